"""A run directory's files: atomic writes (a kill leaves the old file or the new one, whole) and
their paths as the commands show them."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path


def atomic_write(path: str | Path, content: str | Callable[[Path], object]) -> None:
    """Write ``path`` atomically: ``content`` (text, or a function that writes the file it is given)
    goes to ``<path>.tmp`` beside it, which is then renamed onto ``path``."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    if isinstance(content, str):
        tmp.write_text(content)
    else:
        content(tmp)
    os.replace(tmp, path)


def from_cwd(path: str | Path) -> Path:
    """``path`` relative to the current directory when under it, else absolute."""
    path, cwd = Path(path).resolve(), Path.cwd().resolve()
    return path.relative_to(cwd) if path.is_relative_to(cwd) else path
