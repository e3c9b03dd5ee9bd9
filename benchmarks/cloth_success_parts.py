"""Which part of Cloth-Hanging's success a trained policy misses: the hole's distance to the
hanger (< SUCCESS_DIST) or the alignment of its normal with the beam axis (> SUCCESS_ALIGN).

Runs the evaluation of ``hepi eval`` (hepi.rl.episodes.run_episodes: the run's best checkpoint,
mean actions, the fixed evaluation scenes) and records both quantities at each episode's last
step, where success is judged.

    python benchmarks/cloth_success_parts.py runs/<cloth run> [--num-envs 200] [--option hole_set=test]

Writes <run>/success-parts.json (or --out).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import hepi
from hepi.eval.evaluate import open_run, parse_options
from hepi.rl.config import EvalConfig
from hepi.rl.episodes import run_episodes
from hepi.tasks.cloth_hanging import SUCCESS_ALIGN, SUCCESS_DIST

PERCENTILES = (10, 25, 50, 75, 90)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--num-envs", type=int, default=200)
    parser.add_argument("--seed", type=int, default=EvalConfig.seed, help="evaluation scenes' seed")
    parser.add_argument(
        "--option", action="append", default=[], help="task option KEY=VALUE (e.g. hole_set=test)"
    )
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    run = open_run("cloth_success_parts", args.run, "best")  # the run's threads applied
    if run is None:
        raise SystemExit(2)
    if run.task_id != "cloth-hanging":
        parser.error(f"{args.run} is a run of {run.task_id}, not cloth-hanging")
    try:
        options = {**run.task_options, **parse_options(args.option)}
    except ValueError as exc:
        parser.error(str(exc))
    task = hepi.make("cloth-hanging", args.num_envs, seed=args.seed, nthread=1, **options)
    last: dict[str, np.ndarray] = {}
    judge = task.success

    def success() -> np.ndarray:  # the task's success, recording what it thresholds
        pos = task.particle_positions()
        last["distance"] = np.linalg.norm(task.hole_centre(pos) - task.hanger_centre(), axis=-1)
        last["alignment"] = task.alignment(pos)
        return judge()

    task.success = success
    episodes = run_episodes(task, run.act)
    near, aligned = last["distance"] < SUCCESS_DIST, last["alignment"] > SUCCESS_ALIGN
    name = args.run.resolve().name  # the run's name, not this machine's path
    result = {
        "run": name,
        "checkpoint": f"{name}/{run.path.name}",
        "options": args.option,
        "num_episodes": args.num_envs,
        "success_rate": episodes["success_rate"],
        "success_dist": SUCCESS_DIST,
        "success_align": SUCCESS_ALIGN,
        "near": float(near.mean()),
        "aligned": float(aligned.mean()),
        "both": float((near & aligned).mean()),
        **{
            f"{k}_percentiles": dict(
                zip(PERCENTILES, np.percentile(last[k], PERCENTILES).tolist(), strict=True)
            )
            for k in ("distance", "alignment")
        },
    }
    print(
        f"success {result['success_rate']:.3f}: distance < {SUCCESS_DIST} m in {result['near']:.3f}, "
        f"alignment > {SUCCESS_ALIGN} in {result['aligned']:.3f}, both {result['both']:.3f}"
    )
    out = args.out or args.run / "success-parts.json"
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
