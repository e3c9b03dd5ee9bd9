"""The runner of on-policy training: iterations of the learner's collection and update
(:mod:`hepi.rl.learner`) until the frame or wall-clock budget is spent, periodic evaluation on
fixed scenes and the choice of best.pt, checkpoints that resume exactly, SIGTERM as Ctrl-C,
JSONL + TensorBoard logs and a progress bar.

The configuration is a dict (from Hydra, see ``configs/``, or partial from Python) with the keys
of :class:`hepi.rl.config.TrainConfig`, which fills in and checks the rest. A run lives in one
directory: ``config.yaml``, ``task.json`` (the task's resolved options - features, shapes, yaw
rule, ... with the code's defaults filled in - and its feature names: what the benchmark was),
``last.pt`` (resumable), ``best.pt`` (best evaluation success rate, ties broken by return; with
``eval.finalists`` the best of a final, larger selection: :mod:`hepi.rl.selection`, which writes
``finalists/`` and ``selection.json``), ``log.jsonl``, ``tb/``.

Each iteration collects ``rollout_steps`` (a multiple of the horizon) steps of ``num_envs`` envs,
so iterations end at episode boundaries, where the task has just drawn new scenes. The
checkpoint stores the task's state there (``task.get_state()``), and a resumed run restores it.
"""

from __future__ import annotations

import copy
import json
import math
import shlex
import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import torch
from omegaconf import OmegaConf

import hepi
from hepi.rl import checkpoint
from hepi.rl.config import validated
from hepi.rl.device import torch_device
from hepi.rl.episodes import run_episodes
from hepi.rl.files import atomic_write
from hepi.rl.learner import Learner, TrainingDiverged
from hepi.rl.logger import Logger
from hepi.rl.memory import keep_freed_memory
from hepi.rl.networks import build_networks
from hepi.rl.normalize import VecNormalizer
from hepi.rl.progress import Tick, TrainingProgress, count
from hepi.rl.rollout import Samples
from hepi.rl.selection import Finalists, record, rescore, score

__all__ = ["BudgetSpent", "Terminated", "Trainer", "TrainingDiverged", "how_stopped"]


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived while training (``kill``, a scheduler's stop): handled as Ctrl-C is."""


class BudgetSpent(Exception):
    """``max_minutes`` ran out inside an iteration (after this invocation's first): it is dropped."""


def how_stopped(stop: KeyboardInterrupt) -> tuple[str, int]:
    """What stopped a run, in words, and the exit code of ``hepi train`` for it (128 + signal)."""
    return ("terminated (SIGTERM)", 143) if isinstance(stop, Terminated) else ("interrupted", 130)


@contextmanager
def _sigterm_interrupts() -> Iterator[None]:
    """While the block runs, SIGTERM raises :class:`Terminated` in the main thread (the handler
    before it is restored afterwards); in other threads, which cannot take signals, nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    raised = False

    def handler(signum, frame):
        nonlocal raised
        if not raised:  # once: a second SIGTERM must not cut the save of last.pt short
            raised = True
            raise Terminated(f"signal {signum}")

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class Trainer:
    """Train ``cfg["model"]`` with ``cfg["algo"]`` on ``cfg["task"]``; see the module docstring.

    run_dir: the run's directory (None: a trainer that collects, updates and evaluates, but cannot
    :meth:`train`); progress: show a progress bar while training. The learner (``learner``: its
    optimizers, executor and the observation it collects from next) shares the trainer's policy,
    critic, normalizer and ``generator`` (the observation and action noise, the minibatches).
    """

    def __init__(self, cfg: dict[str, Any], run_dir: str | Path | None = None, progress: bool = True):
        self.cfg = cfg = validated(cfg)  # a copy, every key present (hepi.rl.config)
        self.run_dir = Path(run_dir) if run_dir is not None else None
        self.show_progress = progress  # a progress bar on stdout
        if cfg["threads"]:
            torch.set_num_threads(int(cfg["threads"]))
        if cfg["keep_freed_memory"]:
            keep_freed_memory()
        torch.manual_seed(cfg["seed"])
        self.device = torch_device(cfg["device"])
        self.physics = {"backend": cfg["backend"], "warp_device": cfg["warp_device"]}
        task_opts = cfg["task"]["options"]
        self.task = hepi.make(
            cfg["task"]["id"], cfg["num_envs"], seed=cfg["seed"], **self.physics, **task_opts
        )
        self.spec = self.task.spec
        networks = build_networks(cfg, self.spec).to(self.device)
        self.policy, self.critic = networks.policy, networks.critic
        self.normalizer = VecNormalizer.for_spec(self.spec, floor=cfg["normalizer"]["floor"])
        self.generator = torch.Generator().manual_seed(cfg["seed"])
        self.learner = Learner(cfg, self.task, networks, self.normalizer, self.device, self.generator)
        self.iteration, self.frames, self.elapsed, self.wall = 0, 0, 0.0, 0.0
        self.invocation_wall = 0.0  # s of training + evaluation in this invocation (the max_minutes budget)
        # s charged to max_minutes before this invocation: 0 for `resume=` (each invocation has its
        # own budget); a resumed sweep job sets the run's wall (its budget is the whole run's)
        self.budget_spent_s = 0.0
        self.best_success, self.best_return = -math.inf, -math.inf
        self.finalists = Finalists(cfg["eval"]["finalists"])
        self._eval_task = None
        self._snapshot: dict | None = None
        self._tick: Tick | None = None  # while training: the progress of evaluations
        self._iteration_start: float | None = None  # perf_counter at the iteration in progress
        self._first_iteration = 0  # self.iteration when train() began

    # ------------------------------------------------------------------ an iteration's steps
    def collect(self) -> tuple[Samples, dict[str, float]]:
        """The learner's collection: the samples of ``rollout_steps`` steps of every env, train/ scalars."""
        return self.learner.collect()

    def update(self, samples: Samples) -> dict[str, float]:
        """The learner's update on ``samples`` at this point of the run; its loss/ scalars."""
        fraction_done = min(self.frames / self.cfg["total_frames"], 1.0)
        return self.learner.update(samples, fraction_done, self.iteration + 1)

    def evaluate(self) -> dict[str, float]:
        """Mean-action episodes on the fixed evaluation scenes (cfg["eval"]: num_envs, seed), the
        policy in eval mode, acting as the learner's actor does (over its update processes, if any)."""
        if self._eval_task is None:
            ev, task = self.cfg["eval"], self.cfg["task"]
            self._eval_task = hepi.make(
                task["id"], ev["num_envs"], seed=ev["seed"], **self.physics, **task["options"]
            )
        was_training = self.policy.training
        self.policy.eval()
        try:
            return run_episodes(self._eval_task, self.learner.actor, tick=self._tick)
        finally:
            self.policy.train(was_training)

    # ------------------------------------------------------------------ checkpoints
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue the run (see :mod:`hepi.rl.checkpoint`)."""
        state = copy.deepcopy(
            {
                "config": self.cfg,
                "policy": self.policy.state_dict(),
                "critic": self.critic.state_dict(),
                "normalizer": self.normalizer.state_dict(),
                "opt_actor": self.learner.opt_actor.state_dict(),
                "opt_critic": self.learner.opt_critic.state_dict(),
                "counters": {
                    "iteration": self.iteration,
                    "frames": self.frames,
                    "elapsed": self.elapsed,
                    "wall": self.wall,
                    "best_return": self.best_return,
                    "best_success": self.best_success,
                    "finalists": self.finalists.records,
                },
                "rng": {"global": checkpoint.global_rng_state(), "sampler": self.generator.get_state()},
            }
        )
        state["task"] = checkpoint.to_tensors(self.task.get_state())  # get_state copies already
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`state_dict`, including the task's scenes at the iteration boundary."""
        self.policy.load_state_dict(state["policy"])
        self.critic.load_state_dict(state["critic"])
        self.normalizer.load_state_dict(state["normalizer"])
        self.learner.opt_actor.load_state_dict(state["opt_actor"])
        self.learner.opt_critic.load_state_dict(state["opt_critic"])
        c = state["counters"]
        self.iteration, self.frames = c["iteration"], c["frames"]
        self.elapsed, self.wall = c["elapsed"], c["wall"]
        self.best_return = c["best_return"]
        self.best_success = c["best_success"]
        self.finalists.records = list(c.get("finalists", []))  # checkpoints before finalists: none
        checkpoint.set_global_rng_state(state["rng"]["global"])
        self.generator.set_state(state["rng"]["sampler"])
        self.learner.obs = self.task.set_state(checkpoint.to_arrays(state["task"]))  # the scenes in progress

    @classmethod
    def from_checkpoint(
        cls,
        path: str | Path,
        run_dir: str | Path | None = None,
        overrides: dict[str, Any] | None = None,
        progress: bool = True,
    ) -> Trainer:
        """A trainer restored from ``path``; ``overrides`` are merged into the saved config."""
        state = checkpoint.load(path)
        cfg = OmegaConf.to_container(OmegaConf.merge(state["config"], overrides or {}))
        trainer = cls(cfg, run_dir=run_dir, progress=progress)
        trainer.load_state_dict(state)
        return trainer

    def close(self) -> None:
        """Stop the update's worker threads and processes (the trainer cannot update afterwards)."""
        self.learner.close()

    def save(self, name: str, state: dict[str, Any] | None = None) -> None:
        checkpoint.save(self.run_dir / f"{name}.pt", state or self.state_dict())

    # ------------------------------------------------------------------ the loop
    def task_record(self) -> dict[str, Any]:
        """The task as trained: id, resolved options (defaults filled in) and feature names."""
        options = {k: list(v) if isinstance(v, tuple) else v for k, v in self.task.options.items()}
        spec = self.spec
        return {
            "task": spec.name,
            "options": options,
            "obj_vec": list(spec.obj_vec),
            "act_vec": list(spec.act_vec),
            "act_scalar": list(spec.act_scalar),
            "length_scale": spec.length_scale,
        }

    def train(self) -> dict[str, float]:
        """Train until ``total_frames``, or until ``max_minutes`` of wall-clock (training +
        evaluation) are spent: this call's iterations plus ``budget_spent_s``; returns the last
        scalars.

        A NaN loss stops the run (TrainingDiverged) and keeps the last good checkpoint; Ctrl-C
        (KeyboardInterrupt) or SIGTERM (Terminated, a KeyboardInterrupt) writes the state after the
        last completed iteration to last.pt and re-raises.
        """
        if self.run_dir is None:
            raise ValueError("run_dir is needed to train (checkpoints and logs)")
        self.run_dir.mkdir(parents=True, exist_ok=True)
        atomic_write(self.run_dir / "config.yaml", OmegaConf.to_yaml(self.cfg))
        atomic_write(self.run_dir / "task.json", json.dumps(self.task_record(), indent=2) + "\n")
        logger = Logger(self.run_dir, tensorboard=self.cfg["tensorboard"])
        logger.truncate(self.frames)  # a resumed run rewrites what followed its checkpoint
        self._snapshot = self.state_dict()
        self.invocation_wall, self._first_iteration = 0.0, self.iteration
        scalars: dict[str, float] = {}
        per_iteration = self.cfg["num_envs"] * self.cfg["rollout_steps"]
        iterations_left = math.ceil(max(0, self.cfg["total_frames"] - self.frames) / per_iteration)
        bar = TrainingProgress(self.show_progress, self.frames + iterations_left * per_iteration, self.frames)
        self._tick = bar.step
        self.learner.tick = self._budget_tick
        with _sigterm_interrupts():
            try:
                while not self._finished():
                    try:
                        scalars = self._iteration()
                    except BudgetSpent:
                        self._drop_iteration(bar)
                        break
                    logger.log(self.frames, scalars)
                    self._snapshot = self.state_dict()
                    finished = self._finished()
                    if self.iteration % self.cfg["checkpoint_every"] == 0 or finished:
                        self.save("last", self._snapshot)
                    if "eval/return_mean" in scalars:
                        self._keep_evaluated(scalars)
                    bar.update(self.frames, scalars)
                if self.finalists.k:
                    bar.close()
                    self._select_best(scalars)
            except KeyboardInterrupt as stop:
                self.save("last", self._snapshot)
                bar.close()  # print below the bar, on the real stdout: the command must not wrap
                print(
                    f"\n{how_stopped(stop)[0]}: saved {self.run_dir / 'last.pt'} "
                    f"(iteration {self._snapshot['counters']['iteration']}); continue with:\n"
                    f"hepi train resume={shlex.quote(str(self.run_dir))}",
                    flush=True,
                )
                raise
            finally:
                bar.close()
                logger.close()
                self.learner.tick = self._tick = None
        return scalars

    def _keep_evaluated(self, scalars: dict[str, float]) -> None:
        """After an evaluation: best.pt if it beats the best so far (higher success rate, then higher
        return), the finalists if it is among their best; last.pt with the new counters."""
        evaluation = _evaluation(scalars)
        is_best = score(evaluation) > (self.best_success, self.best_return)
        if is_best:
            self.best_success, self.best_return = score(evaluation)
        if self.finalists.k:
            self.finalists.offer(self.run_dir / "finalists", evaluation, self._snapshot)
        self._snapshot["counters"].update(
            best_success=self.best_success,
            best_return=self.best_return,
            finalists=list(self.finalists.records),
        )
        if is_best:
            self.save("best", self._snapshot)
        self.save("last", self._snapshot)

    def _select_best(self, scalars: dict[str, float]) -> None:
        """The final selection (hepi.rl.selection): the finalists and the final policy scored on
        ``eval.final_num_envs`` scenes of ``eval.final_seed``; the best -> best.pt, every score ->
        selection.json. ``scalars``: the last iteration's (its evaluation is the final policy's)."""
        start = time.perf_counter()
        ev, task_cfg = self.cfg["eval"], self.cfg["task"]
        candidates = self.finalists.states(self.run_dir / "finalists")
        evaluated = "eval/success_rate" in scalars  # not so after a dropped iteration
        if evaluated and all(r["iteration"] != self.iteration for r, _ in candidates):
            candidates.append((record(_evaluation(scalars), self._snapshot["counters"]), self._snapshot))
        if not candidates:
            print("selecting best.pt: no evaluated checkpoint; best.pt stays as it is", flush=True)
            return
        scenes = ev["final_num_envs"]
        print(
            f"selecting best.pt: {len(candidates)} checkpoints, {scenes} scenes each (seed "
            f"{ev['final_seed']})",
            flush=True,
        )
        task = hepi.make(task_cfg["id"], scenes, seed=ev["final_seed"], **self.physics, **task_cfg["options"])
        best, rows = rescore(
            candidates, task, copy.deepcopy(self.policy), copy.deepcopy(self.normalizer), str(self.device)
        )
        chosen = candidates[best][1]
        chosen["counters"]["selected"] = rows[best]
        self.save("best", chosen)
        seconds = time.perf_counter() - start
        atomic_write(
            self.run_dir / "selection.json",
            json.dumps(
                {
                    "num_envs": scenes,
                    "seed": ev["final_seed"],
                    "seconds": seconds,
                    "chosen": best,
                    "candidates": rows,
                },
                indent=2,
            )
            + "\n",
        )
        for i, row in enumerate(rows):
            print(
                f"  {'*' if i == best else ' '} iteration {row['iteration']:>5} ({count(row['frames'])} "
                f"frames): evaluation {row['success_rate']:.0%}, selection {row['final_success_rate']:.0%} "
                f"return {row['final_return_mean']:.3g}",
                flush=True,
            )
        print(f"best.pt = iteration {rows[best]['iteration']} ({seconds:.0f} s)", flush=True)

    def _drop_iteration(self, bar: TrainingProgress) -> None:
        """After BudgetSpent: the state of the last completed iteration, in memory and in last.pt."""
        self.load_state_dict(self._snapshot)
        self.save("last", self._snapshot)
        bar.close()
        print(f"max_minutes={self.cfg['max_minutes']:g} ran out in iteration {self.iteration + 1}: "
              f"dropped; last.pt holds iteration {self.iteration}", flush=True)

    def _budget_tick(self, what: str, done: int, total: int) -> None:
        """The learner's steps: shown, and from this invocation's second iteration on, BudgetSpent
        once ``max_minutes`` is spent (the iteration in progress is dropped, as Ctrl-C drops it)."""
        self._tick(what, done, total)
        if self._iteration_start is not None and self.iteration > self._first_iteration:
            if self._finished(time.perf_counter() - self._iteration_start):
                raise BudgetSpent

    def _finished(self, running_s: float = 0.0) -> bool:
        """True once total_frames are done or the budget max_minutes (if set) is spent: the
        wall-clock of this invocation's iterations (``invocation_wall``, plus ``running_s`` of the
        one running) and ``budget_spent_s``. Each invocation trains one iteration at least."""
        budget = self.cfg["max_minutes"]
        spent = self.budget_spent_s + self.invocation_wall + running_s
        out_of_time = bool(budget) and spent / 60 >= budget
        return self.frames >= self.cfg["total_frames"] or out_of_time

    def _iteration(self) -> dict[str, float]:
        start = self._iteration_start = time.perf_counter()
        samples, scalars = self.collect()
        t_collect = time.perf_counter() - start
        scalars.update(self.update(samples))
        self.iteration += 1
        self.frames += samples.size
        dt = time.perf_counter() - start
        self.elapsed += dt
        scalars.update(
            {
                "iteration": self.iteration,
                "time/train_s": self.elapsed,
                "time/fps": samples.size / dt,
                "time/collect_fraction": t_collect / dt,
            }
        )
        every = self.cfg["eval"]["every"]
        last = self._finished(time.perf_counter() - start)
        if last or (every and self.iteration % every == 0):  # every = 0: only at the end
            scalars.update({f"eval/{k}": v for k, v in self.evaluate().items()})
        spent = time.perf_counter() - start
        self.wall += spent
        self.invocation_wall += spent
        scalars["time/wall_s"] = self.wall  # training + evaluation, summed over resumes
        return scalars


def _evaluation(scalars: dict[str, float]) -> dict[str, float]:
    """An iteration's evaluation (success_rate, return_mean) from its ``eval/`` scalars."""
    return {k: scalars[f"eval/{k}"] for k in ("success_rate", "return_mean")}
