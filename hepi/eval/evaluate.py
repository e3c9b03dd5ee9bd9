"""Evaluation on fixed scenes with the policy's mean action, and ``hepi eval <run dir>``.

    hepi eval runs/<run> [--checkpoint best|last] [--num-envs N] [--seed S] [--out FILE]
                         [--option shapes=[star,heart]] [--option resolution=high] [--noise pos=0.01 vel=0.05]

writes ``eval-<what differs>.json`` into the run directory (``eval.json`` for the run's own task
on its own evaluation scenes; ``eval-shapes=star,heart.json``, ``eval-noise-pos=0.01.json``, ...:
one file per evaluation, so none overwrites another): return_mean, return_std, success_rate,
num_episodes, the mean return of every reward term, and what was evaluated (``changes``: what
differs from the run's training task and evaluation). ``--option`` changes a task option for the
evaluation only (generalization to unseen shapes or cloth holes, high-resolution objects);
``--noise`` adds the paper's observation noise (Gaussian, on positions and velocities before
normalization and before the kNN edges; :mod:`hepi.eval.noise`), for robustness.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Any

import torch
import yaml

import hepi
from hepi.eval.noise import add_observation_noise, parse_noise
from hepi.rl.checkpoint import CHECKPOINTS, CorruptCheckpoint, PolicyCheckpoint, load_policy
from hepi.rl.episodes import run_episodes
from hepi.rl.files import from_cwd
from hepi.rl.progress import Tick, step_bar
from hepi.tasks.registry import task_class


def open_run(prog: str, run_dir: Path, which: str) -> PolicyCheckpoint | None:
    """The run's policy for a command line ``prog``, or None after one line on stderr saying what
    is missing or unreadable (no traceback); the run's torch threads applied."""
    try:
        run = load_policy(run_dir, which)
    except (FileNotFoundError, CorruptCheckpoint) as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return None
    run.use_threads()
    return run


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hepi eval",
        description="evaluate a training run's policy (its mean action) on fixed scenes; writes "
                    "<run dir>/eval.json, or eval-<what differs>.json for changed options or noise",
    )
    parser.add_argument("run_dir", type=Path, help="a run directory written by hepi train")
    parser.add_argument("--checkpoint", default="best", choices=CHECKPOINTS,
                        help="best.pt (the best evaluation in training; the default) or last.pt")
    parser.add_argument("--num-envs", type=int, default=None, help="scenes (default: the run's eval size)")
    parser.add_argument("--seed", type=int, default=None, help="scene seed (default: the run's eval seed)")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output file (default <run dir>/eval.json, or eval-<what differs>.json)",
    )
    parser.add_argument(
        "--option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="task option for this evaluation (YAML value), e.g. shapes=[star,heart]",
    )
    parser.add_argument(
        "--noise",
        nargs="+",
        default=[],
        metavar="KEY=STD",
        help="observation noise before normalization: pos=STD (m) and/or vel=STD (m/s)",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    """``hepi eval <run dir>``: evaluate the run's best (or last) checkpoint -> eval-<...>.json."""
    parser = _parser()
    args = parser.parse_args(argv)
    run = open_run("hepi eval", args.run_dir, args.checkpoint)
    if run is None:
        return 2
    try:
        noise = parse_noise(args.noise)
    except ValueError as exc:
        parser.error(str(exc))
    try:
        overrides = parse_options(args.option)
    except ValueError as exc:
        parser.error(str(exc))
    try:
        with step_bar("hepi eval") as tick:
            result = evaluate(run, overrides, noise, args.num_envs, args.seed, tick)
    except ValueError as exc:
        parser.error(str(exc))
    out = args.out or args.run_dir / result["name"]
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    print(f"wrote {out}")
    return 0


def parse_options(items: list[str]) -> dict[str, Any]:
    """``--option KEY=VALUE`` items -> task options (each VALUE read as YAML: shapes=[star,heart])."""
    options = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--option expects KEY=VALUE, got {item!r}")
        options[key] = yaml.safe_load(value)
    return options


def _listed(options: dict[str, Any]) -> dict[str, Any]:
    """Options with tuples as lists (JSON's and YAML's sequences)."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in options.items()}


def _recorded(path: Path) -> str:
    """A checkpoint's path as an evaluation records it: relative to the working directory when under
    it, else its run directory's name and file (no absolute path of this machine in a record)."""
    path = from_cwd(path)
    return f"{path.parent.name}/{path.name}" if path.is_absolute() else str(path)


def _text(value: Any) -> str:
    """A value in a file name: lists comma-joined, numbers short, only [A-Za-z0-9._,+-] kept."""
    if isinstance(value, list | tuple):
        text = ",".join(_text(v) for v in value)
    elif isinstance(value, bool) or value is None:
        text = str(value).lower()
    elif isinstance(value, float):
        text = f"{value:g}"
    else:
        text = str(value)
    return re.sub(r"[^A-Za-z0-9._,+-]", "_", text)


def eval_name(changes: dict[str, Any]) -> str:
    """The file of an evaluation that differs from its run's own by ``changes`` (ordered):
    {} -> "eval.json", {"shapes": ["star", "heart"]} -> "eval-shapes=star,heart.json",
    {"noise-pos": 0.01} -> "eval-noise-pos=0.01.json"."""
    if not changes:
        return "eval.json"
    return "eval-" + "-".join(f"{k}={_text(v)}" for k, v in changes.items()) + ".json"


def eval_changes(
    run: PolicyCheckpoint,
    options: dict[str, Any] | None = None,
    noise: dict[str, float] | None = None,
    num_envs: int | None = None,
    seed: int | None = None,
) -> dict[str, Any]:
    """What an evaluation of ``run`` with these settings changes from the run's own evaluation: the
    resolved task options that differ from training, non-zero noise (``noise-pos``, ``noise-vel``),
    a checkpoint other than best.pt, other scenes (``num_envs``, ``eval_seed``). Builds no env."""
    cfg = run.config
    cls = task_class(run.task_id)
    trained = _listed(cls.resolve_options(**run.task_options))
    resolved = _listed(cls.resolve_options(**{**run.task_options, **(options or {})}))
    changes: dict[str, Any] = {k: v for k, v in resolved.items() if trained.get(k) != v}
    changes.update({f"noise-{k}": v for k, v in (noise or {}).items() if v})
    own = {"checkpoint": "best", "num_envs": cfg["eval"]["num_envs"], "eval_seed": cfg["eval"]["seed"]}
    given = {
        "checkpoint": run.path.stem,
        "num_envs": num_envs or own["num_envs"],
        "eval_seed": own["eval_seed"] if seed is None else seed,
    }
    changes.update({k: v for k, v in given.items() if v != own[k]})
    return changes


def evaluate(
    run: PolicyCheckpoint,
    options: dict[str, Any] | None = None,
    noise: dict[str, float] | None = None,
    num_envs: int | None = None,
    seed: int | None = None,
    tick: Tick | None = None,
) -> dict[str, Any]:
    """Mean-action episodes of ``run`` on fixed scenes, with task ``options`` and observation ``noise``
    ({"pos": std, "vel": std}) for this evaluation only; ``num_envs`` and ``seed`` default to the run's
    evaluation. The result names its file (``name``: :func:`eval_name` of ``changes``, what differs
    from the run's own evaluation, :func:`eval_changes`). ``tick``: told of each env step."""
    cfg = run.config
    noise = {"pos": 0.0, "vel": 0.0, **(noise or {})}
    num_envs = num_envs or cfg["eval"]["num_envs"]
    seed = cfg["eval"]["seed"] if seed is None else seed
    task = hepi.make(run.task_id, num_envs, seed=seed, **{**run.task_options, **(options or {})})
    changes = eval_changes(run, options, noise, num_envs, seed)
    generator = torch.Generator().manual_seed(seed)  # the noise's draws

    def noisy(obs):
        return add_observation_noise(obs, task.spec, noise["pos"], noise["vel"], generator)

    result = run_episodes(task, run.act, noisy, tick)
    result.update(
        {
            "name": eval_name(changes),
            "changes": changes,
            "task_options": _listed(task.options),
            "noise": noise,
        }
    )
    result.update(
        {
            "checkpoint": _recorded(run.path),
            "frames": run.frames,
            "iteration": run.iteration,
            "task": run.task_id,
            "model": cfg["model"]["name"],
            "algo": cfg["algo"]["name"],
            "seed": cfg["seed"],
            "eval_seed": seed,
        }
    )
    return result
