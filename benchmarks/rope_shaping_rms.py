"""How far from Rope-Shaping's success does a trained policy end? The final RMS of every episode.

Runs a training run's checkpoint (its mean action) on the evaluation scenes of ``hepi eval`` (the
run's task options and evaluation seed) for the episode's HORIZON - 1 steps (the last step resets
the scene) and scores each env with the success measure (``rope_shaping.offset_rms``: the rope's
offsets from its chord's mid-point against the W's, RMS over vertices, in m): quantiles, the best
episode, and how many end under the threshold and under 1.25x / 1.5x of it, beside the straight
rope on the W's chord (``policy_baselines.chord_reference``) and the start.

    python benchmarks/rope_shaping_rms.py RUN_DIR [--checkpoint best|last] [--num-envs 200] [--out PATH]

Writes <RUN_DIR>/rms-<checkpoint>-<num_envs>.json (or ``--out``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

import hepi
from hepi.rl.checkpoint import CHECKPOINTS, load_policy
from hepi.rl.progress import step_bar
from hepi.tasks import rope_shaping

sys.path.insert(0, str(Path(__file__).parent))
from policy_baselines import chord_reference  # noqa: E402

QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9)


def summary(rms: np.ndarray) -> dict:
    """[B] final RMS (m) -> quantiles, best, and the shares under 1, 1.25 and 1.5 x SUCCESS_RMS."""
    s = rope_shaping.SUCCESS_RMS
    return {
        "quantiles_m": {str(q): float(np.quantile(rms, q)) for q in QUANTILES},
        "best_m": float(rms.min()),
        "under": {f"{f:g}x": float((rms < f * s).mean()) for f in (1.0, 1.25, 1.5)},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", type=Path, help="a rope-shaping run directory written by hepi train")
    parser.add_argument("--checkpoint", default="best", choices=CHECKPOINTS)
    parser.add_argument("--num-envs", type=int, default=200, help="evaluation scenes")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    run = load_policy(args.run_dir, args.checkpoint)
    if run.task_id != "rope-shaping":
        parser.error(f"{args.run_dir} trained {run.task_id}; this measures rope-shaping runs")
    run.use_threads()
    seed = run.config["eval"]["seed"]
    task = hepi.make(run.task_id, num_envs=args.num_envs, seed=seed, **run.task_options)
    obs = task.reset()
    start = rope_shaping.offset_rms(task.rope_positions(), task.target_points())
    with torch.no_grad(), step_bar("rope-shaping RMS") as tick:
        for t in range(task.HORIZON - 1):
            obs, *_ = task.step(run.act(obs))
            tick("steps", t + 1, task.HORIZON - 1)
    final = rope_shaping.offset_rms(task.rope_positions(), task.target_points())
    result = {
        "run": args.run_dir.name, "checkpoint": args.checkpoint, "frames": run.frames,
        "num_envs": args.num_envs, "eval_seed": seed,
        "success_rms_m": rope_shaping.SUCCESS_RMS, "final": summary(final), "start": summary(start),
        "chord_rms_m": chord_reference()["final_rms"],
    }
    q = result["final"]["quantiles_m"]
    under = result["final"]["under"]
    print(f"final RMS over {args.num_envs} scenes: median {q['0.5']:.3f} m (10%-90%: {q['0.1']:.3f}-"
          f"{q['0.9']:.3f}), best {result['final']['best_m']:.3f} m; under {rope_shaping.SUCCESS_RMS} m: "
          f"{under['1x']:.1%}, under 1.25x: {under['1.25x']:.1%}, under 1.5x: {under['1.5x']:.1%}; start "
          f"median {result['start']['quantiles_m']['0.5']:.3f} m, the straight chord "
          f"{result['chord_rms_m']:.3f} m")
    out = args.out or args.run_dir / f"rms-{args.checkpoint}-{args.num_envs}.json"
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
