"""The torch device of a run: a CUDA device this machine lacks is named, not a deep torch error."""

from __future__ import annotations

import torch


def torch_device(name: str) -> torch.device:
    """``name`` ("cpu", "cuda", "cuda:N") as a torch.device; ValueError when CUDA is not here."""
    try:
        device = torch.device(name)
    except RuntimeError:
        raise ValueError(f"device {name!r} is not a torch device; use cpu, cuda or cuda:N") from None
    if device.type == "cuda":
        if not torch.cuda.is_available():
            build = f"CUDA {torch.version.cuda}" if torch.version.cuda else "a CPU-only build"
            raise ValueError(f"device {name!r}: torch {torch.__version__} ({build}) sees no CUDA GPU "
                             f"here; use device=cpu")
        if device.index is not None and device.index >= torch.cuda.device_count():
            raise ValueError(f"device {name!r}: this machine has {torch.cuda.device_count()} CUDA "
                             f"device(s), cuda:0 to cuda:{torch.cuda.device_count() - 1}")
    return device


def inference_device(name: str) -> torch.device:
    """The run's device where it exists here, else the CPU (a GPU-trained policy evaluated on a laptop)."""
    try:
        return torch_device(name)
    except ValueError:
        return torch.device("cpu")
