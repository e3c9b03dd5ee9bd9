"""Env throughput of the deformable tasks against bare ``mujoco.batch.Batch.step``, and memory per env.

Throughput uses ``measure`` of ``benchmarks/env_throughput.py`` (one full episode through
``task.step`` against a bare replay of the same physics steps on the same models, fastest of
``--repeats``). Memory per env: the resident-memory growth of building, resetting and stepping
the largest batch minus that of the smallest, per env of difference (fixed costs cancel), each
in a fresh interpreter.

    python benchmarks/env_throughput_deformable.py                  # B = 64 and 256, all three
    python benchmarks/env_throughput_deformable.py --sizes 16 --repeats 1 --tasks rope-closing
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import torch

import hepi

sys.path.insert(0, str(Path(__file__).parent))
from env_throughput import RATIO_NOTE, machine, measure_sizes  # noqa: E402

TASKS = ("rope-closing", "rope-shaping", "cloth-hanging")
DEFAULT_OUT = Path(__file__).parent / "results" / "env_throughput_deformable.json"


def rss_bytes() -> int:
    """Resident memory of this process (bytes), from /proc."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def memory_growth(task_id: str, num_envs: int) -> int:
    """Resident-memory growth (bytes) of building, resetting and stepping ``num_envs`` envs."""
    before = rss_bytes()
    task = hepi.make(task_id, num_envs=num_envs, seed=0)
    task.reset()
    task.step(torch.zeros(num_envs, *task.action_shape))
    return rss_bytes() - before


def memory_per_env(task_id: str, small: int, large: int) -> float:
    """KiB per env: (growth for ``large`` envs - growth for ``small``) / (large - small), each
    measured in a fresh interpreter (freed memory of earlier runs would hide the growth)."""
    growth = []
    for n in (small, large):
        code = f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); " \
               f"from env_throughput_deformable import memory_growth; print(memory_growth({task_id!r}, {n}))"
        out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
        growth.append(int(out.stdout.split()[-1]))
    return (growth[1] - growth[0]) / (large - small) / 1024


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS))
    parser.add_argument("--sizes", nargs="+", type=int, default=[64, 256])
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--memory-only", action="store_true", help="only measure memory; merge into --out")
    args = parser.parse_args(argv)
    if args.memory_only:
        result = json.loads(args.out.read_text()) if args.out.exists() else {}
        memory = result.setdefault("memory_per_env_kib", {})
        for task_id in args.tasks:
            memory[task_id] = round(memory_per_env(task_id, min(args.sizes), max(args.sizes)), 1)
            print(f"{task_id:<16} memory per env: {memory[task_id]} KiB", flush=True)
        args.out.write_text(json.dumps(result, indent=2) + "\n")
        return 0
    torch.set_num_threads(1)  # the graphs are small; more threads only contend
    rows, memory = [], {}
    print(f"{'task':<28}{'B':>6}{'env frames/s':>14}{'env phys/s':>12}{'bare phys/s':>13}{'ratio':>7}")
    for task_id in args.tasks:
        rows += measure_sizes(task_id, args.sizes, args.repeats)
        if len(args.sizes) > 1:
            memory[task_id] = round(memory_per_env(task_id, min(args.sizes), max(args.sizes)), 1)
            print(f"{task_id:<28} memory per env: {memory[task_id]} KiB", flush=True)
    result = {"machine": machine(), "note": RATIO_NOTE, "results": rows, "memory_per_env_kib": memory}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
