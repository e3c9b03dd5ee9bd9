"""The final selection of best.pt: the run keeps the checkpoints of its ``k`` best training
evaluations (``finalists/``), and when it ends scores them and the final policy on more scenes,
of another seed, than a training evaluation uses; the best of that second look becomes best.pt.

Why: a training evaluation on a few scenes is noisy (16 cloth scenes: a standard error of about 12
points of success), so the best of dozens of them is partly the noise's pick. Scoring a handful of
candidates once on 64 scenes costs a few evaluations and picks by the policy instead.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from torch import nn

from hepi.rl import checkpoint
from hepi.rl.episodes import Actor, run_episodes
from hepi.rl.normalize import VecNormalizer


def score(scalars: dict[str, float]) -> tuple[float, float]:
    """The order of evaluations: success rate, then return (higher is better)."""
    return scalars["success_rate"], scalars["return_mean"]


def record(evaluation: dict[str, float], counters: dict[str, Any]) -> dict[str, Any]:
    """A candidate: its iteration and frames (``counters``) and its training ``evaluation``."""
    return {
        "iteration": counters["iteration"],
        "frames": counters["frames"],
        "success_rate": evaluation["success_rate"],
        "return_mean": evaluation["return_mean"],
    }


class Finalists:
    """The ``k`` best training evaluations' checkpoints, on disk in a run's ``finalists/``.

    ``records``: one dict per kept checkpoint - iteration, frames, success_rate, return_mean (of
    its training evaluation), file (its name in ``finalists/``) - best first. They go into the run's
    counters, so a resumed run keeps them.
    """

    def __init__(self, k: int, records: list[dict[str, Any]] | None = None):
        self.k = k
        self.records = list(records or [])

    def offer(self, directory: Path, evaluation: dict[str, float], state: dict[str, Any]) -> None:
        """Keep ``state`` if its training ``evaluation`` (success_rate, return_mean) is among the k best."""
        new = record(evaluation, state["counters"])
        new["file"] = f"iteration-{new['iteration']}.pt"
        # a resumed run evaluates an iteration again after the checkpoint it came from: replace it
        kept = [r for r in self.records if r["iteration"] != new["iteration"]]
        ranked = sorted(kept + [new], key=score, reverse=True)
        self.records, dropped = ranked[: self.k], ranked[self.k :]
        if new in self.records:
            directory.mkdir(parents=True, exist_ok=True)
            checkpoint.save(directory / new["file"], state)
        for r in dropped:
            (directory / r["file"]).unlink(missing_ok=True)

    def states(self, directory: Path) -> list[tuple[dict[str, Any], dict[str, Any]]]:
        """(record, checkpoint state) of each kept checkpoint, best first."""
        return [(r, checkpoint.load(directory / r["file"])) for r in self.records]


def rescore(
    candidates: list[tuple[dict[str, Any], dict[str, Any]]],
    task,
    policy: nn.Module,
    normalizer: VecNormalizer,
    device: str = "cpu",
) -> tuple[int, list[dict[str, Any]]]:
    """Score each (record, state) of ``candidates`` on ``task``'s scenes (one mean-action episode
    per env; ``policy``, put in eval mode, and ``normalizer`` are overwritten with each state's).
    Returns the index of the best (success rate, then return) and one row per candidate: its record
    without the file name, and ``final_success_rate``, ``final_return_mean``."""
    actor = Actor.of_policy(policy.eval(), normalizer, device)
    results = []
    for _, state in candidates:  # a handful of checkpoints, each a batched evaluation
        policy.load_state_dict(state["policy"])
        normalizer.load_state_dict(state["normalizer"])
        results.append(run_episodes(task, actor))
    rows = [
        {
            **{k: v for k, v in rec.items() if k != "file"},
            "final_success_rate": res["success_rate"],
            "final_return_mean": res["return_mean"],
        }
        for (rec, _), res in zip(candidates, results, strict=True)
    ]
    return max(range(len(rows)), key=lambda i: score(results[i])), rows
