"""Env throughput of the deformable tasks against bare ``mujoco.batch.Batch.step``.

For each task and batch size B, one run times (a) ``task.step`` with random actions (physics,
action mapping, observation graph, reward, success, auto-resets) and (b) ``Batch.step`` alone over
the same models, the same number of physics steps per env step and the same thread count.
Frames = env steps x envs. Memory per env = the difference of the resident-memory growth of building and
running the largest and the smallest batch, per env of difference (fixed costs cancel).

    python benchmarks/env_throughput_deformable.py                 # B = 64 and 256, all tasks
    python benchmarks/env_throughput_deformable.py --steps 20 --tasks rope-closing
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import mujoco.batch
import numpy as np
import torch

import hepi

RESULTS = Path(__file__).parent / "results" / "env_throughput_deformable.json"
TASKS = ("rope-closing", "rope-shaping", "cloth-hanging")


def rss_bytes() -> int:
    """Resident memory of this process (bytes), from /proc."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def time_task(task, steps: int, rng: np.random.Generator) -> float:
    """Frames per second of ``task.step`` over ``steps`` env steps (after one warm-up step)."""
    actions = torch.from_numpy(rng.uniform(-1, 1, (steps + 1, task.num_envs, *task.action_shape))).float()
    task.step(actions[0])
    start = time.perf_counter()
    for a in actions[1:]:
        task.step(a)
    return steps * task.num_envs / (time.perf_counter() - start)


def time_bare(task, steps: int, nthread: int) -> float:
    """Frames per second of bare ``Batch.step`` on the task's models, same physics steps per frame."""
    batch = mujoco.batch.Batch(task.model, task.num_envs, nthread=nthread)
    if any(m is not task.model for m in task.models):
        batch.set_models(task.models)
    batch.bind("qpos")[:] = task.qpos  # start from the task's scenes
    ctrl = batch.bind("ctrl")
    ctrl[:] = np.random.default_rng(0).uniform(-1, 1, ctrl.shape)
    batch.step(nstep=task.DECIMATION)
    start = time.perf_counter()
    for _ in range(steps):
        batch.step(nstep=task.DECIMATION)
    return steps * task.num_envs / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[64, 256])
    parser.add_argument("--steps", type=int, default=50, help="env steps timed per measurement")
    parser.add_argument("--nthread", type=int, default=1, help="physics threads (default 1: per core)")
    parser.add_argument("--tasks", nargs="+", default=[t for t in TASKS if t in hepi.list_tasks()])
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    results = json.loads(args.out.read_text()) if args.out.exists() else {}
    for task_id in args.tasks:
        entry = {"nthread": args.nthread, "steps": args.steps, "machine": platform.machine()}
        rss, alive = [], []  # tasks stay alive so that each one's memory growth is its own
        for size in sorted(args.sizes):
            before = rss_bytes()
            task = hepi.make(task_id, num_envs=size, seed=0, nthread=args.nthread)
            task.reset()
            rng = np.random.default_rng(0)
            fps = time_task(task, args.steps, rng)
            rss.append((size, rss_bytes() - before))
            bare = time_bare(task, args.steps, args.nthread)
            entry[f"B{size}"] = {
                "frames_per_s": round(fps, 1),
                "bare_batch_frames_per_s": round(bare, 1),
                "ratio": round(fps / bare, 3),
                "physics_steps_per_s": round(fps * task.DECIMATION, 1),
            }
            print(task_id, size, json.dumps(entry[f"B{size}"]), flush=True)
            alive.append(task)
        if len(rss) > 1:
            (b0, m0), (b1, m1) = rss[0], rss[-1]
            entry["memory_per_env_kib"] = round((m1 - m0) / (b1 - b0) / 1024, 1)
        results[task_id] = entry
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
