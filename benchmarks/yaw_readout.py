"""Can HEPi read Rigid-Sliding's yaw command from the paper's features? A supervised probe.

On fixed random sliding scenes (all ten shapes, ``features="paper"``), HEPi at the CPU preset's size
(ori_dim 8, hidden 32) regresses the second action vector onto the vector that a yaw rule turns
into w = gain sin(yaw error) - the part of the yaw command a policy must learn from the object
nodes' d_target vectors. Two choices are crossed, each as a ratio in one run:

* the yaw rule: "along" (target v2 = sin(err) * heading) or "heading" (v2 = sin(err) * z x heading);
* on sliding, the length unit of edge offsets (``TaskSpec.length_scale``): 1 m or the rigid tasks'
  0.1 m; on insertion (``--task rigid-insertion``: 3D HEPi, hemisphere grid, eight shapes, 0.1 m),
  the model's ``handed`` invariant (o x rel) . z off or on.

Writes benchmarks/results/yaw_readout[-<task>].json: the mean squared error (relative to the
target's variance) after each block of Adam steps, per configuration.

    python benchmarks/yaw_readout.py [--task rigid-sliding] [--steps 300] [--scenes 512]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np
import torch

import hepi
from hepi.nn import make_policy
from hepi.rl.normalize import VecNormalizer

RESULTS = Path(__file__).parent / "results"
YAW_QPOS = {"rigid-sliding": 2, "rigid-insertion": 3}  # the yaw hinge's qpos index


def targets(task, rule: str) -> torch.Tensor:
    """[B, 2] the v2 whose yaw rule gives gain * sin(goal yaw - yaw)."""
    yaw = task.qpos[:, YAW_QPOS[task.NAME]]
    err = np.sin(np.arctan2(task.goal_heading[:, 1], task.goal_heading[:, 0]) - yaw)
    lever = task.lever()
    across = np.stack([-lever[:, 1], lever[:, 0], np.zeros(len(lever))], 1)  # z x heading
    direction = (lever if rule == "along" else across)[:, : task.spec.dim]
    return torch.tensor(err[:, None] * direction, dtype=torch.float32)


def probe(task, obs, rule: str, length_scale: float, handed: bool | None, steps: int, every: int,
          seed: int = 0) -> list[float]:
    spec = dataclasses.replace(task.spec, length_scale=length_scale)
    norm = VecNormalizer({"obj": len(spec.obj_vec), "act": len(spec.act_vec), "critic": len(spec.critic_vec)})
    norm.update(obs)
    x, y = norm(obs), targets(task, rule)
    variance = float((y**2).sum(-1).mean())
    torch.manual_seed(seed)
    policy = make_policy("hepi", spec, ori_dim=8, hidden=32, handed=handed)
    opt = torch.optim.Adam(policy.parameters(), lr=1e-3)
    gen = torch.Generator().manual_seed(seed)
    curve = []
    for step in range(1, steps + 1):
        idx = torch.randint(0, len(y), (128,), generator=gen)
        loss = ((policy.mean_std(x.index(idx))[0][:, 0, 1] - y[idx]) ** 2).sum(-1).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step % every == 0:
            with torch.no_grad():
                mse = ((policy.mean_std(x)[0][:, 0, 1] - y) ** 2).sum(-1).mean().item()
            curve.append(mse / variance)
    return curve


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="rigid-sliding", choices=sorted(YAW_QPOS))
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--every", type=int, default=50)
    parser.add_argument("--scenes", type=int, default=512)
    args = parser.parse_args()
    torch.set_num_threads(1)
    task = hepi.make(args.task, args.scenes, seed=0, nthread=1)
    obs = task.reset()
    results = []
    second = [(1.0, None), (0.1, None)] if task.spec.dim == 2 else [(0.1, False), (0.1, True)]
    for rule in ("along", "heading"):
        for scale, handed in second:
            start = time.perf_counter()
            curve = probe(task, obs, rule, scale, handed, args.steps, args.every)
            results.append({"rule": rule, "length_scale": scale, "handed": handed, "relative_mse": curve,
                            "seconds": time.perf_counter() - start})
            print(f"rule {rule:8s} length_scale {scale:4.2f} handed {handed!s:5s}: relative MSE every "
                  f"{args.every} steps " + " ".join(f"{v:.3f}" for v in curve), flush=True)
    out = RESULTS / ("yaw_readout.json" if args.task == "rigid-sliding" else f"yaw_readout-{args.task}.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    summary = {"task": args.task, "steps": args.steps, "every": args.every, "scenes": args.scenes,
               "model": "hepi ori_dim 8 hidden 32", "features": "paper", "results": results}
    out.write_text(json.dumps(summary, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
