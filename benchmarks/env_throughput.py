"""Env throughput of the rigid tasks against bare ``mujoco.batch.Batch.step`` on the same physics.

For each task and batch size B, full episodes (HORIZON env steps, the last one including
the auto-reset and its warm-up) are timed through ``task.step`` with pre-drawn random actions.
The bare run replays exactly the same physics on a second Batch of the same per-env models
from the same start state: the recorded controls, DECIMATION physics steps per env step, and
the WARMUP * DECIMATION steps of the reset. Env step k and bare step k alternate, so both
see the same load on a shared machine; the totals over all repeats give the ratio.
Prints a table and writes JSON.

    python benchmarks/env_throughput.py [--sizes 64 256 1024] [--repeats 3] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import mujoco
import mujoco.batch
import torch

import hepi

RIGID_TASKS = ("rigid-sliding", "rigid-pushing", "rigid-insertion", "rigid-insertion-two-agents")
DEFAULT_OUT = Path(__file__).parent / "results" / "env_throughput.json"


RATIO_NOTE = "ratio = bare Batch.step time / env time over the same physics steps (1.0 = no overhead)"


def machine() -> dict:
    """What the figures were measured on."""
    return {"platform": platform.platform(), "processor": platform.processor(),
            "cpu_count": os.cpu_count(), "mujoco": mujoco.__version__, "torch": torch.__version__}


def measure_sizes(task_id: str, sizes: list[int], repeats: int) -> list[dict]:
    """:func:`measure` at each batch size, printing a table row per size."""
    rows = []
    for n in sizes:
        r = measure(task_id, n, repeats)
        rows.append(r)
        print(f"{task_id:<28}{n:>6}{r['env_frames_per_s']:>14.0f}{r['env_physics_steps_per_s']:>12.0f}"
              f"{r['bare_physics_steps_per_s']:>13.0f}{r['ratio']:>7.2f}", flush=True)
    return rows


def measure(task_id: str, num_envs: int, repeats: int, seed: int = 0) -> dict:
    """Mean env episode time and mean bare replay time (s), and the ratio of throughputs."""
    task = hepi.make(task_id, num_envs, seed=seed)
    g = torch.Generator().manual_seed(seed)
    actions = [torch.rand(num_envs, *task.action_shape, generator=g) * 2 - 1 for _ in range(task.HORIZON)]
    task.reset()
    state0 = {k: getattr(task, k).copy() for k in ("qpos", "qvel")}
    mocap0 = (task.mocap_pos.copy(), task.mocap_quat.copy())
    ctrls = []
    for a in actions:  # untimed pass: record the controls the env writes
        task.step(a)
        ctrls.append(task.ctrl.copy())

    bare = mujoco.batch.Batch(task.model, num_envs, nthread=task.batch.nthread)
    if any(m is not task.model for m in task.models):
        bare.set_models(task.models)
    b_qpos, b_qvel, b_ctrl = bare.bind("qpos"), bare.bind("qvel"), bare.bind("ctrl")
    b_mpos, b_mquat = bare.bind("mocap_pos"), bare.bind("mocap_quat")
    physics_steps = task.HORIZON * task.DECIMATION + task.WARMUP * task.DECIMATION

    env_t = bare_t = 0.0
    last = task.HORIZON - 1
    for _ in range(repeats):
        task.reset()
        bare.reset()
        b_qpos[:], b_qvel[:] = state0["qpos"], state0["qvel"]
        b_mpos[:], b_mquat[:] = mocap0
        for k, (a, c) in enumerate(zip(actions, ctrls, strict=True)):
            t0 = time.perf_counter()
            task.step(a)
            t1 = time.perf_counter()
            b_ctrl[:] = c
            bare.step(nstep=task.DECIMATION)
            if k == last:  # the auto-reset's warm-up
                b_ctrl[:] = 0.0
                bare.step(nstep=task.WARMUP * task.DECIMATION)
            t2 = time.perf_counter()
            env_t += t1 - t0
            bare_t += t2 - t1
    env_t, bare_t = env_t / repeats, bare_t / repeats
    return {
        "task": task_id,
        "num_envs": num_envs,
        "env_steps": task.HORIZON,
        "physics_steps_per_env": physics_steps,
        "env_seconds": env_t,
        "bare_seconds": bare_t,
        "env_frames_per_s": task.HORIZON * num_envs / env_t,
        "env_physics_steps_per_s": physics_steps * num_envs / env_t,
        "bare_physics_steps_per_s": physics_steps * num_envs / bare_t,
        "ratio": bare_t / env_t,
        "instabilities": task.total_instabilities,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(RIGID_TASKS))
    parser.add_argument("--sizes", nargs="+", type=int, default=[64, 256, 1024])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    torch.set_num_threads(2)
    print(f"{'task':<28}{'B':>6}{'env frames/s':>14}{'env phys/s':>12}{'bare phys/s':>13}{'ratio':>7}")
    rows = [r for task_id in args.tasks for r in measure_sizes(task_id, args.sizes, args.repeats)]
    result = {"machine": machine(), "note": RATIO_NOTE, "results": rows}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
