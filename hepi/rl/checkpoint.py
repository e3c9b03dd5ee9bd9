"""Checkpoints: everything a run needs to continue exactly, saved with torch.save and loaded
with ``weights_only=True`` (tensors, numbers, strings, lists and dicts only)."""

from __future__ import annotations

import os
import random
from pathlib import Path
from typing import Any

import numpy as np
import torch


def save(path: str | Path, state: dict[str, Any]) -> None:
    """Write ``state`` atomically (a temporary file renamed into place)."""
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(state, tmp)
    os.replace(tmp, path)


def load(path: str | Path) -> dict[str, Any]:
    """Load a checkpoint written by :func:`save` (weights_only=True, onto the CPU)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {path}")
    return torch.load(path, map_location="cpu", weights_only=True)


def to_tensors(tree: Any) -> Any:
    """``tree`` (dicts, lists, tuples) with its numpy arrays as torch tensors (weights_only-safe)."""
    if isinstance(tree, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(tree))
    if isinstance(tree, dict):
        return {k: to_tensors(v) for k, v in tree.items()}
    if isinstance(tree, list | tuple):
        return type(tree)(to_tensors(v) for v in tree)
    return tree


def to_arrays(tree: Any) -> Any:
    """The inverse of :func:`to_tensors`: tensors back to numpy arrays."""
    if isinstance(tree, torch.Tensor):
        return tree.numpy()
    if isinstance(tree, dict):
        return {k: to_arrays(v) for k, v in tree.items()}
    if isinstance(tree, list | tuple):
        return type(tree)(to_arrays(v) for v in tree)
    return tree


def global_rng_state() -> dict[str, Any]:
    """The states of Python's, numpy's legacy and torch's global RNGs, as safe types."""
    kind, keys, pos, has_gauss, gauss = np.random.get_state()
    return {
        "python": [list(s) if isinstance(s, tuple) else s for s in random.getstate()],
        "numpy": {"kind": kind, "keys": torch.from_numpy(keys.astype(np.int64)), "pos": int(pos),
                  "has_gauss": int(has_gauss), "gauss": float(gauss)},
        "torch": torch.get_rng_state(),
    }


def set_global_rng_state(state: dict[str, Any]) -> None:
    """Restore what :func:`global_rng_state` returned."""
    version, internal, gauss = state["python"]
    random.setstate((version, tuple(internal), gauss))
    n = state["numpy"]
    keys = n["keys"].numpy().astype(np.uint32)
    np.random.set_state((n["kind"], keys, n["pos"], n["has_gauss"], n["gauss"]))
    torch.set_rng_state(state["torch"])
