"""``hepi bench <benchmark> [args]``: run one of the repository's benchmark scripts.

The scripts live in ``benchmarks/`` of a source checkout (``pip install -e .``); each measures
speed as ratios within one run. Run through ``hepi bench``, a script writes its JSON to
``bench/<benchmark>.json`` of the current directory (or the ``--out`` given), never to the
committed ``benchmarks/results/`` (which ``python benchmarks/<script>.py`` updates).
"""

from __future__ import annotations

import runpy
import sys
import time
from pathlib import Path

BENCHMARKS_DIR = Path(__file__).resolve().parent.parent / "benchmarks"
OUT_DIR = Path("bench")  # relative to the current directory; ignored by the repository's .gitignore

# name -> (script, what it measures, whether it takes --out)
BENCHMARKS: dict[str, tuple[str, str, bool]] = {
    "env": ("env_throughput.py", "rigid-task env frames/s against bare Batch.step", True),
    "env-deformable": ("env_throughput_deformable.py", "deformable-task frames/s and memory per env", True),
    "networks": ("networks.py", "policy forward/backward time and peak memory", True),
    "stability": ("physics_stability.py", "every task's physics under random full-magnitude actions", True),
    "scripted": ("scripted_rigid.py", "success of the scripted rigid controllers", True),
    "shape-models": ("shape_models.py", "per-shape models against one all-shapes model (prints only)", False),
}


def _usage() -> str:
    lines = ["usage: hepi bench <benchmark> [args]   (args go to the script; try --help)",
             f"results go to {OUT_DIR}/<benchmark>.json here unless --out PATH is given", "", "benchmarks:"]
    lines += [f"  {name:<15} {what}" for name, (_, what, _) in BENCHMARKS.items()]
    return "\n".join(lines)


def _given_out(args: list[str]) -> bool:
    """Whether the script's arguments name their own output (``--out PATH`` or ``--out=PATH``)."""
    return any(a == "--out" or a.startswith("--out=") for a in args)


def script_args(name: str, args: list[str]) -> tuple[list[str], Path | None]:
    """The arguments to run benchmark ``name`` with, and its default output (None where the user
    gave ``--out`` or the script writes no file): ``bench/<name>.json`` of the current directory."""
    takes_out = BENCHMARKS[name][2]
    if not takes_out or _given_out(args) or {"-h", "--help"} & set(args):
        return args, None
    out = OUT_DIR / f"{name}.json"
    return [*args, "--out", str(out)], out


def _written(folder: Path, since: float) -> list[Path]:
    """The files of ``folder`` written at or after ``since`` (a script may write beside its --out)."""
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if p.is_file() and p.stat().st_mtime >= since)


def main(argv: list[str]) -> int:
    """``hepi bench <benchmark> [args]``: run the script with ``args``; exit code."""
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
    args, out = script_args(name, rest)
    start = time.time() - 1  # file times may be coarser than the clock
    saved = sys.argv
    sys.argv = [str(script), *args]
    try:
        runpy.run_path(str(script), run_name="__main__")
    except SystemExit as exc:
        code = int(exc.code or 0)
    else:
        code = 0
    finally:
        sys.argv = saved
    written = _written(out.parent, start) if out is not None and code == 0 else []
    if written:  # (none for a script's --table, which only reads)
        print(f"hepi bench: results in {', '.join(map(str, written))}")
    return code
