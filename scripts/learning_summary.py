"""Summaries of learning runs for docs/RESULTS.md: one row per run directory.

    python scripts/learning_summary.py RUN_DIR... [--eval eval-200.json] [--target 0.8] \
        [--out benchmarks/results/learning.json [--append]]
    python scripts/learning_summary.py --table [--out benchmarks/results/learning.json]   # every row
    python scripts/learning_summary.py --readme     # the README's summary table

Per run: task, model, algo, seed, the task options that define the benchmark (features, yaw rule,
shapes), the budget, frames and frames/s, the first evaluation at or above ``--target`` success
(frames, wall-clock minutes), the best and last evaluation success, and the final ``hepi eval``
(``--eval``, a file in the run directory) when there is one, and the ``hepi train`` command (the
run's first Hydra record, without the machine's ``runs_root``) with each ``resume=`` that continued
it. Prints a Markdown table. ``--append`` keeps the rows already in ``--out`` (runs summarized again
replace their old row); ``--table`` prints the table of every row in ``--out``.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import yaml
from omegaconf import OmegaConf

from hepi.rl.logger import read_log
from hepi.rl.progress import count
from hepi.tasks.registry import list_tasks, task_class

DEFAULT_OUT = Path(__file__).parents[1] / "benchmarks" / "results" / "learning.json"


def _overrides(record: Path, run_dir: Path) -> str:
    """``hepi train`` with the overrides of one Hydra record, without ``runs_root`` (the run: RUN)."""
    overrides = [o.replace(str(run_dir), "RUN").replace("RUN/", "RUN")
                 for o in yaml.safe_load(record.read_text()) if not o.startswith("runs_root=")]
    return " ".join(["hepi train", *overrides])


def command(run_dir: Path) -> str | None:
    """How the run was started (Hydra's first record, .hydra/overrides.yaml); None if absent."""
    record = run_dir / ".hydra" / "overrides.yaml"
    return _overrides(record, run_dir) if record.is_file() else None


def resumes(run_dir: Path) -> list[str]:
    """The ``hepi train resume=RUN ...`` invocations that continued the run, in order."""
    return [_overrides(r, run_dir) for r in sorted((run_dir / ".hydra").glob("resume-*/overrides.yaml"))]


def summarize(run_dir: Path, eval_name: str, target: float) -> dict:
    cfg = OmegaConf.to_container(OmegaConf.load(run_dir / "config.yaml"))
    rows = read_log(run_dir)
    evals = [r for r in rows if r.get("eval/success_rate") is not None]
    record = run_dir / "task.json"  # the options as trained (older runs: the final evaluation's)
    final = run_dir / eval_name
    if record.is_file():
        options = json.loads(record.read_text())["options"]
    elif final.is_file():
        options = json.loads(final.read_text())["task_options"]
    else:
        options = task_class(cfg["task"]["id"]).resolve_options(**(cfg["task"].get("options") or {}))
    first = next((r for r in evals if r["eval/success_rate"] >= target), None)
    last = rows[-1]
    out = {
        "run": run_dir.name, "task": cfg["task"]["id"], "model": cfg["model"]["name"],
        "algo": cfg["algo"]["name"], "seed": cfg["seed"],
        "options": {k: list(v) if isinstance(v, tuple) else v for k, v in options.items()},
        "max_minutes": cfg.get("max_minutes"), "frames": last["frames"],
        "wall_minutes": last["time/wall_s"] / 60, "fps": last["frames"] / last["time/train_s"],
        "target": target,
        "first_at_target": None if first is None else {"frames": first["frames"],
                                                       "minutes": first["time/wall_s"] / 60},
        "eval_best_success": max(r["eval/success_rate"] for r in evals) if evals else None,
        "eval_last_success": evals[-1]["eval/success_rate"] if evals else None,
        "eval_points": len(evals),
        "command": command(run_dir),
        "resumes": resumes(run_dir),
    }
    if final.is_file():
        e = json.loads(final.read_text())
        keys = ("success_rate", "return_mean", "return_std", "num_episodes", "frames", "checkpoint")
        out["final_eval"] = {k: e[k] for k in keys}
        checkpoint = Path(e["checkpoint"]).name  # by the run's name, not the machine's path
        out["final_eval"]["checkpoint"] = f"{run_dir.resolve().name}/{checkpoint}"
        out["final_eval"]["options"] = e.get("task_options")
    return out


def markdown(rows: list[dict]) -> str:
    lines = ["| task | model | features | shapes | budget (min) | frames | frames/s | first eval >= target "
             "(frames, min) | `hepi eval` best.pt: success / return | command |", "|---|" * 1 + "---|" * 9]
    for r in rows:
        o, f = r["options"], r.get("final_eval")
        first = r["first_at_target"]
        final = "-" if f is None else (f"{f['success_rate']:.3f} / {f['return_mean']:.3f} "
                                       f"({f['num_episodes']} scenes)")
        reached = "none" if first is None else f"{first['frames']:,}, {first['minutes']:.1f}"
        how = f"`{r.get('command') or '-'}`" + "".join(f", then `{c}`" for c in r.get("resumes") or [])
        lines.append(
            f"| {r['task']} | {r['model']} + {r['algo']} seed {r['seed']} | {o.get('features')} | "
            f"{len(o.get('shapes') or []) or '-'} | {r['max_minutes']:g} | {r['frames']:,} | "
            f"{r['fps']:.0f} | "
            f"{r['target']:g}: {reached} | {final} | {how} |")
    return "\n".join(lines)


def _stamp(run: str) -> str:
    """The start time in a run directory's name (``...-20261223-184843...``); "" if none."""
    found = re.search(r"\d{8}-\d{6}", run)
    return found.group() if found else ""


def latest_preset_runs(rows: list[dict]) -> dict[tuple, list[dict]]:
    """The rows of ``preset=cpu`` runs with the benchmark's task options (no ``task.options.``
    override; a row's ``not_preset`` says why a run no longer is one), the latest run of each seed,
    per (task, model + algo) in the registry's task order."""
    latest: dict[tuple, dict] = {}
    for r in rows:
        how = r.get("command") or ""
        if "preset=cpu" in how.split() and "task.options." not in how and not r.get("not_preset"):
            key = (r["task"], f"{r['model']} + {r['algo']}", r["seed"])
            if key not in latest or _stamp(r["run"]) > _stamp(latest[key]["run"]):
                latest[key] = r
    cells: dict[tuple, list[dict]] = {}
    order = {t: i for i, t in enumerate(list_tasks())}
    for key in sorted(latest, key=lambda k: (order[k[0]], k[1], k[2])):
        cells.setdefault(key[:2], []).append(latest[key])
    return cells


def readme_table(rows: list[dict]) -> str:
    """The README's summary: per task and method, each seed's best.pt success on the final
    evaluation's scenes (``hepi eval``) and each seed's frames and wall-clock minutes (a frame budget's
    ``max_minutes`` is only a cap), from the rows of :func:`latest_preset_runs`."""
    lines = ["| task | method | seeds | best.pt success per seed (scenes) "
             "| frames, wall-clock min per seed |", "|---|---|---|---|---|"]
    for (task, method), rs in latest_preset_runs(rows).items():
        finals = [r.get("final_eval") for r in rs]
        success = ", ".join("-" if f is None else f"{f['success_rate']:.3f}" for f in finals)
        scenes = sorted({f["num_episodes"] for f in finals if f})
        spent = ", ".join(f"{count(r['frames'])} in {r['wall_minutes']:.0f}" for r in rs)
        scenes = ", ".join(map(str, scenes))
        lines.append(f"| {task} | {method} | {len(rs)} | {success} ({scenes}) | {spent} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="*", type=Path)
    parser.add_argument("--eval", default="eval-200.json", help="the final evaluation's file in each run")
    parser.add_argument("--target", type=float, default=0.8)
    parser.add_argument("--out", type=Path, default=None,
                        help=f"JSON of the rows (--table: {DEFAULT_OUT.name} by default)")
    parser.add_argument("--append", action="store_true", help="keep the rows already in --out")
    parser.add_argument("--table", action="store_true", help="print the table of every row in --out")
    parser.add_argument("--readme", action="store_true",
                        help="print the README's summary of the rows in --out (latest preset run per seed)")
    args = parser.parse_args()
    if args.table or args.readme:
        rows = json.loads((args.out or DEFAULT_OUT).read_text())
        print(readme_table(rows) if args.readme else markdown(rows))
        return
    if not args.runs:
        parser.error("give run directories, or --table")
    rows = [summarize(d, args.eval, args.target) for d in args.runs]
    print(markdown(rows))
    if args.out:
        if args.append and args.out.is_file():
            names = {r["run"] for r in rows}
            rows = [r for r in json.loads(args.out.read_text()) if r["run"] not in names] + rows
        args.out.write_text(json.dumps(rows, indent=2) + "\n")
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
