"""Atomic writes of a run directory's files: a kill leaves the old file or the new one, whole."""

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
