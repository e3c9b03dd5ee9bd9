"""Success rates of the true-state scripted controllers on the rigid tasks.

Runs ``--episodes`` episodes per task (one lockstep batch of that many envs, seed ``--seed``),
prints the success rate and the final errors, and writes JSON.

    python benchmarks/scripted_rigid.py [--episodes 256] [--seed 0] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

import hepi
from hepi.tasks.scripted import scripted_policy

RIGID_TASKS = ("rigid-sliding", "rigid-pushing", "rigid-insertion", "rigid-insertion-two-agents")
DEFAULT_OUT = Path(__file__).parent / "results" / "scripted_rigid.json"


def run(task_id: str, episodes: int, seed: int) -> dict:
    """One episode in each of ``episodes`` envs; success and errors at the episode's end."""
    task = hepi.make(task_id, num_envs=episodes, seed=seed)
    policy = scripted_policy(task)
    obs = task.reset()
    ret = torch.zeros(episodes)
    t0 = time.perf_counter()
    for step in range(task.HORIZON):
        if step == task.HORIZON - 1:
            dist, angle = task.pose_errors()  # the state the last action starts from
        obs, reward, _, _, info = task.step(policy(obs))
        ret += reward
    success = info["success"].numpy()
    names = np.array(task.shapes)[task.env_shape]
    return {
        "task": task_id,
        "episodes": episodes,
        "seed": seed,
        "success_rate": float(success.mean()),
        "per_shape": {s: float(success[names == s].mean()) for s in task.shapes},
        "median_pos_error_before_last_step": float(np.median(dist)),
        "median_angle_before_last_step": float(np.median(angle)),
        "mean_return": float(ret.mean()),
        "instabilities": task.total_instabilities,
        "seconds": time.perf_counter() - t0,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(RIGID_TASKS))
    parser.add_argument("--episodes", type=int, default=256)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    rows = []
    for task_id in args.tasks:
        r = run(task_id, args.episodes, args.seed)
        rows.append(r)
        print(f"{task_id:<28} success {r['success_rate']:.3f} ({args.episodes} episodes)  "
              f"return {r['mean_return']:.2f}  instabilities {r['instabilities']}", flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"results": rows}, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
