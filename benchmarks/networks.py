"""Network speed and memory: forward and forward+backward per 1000 graphs, per model, task size, ori_dim.

    python benchmarks/networks.py             # sweep -> benchmarks/results/networks.json
    python benchmarks/networks.py --target    # only HEPi at the paper's config, 1000 graphs (the target)
    python benchmarks/networks.py --components --batch 250 --threads 1   # HEPi time per component + FLOPs
    python benchmarks/networks.py --target --precision bfloat16 --shards 2   # mixed precision, 2 shards

Time: median of ``--repeats`` runs after a warm-up, wall clock and process CPU time, with
``--threads`` intra-op threads; the sweep runs ``--batch`` graphs and also reports seconds per 1000
graphs (time * 1000 / batch). Peak memory: the highest total size of live tensors during one run,
from the PyTorch profiler's memory timeline (tensors created minus destroyed, inputs and weights
included), at the batch that ran (with ``--shards``: measured unsharded, the same tensors live at
once). glibc keeps freed memory (hepi.rl.memory.keep_freed_memory).

``--shards N``: forward+backward of N batch shards on N worker threads with one torch thread each
(hepi.nn.parallel.ShardedBackward); the forward-only row then uses the calling thread's ``--threads``.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import statistics
import time
from pathlib import Path

import torch
from torch.profiler import ProfilerActivity, profile

from hepi.nn import make_policy
from hepi.nn.parallel import ShardedBackward
from hepi.nn.synthetic import high_res, random_graph
from hepi.rl.memory import keep_freed_memory
from hepi.tasks.registry import spec as task_spec

EQUIVARIANT = ("hepi", "hepi-attention", "vn-local", "empn", "empn-attention")
MODELS = EQUIVARIANT + ("transformer", "gnn", "heterognn")
OUT = Path(__file__).parent / "results" / "networks.json"


def _loss(policy, graph):
    mean, std = policy.mean_std(graph)
    return mean.square().sum() + std.sum(), {}


def _step(policy, graph, backward: bool, shards: ShardedBackward | None = None) -> None:
    if not backward:
        _loss(policy, graph)
    elif shards is None:
        _loss(policy, graph)[0].backward()
    else:
        shards(lambda s: _loss(policy, graph.index(s)), graph.batch_size)


def time_model(policy, graph, backward: bool, repeats: int, shards: ShardedBackward | None = None
               ) -> tuple[float, float]:
    """Median wall time and median process CPU time (s) of one forward (+ backward) pass.

    One warm-up pass first. CPU time counts every thread of this process, so on a shared machine
    it is the steadier figure; with one thread it is about the wall time of an idle machine.
    """
    wall, cpu = [], []
    for i in range(repeats + 1):
        policy.zero_grad(set_to_none=True)
        t0, c0 = time.perf_counter(), time.process_time()
        if backward:
            _step(policy, graph, True, shards)
        else:
            with torch.no_grad():
                _step(policy, graph, False)
        if i:
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu)


def peak_memory(policy, graph, backward: bool) -> int:
    """Peak bytes of live tensors during one forward (+ backward) pass.

    The profiler's records sit in reference cycles; until collected, every garbage-collector pass
    walks them, and later passes of the network ran ~18% slower (2 shards, bf16): collected here.
    """
    policy.zero_grad(set_to_none=True)
    with profile(activities=[ProfilerActivity.CPU], profile_memory=True, record_shapes=True,
                 with_stack=True) as prof:
        if backward:
            _step(policy, graph, True)
        else:
            with torch.no_grad():
                _step(policy, graph, False)
    live = peak = 0
    for _, action, _, size in sorted(prof._memory_profile().timeline, key=lambda e: e[0]):
        name = action.name
        if name in ("PREEXISTING", "CREATE"):
            live += size
        elif name == "DESTROY":
            live -= size
        peak = max(peak, live)
    del prof
    gc.collect()
    return peak


# profiler labels (record_function scopes in hepi/nn/kernels.py, autograd nodes, aten ops) per component
COMPONENTS = {
    "basis MLP (edge rows)": ("basis_mlp",),
    "kernel projection": ("kernel_projection",),
    "spatial aggregation": ("spatial_aggregation",),
    "fibre mixing": ("FibreMix", "FibreMixBackward"),
    "GELU MLPs (ConvNeXt, node rows)": ("GeluMLP", "GeluMLPBackward"),
    "LayerNorm": ("aten::native_layer_norm", "aten::native_layer_norm_backward"),
}


def hepi_macs(batch: int, num_obj: int, k: int, num_act: int, ori: int, hidden: int, widening: int,
              poly: int, inputs: int) -> dict[str, float]:
    """Forward multiply-adds per component of HEPi with one object layer and one actuator layer.

    Edge rows: object edges B N k and object-to-actuator edges B A N, each times ``ori`` orientations;
    node rows: B N ori (object ConvNeXt) and B A ori (actuator). ``poly`` polynomial features,
    ``inputs`` lifted input channels (scalars + vectors).
    """
    edge_rows = batch * (num_obj * k + num_act * num_obj) * ori
    node_rows = batch * (num_obj + num_act) * ori
    return {
        "basis MLP (edge rows)": edge_rows * (poly * hidden + hidden * hidden),
        "kernel projection": edge_rows * hidden * hidden,
        "spatial aggregation": edge_rows * hidden,
        "fibre mixing": node_rows * ori * hidden,
        "GELU MLPs (ConvNeXt, node rows)": node_rows * 2 * widening * hidden * hidden,
        "LayerNorm": node_rows * hidden,
        "embedding and readout": node_rows * inputs * hidden,
    }


def components(batch: int, repeats: int) -> dict:
    """HEPi at the paper's config on rigid-sliding graphs: profiler CPU time per component (fwd+bwd)."""
    spec = task_spec("rigid-sliding")
    torch.manual_seed(0)
    policy = make_policy("hepi", spec, ori_dim=16)
    graph = random_graph(spec, batch, min_real=spec.num_obj)
    total = time_model(policy, graph, True, repeats)[1]
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        _step(policy, graph, True)
    by_key = {e.key: e.cpu_time_total / 1e6 for e in prof.key_averages()}
    profiled = sum(e.self_cpu_time_total for e in prof.key_averages()) / 1e6
    seconds = {name: sum(by_key.get(k, 0.0) for k in keys) for name, keys in COMPONENTS.items()}
    macs = hepi_macs(batch, spec.num_obj, 3, spec.num_act, 16, 64, 4, 6,
                     len(spec.obj_scalar) + len(spec.obj_vec))
    return {"batch": batch, "fwd_bwd_cpu_s": total, "profiled_cpu_s": profiled,
            "component_cpu_s": seconds, "forward_gmac": {k: v / 1e9 for k, v in macs.items()}}


def measure(name: str, spec, batch: int, ori_dim: int | None, repeats: int, memory: bool,
            num_obj: int | None = None, precision: str = "float32", shards: int = 1) -> dict:
    """Forward and forward+backward seconds (and peak bytes) for ``batch`` graphs."""
    torch.manual_seed(0)
    options = {} if ori_dim is None else {"ori_dim": ori_dim}
    if precision != "float32":
        options["precision"] = precision
    policy = make_policy(name, spec, **options)
    graph = random_graph(spec, batch, min_real=num_obj or spec.num_obj)  # every node real
    row = {"model": name, "task": spec.name, "num_obj": graph.obj.num_nodes, "num_act": spec.num_act,
           "ori_dim": ori_dim, "batch": batch, "precision": precision, "shards": shards}
    pool = ShardedBackward(shards) if shards > 1 else None
    passes = ((False, "forward"), (True, "forward_backward"))
    for backward, key in passes:
        row[f"{key}_s"], row[f"{key}_cpu_s"] = time_model(policy, graph, backward, repeats,
                                                          pool if backward else None)
        row[f"{key}_s_per_1000"] = row[f"{key}_s"] * 1000 / batch
        row[f"{key}_cpu_s_per_1000"] = row[f"{key}_cpu_s"] * 1000 / batch
    for backward, key in passes if memory else ():  # memory last, see peak_memory
        # the profiler sees only this thread's tensors: shards run here one after the other
        row[f"{key}_peak_mib"] = peak_memory(policy, graph, backward) / 2**20
    return row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--target", action="store_true",
                        help="only HEPi, rigid-sliding, 1000 graphs, ori_dim 16")
    parser.add_argument("--components", action="store_true",
                        help="HEPi at the paper's config: CPU time per component and FLOP budget")
    parser.add_argument("--models", nargs="*", default=list(MODELS))
    parser.add_argument("--batch", type=int, default=100, help="graphs per sweep measurement")
    parser.add_argument("--precision", default="float32", choices=("float32", "bfloat16"),
                        help="the equivariant models' compute precision (--target only)")
    parser.add_argument("--shards", type=int, default=1,
                        help="forward+backward in this many batch shards on worker threads (--target only)")
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--table", type=Path, help="print the Markdown tables of a results JSON and exit")
    args = parser.parse_args(argv)
    if args.table:
        print(markdown_tables(json.loads(args.table.read_text())["rows"]))
        return 0
    torch.set_num_threads(args.threads)
    kept = keep_freed_memory()  # as hepi train does (configs/config.yaml keep_freed_memory)
    rows = []

    def run(*a, **kw):
        row = measure(*a, **kw)
        rows.append(row)
        print(json.dumps(row))

    if args.components:
        result = components(args.batch, args.repeats)
        print(json.dumps(result, indent=1))
        out = args.out.with_name("networks_components.json")
        result["meta"] = {"machine": _cpu_name(), "threads": args.threads, "torch": torch.__version__,
                          "load_average": os.getloadavg()}
        out.write_text(json.dumps(result, indent=1))
        return 0
    if args.target:
        run("hepi", task_spec("rigid-sliding"), 1000, 16, args.repeats, memory=True,
            precision=args.precision, shards=args.shards)
    else:
        for name in args.models:
            for task in ("rigid-sliding", "rigid-insertion-two-agents", "rope-shaping", "cloth-hanging"):
                for ori in ((8, 16, 24) if name in EQUIVARIANT else (None,)):
                    run(name, task_spec(task), args.batch, ori, args.repeats, memory=True)
        for n in (25, 100, 500, 2000):  # growth with object nodes (kNN graphs), same total nodes
            spec = high_res(task_spec("rigid-pushing"), n)
            for name in ("hepi", "empn", "transformer"):
                run(name, spec, max(1, 2500 // n), 16 if name in EQUIVARIANT else None, args.repeats,
                    memory=False)
    suffix = "".join(f"_{tag}" for tag, on in ((args.precision, args.precision != "float32"),
                                                  (f"{args.shards}shards", args.shards > 1),
                                                  (f"{args.threads}thread", args.threads != 2)) if on)
    out = args.out.with_name(f"networks_target{suffix}.json") if args.target else args.out
    out.parent.mkdir(parents=True, exist_ok=True)
    meta = {"machine": _cpu_name(), "threads": args.threads, "torch": torch.__version__,
            "keep_freed_memory": kept, "repeats": args.repeats, "load_average": os.getloadavg(),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
    out.write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    return 0


def markdown_tables(rows: list[dict]) -> str:
    """Per model and task: seconds per 1000 graphs (wall / CPU) and peak MiB; then node growth."""
    lines = ["| model | task | ori_dim | fwd s/1000 (wall / CPU) | fwd+bwd s/1000 (wall / CPU) | "
             "peak MiB fwd / fwd+bwd (batch) |", "|---|---|---|---|---|---|"]
    growth = ["| model | object nodes | graphs | fwd+bwd s per graph (wall / CPU) |", "|---|---|---|---|"]
    for r in rows:
        if "forward_peak_mib" in r:
            lines.append(
                f"| {r['model']} | {r['task']} | {r['ori_dim'] or '-'} | "
                f"{r['forward_s_per_1000']:.2f} / {r['forward_cpu_s_per_1000']:.2f} | "
                f"{r['forward_backward_s_per_1000']:.2f} / {r['forward_backward_cpu_s_per_1000']:.2f} | "
                f"{r['forward_peak_mib']:.0f} / {r['forward_backward_peak_mib']:.0f} ({r['batch']}) |")
        else:
            growth.append(f"| {r['model']} | {r['num_obj']} | {r['batch']} | "
                          f"{r['forward_backward_s'] / r['batch']:.4f} / "
                          f"{r['forward_backward_cpu_s'] / r['batch']:.4f} |")
    return "\n".join(lines + [""] + growth)


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return f"{line.split(':', 1)[1].strip()} x {os.cpu_count()}"
    except OSError:
        pass
    return platform.machine()


if __name__ == "__main__":
    raise SystemExit(main())
