"""Does the trainer's update move the policy's translation toward the target? A probe of learning.

For a few training iterations of the CPU preset (real task, real HEPi + TRPL), after each collection:

* ``cos``: mean over samples of cos(mean action v1, -pos), pos = the actuator's ``pos`` feature
  (object or gripper relative to the target), so 1 = the translation heads for the target;
* ``speed``: mean |v1| (m/s);
* ``signal``: E[((a - mu) . -pos/|pos|) A] / std((a - mu) . -pos/|pos|), with A the standardized
  GAE advantages: > 0 when the sampled actions that head for the target more than the mean did
  were judged better, which is the direction the policy-gradient step takes;
* ``value_error``: mean (returns - values)^2 of the batch.

Settings are Hydra overrides on top of ``preset=cpu task=<task>``, one configuration per
``--setting`` (crossed with each ``--task``). Writes benchmarks/results/translation_probe.json.

    python benchmarks/translation_probe.py --task rigid-sliding --task rigid-insertion \
        --setting "" --setting "trust_region.coef=1.0" [--iterations 12]
"""

from __future__ import annotations

import argparse
import json
import shlex
import time
from pathlib import Path

import torch

from hepi.rl.train_cli import compose_config
from hepi.rl.trainer import Trainer

OUT = Path(__file__).parent / "results" / "translation_probe.json"


def probe(task: str, overrides: list[str], iterations: int) -> list[dict[str, float]]:
    cfg = compose_config(["preset=cpu", f"task={task}", "tensorboard=false", *overrides])
    trainer = Trainer(cfg, run_dir=None, progress=False)
    ipos = trainer.spec.act_vec.index("pos")
    rows = []
    for _ in range(iterations):
        batch, _ = trainer.collect()
        mu = batch.means[:, 0, 0]  # [N, dim] first actuator's first vector
        pos = batch.obs.act.vec[:, 0, ipos, : mu.shape[1]]
        to_target = -pos / pos.norm(dim=-1, keepdim=True).clamp_min(1e-6)
        cos = (mu * to_target).sum(-1) / mu.norm(dim=-1).clamp_min(1e-9)
        along = ((batch.actions[:, 0, 0] - mu) * to_target).sum(-1)
        adv = (batch.advantages - batch.advantages.mean()) / batch.advantages.std()
        rows.append({"cos": float(cos.mean()), "speed": float(mu.norm(dim=-1).mean()),
                     "signal": float((along * adv).mean() / along.std()),
                     "value_error": float(((batch.returns - batch.values) ** 2).mean())})
        trainer.update(batch)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", action="append", default=None)
    parser.add_argument("--setting", action="append", default=None, help="Hydra overrides, space-separated")
    parser.add_argument("--iterations", type=int, default=12)
    args = parser.parse_args()
    torch.set_num_threads(1)
    results = []
    for task in args.task or ["rigid-sliding", "rigid-insertion"]:
        for setting in args.setting or [""]:
            start = time.perf_counter()
            rows = probe(task, shlex.split(setting), args.iterations)
            results.append({"task": task, "setting": setting, "iterations": rows,
                            "seconds": time.perf_counter() - start})
            print(f"{task} [{setting or 'preset'}]: cos " + " ".join(f"{r['cos']:+.2f}" for r in rows)
                  + " | signal " + " ".join(f"{r['signal']:+.3f}" for r in rows), flush=True)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps({"preset": "cpu", "features": "paper", "results": results}, indent=2) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
