"""``hepi report SWEEP_DIR|RUN_DIR ... --out report/``: the paper's tables and figures over runs.

A run directory holds config.yaml and log.jsonl (written by ``hepi train``) and the evaluations
``hepi eval`` wrote (eval.json, eval-<what differs>.json). A sweep directory (an experiment's
``runs/<experiment>-<scale>``) holds run directories. Runs are grouped into cells by task, model,
algorithm and the experiment's own cell keys (``experiment.cell``: the training shapes, an
ablated option, a PPO arm); seeds are the samples. A cell whose runs differ in anything else of
their task (shapes, features, ...), model or algorithm is refused, and so is one whose final
scores come from different evaluations (each number says which evaluation it comes from). A seed
run twice in a cell (alike) counts once: the run whose log.jsonl was written last, with a note
naming the runs left out.

Writes into ``--out``: final.{md,csv} (IQM and 95% stratified-bootstrap CIs per cell, the runs'
median frames and how many have not finished training),
overall.{md,csv} (per method over tasks), final-{return,success}.{png,pdf} (bars),
curves-<task>-{return,success}.{png,pdf} (IQM learning curves with 95% bands; ``--log-curves KEY``
adds curves-<task>-<KEY>.{png,pdf} of a training-log quantity, loss/entropy say; ``A|B`` per run
the first of the keys it logged), and where the runs
have such evaluations generalization.{md,csv,png} (unseen shapes) and robustness.{md,csv} with
robustness-<cell>.{png,pdf} (noise x resolution heat maps); summary.json; index.md linking them.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from hepi.eval.stats import bootstrap_band, iqm, stratified_bootstrap_ci
from hepi.rl.logger import read_log
from hepi.tasks.registry import task_class

METRICS = {"return": "return_mean", "success": "success_rate"}
ROBUSTNESS_KEYS = {"resolution", "noise-pos", "noise-vel"}


class ReportError(ValueError):
    """Runs that cannot be reported together (one line: what and where)."""


def find_runs(paths: list[Path]) -> list[Path]:
    """The run directories among ``paths`` and their subdirectories (sweep directories)."""
    def is_run(p: Path) -> bool:
        return (p / "config.yaml").is_file() and (p / "log.jsonl").is_file()

    found = []
    for path in paths:
        if is_run(path):
            found.append(path)
        elif path.is_dir():
            found += sorted(p for p in path.iterdir() if p.is_dir() and is_run(p))
    return list(dict.fromkeys(found))


def _short(key: str) -> str:
    return key.rsplit(".", 1)[-1]


def _text(value: Any) -> str:
    if isinstance(value, list | tuple):
        return "[" + ",".join(map(str, value)) + "]"
    return str(value)


def _plain(value: Any) -> Any:
    return OmegaConf.to_container(value, resolve=True) if OmegaConf.is_config(value) else value


def _curve(records: list[dict], key: str) -> np.ndarray:
    """Rows [frames, value, wall-clock minutes] of the log records that have ``key``: [P, 3]."""
    rows = [[r["frames"], r[key], r.get("time/wall_s", np.nan) / 60]
            for r in records if r.get(key) is not None]
    return np.array(rows, dtype=float).reshape(-1, 3)


def _log_curve(log: list[dict], spec: str) -> np.ndarray:
    """The curve of ``spec``: a log.jsonl key, or alternatives ``A|B`` (the first key this run
    logged: one quantity that algorithms name differently, PPO's loss/approx_kl and TRPL's
    loss/kl_projected say): [P, 3]."""
    for key in spec.split("|"):
        curve = _curve(log, key)
        if len(curve):
            return curve
    return curve  # none logged: empty


def load_run(run_dir: Path, final: str = "eval.json", log_keys: Sequence[str] = ()) -> dict | None:
    """The run's identity, curves (the evaluation metrics, and the training-log quantities
    ``log_keys``), final scores (from the evaluation file ``final`` if it has one, else - or with
    ``final="log"`` - its last training evaluation) and every evaluation file; None if the run has
    no evaluation at all."""
    cfg = OmegaConf.load(run_dir / "config.yaml")
    log = read_log(run_dir)
    records = [r for r in log if r.get("eval/return_mean") is not None]
    evals = {p.name: json.loads(p.read_text()) for p in sorted(run_dir.glob("eval*.json"))}
    if not records and final not in evals:
        return None
    task_json = run_dir / "task.json"
    task_opts = dict(_plain(cfg.task.get("options")) or {})
    if task_json.is_file():
        options = json.loads(task_json.read_text())["options"]
    else:
        options = task_class(cfg.task.id).resolve_options(**task_opts)
    options = {k: list(v) if isinstance(v, tuple) else v for k, v in options.items()}
    curve = {m: _curve(records, f"eval/{k}") for m, k in METRICS.items()}
    curve.update({key: _log_curve(log, key) for key in log_keys})
    if final != "log" and final in evals:
        e = evals[final]
        scores = {m: float(e[k]) for m, k in METRICS.items()}
        source = f"{final} ({Path(e['checkpoint']).name}, {e['num_episodes']} scenes)"
    else:
        scores = {m: float(curve[m][-1, 1]) for m in METRICS}
        n = records[-1].get("eval/num_episodes")
        source = f"last training evaluation in log.jsonl (final policy, {int(n) if n else '?'} scenes)"
    cell_keys = list(OmegaConf.select(cfg, "experiment.cell", default=None) or [])
    variant = tuple((_short(k), _text(_plain(OmegaConf.select(cfg, k, default=None)))) for k in cell_keys)
    model_options = _plain(cfg.model.get("options")) or {}
    return {"task": cfg.task.id, "model": cfg.model.name, "algo": cfg.algo.name, "seed": int(cfg.seed),
            "dir": str(run_dir), "written": (run_dir / "log.jsonl").stat().st_mtime, "variant": variant,
            "options": options, "model_options": model_options,
            "algo_cfg": _plain(cfg.algo),
            "experiment": OmegaConf.select(cfg, "experiment.name", default=None),
            "curve": curve,
            "final": scores, "source": source, "evals": evals, **_progress(cfg, log)}


def _progress(cfg, log: list[dict]) -> dict:
    """The frames a run has trained, and whether its training ended: total_frames reached or its
    max_minutes spent (unknown budgets count as ended); an unfinished run is still training or was
    cut off, and its scores are not final."""
    last = log[-1] if log else {}
    frames = int(last.get("frames", 0))
    total = OmegaConf.select(cfg, "total_frames", default=None)
    budget = OmegaConf.select(cfg, "max_minutes", default=None)
    spent = last.get("time/wall_s", 0.0) / 60
    ended = total is None or frames >= total or bool(budget and spent >= budget)
    return {"frames": frames, "total_frames": total, "unfinished": not ended}


def label(run_or_cell: dict) -> str:
    """A method's name: "hepi + trpl", "hepi + trpl, ori_dim=8"."""
    r = run_or_cell
    return f"{r['model']} + {r['algo']}" + "".join(f", {k}={v}" for k, v in r["variant"])


def cells_of(runs: list[dict]) -> dict[tuple, list[dict]]:
    """Runs grouped by (task, model, algo, variant); ReportError if a cell mixes runs of different
    task options (shapes, features, ...), model options, algorithm settings or final evaluations.
    A cell may hold a seed more than once (:func:`latest_of_each_seed` picks one)."""
    cells: dict[tuple, list[dict]] = defaultdict(list)
    for r in runs:
        cells[(r["task"], r["model"], r["algo"], r["variant"])].append(r)
    for key, rs in cells.items():
        first = rs[0]
        for r in rs[1:]:
            for field, what in (("options", "task option"), ("model_options", "model option"),
                                ("algo_cfg", "algorithm setting")):
                a, b = first[field], r[field]
                diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
                if diff:
                    k = diff[0]
                    raise ReportError(
                        f"cell {key[0]} / {label(first)} mixes runs of different {what}s: "
                        f"{k}={a.get(k)!r} in {first['dir']}, {k}={b.get(k)!r} in {r['dir']}; "
                        f"report them apart")
            if r["source"].split(" (")[0] != first["source"].split(" (")[0]:
                raise ReportError(
                    f"cell {key[0]} / {label(first)} mixes final evaluations: {first['source']} in "
                    f"{first['dir']}, {r['source']} in {r['dir']}; evaluate every run alike (hepi eval), "
                    f"report them apart, or pass --final log (every run's last training evaluation)")
    return dict(sorted(cells.items()))


def _name(run: dict) -> str:
    """A run by its directory's name (what the report's files hold, not the machine's path)."""
    return Path(run["dir"]).resolve().name


def latest_of_each_seed(cells: dict[tuple, list[dict]]) -> tuple[dict[tuple, list[dict]], list[str]]:
    """Each cell with one run per seed, the latest (log.jsonl written last; then the directory name),
    and a note per seed run more than once, naming the run kept and the runs left out."""
    kept, notes = {}, []
    for key, rs in cells.items():
        by_seed: dict[int, list[dict]] = defaultdict(list)
        for r in rs:
            by_seed[r["seed"]].append(r)
        kept[key] = []
        for seed, runs in sorted(by_seed.items()):
            *older, latest = sorted(runs, key=lambda r: (r["written"], r["dir"]))
            kept[key].append(latest)
            if older:
                notes.append(f"{key[0]} / {label(latest)}: seed {seed} was run {len(runs)} times; kept the "
                             f"latest, {_name(latest)}; left out {', '.join(map(_name, older))}")
    return kept, notes


def _ci(values: list[float], reps: int) -> list[float]:
    return list(stratified_bootstrap_ci(np.array(values), reps=reps))


def summarize(cells: dict[tuple, list[dict]], reps: int = 2000) -> dict:
    """IQM and 95% CI of each metric per cell, and per method over its tasks (stratified by task)."""
    per_cell = []
    for (task, _, _, _), rs in cells.items():
        entry = {"task": task, "method": label(rs[0]), "model": rs[0]["model"], "algo": rs[0]["algo"],
                 "variant": dict(rs[0]["variant"]), "seeds": len(rs), "source": rs[0]["source"],
                 "frames": int(np.median([r["frames"] for r in rs])),
                 "unfinished": sum(r["unfinished"] for r in rs)}
        entry.update({m: _ci([r["final"][m] for r in rs], reps) for m in METRICS})
        per_cell.append(entry)
    methods: dict[str, dict[str, list]] = defaultdict(dict)
    for (task, _, _, _), rs in cells.items():
        methods[label(rs[0])][task] = rs
    overall = []
    for method, tasks in sorted(methods.items()):
        n = min(len(v) for v in tasks.values())  # the stratified bootstrap pairs n runs per task
        entry = {"method": method, "tasks": sorted(tasks), "seeds_per_task": n,
                 "left_out": {t: len(v) - n for t, v in sorted(tasks.items()) if len(v) > n}}
        for m in METRICS:
            scores = np.array([[t[i]["final"][m] for t in tasks.values()] for i in range(n)])
            entry[m] = list(stratified_bootstrap_ci(scores, reps=reps))
        overall.append(entry)
    return {"cells": per_cell, "overall": overall}


def _cell(v: list[float]) -> str:
    return f"{v[0]:.3f} [{v[1]:.3f}, {v[2]:.3f}]"


def write_table(out: Path, name: str, header: list[str], rows: list[list[Any]]) -> list[Path]:
    """<out>/<name>.md (a Markdown table) and <out>/<name>.csv; CI triples as "est [low, high]" in
    Markdown and as three columns in CSV."""
    md = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    md += ["| " + " | ".join(_cell(c) if isinstance(c, list) else str(c) for c in row) + " |" for row in rows]
    (out / f"{name}.md").write_text("\n".join(md) + "\n")
    with (out / f"{name}.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow([c for h, c0 in zip(header, rows[0] if rows else header, strict=True)
                    for c in ([h, f"{h}_low", f"{h}_high"] if isinstance(c0, list) else [h])])
        for row in rows:
            w.writerow([x for c in row for x in (c if isinstance(c, list) else [c])])
    return [out / f"{name}.md", out / f"{name}.csv"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path.with_suffix(".png"), dpi=120)
    fig.savefig(path.with_suffix(".pdf"))
    _pyplot().close(fig)
    return path.with_suffix(".png")


def plot_bars(entries: list[dict], out: Path, name: str) -> list[Path]:
    """One figure per metric: a panel per task, a bar per method with its 95% CI."""
    plt = _pyplot()
    groups = sorted({e["task"] for e in entries})
    methods = sorted({e["method"] for e in entries})
    colors = {m: plt.cm.tab10(i % 10) for i, m in enumerate(methods)}
    written = []
    for m in METRICS:
        cols = min(len(groups), 4)
        rows = -(-len(groups) // cols)
        fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols + 1.5, 3.0 * rows), squeeze=False)
        for ax, g in zip(axes.flat, groups, strict=False):
            es = [e for e in entries if e["task"] == g]
            est = np.array([e[m][0] for e in es])
            err = np.array([[e[m][0] - e[m][1], e[m][2] - e[m][0]] for e in es]).T
            ax.bar(range(len(es)), est, yerr=err, capsize=3, color=[colors[e["method"]] for e in es])
            ax.set_xticks(range(len(es)), [e["method"] for e in es], rotation=30, ha="right", fontsize=7)
            ax.set_title(str(g), fontsize=9)
            ax.set_ylabel(f"IQM {m}")
            ax.grid(alpha=0.3, axis="y")
        for ax in list(axes.flat)[len(groups):]:
            ax.set_visible(False)
        written.append(_save(fig, out / f"{name}-{m}"))
    return written


def frames_tick(frames: float) -> str:
    """A frames axis label: 0, 250k, 1.5M (matplotlib's plain 250000 labels overlap)."""
    if abs(frames) >= 1e6:
        return f"{frames / 1e6:g}M"
    return f"{frames / 1e3:g}k" if abs(frames) >= 1e3 else f"{frames:g}"


def shared_points(runs: list[dict], metric: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The evaluations every run made at the same frame count (runs cut off by a wall-clock budget
    evaluate last at frames of their own) -> frames [P], minutes [seeds, P], values [seeds, P].

    Each run's ``curve[metric]`` holds rows [frames, value, minutes]."""
    curves = [r["curve"][metric] for r in runs if len(r["curve"][metric])]
    frames = np.array(sorted(set.intersection(*(set(c[:, 0]) for c in curves))))
    rows = [c[np.searchsorted(c[:, 0], frames)] for c in curves]  # frames are ascending in a log
    return frames, np.stack([r[:, 2] for r in rows]), np.stack([r[:, 1] for r in rows])


def plot_curves(cells: dict[tuple, list[dict]], out: Path, x: str = "frames",
                reps: int = 2000, log_keys: Sequence[str] = ()) -> list[Path]:
    """One figure per task and metric (the evaluation's, then the training-log quantities
    ``log_keys`` the runs were loaded with): per method the IQM over seeds with its 95% bootstrap
    band (seeds resampled, ``reps`` replicates) at the frames every seed has a value at, against
    frames or the seeds' median wall-clock minutes there (``x="time"``)."""
    plt = _pyplot()
    written = []
    for task in sorted({key[0] for key in cells}):
        for m in [*METRICS, *log_keys]:
            fig, ax = plt.subplots(figsize=(5, 3.5))
            for key, rs in cells.items():
                if key[0] != task or not any(len(r["curve"][m]) for r in rs):
                    continue
                frames, minutes, ys = shared_points(rs, m)  # ys [seeds, points]
                xs = frames if x == "frames" else np.median(minutes, axis=0)
                ax.plot(xs, iqm(ys, axis=0), marker="o", markersize=3,  # one evaluation: a point
                        label=f"{label(rs[0])} ({len(ys)} seeds)")
                if len(ys) > 1:
                    ax.fill_between(xs, *bootstrap_band(ys, reps=reps), alpha=0.2)
            ax.set_xlabel("frames" if x == "frames" else "wall-clock (min)")
            if x == "frames":
                ax.xaxis.set_major_formatter(lambda v, _: frames_tick(v))
            quantity = f"{'evaluation ' if m in METRICS else ''}{m.replace('|', ' or ')}"
            sep = "\n" if len(quantity) > 30 else " "  # a long name: the CI note on a second line
            ax.set_ylabel(f"{quantity}{sep}(IQM, 95% CI)")
            ax.set_title(task)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
            name = m.replace("/", "-").replace("|", "-or-")
            written.append(_save(fig, out / f"curves-{task}-{name}{'' if x == 'frames' else '-time'}"))
    return written


def _unseen(run: dict) -> dict | None:
    """The run's evaluation on shapes it did not train on (its changes: shapes only), if any."""
    trained = set(run["options"].get("shapes") or ())
    for e in run["evals"].values():
        shapes = e.get("changes", {}).get("shapes")
        if set(e.get("changes", {})) == {"shapes"} and not trained & set(shapes):
            return e
    return None


def generalization(cells: dict[tuple, list[dict]], out: Path, reps: int) -> list[Path]:
    """Per cell: the final scores on the trained shapes beside the IQM on the unseen shapes; a table
    and bars of the unseen scores per task (none if no run has such an evaluation). Unfinished runs
    without the evaluation (a sweep still training) are left out; a finished one is an error."""
    rows, entries = [], []
    for (task, _, _, _), all_runs in cells.items():
        # an unfinished run has not had its after-training evaluations yet: left out of this table
        rs = [r for r in all_runs if _unseen(r) is not None or not r["unfinished"]]
        unseen = [e for e in map(_unseen, rs) if e is not None]
        if not unseen:
            continue
        if len(unseen) < len(rs):
            raise ReportError(f"cell {task} / {label(rs[0])}: {len(rs) - len(unseen)} of {len(rs)} finished "
                              f"runs have no evaluation on unseen shapes; evaluate every run alike or "
                              f"report them apart")
        trained = _text(rs[0]["options"].get("shapes"))
        scores = {m: _ci([e[k] for e in unseen], reps) for m, k in METRICS.items()}
        rows.append([task, label(rs[0]), trained, len(rs), _ci([r["final"]["return"] for r in rs], reps),
                     _ci([r["final"]["success"] for r in rs], reps), scores["return"], scores["success"],
                     f"eval-shapes=<unseen>.json ({unseen[0]['num_episodes']} scenes)"])
        method = f"{rs[0]['model']} + {rs[0]['algo']}"
        rows[-1][1] = method
        entries.append({"task": task, "method": method, "trained": trained,
                        "n_trained": len(rs[0]["options"].get("shapes") or ()), "unseen": scores,
                        "seen": {"return": rows[-1][4], "success": rows[-1][5]}})
    if not rows:
        return []
    header = ["task", "method", "trained on", "seeds", "return (trained shapes)", "success (trained shapes)",
              "return (unseen)", "success (unseen)", "unseen from"]
    return write_table(out, "generalization", header, rows) + plot_generalization(entries, out)


def plot_generalization(entries: list[dict], out: Path) -> list[Path]:
    """One figure per metric: a panel per task, the training sets on x (fewest shapes first), a bar
    per method with the IQM on the unseen shapes and its 95% CI, a dot on the trained shapes."""
    plt = _pyplot()
    tasks = sorted({e["task"] for e in entries})
    methods = sorted({e["method"] for e in entries})
    colors = {m: plt.cm.tab10(i % 10) for i, m in enumerate(methods)}
    width = 0.8 / len(methods)
    written = []
    for m in METRICS:
        fig, axes = plt.subplots(1, len(tasks), figsize=(4.5 * len(tasks) + 1, 3.8), squeeze=False)
        for ax, task in zip(axes.flat, tasks, strict=True):
            es = [e for e in entries if e["task"] == task]
            sets = sorted({(e["n_trained"], e["trained"]) for e in es})
            for j, method in enumerate(methods):
                mine = {e["trained"]: e for e in es if e["method"] == method}
                xs = [i + (j - (len(methods) - 1) / 2) * width for i, (_, t) in enumerate(sets) if t in mine]
                if not xs:
                    continue
                got = [mine[t] for _, t in sets if t in mine]
                est = np.array([e["unseen"][m][0] for e in got])
                err = np.array([[e["unseen"][m][0] - e["unseen"][m][1], e["unseen"][m][2] - e["unseen"][m][0]]
                                for e in got]).T
                ax.bar(xs, est, width, yerr=err, capsize=3, color=colors[method], label=f"{method}: unseen")
                ax.plot(xs, [e["seen"][m][0] for e in got], "o", color=colors[method], mec="black",
                        label=f"{method}: trained shapes")
            ax.set_xticks(range(len(sets)), [t.replace(",", ",\n") for _, t in sets], fontsize=8)
            ax.set_xlabel("trained on")
            ax.set_ylabel(f"IQM {m} (95% CI)")
            ax.set_title(f"{task}: {m} on the unseen shapes", fontsize=9)
            ax.grid(alpha=0.3, axis="y")
        axes.flat[-1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
        written.append(_save(fig, out / f"generalization-{m}"))
    return written


def _resolution(run: dict) -> str:
    """The run's object resolution ("low" | "high"), or "-" for a task without that option."""
    return run["options"].get("resolution", "-")


def _robustness_point(run: dict, e: dict) -> tuple[str, float, float] | None:
    changes = e.get("changes", {})
    if not set(changes) <= ROBUSTNESS_KEYS:
        return None
    return (changes.get("resolution", _resolution(run)),
            float(changes.get("noise-pos", 0.0)), float(changes.get("noise-vel", 0.0)))


def colour_range(values: np.ndarray) -> tuple[float, float, str]:
    """A heat map's colour limits and tick format: the values' range (widened to 1 around a single
    value), with as many decimals as the ticks need to differ (about 5 ticks on a colorbar)."""
    low, high = float(values.min()), float(values.max())
    if not high > low:
        low, high = low - 0.5, high + 0.5
    decimals = max(0, 1 - int(np.floor(np.log10((high - low) / 5))))
    return low, high, f"%.{decimals}f"


def robustness(cells: dict[tuple, list[dict]], out: Path, reps: int) -> list[Path]:
    """Per cell: IQM return over seeds on every (resolution, position noise, velocity noise) that its
    runs were evaluated at; a table and a heat map per cell (none without noise or resolution
    evaluations)."""
    plt = _pyplot()
    rows, written = [], []
    for (task, _, _, _), rs in cells.items():
        points: dict[tuple, list[dict]] = defaultdict(list)
        for r in rs:
            for e in r["evals"].values():
                p = _robustness_point(r, e)
                if p is not None:
                    points[p].append(e)
        if not any(p[1] or p[2] or p[0] != _resolution(rs[0]) for p in points):
            continue
        grid = {}
        for p, es in sorted(points.items()):
            scores = {m: _ci([e[k] for e in es], reps) for m, k in METRICS.items()}
            rows.append([task, label(rs[0]), *p, len(es), scores["return"], scores["success"]])
            grid[p] = scores["return"][0]
        resolutions = sorted({p[0] for p in grid}, key=lambda r: (r != "low", r))  # low first
        pos, vel = sorted({p[1] for p in grid}), sorted({p[2] for p in grid})
        fig, axes = plt.subplots(1, len(resolutions), figsize=(3.6 * len(resolutions) + 1, 3.6),
                                 squeeze=False, layout="constrained")
        low, high, fmt = colour_range(np.array(list(grid.values())))
        for ax, res in zip(axes.flat, resolutions, strict=True):
            mat = np.array([[grid.get((res, p, v), np.nan) for v in vel] for p in pos])
            im = ax.imshow(mat, cmap="viridis", vmin=low, vmax=high, origin="lower", aspect="auto")
            for i, j in np.ndindex(mat.shape):
                if np.isfinite(mat[i, j]):  # dark text on viridis' bright upper half
                    bright = (mat[i, j] - low) / (high - low) > 0.6
                    ax.text(j, i, f"{mat[i, j]:.2f}", ha="center", va="center", fontsize=7,
                            color="k" if bright else "w")
            ax.set_xticks(range(len(vel)), [f"{v:g}" for v in vel])
            ax.set_yticks(range(len(pos)), [f"{p:g}" for p in pos])
            ax.set_xlabel("velocity noise std (m/s)")
            ax.set_ylabel("position noise std (m)")
            ax.set_title(f"{res} resolution", fontsize=9)
        fig.colorbar(im, ax=axes.ravel().tolist(), label="IQM return", format=fmt)
        fig.suptitle(f"{task} / {label(rs[0])}", fontsize=9)
        stem = f"robustness-{task}-{label(rs[0])}".replace(" + ", "-").replace(", ", "-").replace("=", "")
        fig.savefig(out / f"{stem}.png", dpi=120)
        fig.savefig(out / f"{stem}.pdf")
        plt.close(fig)
        written.append(out / f"{stem}.png")
    if not rows:
        return []
    header = ["task", "method", "resolution", "noise pos (m)", "noise vel (m/s)", "seeds", "return",
              "success"]
    return write_table(out, "robustness", header, rows) + written


def _sources(paths: list[Path]) -> str:
    """The report's inputs in a line by name (no machine's path): up to three, else their common
    folder's and a count."""
    if len(paths) <= 3:
        return ", ".join(p.resolve().name for p in paths)
    return f"{len(paths)} paths under {Path(os.path.commonpath([p.resolve() for p in paths])).name}"


def _index(out: Path, paths: list[Path], runs: list[dict], skipped: int, files: list[Path],
           summary: dict, repeated: list[str]) -> Path:
    sources = sorted({c["source"].split(" (")[0] for c in summary["cells"]})
    experiments = sorted({r["experiment"] for r in runs if r["experiment"]})
    lines = ["# Report", "", f"{len(runs)} runs from {_sources(paths)}"
             + (f" (experiments: {', '.join(experiments)})" if experiments else "")
             + (f"; {skipped} runs without any evaluation left out" if skipped else "") + ".",
             "IQM over seeds with 95% stratified-bootstrap confidence intervals. Final scores from: "
             + "; ".join(sources) + " (per cell: final.md, column `from`; `frames`: the median run's).", ""]
    if repeated:
        lines += ["Seeds run more than once count once, by their latest run:", ""]
        lines += [f"- {note}" for note in repeated] + [""]
    unfinished = [r for r in runs if r["unfinished"]]
    if unfinished:
        n = len(unfinished)
        lines += [f"**{n} run{' has' if n == 1 else 's have'} not finished training** (scores not final; "
                  "final.md, column `unfinished`):", ""]
        lines += [f"- {_name(r)}: {r['frames']} of {r['total_frames']} frames" for r in unfinished] + [""]
    for o in summary["overall"]:
        if o["left_out"]:
            extra = ", ".join(f"{t} {k}" for t, k in o["left_out"].items())
            lines += [f"Overall score of {o['method']}: {o['seeds_per_task']} runs per task (the first by "
                      f"directory name); runs left out of it: {extra} (final.md has them all).", ""]
    captions = {"final": "final scores per task and method", "overall": "per method over its tasks",
                "generalization": "trained shapes against unseen shapes",
                "robustness": "return under position x velocity noise, per resolution"}
    tables = [f for f in files if f.suffix == ".md"]
    lines += ["## Tables", ""] + [f"- {captions[f.stem]}: [{f.name}]({f.name}), [{f.stem}.csv]({f.stem}.csv)"
                                  for f in tables]
    lines += ["", "## Figures", "", "PNG here, PDF beside each.", ""]
    lines += [f"![{f.stem}]({f.name})" for f in files if f.suffix == ".png"]
    (out / "index.md").write_text("\n".join(lines) + "\n")
    return out / "index.md"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hepi report",
        description="the paper's tables and figures over runs: IQM with 95% stratified-bootstrap CIs "
                    "per task and method, learning curves with bands, bars; index.md lists them",
    )
    parser.add_argument("paths", nargs="+", type=Path, help="run directories or sweep directories")
    parser.add_argument("--out", type=Path, default=Path("report"),
                        help="output directory (default: report/)")
    parser.add_argument("--reps", type=int, default=2000, help="bootstrap replicates")
    parser.add_argument("--x", choices=["frames", "time"], default="frames", help="x axis of the curves")
    parser.add_argument("--final", default="eval.json",
                        help="evaluation file of the final scores (default eval.json; runs without it: "
                             "their last training evaluation; log: always the last training evaluation)")
    parser.add_argument("--log-curves", nargs="+", default=[], metavar="KEY",
                        help="training-log quantities (keys of log.jsonl) to draw as curves too, "
                             "e.g. loss/entropy train/return_mean; A|B: per run the first key it "
                             "logged, e.g. 'loss/approx_kl|loss/kl_projected' (PPO's and TRPL's KL)")
    return parser


def main(argv: list[str] | None = None) -> int:
    """``hepi report PATH ... --out DIR``: tables and figures over the runs in PATHs."""
    args = _parser().parse_args(argv)
    dirs = find_runs(args.paths)
    if not dirs:
        print(f"hepi report: no run directory (config.yaml and log.jsonl, written by hepi train) in "
              f"{', '.join(map(str, args.paths))}", file=sys.stderr)
        return 2
    loaded = [load_run(d, args.final, args.log_curves) for d in dirs]
    runs = loaded_runs = [r for r in loaded if r is not None]
    if not runs:
        print(f"hepi report: no run with an evaluation among the {len(dirs)} run directories",
              file=sys.stderr)
        return 2
    missing = [k for k in args.log_curves if not any(len(r["curve"][k]) for r in runs)]
    if missing:
        keys = sorted({k for row in read_log(dirs[0]) for k in row} - {"frames"})
        print(f"hepi report: --log-curves {' '.join(missing)}: no run's log.jsonl has it; its keys: "
              f"{', '.join(keys)}", file=sys.stderr)
        return 2
    try:
        cells, repeated = latest_of_each_seed(cells_of(runs))
        runs = [r for rs in cells.values() for r in rs]
        for note in repeated:
            print(f"hepi report: {note}")
        args.out.mkdir(parents=True, exist_ok=True)
        summary = summarize(cells, reps=args.reps)
        files = write_table(args.out, "final", ["task", "method", "seeds", "unfinished", "frames", "return",
                                                "success", "from"],
                            [[c["task"], c["method"], c["seeds"], c["unfinished"], c["frames"], c["return"],
                              c["success"], c["source"]] for c in summary["cells"]])
        files += write_table(args.out, "overall", ["method", "tasks", "seeds/task", "return", "success"],
                             [[o["method"], len(o["tasks"]), o["seeds_per_task"], o["return"], o["success"]]
                              for o in summary["overall"]])
        files += plot_bars(summary["cells"], args.out, "final")
        files += generalization(cells, args.out, args.reps)
        files += robustness(cells, args.out, args.reps)
        files += plot_curves(cells, args.out, x=args.x, reps=args.reps, log_keys=args.log_curves)
    except ReportError as exc:
        print(f"hepi report: {exc}", file=sys.stderr)
        return 2
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    index = _index(args.out, args.paths, runs, len(dirs) - len(loaded_runs), files, summary, repeated)
    print((args.out / "final.md").read_text())
    print(f"wrote {index} and {len(files)} tables and figures")
    return 0
