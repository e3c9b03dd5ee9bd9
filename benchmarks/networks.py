"""Network speed and memory: forward and forward+backward per 1000 graphs, per model, task size, ori_dim.

    python benchmarks/networks.py             # sweep -> benchmarks/results/networks.json
    python benchmarks/networks.py --target    # only HEPi at the paper's config, 1000 graphs (the target)

Time: median of ``--repeats`` runs after a warm-up, wall clock and process CPU time, with
``--threads`` intra-op threads; the sweep runs ``--batch`` graphs and also reports seconds per 1000
graphs (time * 1000 / batch). Peak memory: the highest total size of live tensors during one run,
from the PyTorch profiler's memory timeline (tensors created minus destroyed, inputs and weights
included), at the batch that ran.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import torch
from torch.profiler import ProfilerActivity, profile

from hepi.nn import make_policy
from hepi.nn.synthetic import high_res, random_graph
from hepi.tasks.registry import spec as task_spec

EQUIVARIANT = ("hepi", "hepi-attention", "vn-local", "empn", "empn-attention")
MODELS = EQUIVARIANT + ("transformer", "gnn", "heterognn")
OUT = Path(__file__).parent / "results" / "networks.json"


def _step(policy, graph, backward: bool) -> None:
    mean, std = policy.mean_std(graph)
    if backward:
        (mean.square().sum() + std.sum()).backward()


def time_model(policy, graph, backward: bool, repeats: int) -> tuple[float, float]:
    """Median wall time and median process CPU time (s) of one forward (+ backward) pass.

    One warm-up pass first. CPU time counts every thread of this process, so on a shared machine
    it is the steadier figure; with one thread it is about the wall time of an idle machine.
    """
    wall, cpu = [], []
    for i in range(repeats + 1):
        policy.zero_grad(set_to_none=True)
        t0, c0 = time.perf_counter(), time.process_time()
        if backward:
            _step(policy, graph, True)
        else:
            with torch.no_grad():
                _step(policy, graph, False)
        if i:
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu)


def peak_memory(policy, graph, backward: bool) -> int:
    """Peak bytes of live tensors during one forward (+ backward) pass."""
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
    return peak


def measure(name: str, spec, batch: int, ori_dim: int | None, repeats: int, memory: bool,
            num_obj: int | None = None) -> dict:
    """Forward and forward+backward seconds (and peak bytes) for ``batch`` graphs."""
    torch.manual_seed(0)
    options = {} if ori_dim is None else {"ori_dim": ori_dim}
    policy = make_policy(name, spec, **options)
    graph = random_graph(spec, batch, min_real=num_obj or spec.num_obj)  # every node real
    row = {"model": name, "task": spec.name, "num_obj": graph.obj.num_nodes, "num_act": spec.num_act,
           "ori_dim": ori_dim, "batch": batch}
    for backward, key in ((False, "forward"), (True, "forward_backward")):
        row[f"{key}_s"], row[f"{key}_cpu_s"] = time_model(policy, graph, backward, repeats)
        row[f"{key}_s_per_1000"] = row[f"{key}_s"] * 1000 / batch
        row[f"{key}_cpu_s_per_1000"] = row[f"{key}_cpu_s"] * 1000 / batch
        if memory:
            row[f"{key}_peak_mib"] = peak_memory(policy, graph, backward) / 2**20
    return row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--target", action="store_true",
                        help="only HEPi, rigid-sliding, 1000 graphs, ori_dim 16")
    parser.add_argument("--models", nargs="*", default=list(MODELS))
    parser.add_argument("--batch", type=int, default=100, help="graphs per sweep measurement")
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--table", type=Path, help="print the Markdown tables of a results JSON and exit")
    args = parser.parse_args(argv)
    if args.table:
        print(markdown_tables(json.loads(args.table.read_text())["rows"]))
        return 0
    torch.set_num_threads(args.threads)
    rows = []

    def run(*a, **kw):
        row = measure(*a, **kw)
        rows.append(row)
        print(json.dumps(row))

    if args.target:
        run("hepi", task_spec("rigid-sliding"), 1000, 16, args.repeats, memory=True)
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
    out = args.out.with_name("networks_target.json") if args.target else args.out
    out.parent.mkdir(parents=True, exist_ok=True)
    meta = {"machine": _cpu_name(), "threads": args.threads, "torch": torch.__version__,
            "load_average": os.getloadavg(), "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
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
