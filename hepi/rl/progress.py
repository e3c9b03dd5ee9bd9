"""Progress of training and evaluation, shown while it happens.

``Tick`` is the callback that long steps report to: ``tick(what, done, total)`` after each of
their steps (collection per env step, the update per minibatch, an evaluation per env step).
:class:`TrainingProgress` shows a run: on a terminal a rich bar over frames with the latest
evaluation and the step in progress; written to a file (no terminal), one line per iteration and
a line for a step that runs for longer than ``QUIET_S``, so a log shows signs of life.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TextIO

Tick = Callable[[str, int, int], None]  # (what, done, total), e.g. ("collect", 40, 200)
QUIET_S = 60.0  # without a terminal: the longest a step goes unreported
# the bar's fixed columns: "train", the bar, frames (up to "100.0k/100.0k"), elapsed time
FIXED_WIDTHS = (5, 12, 13, 7)


def count(n: int) -> str:
    """A short frame count: 950, 3.2k, 100.0k, 1.20M."""
    if n < 1000:
        return str(n)
    return f"{n / 1e3:.1f}k" if n < 1_000_000 else f"{n / 1e6:.2f}M"


def describe(scalars: dict[str, float]) -> str:
    """The latest results, the evaluation first: "eval succ 80% ret -8.12 | train ret -9.34"."""
    parts = []
    if "eval/success_rate" in scalars:
        parts.append(f"eval succ {scalars['eval/success_rate']:.0%} ret {scalars['eval/return_mean']:.3g}")
    if "train/return_mean" in scalars:
        parts.append(f"train ret {scalars['train/return_mean']:.3g}")
    return " | ".join(parts)


class TrainingProgress:
    """Frames ``done`` of ``total``, the latest results and the step in progress (or nothing if not
    ``enabled``). ``total`` is where the run stops: total_frames rounded up to whole iterations."""

    def __init__(self, enabled: bool, total: int, done: int, stream: TextIO | None = None) -> None:
        from rich.console import Console

        self.total, self.done, self.stream = total, done, stream or sys.stdout
        self.latest: dict[str, float] = {}  # the last value of each scalar: evaluations are periodic
        self.bar = self.plain = None
        self.last_line = time.monotonic()
        if not enabled:
            return
        console = Console(file=self.stream)
        if not console.is_terminal:
            self.plain = True
            self._print(f"train {self._frames()}")
            return
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
        from rich.table import Column

        def fixed(width: int) -> dict:
            return {"table_column": Column(no_wrap=True, min_width=width)}

        label, bar, frames, elapsed = FIXED_WIDTHS
        self.bar = Progress(
            TextColumn("[bold]train", **fixed(label)), BarColumn(bar_width=bar, **fixed(bar)),
            TextColumn("{task.fields[frames]}", **fixed(frames)), TimeElapsedColumn(**fixed(elapsed)),
            TextColumn("{task.description}", table_column=Column(no_wrap=True)), console=console,
        )
        self.bar.start()
        self.id = self.bar.add_task("", total=total, completed=done, frames=self._frames())

    def _frames(self) -> str:
        return f"{count(self.done)}/{count(self.total)}"

    def _fit(self, text: str) -> str:
        """The text cut to the width the fixed columns leave (rich would squeeze them instead)."""
        room = self.bar.console.width - sum(FIXED_WIDTHS) - len(FIXED_WIDTHS)
        return text if len(text) <= room else text[: max(0, room - 1)] + "\u2026"

    def _print(self, line: str) -> None:
        print(line, file=self.stream, flush=True)
        self.last_line = time.monotonic()

    def step(self, what: str, done: int, total: int) -> None:
        """A step of the iteration in progress (a :data:`Tick`)."""
        now = f"{what} {done}/{total}"
        if self.bar is not None:
            latest = describe(self.latest)
            self.bar.update(self.id, description=self._fit(f"{now} | {latest}" if latest else now))
        elif self.plain and time.monotonic() - self.last_line > QUIET_S:
            self._print(f"  ... {now}")

    def update(self, frames: int, scalars: dict[str, float]) -> None:
        """An iteration ended at ``frames`` with ``scalars``."""
        self.done = frames
        self.latest.update(scalars)
        if self.bar is not None:
            text = describe(self.latest)
            self.bar.update(self.id, completed=frames, frames=self._frames(), description=self._fit(text))
        elif self.plain:
            self._print(f"train {self._frames()} iteration {int(scalars.get('iteration', 0))} "
                        f"{scalars.get('time/fps', 0.0):.0f} frames/s | {describe(self.latest)}")

    def close(self) -> None:
        """Stop the bar (again: a no-op)."""
        if self.bar is not None:
            self.bar.stop()
        self.bar = self.plain = None


@contextmanager
def step_bar(label: str, enabled: bool = True) -> Iterator[Tick]:
    """A rich bar over one long step's ``done`` / ``total`` (e.g. ``hepi eval``'s env steps), as a
    :data:`Tick` to pass to it; nothing shown if not ``enabled``."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(TextColumn(f"[bold]{label}"), TextColumn("{task.description}"), BarColumn(),
                  MofNCompleteColumn(), TextColumn("steps"), TimeRemainingColumn(),
                  disable=not enabled) as bar:
        job = bar.add_task("", total=None)

        def tick(what: str, done: int, total: int) -> None:
            bar.update(job, description=what, completed=done, total=total)

        yield tick
