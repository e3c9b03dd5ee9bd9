"""Evaluation on fixed scenes with the policy's mean action, and ``hepi eval <run dir>``.

    hepi eval runs/<run> [--checkpoint best|last] [--num-envs N] [--seed S] [--out eval.json]
                         [--option shapes=[star,heart]] [--option resolution=high] [--noise pos=0.01 vel=0.05]

writes ``eval.json`` into the run directory: return_mean, return_std, success_rate,
num_episodes, the mean return of every reward term, and what was evaluated. ``--option`` changes
a task option for the evaluation only (generalization to unseen shapes or cloth holes,
high-resolution objects); ``--noise`` adds the paper's observation noise (Gaussian, on positions
and velocities before normalization and before the kNN edges; :mod:`hepi.eval.noise`), for robustness.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch
import yaml

import hepi
from hepi.eval.noise import add_observation_noise, parse_noise
from hepi.rl.checkpoint import CHECKPOINTS, PolicyCheckpoint, load_policy
from hepi.rl.episodes import run_episodes

EVAL_SEED = 1_000_003  # default seed of the fixed evaluation scenes


def open_run(prog: str, run_dir: Path, which: str) -> PolicyCheckpoint | None:
    """The run's policy for a command line ``prog``, or None after one line on stderr saying what
    is missing (no traceback); the run's torch threads applied."""
    try:
        run = load_policy(run_dir, which)
    except FileNotFoundError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return None
    run.use_threads()
    return run


def main(argv: list[str] | None = None) -> int:
    """``hepi eval <run dir>``: evaluate the run's best (or last) checkpoint -> eval.json."""
    parser = argparse.ArgumentParser(prog="hepi eval", description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--checkpoint", default="best", choices=CHECKPOINTS)
    parser.add_argument("--num-envs", type=int, default=None, help="scenes (default: the run's eval size)")
    parser.add_argument("--seed", type=int, default=None, help="scene seed (default: the run's eval seed)")
    parser.add_argument("--out", type=Path, default=None, help="output file (default <run dir>/eval.json)")
    parser.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                        help="task option for this evaluation (YAML value), e.g. shapes=[star,heart]")
    parser.add_argument("--noise", nargs="+", default=[], metavar="KEY=STD",
                        help="observation noise before normalization: pos=STD (m) and/or vel=STD (m/s)")
    args = parser.parse_args(argv)
    run = open_run("hepi eval", args.run_dir, args.checkpoint)
    if run is None:
        return 2
    try:
        noise = parse_noise(args.noise)
    except ValueError as exc:
        parser.error(str(exc))
    overrides = {}
    for item in args.option:
        key, sep, value = item.partition("=")
        if not sep or not key:
            parser.error(f"--option expects KEY=VALUE, got {item!r}")
        overrides[key] = yaml.safe_load(value)
    cfg = run.config
    num_envs = args.num_envs or cfg["eval"]["num_envs"]
    seed = cfg["eval"]["seed"] if args.seed is None else args.seed
    try:
        task = hepi.make(run.task_id, num_envs, seed=seed, **{**run.task_options, **overrides})
    except ValueError as exc:
        parser.error(str(exc))
    generator = torch.Generator().manual_seed(seed)  # the noise's draws

    def noisy(obs):
        return add_observation_noise(obs, task.spec, noise["pos"], noise["vel"], generator)

    result = run_episodes(task, run.policy, run.normalizer, str(run.device), noisy)
    resolved = {k: list(v) if isinstance(v, tuple) else v for k, v in task.options.items()}
    result.update({"task_options": resolved, "noise": noise})
    result.update({"checkpoint": str(run.path), "frames": run.frames, "iteration": run.iteration,
                   "task": run.task_id, "model": cfg["model"]["name"], "algo": cfg["algo"]["name"],
                   "seed": cfg["seed"], "eval_seed": seed})
    out = args.out or args.run_dir / "eval.json"
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    return 0
