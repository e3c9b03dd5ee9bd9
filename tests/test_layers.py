"""The package's import direction: graph/spec <- tasks, nn <- rl <- eval <- cli, no arrow back up.

Every ``import`` of every module of ``hepi/`` is read from its source (ast, function-level and
TYPE_CHECKING imports included), and each module may import only the layers listed for its own.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "hepi"
# layer of each top-level name of the package; the package itself (hepi.make) is the task registry
LAYERS = {"graph": "core", "spec": "core", "tasks": "tasks", "": "tasks", "nn": "nn", "rl": "rl",
          "eval": "eval", "cli": "cli", "bench": "cli", "pyg": "core", "gym": "tasks", "torchrl": "tasks"}
# what a module of each layer may import (its own layer included)
ALLOWED = {
    "core": {"core"},
    "tasks": {"core", "tasks"},
    "nn": {"core", "nn"},
    "rl": {"core", "tasks", "nn", "rl"},
    "eval": {"core", "tasks", "nn", "rl", "eval"},
    "cli": {"core", "tasks", "nn", "rl", "eval", "cli"},
}


def layer(module: str) -> str:
    """The layer of a dotted module name inside the package ("hepi.rl.trainer" -> "rl")."""
    parts = module.split(".")
    return LAYERS[parts[1] if len(parts) > 1 else ""]


def imported(source: str) -> set[str]:
    """The hepi modules a source imports; ``from hepi import x`` names hepi.x when x is a module."""
    out = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "hepi"}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module == "hepi":
                for a in node.names:
                    sub = PACKAGE / a.name
                    out.add(f"hepi.{a.name}" if sub.is_dir() or sub.with_suffix(".py").is_file() else "hepi")
            elif node.module.split(".")[0] == "hepi":
                out.add(node.module)
    return out


def modules() -> dict[str, Path]:
    """Every module of the package: dotted name -> file."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def test_every_module_has_a_layer():
    assert {layer(m) for m in modules()} <= set(ALLOWED)


def test_the_reader_sees_function_level_and_package_imports():
    source = "import hepi\nfrom hepi import graph\ndef f():\n    from hepi.rl import trainer\n"
    assert imported(source) == {"hepi", "hepi.graph", "hepi.rl"}
    assert "hepi.tasks.scripted" in imported(modules()["hepi.eval.render"].read_text())


@pytest.mark.parametrize("module", sorted(modules()))
def test_no_import_back_up(module):
    own = layer(module)
    bad = sorted(m for m in imported(modules()[module].read_text()) if layer(m) not in ALLOWED[own])
    assert not bad, f"{module} ({own} layer) imports {bad}; {own} may import only {sorted(ALLOWED[own])}"
