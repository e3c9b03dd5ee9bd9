"""``hepi report runs/* --out report/``: IQM tables with 95% stratified bootstrap CIs and
learning curves (evaluation return and success against frames) over a set of runs.

Each run directory holds config.yaml and log.jsonl (written by ``hepi train``) and, if
``hepi eval`` ran, eval.json (used as the run's final score; otherwise its last evaluation).
Runs are grouped by (task, model, algo); seeds are the samples.
Writes <out>/summary.md, <out>/summary.json and <out>/<task>-{return,success}.png.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from hepi.eval.stats import bootstrap_band, iqm, stratified_bootstrap_ci
from hepi.rl.logger import read_log

METRICS = {"return": "return_mean", "success": "success_rate"}


def load_run(run_dir: Path) -> dict | None:
    """The run's identity, evaluation curve and final scores; None if it has no evaluation."""
    cfg_path, log_path = run_dir / "config.yaml", run_dir / "log.jsonl"
    if not (cfg_path.is_file() and log_path.is_file()):
        return None
    cfg = OmegaConf.load(cfg_path)
    evals = [r for r in read_log(run_dir) if r.get("eval/return_mean") is not None]
    if not evals:
        return None
    curve = {m: np.array([[r["frames"], r[f"eval/{k}"]] for r in evals]) for m, k in METRICS.items()}
    minutes = np.array([r.get("time/wall_s", np.nan) / 60 for r in evals])
    final = {m: float(c[-1, 1]) for m, c in curve.items()}
    eval_json = run_dir / "eval.json"
    if eval_json.is_file():
        e = json.loads(eval_json.read_text())
        final = {m: float(e[k]) for m, k in METRICS.items()}
    return {"task": cfg.task.id, "model": cfg.model.name, "algo": cfg.algo.name, "seed": int(cfg.seed),
            "dir": str(run_dir), "curve": curve, "minutes": minutes, "final": final}


def summarize(runs: list[dict], reps: int = 2000) -> dict:
    """Per (task, model, algo) and per (model, algo) over tasks: IQM and 95% CI of each metric."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in runs:
        groups[(r["task"], r["model"], r["algo"])].append(r)
    per_task = {}
    for (task, model, algo), rs in sorted(groups.items()):
        entry = {"seeds": len(rs)}
        for m in METRICS:
            entry[m] = stratified_bootstrap_ci(np.array([r["final"][m] for r in rs]), reps=reps)
        per_task[f"{task}|{model}|{algo}"] = entry
    # aggregate over tasks: stratified by task, the runs of each task are resampled (equal seeds)
    overall = {}
    by_method: dict[tuple, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for r in runs:
        by_method[(r["model"], r["algo"])][r["task"]].append(r)
    for (model, algo), tasks in sorted(by_method.items()):
        n = min(len(v) for v in tasks.values())
        entry = {"tasks": sorted(tasks), "seeds_per_task": n}
        for m in METRICS:
            scores = np.array([[t[i]["final"][m] for t in tasks.values()] for i in range(n)])
            entry[m] = stratified_bootstrap_ci(scores, reps=reps)
        overall[f"{model}|{algo}"] = entry
    return {"per_task": per_task, "overall": overall}


def _markdown(summary: dict) -> str:
    def cell(v):
        return f"{v[0]:.3f} [{v[1]:.3f}, {v[2]:.3f}]"

    lines = ["# Report", "", "IQM over seeds with 95% stratified bootstrap confidence intervals.", "",
             "| task | model | algo | seeds | return | success |", "|---|---|---|---|---|---|"]
    for key, e in summary["per_task"].items():
        task, model, algo = key.split("|")
        lines.append(f"| {task} | {model} | {algo} | {e['seeds']} | "
                     f"{cell(e['return'])} | {cell(e['success'])} |")
    lines += ["", "| model | algo | tasks | seeds/task | return | success |", "|---|---|---|---|---|---|"]
    for key, e in summary["overall"].items():
        model, algo = key.split("|")
        lines.append(f"| {model} | {algo} | {len(e['tasks'])} | {e['seeds_per_task']} | "
                     f"{cell(e['return'])} | {cell(e['success'])} |")
    return "\n".join(lines) + "\n"


def plot_curves(runs: list[dict], out: Path, x: str = "frames") -> list[Path]:
    """One figure per task and metric: IQM over seeds with its 95% bootstrap band (seeds resampled)
    against frames or against the run's wall-clock minutes (``x="time"``: training and evaluation)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for task in sorted({r["task"] for r in runs}):
        for m in METRICS:
            fig, ax = plt.subplots(figsize=(5, 3.5))
            methods = defaultdict(list)
            for r in runs:
                if r["task"] == task:
                    c = r["curve"][m]
                    xs = c[:, 0] if x == "frames" else r["minutes"]
                    methods[f"{r['model']} + {r['algo']}"].append(np.stack([xs, c[:, 1]], 1))
            for label, curves in sorted(methods.items()):
                n = min(len(c) for c in curves)
                frames = curves[0][:n, 0]  # x of the first seed (equal frames across seeds)
                ys = np.stack([c[:n, 1] for c in curves])  # [seeds, points]
                ax.plot(frames, iqm(ys, axis=0), label=f"{label} ({len(curves)} seeds)")
                if len(curves) > 1:
                    ax.fill_between(frames, *bootstrap_band(ys), alpha=0.2)
            ax.set_xlabel("frames" if x == "frames" else "wall-clock (min)")
            ax.set_ylabel(f"evaluation {m}")
            ax.set_title(task)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
            fig.tight_layout()
            path = out / f"{task}-{m}{'' if x == 'frames' else '-time'}.png"
            fig.savefig(path, dpi=120)
            plt.close(fig)
            written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hepi report", description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run directories")
    parser.add_argument("--out", type=Path, default=Path("report"))
    parser.add_argument("--reps", type=int, default=2000, help="bootstrap replicates")
    parser.add_argument("--x", choices=["frames", "time"], default="frames", help="x axis of the curves")
    args = parser.parse_args(argv)
    runs = [r for r in (load_run(d) for d in args.runs if d.is_dir()) if r is not None]
    if not runs:
        print("hepi report: no run with an evaluation among the given directories")
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    summary = summarize(runs, reps=args.reps)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (args.out / "summary.md").write_text(_markdown(summary))
    plots = plot_curves(runs, args.out, x=args.x)
    print(_markdown(summary))
    print(f"wrote {args.out / 'summary.md'}, summary.json and {len(plots)} plots")
    return 0
