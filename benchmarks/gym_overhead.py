"""The Gymnasium vector env's step against the native ``task.step`` it wraps (hepi.gym).

Two tasks of the same size and seed, one behind ``HepiVectorEnv`` (numpy actions in, numpy
observations and Gymnasium's vector infos out, the final observation kept at the horizon) and
one native (torch actions, a Graph out), step through the same full episodes with the same
pre-drawn actions; env step k and native step k alternate (their order flipping every step), so
both see the same load on a shared machine. The ratio of the total times is the overhead
(target: at most 1.10). Prints a line per observation mode and writes JSON.

    python benchmarks/gym_overhead.py [--task rigid-sliding] [--num-envs 256] [--episodes 5] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import gymnasium
import mujoco
import numpy as np
import torch

import hepi
from hepi.gym.env import HepiVectorEnv

DEFAULT_OUT = Path(__file__).parent / "results" / "gym_overhead.json"


def machine() -> dict:
    return {"platform": platform.platform(), "processor": platform.processor(), "cpu_count": os.cpu_count(),
            "mujoco": mujoco.__version__, "torch": torch.__version__, "gymnasium": gymnasium.__version__}


def measure(task_id: str, num_envs: int, episodes: int, obs_mode: str, seed: int = 0) -> dict:
    """Total step time (s) of the vector env and of the native task over the same episodes."""
    envs = HepiVectorEnv(task_id, num_envs, obs_mode=obs_mode, seed=seed)
    task = hepi.make(task_id, num_envs, seed=seed)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (task.HORIZON, num_envs, *task.action_shape)).astype(np.float32)
    flat = actions.reshape(task.HORIZON, *envs.action_space.shape)
    envs.reset(seed=seed)
    task.reset()
    gym_t = native_t = 0.0
    per_episode = []
    for _ in range(episodes):
        gym_0, native_0 = gym_t, native_t
        for k in range(task.HORIZON):
            for gym_turn in ((True, False) if k % 2 else (False, True)):
                t0 = time.perf_counter()
                if gym_turn:
                    envs.step(flat[k])
                    gym_t += time.perf_counter() - t0
                else:
                    task.step(torch.from_numpy(actions[k]))
                    native_t += time.perf_counter() - t0
        per_episode.append((gym_t - gym_0) / (native_t - native_0))
    steps = episodes * task.HORIZON
    return {"task": task_id, "num_envs": num_envs, "obs_mode": obs_mode, "steps": steps,
            "gym_ms_per_step": 1e3 * gym_t / steps, "native_ms_per_step": 1e3 * native_t / steps,
            "ratio": gym_t / native_t, "episode_ratios": per_episode}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="rigid-sliding")
    parser.add_argument("--num-envs", type=int, default=256)
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args()
    rows = []
    for mode in ("dict", "flat"):
        row = measure(args.task, args.num_envs, args.episodes, mode)
        rows.append(row)
        print(f"{row['task']} B={row['num_envs']} {mode:<5} gym {row['gym_ms_per_step']:.3f} ms/step, "
              f"native {row['native_ms_per_step']:.3f} ms/step, ratio {row['ratio']:.3f}", flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    note = "ratio = vector env step time / task.step time over the same episodes (1.0 = no overhead)"
    args.out.write_text(json.dumps({"machine": machine(), "note": note, "rows": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
