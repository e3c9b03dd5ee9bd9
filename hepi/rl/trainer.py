"""The on-policy trainer: collect with the current policy, GAE, epochs of minibatch updates of a
PPO or TRPL policy objective and a clipped value loss, periodic evaluation on fixed scenes,
checkpoints that resume exactly, JSONL + TensorBoard logs and a progress bar.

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
from torch import Tensor

import hepi
from hepi.graph import Graph
from hepi.nn import make_critic, make_policy
from hepi.nn.parallel import ShardedBackward
from hepi.rl import checkpoint
from hepi.rl.config import validated
from hepi.rl.device import torch_device
from hepi.rl.episodes import run_episodes
from hepi.rl.files import atomic_write
from hepi.rl.gaussian import flat, log_prob
from hepi.rl.logger import Logger
from hepi.rl.losses import Losses, make_objective, normalized_advantages
from hepi.rl.memory import keep_freed_memory
from hepi.rl.normalize import VecNormalizer
from hepi.rl.processes import UpdateProcesses
from hepi.rl.rollout import Batch, Rollout
from hepi.rl.selection import Finalists, record, rescore, score


def _update_processes(cfg: dict[str, Any], policy, critic, spec,
                      device: torch.device) -> UpdateProcesses | None:
    """The run's update processes (``processes`` > 1), or None; a setting they cannot serve is named."""
    n = cfg["processes"]
    if n == 1:
        return None
    if device.type != "cpu":
        raise ValueError(f"processes={n} splits updates over CPU processes; device={cfg['device']} "
                         "runs them on the accelerator: use processes=1 there")
    if cfg["shards"] > 1:
        raise ValueError(f"processes={n} and shards={cfg['shards']}: choose one way to split the "
                         "minibatches (processes for the CPU's cores)")
    return UpdateProcesses(n, policy, critic, cfg, spec)


class TrainingDiverged(RuntimeError):
    """A loss became NaN or infinite."""


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived while training (``kill``, a scheduler's stop): handled as Ctrl-C is."""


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


def _check_sizes(cfg: dict[str, Any], horizon: int) -> None:
    """The bounds between keys and the task (each key's own: hepi.rl.config)."""
    if cfg["rollout_steps"] % horizon:
        raise ValueError(f"rollout_steps must be a multiple of the task's horizon {horizon}; "
                         f"got {cfg['rollout_steps']}")
    frames = cfg["num_envs"] * cfg["rollout_steps"]
    smallest = max(2, cfg["processes"])
    if cfg["minibatch_size"] < smallest:
        raise ValueError(f"minibatch_size must be >= {smallest} (advantages are normalized over a "
                         f"minibatch; each of the {cfg['processes']} process(es) takes a shard of it); "
                         f"got {cfg['minibatch_size']}")
    if cfg["minibatch_size"] > frames:
        raise ValueError(f"minibatch_size must be <= num_envs * rollout_steps = {frames}; "
                         f"got {cfg['minibatch_size']}")


class Trainer:
    """Train ``cfg["model"]`` with ``cfg["algo"]`` on ``cfg["task"]``; see the module docstring."""

    def __init__(self, cfg: dict[str, Any], run_dir: str | Path | None = None, progress: bool = True):
        self.cfg = cfg = validated(cfg)  # a copy, every key present (hepi.rl.config)
        self.run_dir = Path(run_dir) if run_dir is not None else None
        self.show_progress = progress
        if cfg["threads"]:
            torch.set_num_threads(int(cfg["threads"]))
        if cfg["keep_freed_memory"]:
            keep_freed_memory()
        self.shards = ShardedBackward(cfg["shards"])
        torch.manual_seed(cfg["seed"])
        self.device = torch_device(cfg["device"])
        self.physics = {"backend": cfg["backend"], "warp_device": cfg["warp_device"]}
        task_opts = cfg["task"]["options"]
        self.task = hepi.make(cfg["task"]["id"], cfg["num_envs"], seed=cfg["seed"], **self.physics,
                              **task_opts)
        self.spec = self.task.spec
        _check_sizes(cfg, self.spec.horizon)
        self.policy = make_policy(cfg["model"]["name"], self.spec, **cfg["model"]["options"])
        self.critic = make_critic(self.spec, **cfg["critic"])
        self.policy.to(self.device)
        self.critic.to(self.device)
        self.normalizer = VecNormalizer.for_spec(self.spec, floor=cfg["normalizer"]["floor"])
        self.losses = Losses(self.policy, self.critic, make_objective(dict(cfg["algo"])), cfg)
        self.processes = _update_processes(cfg, self.policy, self.critic, self.spec, self.device)
        adam = dict(eps=cfg["adam_eps"])
        self.opt_actor = torch.optim.Adam(self.policy.parameters(), lr=cfg["lr_actor"], **adam)
        self.opt_critic = torch.optim.Adam(self.critic.parameters(), lr=cfg["lr_critic"], **adam)
        self.generator = torch.Generator().manual_seed(cfg["seed"])
        self.iteration, self.frames, self.elapsed, self.wall = 0, 0, 0.0, 0.0
        self.invocation_wall = 0.0  # s of training + evaluation in this invocation (the max_minutes budget)
        # s charged to max_minutes before this invocation: 0 for `resume=` (each invocation has its
        # own budget); a resumed sweep job sets the run's wall (its budget is the whole run's)
        self.budget_spent_s = 0.0
        self.best_success, self.best_return = -math.inf, -math.inf
        self.finalists = Finalists(cfg["eval"]["finalists"])
        self._eval_task = None
        self.obs: Graph = self.task.reset()
        self._snapshot: dict | None = None

    # ------------------------------------------------------------------ collection
    @torch.no_grad()
    def collect(self) -> tuple[Batch, dict[str, float]]:
        """``rollout_steps`` steps of every env with actions sampled from the current policy."""
        cfg, task = self.cfg, self.task
        roll = Rollout()
        ep_return = torch.zeros(task.num_envs, dtype=torch.float64)
        term_sums: dict[str, torch.Tensor] = {}
        done_returns, successes, term_means, instabilities = [], [], {}, 0
        noise = cfg["normalizer"]["noise_std"]
        obs = self.obs
        for _ in range(cfg["rollout_steps"]):
            self.normalizer.update(obs)
            nobs = self.normalizer(obs, noise_std=noise, generator=self.generator).to(self.device)
            mean, std, value = self.act(nobs)
            eps = torch.randn(mean.shape, generator=self.generator).to(self.device)
            action = mean + std * eps
            var = std**2
            obs, reward, terminated, truncated, info = task.step(action.float().cpu())
            # the time limit (truncated) is treated as terminal: GAE does not bootstrap it
            # (docs/EXTENDING.md, "The time limit"); the results of docs/RESULTS.md were measured so
            done = terminated | truncated
            logp = log_prob(flat(mean), flat(var), flat(action))
            scaled = (reward * cfg["reward_scale"]).to(self.device)
            roll.add(nobs, action, logp, mean, var, value, scaled, done.to(self.device))
            instabilities += info["instabilities"]
            ep_return += reward.double()
            for k, v in info["reward_terms"].items():
                term_sums[k] = term_sums.get(k, torch.zeros_like(ep_return)) + v.double()
            if bool(done.any()):
                done_returns.append(ep_return[done].clone())
                successes.append(info["success"][done].double())
                for k, v in term_sums.items():
                    term_means.setdefault(k, []).append(v[done] * task.dt)
                    v[done] = 0.0
                ep_return[done] = 0.0
        self.obs = obs
        with self.losses.autocast():
            last_value = self.critic(self.normalizer(obs).to(self.device)).float()
        batch = roll.finish(last_value, cfg["gamma"], cfg["lam"])
        batch.obs = batch.obs.to(self.device)
        stats = {"train/instabilities": float(instabilities)}
        if done_returns:
            rets = torch.cat(done_returns)
            stats.update({"train/return_mean": rets.mean().item(),
                          "train/return_std": rets.std(unbiased=False).item(),  # as evaluation's
                          "train/success_rate": torch.cat(successes).mean().item()})
            stats.update({f"train/term/{k}": torch.cat(v).mean().item() for k, v in term_means.items()})
        return batch, stats

    def act(self, obs: Graph) -> tuple[Tensor, Tensor, Tensor]:
        """Policy mean, std [B, *action_shape] and value [B] of normalized observations, over the
        update processes' shards when there are any (the same numbers to float32 round-off)."""
        if self.processes is None:
            return self.losses.forward(obs)
        return self.processes.forward(obs, self.losses.forward)

    # ------------------------------------------------------------------ update
    def update(self, batch: Batch) -> dict[str, float]:
        """Epochs of minibatch updates; returns the mean of every loss statistic."""
        cfg = self.cfg
        progress = min(self.frames / cfg["total_frames"], 1.0)
        if cfg["lr_anneal"]:
            for opt, lr in ((self.opt_actor, cfg["lr_actor"]), (self.opt_critic, cfg["lr_critic"])):
                for group in opt.param_groups:
                    group["lr"] = lr * (1.0 - progress)
        sums: dict[str, float] = {}
        count = 0
        if self.processes is not None:
            self.processes.set_batch(batch)
        for _ in range(cfg["epochs"]):
            for idx in batch.minibatch_indices(cfg["minibatch_size"], self.generator):
                adv = normalized_advantages(batch.advantages[idx])
                self.opt_actor.zero_grad(set_to_none=True)
                self.opt_critic.zero_grad(set_to_none=True)
                # forward + backward of the actor and critic losses of shards of the minibatch (each
                # indexed from the batch once): on worker threads, or over the update processes
                def local(s, idx=idx, adv=adv):
                    return self.losses(batch.index(idx[s]), adv[s], progress)

                if self.processes is not None:
                    _, stats = self.processes(idx, progress, local)
                else:
                    _, stats = self.shards(local, len(idx))
                pi_loss, critic_loss = stats.pop("actor_loss"), stats.pop("critic_loss")
                if not (torch.isfinite(pi_loss) and torch.isfinite(critic_loss)):
                    raise TrainingDiverged(f"non-finite loss at iteration {self.iteration + 1}: "
                                           f"policy {pi_loss.item()}, critic {critic_loss.item()}")
                stats["actor_grad_norm"] = self._step(self.opt_actor, self.policy)
                stats["critic_grad_norm"] = self._step(self.opt_critic, self.critic)
                for k, v in stats.items():
                    sums[k] = sums.get(k, 0.0) + float(v)
                count += 1
        return {f"loss/{k}": v / count for k, v in sums.items()}

    def _step(self, opt: torch.optim.Optimizer, module: torch.nn.Module) -> torch.Tensor:
        """Clip the module's gradient (if configured), step; -> its norm before clipping."""
        max_norm = self.cfg["max_grad_norm"]
        norm = torch.nn.utils.clip_grad_norm_(module.parameters(), max_norm if max_norm else math.inf)
        opt.step()
        return norm.detach()

    # ------------------------------------------------------------------ evaluation
    def evaluate(self) -> dict[str, float]:
        """Mean-action episodes on the fixed evaluation scenes (cfg["eval"]: num_envs, seed); with
        update processes each step's forward is split over them (``act``; its value goes unused),
        else the policy alone computes the mean."""
        if self._eval_task is None:
            ev, task = self.cfg["eval"], self.cfg["task"]
            self._eval_task = hepi.make(task["id"], ev["num_envs"], seed=ev["seed"], **self.physics,
                                        **task["options"])
        split = None if self.processes is None else (lambda graph: self.act(graph)[0])
        return run_episodes(self._eval_task, self.policy, self.normalizer, str(self.device),
                            mean_action=split)

    # ------------------------------------------------------------------ checkpoints
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue the run (see :mod:`hepi.rl.checkpoint`)."""
        state = copy.deepcopy({
            "config": self.cfg,
            "policy": self.policy.state_dict(),
            "critic": self.critic.state_dict(),
            "normalizer": self.normalizer.state_dict(),
            "opt_actor": self.opt_actor.state_dict(),
            "opt_critic": self.opt_critic.state_dict(),
            "counters": {"iteration": self.iteration, "frames": self.frames, "elapsed": self.elapsed,
                         "wall": self.wall, "best_return": self.best_return,
                         "best_success": self.best_success, "finalists": self.finalists.records},
            "rng": {"global": checkpoint.global_rng_state(), "sampler": self.generator.get_state()},
        })
        state["task"] = checkpoint.to_tensors(self.task.get_state())  # get_state copies already
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`state_dict`, including the task's scenes at the iteration boundary."""
        self.policy.load_state_dict(state["policy"])
        self.critic.load_state_dict(state["critic"])
        self.normalizer.load_state_dict(state["normalizer"])
        self.opt_actor.load_state_dict(state["opt_actor"])
        self.opt_critic.load_state_dict(state["opt_critic"])
        c = state["counters"]
        self.iteration, self.frames = c["iteration"], c["frames"]
        self.elapsed, self.wall = c["elapsed"], c["wall"]
        self.best_return = c["best_return"]
        self.best_success = c["best_success"]
        self.finalists.records = list(c.get("finalists", []))  # checkpoints before finalists: none
        checkpoint.set_global_rng_state(state["rng"]["global"])
        self.generator.set_state(state["rng"]["sampler"])
        self.obs = self.task.set_state(checkpoint.to_arrays(state["task"]))  # the scenes in progress

    @classmethod
    def from_checkpoint(cls, path: str | Path, run_dir: str | Path | None = None,
                        overrides: dict[str, Any] | None = None, progress: bool = True) -> Trainer:
        """A trainer restored from ``path``; ``overrides`` are merged into the saved config."""
        state = checkpoint.load(path)
        cfg = OmegaConf.to_container(OmegaConf.merge(state["config"], overrides or {}))
        trainer = cls(cfg, run_dir=run_dir, progress=progress)
        trainer.load_state_dict(state)
        return trainer

    def close(self) -> None:
        """Stop the update's worker threads and processes (the trainer cannot update afterwards)."""
        self.shards.close()
        if self.processes is not None:
            self.processes.close()
            self.processes = None

    def save(self, name: str, state: dict[str, Any] | None = None) -> None:
        checkpoint.save(self.run_dir / f"{name}.pt", state or self.state_dict())

    # ------------------------------------------------------------------ the loop
    def task_record(self) -> dict[str, Any]:
        """The task as trained: id, resolved options (defaults filled in) and feature names."""
        options = {k: list(v) if isinstance(v, tuple) else v for k, v in self.task.options.items()}
        spec = self.spec
        return {"task": spec.name, "options": options, "obj_vec": list(spec.obj_vec),
                "act_vec": list(spec.act_vec), "act_scalar": list(spec.act_scalar),
                "length_scale": spec.length_scale}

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
        self.invocation_wall = 0.0
        scalars: dict[str, float] = {}
        bar = _Progress(self.show_progress, self.cfg["total_frames"], self.frames)
        with _sigterm_interrupts():
            try:
                while not self._finished():
                    scalars = self._iteration()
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
                print(f"\n{how_stopped(stop)[0]}: saved {self.run_dir / 'last.pt'} "
                      f"(iteration {self._snapshot['counters']['iteration']}); continue with:\n"
                      f"hepi train resume={shlex.quote(str(self.run_dir))}", flush=True)
                raise
            finally:
                bar.close()
                logger.close()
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
        self._snapshot["counters"].update(best_success=self.best_success, best_return=self.best_return,
                                          finalists=list(self.finalists.records))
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
        if all(r["iteration"] != self.iteration for r, _ in candidates):
            candidates.append((record(_evaluation(scalars), self._snapshot["counters"]), self._snapshot))
        scenes = ev["final_num_envs"]
        print(f"selecting best.pt: {len(candidates)} checkpoints, {scenes} scenes each (seed "
              f"{ev['final_seed']})", flush=True)
        task = hepi.make(task_cfg["id"], scenes, seed=ev["final_seed"], **self.physics, **task_cfg["options"])
        best, rows = rescore(candidates, task, copy.deepcopy(self.policy), copy.deepcopy(self.normalizer),
                             str(self.device))
        chosen = candidates[best][1]
        chosen["counters"]["selected"] = rows[best]
        self.save("best", chosen)
        seconds = time.perf_counter() - start
        atomic_write(self.run_dir / "selection.json", json.dumps(
            {"num_envs": scenes, "seed": ev["final_seed"], "seconds": seconds, "chosen": best,
             "candidates": rows}, indent=2) + "\n")
        for i, row in enumerate(rows):
            print(f"  {'*' if i == best else ' '} iteration {row['iteration']:>5} ({_count(row['frames'])} "
                  f"frames): evaluation {row['success_rate']:.0%}, selection {row['final_success_rate']:.0%} "
                  f"return {row['final_return_mean']:.3g}", flush=True)
        print(f"best.pt = iteration {rows[best]['iteration']} ({seconds:.0f} s)", flush=True)

    def _finished(self, running_s: float = 0.0) -> bool:
        """True once total_frames are done or the budget max_minutes (if set) is spent: the
        wall-clock of this invocation's iterations (``invocation_wall``, plus ``running_s`` of the
        one running) and ``budget_spent_s``. Each invocation trains one iteration at least."""
        budget = self.cfg["max_minutes"]
        spent = self.budget_spent_s + self.invocation_wall + running_s
        out_of_time = bool(budget) and spent / 60 >= budget
        return self.frames >= self.cfg["total_frames"] or out_of_time

    def _iteration(self) -> dict[str, float]:
        start = time.perf_counter()
        batch, scalars = self.collect()
        t_collect = time.perf_counter() - start
        scalars.update(self.update(batch))
        self.iteration += 1
        self.frames += batch.size
        dt = time.perf_counter() - start
        self.elapsed += dt
        scalars.update({"iteration": self.iteration, "time/train_s": self.elapsed,
                        "time/fps": batch.size / dt, "time/collect_fraction": t_collect / dt})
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


def _count(n: int) -> str:
    """A short frame count: 950, 3.2k, 100.0k, 1.20M."""
    if n < 1000:
        return str(n)
    return f"{n / 1e3:.1f}k" if n < 1_000_000 else f"{n / 1e6:.2f}M"


def _describe(scalars: dict[str, float]) -> str:
    """The progress bar's text, the evaluation first: "eval succ 80% ret -8.12 | train ret -9.34"."""
    parts = []
    if "eval/success_rate" in scalars:
        parts.append(f"eval succ {scalars['eval/success_rate']:.0%} ret {scalars['eval/return_mean']:.3g}")
    if "train/return_mean" in scalars:
        parts.append(f"train ret {scalars['train/return_mean']:.3g}")
    return " | ".join(parts)


class _Progress:
    """A rich progress bar over frames (or nothing), compact enough for 80 columns."""

    def __init__(self, enabled: bool, total: int, done: int) -> None:
        self.bar = None
        self.total = total
        self.latest: dict[str, float] = {}  # the last value of each scalar: evaluations are periodic
        if enabled:
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
            from rich.table import Column

            text = TextColumn("{task.description}", table_column=Column(no_wrap=True, overflow="ellipsis"))
            frames = TextColumn("{task.fields[frames]}")
            self.bar = Progress(TextColumn("[bold]train"), BarColumn(bar_width=12), frames,
                                TimeElapsedColumn(), text)
            self.bar.start()
            self.id = self.bar.add_task("", total=total, completed=done, frames=self._frames(done))

    def _frames(self, done: int) -> str:
        return f"{_count(done)}/{_count(self.total)}"

    def update(self, frames: int, scalars: dict[str, float]) -> None:
        if self.bar is None:
            return
        self.latest.update(scalars)
        self.bar.update(self.id, completed=frames, frames=self._frames(frames),
                        description=_describe(self.latest))

    def close(self) -> None:
        """Stop the bar (again: a no-op)."""
        if self.bar is not None:
            self.bar.stop()
            self.bar = None
