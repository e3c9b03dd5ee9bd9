"""Scalar logging: one JSON line per logging step (``log.jsonl``) and TensorBoard event files."""

from __future__ import annotations

import json
import math
from pathlib import Path

from torch.utils.tensorboard import SummaryWriter

from hepi.rl.files import atomic_write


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
        """Drop records beyond ``max_frames`` (a resumed run rewrites what came after its checkpoint)
        and a last line torn by a kill; the file is replaced atomically."""
        if not self.path.exists():
            return
        kept = [r for r in read_log(self.run_dir) if r["frames"] <= max_frames]
        atomic_write(self.path, "".join(json.dumps(r) + "\n" for r in kept))

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


def read_log(run_dir: str | Path) -> list[dict]:
    """All records of a run's log.jsonl; a last line cut short (the run was killed while writing it)
    is left out. Raises ValueError naming the file and line for a corrupt line before the last."""
    path = Path(run_dir) / "log.jsonl"
    text = path.read_text()
    lines = [ln for ln in text.splitlines() if ln.strip()]
    records = []
    for i, line in enumerate(lines):
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError as exc:
            if i == len(lines) - 1 and not text.endswith("\n"):
                break  # torn by a kill mid-write: the record after the last complete one
            raise ValueError(
                f"{path}:{i + 1}: not a JSON record ({exc.msg}); expected one JSON object "
                f"per line, written by hepi train"
            ) from exc
    return records
