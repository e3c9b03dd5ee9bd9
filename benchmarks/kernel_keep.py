"""The fused kernels with their intermediates kept for backward against recomputed, in one run.

HEPi at the cpu preset's size (ori_dim 8, hidden 32), forward + backward of one minibatch of each
task's cpu preset on synthetic graphs of the task's size (all object nodes real), one thread,
alternating ``hepi.nn.kernels.KEEP_BYTES`` between 0 (recompute in backward) and its default (keep
what fits) step by step, so that the shared machine's load falls on both alike. Reports the medians
of forward and backward seconds and the ratio, and the process's peak memory.

    python benchmarks/kernel_keep.py --repeats 6

Writes benchmarks/results/kernel_keep.json (or ``--out``).
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import time
from pathlib import Path

import torch

from hepi.nn import kernels, make_policy
from hepi.nn.synthetic import random_graph
from hepi.rl.memory import keep_freed_memory
from hepi.tasks.registry import spec

OUT = Path(__file__).parent / "results" / "kernel_keep.json"
MINIBATCH = {"rope-shaping": 200, "rope-closing": 200, "cloth-hanging": 800, "rigid-insertion": 512}


def fwd_bwd(policy: torch.nn.Module, graph) -> tuple[float, float]:
    """Seconds of one forward and one backward of a loss on the policy's mean and std."""
    start = time.perf_counter()
    mean, std = policy.mean_std(graph)
    loss = mean.square().sum() + std.sum()
    mid = time.perf_counter()
    loss.backward()
    return mid - start, time.perf_counter() - mid


def measure(task: str, batch: int, repeats: int) -> dict:
    s = spec(task)
    policy = make_policy("hepi", s, ori_dim=8, hidden=32)
    graph = random_graph(s, batch, min_real=s.num_obj)
    settings = {"recompute": 0, "keep": kernels.KEEP_BYTES}
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in settings}
    try:
        for _ in range(repeats + 1):  # the first round warms up
            for name, budget in settings.items():
                kernels.KEEP_BYTES = budget
                times[name].append(fwd_bwd(policy, graph))
    finally:
        kernels.KEEP_BYTES = settings["keep"]
    row = {"task": task, "batch": batch}
    for name, ts in times.items():
        ts = ts[1:]
        row[name] = {"forward_s": statistics.median(t[0] for t in ts),
                     "backward_s": statistics.median(t[1] for t in ts),
                     "total_s": statistics.median(sum(t) for t in ts)}
    row["ratio"] = row["recompute"]["total_s"] / row["keep"]["total_s"]
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", action="append", default=None, help=f"default: {', '.join(MINIBATCH)}")
    parser.add_argument("--repeats", type=int, default=6)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    torch.set_num_threads(1)
    keep_freed_memory()
    rows = []
    for task in args.task or list(MINIBATCH):
        rows.append(row := measure(task, MINIBATCH.get(task, 200), args.repeats))
        print(f"{task} ({row['batch']} graphs): recompute {row['recompute']['total_s']:.3f} s, keep "
              f"{row['keep']['total_s']:.3f} s (x{row['ratio']:.2f}; backward "
              f"{row['recompute']['backward_s']:.3f} -> {row['keep']['backward_s']:.3f} s)", flush=True)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    args.out.write_text(json.dumps({"keep_bytes": kernels.KEEP_BYTES, "threads": 1, "max_rss_mib": peak,
                                    "rows": rows}, indent=2) + "\n")
    print(f"peak memory {peak:.0f} MiB; wrote {args.out}")


if __name__ == "__main__":
    main()
