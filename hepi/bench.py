"""``hepi bench <benchmark> [args]``: run one of the repository's benchmark scripts.

The scripts live in ``benchmarks/`` of a source checkout (``pip install -e .``); each measures
speed as ratios within one run and writes JSON to ``benchmarks/results/``.
"""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

BENCHMARKS_DIR = Path(__file__).resolve().parent.parent / "benchmarks"

# name -> (script, what it measures)
BENCHMARKS: dict[str, tuple[str, str]] = {
    "env": ("env_throughput.py", "rigid-task env frames/s against bare Batch.step"),
    "env-deformable": ("env_throughput_deformable.py", "deformable-task frames/s and memory per env"),
    "networks": ("networks.py", "policy forward/backward time and peak memory"),
    "stability": ("physics_stability.py", "every task's physics under random full-magnitude actions"),
    "scripted": ("scripted_rigid.py", "success of the scripted rigid controllers"),
    "shape-models": ("shape_models.py", "per-shape models against one all-shapes model"),
}


def _usage() -> str:
    lines = ["usage: hepi bench <benchmark> [args]   (args go to the script; try --help)", "", "benchmarks:"]
    lines += [f"  {name:<15} {what}" for name, (_, what) in BENCHMARKS.items()]
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0
    name, rest = argv[0], argv[1:]
    if name not in BENCHMARKS:
        print(f"hepi bench: unknown benchmark {name!r}; choose one of: {', '.join(BENCHMARKS)}",
              file=sys.stderr)
        return 2
    script = BENCHMARKS_DIR / BENCHMARKS[name][0]
    if not script.is_file():
        print(f"hepi bench: {script} not found; the benchmarks ship with a source checkout "
              "(git clone, then pip install -e .)", file=sys.stderr)
        return 2
    saved = sys.argv
    sys.argv = [str(script), *rest]
    try:
        runpy.run_path(str(script), run_name="__main__")
    except SystemExit as exc:
        return int(exc.code or 0)
    finally:
        sys.argv = saved
    return 0
