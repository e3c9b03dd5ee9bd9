"""Scalar logging: one JSON line per logging step (``log.jsonl``) and TensorBoard event files."""

from __future__ import annotations

import json
import math
from pathlib import Path

from torch.utils.tensorboard import SummaryWriter


class Logger:
    """``log(step, {name: value})`` appends to run_dir/log.jsonl and writes TensorBoard scalars."""

    def __init__(self, run_dir: str | Path, tensorboard: bool = True) -> None:
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.path = self.run_dir / "log.jsonl"
        self.writer = SummaryWriter(str(self.run_dir / "tb")) if tensorboard else None

    def log(self, step: int, scalars: dict[str, float]) -> None:
        """step: frames so far; scalars: name -> float (non-finite values are written as null)."""
        record = {"frames": int(step)}
        record.update({k: (float(v) if math.isfinite(float(v)) else None) for k, v in scalars.items()})
        with self.path.open("a") as f:
            f.write(json.dumps(record) + "\n")
        if self.writer is not None:
            for k, v in scalars.items():
                self.writer.add_scalar(k, float(v), int(step))
            self.writer.flush()

    def truncate(self, max_frames: int) -> None:
        """Drop records beyond ``max_frames`` (a resumed run rewrites what came after its checkpoint)."""
        if not self.path.exists():
            return
        lines = [ln for ln in self.path.read_text().splitlines() if ln.strip()]
        kept = [ln for ln in lines if json.loads(ln)["frames"] <= max_frames]
        self.path.write_text("".join(ln + "\n" for ln in kept))

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


def read_log(run_dir: str | Path) -> list[dict]:
    """All records of a run's log.jsonl."""
    path = Path(run_dir) / "log.jsonl"
    return [json.loads(ln) for ln in path.read_text().splitlines() if ln.strip()]
