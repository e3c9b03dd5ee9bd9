"""An experiment's evaluations after training (``experiment.evals`` of configs/experiment/<name>.yaml).

Each entry of ``evals`` maps keys to lists of values, and every combination is one evaluation of
the run's best checkpoint (:func:`hepi.eval.evaluate.evaluate`), written to its own
``eval-<what differs>.json``. Keys: ``noise_pos`` and ``noise_vel`` (observation noise std, m and
m/s) and task options by name; ``shapes: [unseen]`` means the task's shapes the run did not train on.

    evals:
      - {shapes: [unseen]}                                                  # 1 evaluation
      - {resolution: [low, high], noise_pos: [0.0, 0.01], noise_vel: [0.0]}  # 4 evaluations

:class:`EvaluateAfterTraining` (a Hydra callback the experiment names) runs them in the job's own
process after a job that trained without error, skipping those already written, so a re-run
sweep completes them.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path
from typing import Any

from hydra.core.utils import JobReturn, JobStatus
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from hepi.eval.evaluate import eval_changes, eval_name, evaluate
from hepi.rl.checkpoint import load_policy
from hepi.tasks.registry import task_class

NOISE = {"noise_pos": "pos", "noise_vel": "vel"}


def expand(evals: list[dict[str, list]], task_id: str,
           trained: dict[str, Any]) -> list[tuple[dict[str, Any], dict[str, float]]]:
    """The (task options, noise) of every evaluation of ``evals`` for a run of ``task_id`` trained
    with the resolved options ``trained``."""
    out = []
    for entry in evals:
        for values in itertools.product(*entry.values()):
            options, noise = {}, {}
            for key, value in zip(entry, values, strict=True):
                if key in NOISE:
                    noise[NOISE[key]] = float(value)
                elif key == "shapes" and value == "unseen":
                    shapes = task_class(task_id).SHAPE_SET
                    options["shapes"] = [s for s in shapes if s not in trained["shapes"]]
                else:
                    options[key] = value
            out.append((options, noise))
    return out


def run_evals(run_dir: Path, evals: list[dict[str, list]]) -> list[Path]:
    """Write every evaluation of ``evals`` for the run in ``run_dir`` that has no file yet; the
    files written."""
    run = load_policy(run_dir)
    run.use_threads()
    trained = task_class(run.task_id).resolve_options(**run.task_options)
    written = []
    for options, noise in expand(evals, run.task_id, trained):
        if (run_dir / eval_name(eval_changes(run, options, noise))).is_file():
            continue
        result = evaluate(run, options, noise)
        path = run_dir / result["name"]
        path.write_text(json.dumps(result, indent=2) + "\n")
        print(f"{path}: return {result['return_mean']:.4g}, success {result['success_rate']:.0%}", flush=True)
        written.append(path)
    return written


class EvaluateAfterTraining(Callback):
    """Hydra callback: after a job that trained without error (exit code 0), the experiment's evals."""

    def on_job_end(self, config: DictConfig, job_return: JobReturn, **kwargs: Any) -> None:
        if job_return.status == JobStatus.COMPLETED and job_return.return_value == 0:
            run_evals(Path(config.hydra.runtime.output_dir),
                      OmegaConf.to_container(config.experiment.evals, resolve=True))
