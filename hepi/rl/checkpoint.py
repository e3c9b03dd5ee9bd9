"""Checkpoints: everything a run needs to continue exactly, saved with torch.save and loaded
with ``weights_only=True`` (tensors, numbers, strings, lists and dicts only); and
:func:`load_policy`, the policy of a run for inference (no training envs, no optimizers).

A run directory written by ``hepi train`` holds ``last.pt`` (the latest state) and ``best.pt``
(the best evaluation so far); see :mod:`hepi.rl.trainer`.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from hepi.graph import Graph
from hepi.rl.device import inference_device
from hepi.rl.episodes import Actor
from hepi.rl.files import atomic_write
from hepi.rl.networks import build_networks
from hepi.rl.normalize import VecNormalizer
from hepi.tasks.registry import spec as task_spec

CHECKPOINTS = ("best", "last")
# what the trainer's state_dict holds, so every checkpoint of hepi train
KEYS = ("config", "policy", "critic", "normalizer", "opt_actor", "opt_critic", "counters", "rng", "task")


class CorruptCheckpoint(ValueError):
    """A checkpoint file that cannot be read (truncated, overwritten) or is not one of hepi train's."""


def save(path: str | Path, state: dict[str, Any]) -> None:
    """Write ``state`` atomically (:func:`hepi.rl.files.atomic_write`)."""
    atomic_write(path, lambda tmp: torch.save(state, tmp))


def load(path: str | Path) -> dict[str, Any]:
    """Load a checkpoint written by :func:`save` (weights_only=True, onto the CPU).

    Raises FileNotFoundError for a missing file, and CorruptCheckpoint, one line naming the file and
    what was expected, for a file torch cannot read (truncated, random bytes) or one that is not a
    dict with the trainer's keys (:data:`KEYS`).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {path}")
    expected = "expected a checkpoint written by hepi train"
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises RuntimeError, UnpicklingError, EOFError, KeyError, ... here
        text = str(exc).strip()
        why = type(exc).__name__ + (": " + text.split(". ")[0].splitlines()[0] if text else "")
        raise CorruptCheckpoint(
            f"{path}: truncated or corrupt ({path.stat().st_size} bytes; torch.load: {why}); {expected}"
        ) from exc
    if not isinstance(state, dict):
        raise CorruptCheckpoint(
            f"{path}: holds a {type(state).__name__}; {expected} (a dict of {', '.join(KEYS)})"
        )
    missing = [k for k in KEYS if k not in state]
    if missing:
        raise CorruptCheckpoint(f"{path}: a dict without {', '.join(missing)}; {expected}")
    return state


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
        "numpy": {
            "kind": kind,
            "keys": torch.from_numpy(keys.astype(np.int64)),
            "pos": int(pos),
            "has_gauss": int(has_gauss),
            "gauss": float(gauss),
        },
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


@dataclass
class PolicyCheckpoint:
    """What inference needs from a checkpoint: the policy (eval mode, on ``device``: the run's, or the
    CPU where this machine lacks it), its frozen normalizer, the task it was trained on, the run's
    config and how far the run had trained."""

    policy: nn.Module
    normalizer: VecNormalizer
    task_id: str
    task_options: dict[str, Any]
    config: dict[str, Any]
    frames: int
    iteration: int
    path: Path
    device: torch.device

    def use_threads(self) -> None:
        """Give torch the run's intra-op ``threads`` (as it trained and evaluated; unset: unchanged)."""
        if self.config.get("threads"):
            torch.set_num_threads(int(self.config["threads"]))

    @cached_property
    def actor(self) -> Actor:
        """Observe -> normalize -> the policy's mean, on this checkpoint's frozen statistics."""
        return Actor.of_policy(self.policy, self.normalizer, self.device)

    def act(self, obs: Graph) -> Tensor:
        """The policy's mean action [B, *action_shape] (float32, CPU) for a raw observation."""
        return self.actor(obs)


def load_policy(run_dir: str | Path, which: str = "best") -> PolicyCheckpoint:
    """The policy of ``run_dir``'s ``which`` checkpoint ("best", falling back to "last" when the run
    has no best.pt yet; or "last"), built from the checkpoint alone.

    Raises FileNotFoundError naming the directory and the files it lacks, CorruptCheckpoint naming
    an unreadable file.
    """
    if which not in CHECKPOINTS:
        raise ValueError(f"checkpoint: expected one of {list(CHECKPOINTS)}, got {which!r}")
    run_dir = Path(run_dir)
    wanted = [f"{name}.pt" for name in dict.fromkeys((which, "last"))]
    path = next((run_dir / name for name in wanted if (run_dir / name).is_file()), None)
    if path is None:
        problem = "does not exist" if not run_dir.exists() else f"holds no {' or '.join(wanted)}"
        raise FileNotFoundError(
            f"{run_dir} {problem}; give a run directory written by hepi train (it holds best.pt and last.pt)"
        )
    state = load(path)
    cfg = state["config"]
    options = dict(cfg["task"].get("options") or {})
    spec = task_spec(cfg["task"]["id"], **options)
    device = inference_device(cfg["device"])
    policy = build_networks(cfg, spec).policy
    policy.load_state_dict(state["policy"])
    normalizer = VecNormalizer.for_spec(spec, floor=cfg["normalizer"]["floor"])
    normalizer.load_state_dict(state["normalizer"])
    counters = state["counters"]
    return PolicyCheckpoint(
        policy.to(device).eval(),
        normalizer,
        cfg["task"]["id"],
        options,
        cfg,
        counters["frames"],
        counters["iteration"],
        path,
        device,
    )
