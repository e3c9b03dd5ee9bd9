"""The ``hepi`` command: ``hepi {train,eval,render,report,bench} ...``.

Each subcommand lives in its own module and is imported only when used.
"""

from __future__ import annotations

import importlib
import sys
from importlib.metadata import PackageNotFoundError, version

# subcommand -> ("module:function", one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "train": ("hepi.rl.train_cli:main", "train a policy (Hydra overrides: task=... model=... algo=...)"),
    "eval": ("hepi.eval.evaluate:main", "evaluate a run's best checkpoint on the fixed scenes"),
    "render": ("hepi.eval.render:main", "render rollouts of a task to MP4"),
    "report": ("hepi.eval.report:main", "IQM tables and learning-curve plots over runs"),
    "bench": ("hepi.bench:main", "measure env and network throughput on this machine"),
}


def _version() -> str:
    """The installed package's version (from its metadata)."""
    try:
        return version("hepi")
    except PackageNotFoundError:
        return "unknown (hepi is not installed: pip install -e .)"


def _usage() -> str:
    lines = ["usage: hepi [--version] <command> [args]", "", "commands:"]
    lines += [f"  {name:<8} {help_}" for name, (_, help_) in COMMANDS.items()]
    lines += ["", "Run `hepi <command> --help` for the options of a command."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run ``hepi <command> [args]`` (argv: the arguments after ``hepi``); the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0
    if argv[0] in ("-V", "--version"):
        print(f"hepi {_version()}")
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"hepi: unknown command {name!r}; choose one of: {', '.join(COMMANDS)}\n", file=sys.stderr)
        print(_usage(), file=sys.stderr)
        return 2
    target = COMMANDS[name][0]
    module, func = target.split(":")
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name and module.startswith(exc.name):
            print(f"hepi: the {name!r} command is not available in this build", file=sys.stderr)
            return 2
        raise
    return int(getattr(mod, func)(rest) or 0)


if __name__ == "__main__":
    sys.exit(main())
