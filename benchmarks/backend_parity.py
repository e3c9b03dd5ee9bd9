"""MuJoCo Warp against MuJoCo's C engine on the same scenes and actions, per task: the largest
differences of state, observation and reward over a few env steps, and the frames/s of each.

Both tasks are built with the same seed (the same scenes) and start each measurement from MuJoCo's
state; each env step applies the same random action to both. Beside them, the sensitivity of the
dynamics themselves: MuJoCo again, with its state rounded to float32 before every env step (what a
float32 engine keeps of it), against the unrounded run: where contacts and flex bodies amplify
rounding, the backends can agree no better than this. Warp runs on ``--warp-device`` (its "cpu"
here: slow, for agreement, not speed; frames/s are timed after a warm-up step that compiles the
kernels).

    python benchmarks/backend_parity.py [--num-envs 16] [--steps 10] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import mujoco
import numpy as np
import torch

import hepi

DEFAULT_OUT = Path(__file__).parent / "results" / "backend_parity.json"


def compare(task_id: str, num_envs: int, steps: int, warp_device: str) -> dict:
    ref = hepi.make(task_id, num_envs=num_envs, seed=3, nthread=1)
    rounded = hepi.make(task_id, num_envs=num_envs, seed=3, nthread=1)
    warp = hepi.make(task_id, num_envs=num_envs, seed=3, backend="mujoco-warp", warp_device=warp_device)
    ref.reset(), rounded.reset(), warp.reset()
    g = torch.Generator().manual_seed(0)
    actions = [torch.rand((num_envs, *ref.action_shape), generator=g) * 2 - 1 for _ in range(steps + 1)]
    for task in (ref, rounded, warp):  # warm-up: Warp compiles its kernels
        task.step(actions[0])
    rounded.batch.state[:] = ref.batch.state
    warp.batch.state[:] = ref.batch.state
    worst = {k: {"qpos": 0.0, "qvel": 0.0, "obj_pos": 0.0, "reward_rel": 0.0} for k in ("warp", "rounded")}
    seconds = {"mujoco": 0.0, "mujoco-warp": 0.0}
    for action in actions[1:]:
        start = time.perf_counter()
        obs_r, rew_r, *_ = ref.step(action)
        seconds["mujoco"] += time.perf_counter() - start
        start = time.perf_counter()
        out_w = warp.step(action)
        seconds["mujoco-warp"] += time.perf_counter() - start
        rounded.batch.state[:] = rounded.batch.state.astype(np.float32)  # what a float32 state keeps
        out_f = rounded.step(action)
        for key, task, (obs, rew, *_) in (("warp", warp, out_w), ("rounded", rounded, out_f)):
            w = worst[key]
            w["qpos"] = max(w["qpos"], float(np.abs(ref.qpos - task.qpos).max()))
            w["qvel"] = max(w["qvel"], float(np.abs(ref.qvel - task.qvel).max()))
            w["obj_pos"] = max(w["obj_pos"], (obs_r.obj.pos - obs.obj.pos).abs().max().item())
            rel = ((rew_r - rew).abs() / rew_r.abs().clamp_min(1e-6)).max().item()
            w["reward_rel"] = max(w["reward_rel"], rel)
    fps = {k: num_envs * steps / v for k, v in seconds.items()}
    return {"task": task_id, "num_envs": num_envs, "steps": steps, "max_abs_diff": worst["warp"],
            "max_abs_diff_float32_state": worst["rounded"], "fps": fps,
            "fps_ratio_warp": fps["mujoco-warp"] / fps["mujoco"], "warp_groups": len(warp.batch._groups)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", nargs="*", default=hepi.list_tasks())
    parser.add_argument("--num-envs", type=int, default=16)
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--warp-device", default="cpu")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args()
    rows = []
    for task_id in args.tasks:
        rows.append(compare(task_id, args.num_envs, args.steps, args.warp_device))
        r = rows[-1]
        d, f = r["max_abs_diff"], r["max_abs_diff_float32_state"]
        fps = r["fps"]
        print(f"{task_id:28s} warp: qpos {d['qpos']:.1e} qvel {d['qvel']:.1e} obs {d['obj_pos']:.1e} "
              f"reward (rel) {d['reward_rel']:.1e} | float32 state: qpos {f['qpos']:.1e} "
              f"qvel {f['qvel']:.1e} | frames/s {fps['mujoco']:.0f} / {fps['mujoco-warp']:.0f}", flush=True)
    import warp

    machine = {"platform": platform.platform(), "cpu_count": os.cpu_count(), "mujoco": mujoco.__version__,
               "warp": warp.__version__, "torch": torch.__version__}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"machine": machine, "warp_device": args.warp_device, "rows": rows},
                                   indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
