"""Training frames/s of presets at two commits, alternating in one run on the same machine.

For each round and task, ``hepi train preset=cpu task=T model=hepi algo=trpl eval.every=0`` runs
two iterations from a git worktree of ``--base`` and one of ``--new`` (default HEAD), one after the
other (base, new, base, new, ...), so that a shared machine's load falls on both alike. Each run's frames/s is
its last iteration's ``time/fps`` in ``log.jsonl`` (the first pays for start-up); its peak memory is
the trainer process's maximum resident set (``ru_maxrss`` of the child). The medians over rounds
and their ratio (new / base) go to the JSON.

    python benchmarks/commit_throughput.py --base 40dcd9a --task rope-closing --task cloth-hanging

Writes benchmarks/results/commit_throughput.json (or ``--out``); runs go to a temporary directory.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hepi.rl.train_cli import compose_config

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "commit_throughput.json"


def train(source: Path, task: str, run_dir: Path, overrides: list[str]) -> dict[str, float]:
    """Two iterations of the task's cpu preset with the code of ``source``: last frames/s, peak MiB."""
    cfg = compose_config(["preset=cpu", f"task={task}", *overrides])
    frames = 2 * cfg["num_envs"] * cfg["rollout_steps"]
    cmd = [sys.executable, "-m", "hepi.cli", "train", "preset=cpu", f"task={task}", "model=hepi", "algo=trpl",
           "eval.every=0", f"total_frames={frames}", "tensorboard=false", f"hydra.run.dir={run_dir}",
           *overrides]
    env = {**os.environ, "PYTHONPATH": str(source)}
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=source, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{task} at {source} failed: {proc.stderr.read().decode()[-2000:]}")
    rows = [json.loads(line) for line in (run_dir / "log.jsonl").read_text().splitlines()]
    fps = [r["time/fps"] for r in rows if "time/fps" in r]
    return {"fps": fps[-1], "max_rss_mib": usage.ru_maxrss / 1024, "wall_s": time.perf_counter() - start}


def compare(task: str, sources: dict[str, Path], rounds: int, overrides: list[str], tmp: Path) -> dict:
    """Alternating runs of ``task`` from each source: per-run figures, medians, ratio, peak memory."""
    runs: dict[str, list[dict[str, float]]] = {name: [] for name in sources}
    for r in range(rounds):
        for name, source in sources.items():
            run = train(source, task, tmp / f"{task}-{name}-{r}", overrides)
            runs[name].append(run)
            print(f"{task} round {r} {name}: {run['fps']:.1f} frames/s, {run['max_rss_mib']:.0f} MiB",
                  flush=True)
    med = {name: statistics.median(x["fps"] for x in v) for name, v in runs.items()}
    peak = {name: max(x["max_rss_mib"] for x in v) for name, v in runs.items()}
    print(f"{task}: {med['base']:.1f} -> {med['new']:.1f} frames/s (x{med['new'] / med['base']:.2f})")
    return {"runs": runs, "fps_median": med, "ratio": med["new"] / med["base"], "max_rss_mib": peak}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", required=True, help="the commit to compare against (any git revision)")
    parser.add_argument("--new", default="HEAD", help="the commit measured against it (default HEAD)")
    parser.add_argument("--task", action="append", required=True, help="a task id; repeatable")
    parser.add_argument("--rounds", type=int, default=2, help="base/new pairs per task")
    parser.add_argument("--override", action="append", default=[],
                        help="a Hydra override for both; repeatable")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    revisions = {name: subprocess.run(["git", "rev-parse", "--short", rev], cwd=ROOT, capture_output=True,
                                      text=True, check=True).stdout.strip()
                 for name, rev in (("base", args.base), ("new", args.new))}
    with tempfile.TemporaryDirectory() as tmp:
        sources = {name: Path(tmp) / name for name in revisions}
        for name, source in sources.items():
            subprocess.run(["git", "worktree", "add", "--detach", str(source), revisions[name]], cwd=ROOT,
                           capture_output=True, check=True)
        try:
            results = {task: compare(task, sources, args.rounds, args.override, Path(tmp))
                       for task in args.task}
        finally:
            for source in sources.values():
                subprocess.run(["git", "worktree", "remove", "--force", str(source)], cwd=ROOT,
                               capture_output=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    report = {**revisions, "overrides": args.override, "tasks": results}
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
