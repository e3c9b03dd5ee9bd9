"""The learning algorithm, PPO or TRPL with a clipped value loss, in two steps:

- :meth:`Learner.collect`: ``rollout_steps`` steps of every env with actions sampled from the
  current policy (observations normalized, with training noise), GAE over them -> :class:`Samples`;
- :meth:`Learner.update`: ``epochs`` passes of random minibatches, one :meth:`Learner.minibatch_step`
  each (zero the gradients, forward + backward, divergence check, clipping, Adam steps), with the
  learning rates annealed linearly over ``total_frames`` (``lr_anneal``).

Where the forward and backward passes run (this thread, worker threads, update processes) is the
executor's (:mod:`hepi.rl.executor`); every way computes the loss of ``Losses.of_minibatch``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import torch
from torch import Tensor

from hepi.rl.episodes import Actor, EpisodeStats
from hepi.rl.executor import make_executor
from hepi.rl.gaussian import flat, log_prob
from hepi.rl.losses import Losses, make_objective
from hepi.rl.networks import Networks
from hepi.rl.normalize import VecNormalizer
from hepi.rl.progress import Tick
from hepi.rl.rollout import Rollout, Samples

if TYPE_CHECKING:
    from hepi.tasks.base import BatchedTask


class TrainingDiverged(RuntimeError):
    """A loss became NaN or infinite."""


def check_sizes(cfg: dict[str, Any], horizon: int) -> None:
    """The bounds between the rollout and minibatch keys and the task (each key's own: hepi.rl.config)."""
    if cfg["rollout_steps"] % horizon:
        raise ValueError(
            f"rollout_steps must be a multiple of the task's horizon {horizon}; got {cfg['rollout_steps']}"
        )
    frames = cfg["num_envs"] * cfg["rollout_steps"]
    if cfg["minibatch_size"] < 2:
        raise ValueError(
            f"minibatch_size must be >= 2 (advantages are normalized over a minibatch); "
            f"got {cfg['minibatch_size']}"
        )
    if cfg["minibatch_size"] > frames:
        raise ValueError(
            f"minibatch_size must be <= num_envs * rollout_steps = {frames}; got {cfg['minibatch_size']}"
        )


class Learner:
    """The policy objective of ``cfg["algo"]`` and the critic of ``networks`` (on ``device``)
    learning on ``task``, its observations scaled by ``normalizer``. ``generator`` draws the
    observation and action noise and the minibatches."""

    def __init__(
        self,
        cfg: dict[str, Any],
        task: BatchedTask,
        networks: Networks,
        normalizer: VecNormalizer,
        device: torch.device,
        generator: torch.Generator,
    ) -> None:
        check_sizes(cfg, task.spec.horizon)
        self.cfg, self.task, self.networks, self.normalizer = cfg, task, networks, normalizer
        self.device, self.generator = device, generator
        self.losses = Losses(networks, make_objective(dict(cfg["algo"])), cfg)
        self.executor = make_executor(cfg, self.losses, task.spec, device)
        self.actor = Actor(normalizer, self.executor.mean_action, device)
        adam = dict(eps=cfg["adam_eps"])
        self.opt_actor = torch.optim.Adam(networks.policy.parameters(), lr=cfg["lr_actor"], **adam)
        self.opt_critic = torch.optim.Adam(networks.critic.parameters(), lr=cfg["lr_critic"], **adam)
        self.obs = task.reset()  # the observation the next collection starts from
        self.tick: Tick | None = None  # told of each env step and minibatch (hepi.rl.progress)

    @torch.no_grad()
    def collect(self) -> tuple[Samples, dict[str, float]]:
        """``rollout_steps`` steps of every env with actions sampled from the current policy -> the
        samples (on ``device``) and train/ statistics of the episodes that ended."""
        cfg, task = self.cfg, self.task
        rollout = Rollout()
        episodes = EpisodeStats(task.num_envs, task.dt)
        instabilities = 0
        obs = self.obs
        steps = cfg["rollout_steps"]
        for t in range(steps):
            self.normalizer.update(obs)
            graph = self.actor.observe(obs, cfg["normalizer"]["noise_std"], self.generator)
            mean, std, value = self.executor.forward(graph)
            eps = torch.randn(mean.shape, generator=self.generator).to(self.device)
            action = mean + std * eps
            var = std**2
            obs, reward, terminated, truncated, info = task.step(action.float().cpu())
            # the time limit (truncated) is treated as terminal: GAE does not bootstrap it
            # (docs/EXTENDING.md, "The time limit"); the results of docs/RESULTS.md were measured so
            done = terminated | truncated
            logp = log_prob(flat(mean), flat(var), flat(action))
            scaled = (reward * cfg["reward_scale"]).to(self.device)
            rollout.add(graph, action, logp, mean, var, value, scaled, done.to(self.device))
            instabilities += info["instabilities"]
            episodes.add(reward, info["reward_terms"], done, info["success"])
            if self.tick is not None:
                self.tick("collect", t + 1, steps)
        self.obs = obs
        last_value = self.networks.value(self.actor.observe(obs))
        samples = rollout.finish(last_value, cfg["gamma"], cfg["lam"])
        samples.obs = samples.obs.to(self.device)
        stats = {"train/instabilities": float(instabilities)}
        stats.update({f"train/{k}": v for k, v in episodes.summary().items() if k != "num_episodes"})
        return samples, stats

    def update(self, samples: Samples, fraction_done: float, iteration: int) -> dict[str, float]:
        """Epochs of minibatch steps on ``samples``; ``fraction_done`` in [0, 1] is the share of
        total_frames done before them, ``iteration`` the run's (named if a loss diverges).
        Returns the mean of every loss statistic (loss/<name>)."""
        cfg = self.cfg
        if cfg["lr_anneal"]:
            for opt, lr in ((self.opt_actor, cfg["lr_actor"]), (self.opt_critic, cfg["lr_critic"])):
                for group in opt.param_groups:
                    group["lr"] = lr * (1.0 - fraction_done)
        self.executor.load(samples)
        sums: dict[str, float] = {}
        count, steps = 0, cfg["epochs"] * (samples.size // cfg["minibatch_size"])
        for _ in range(cfg["epochs"]):
            for idx in samples.minibatch_indices(cfg["minibatch_size"], self.generator):
                for k, v in self.minibatch_step(idx, fraction_done, iteration).items():
                    sums[k] = sums.get(k, 0.0) + float(v)
                count += 1
                if self.tick is not None:
                    self.tick("update", count, steps)
        return {f"loss/{k}": v / count for k, v in sums.items()}

    def minibatch_step(self, idx: Tensor, fraction_done: float, iteration: int) -> dict[str, Tensor]:
        """One gradient step of the actor and the critic on the minibatch ``idx`` [M] of the loaded
        samples -> its statistics, with each network's gradient norm before clipping."""
        self.opt_actor.zero_grad(set_to_none=True)
        self.opt_critic.zero_grad(set_to_none=True)
        _, stats = self.executor.backward(idx, fraction_done)
        actor_loss, critic_loss = stats.pop("actor_loss"), stats.pop("critic_loss")
        if not (torch.isfinite(actor_loss) and torch.isfinite(critic_loss)):
            raise TrainingDiverged(
                f"non-finite loss at iteration {iteration}: "
                f"policy {actor_loss.item()}, critic {critic_loss.item()}"
            )
        stats["actor_grad_norm"] = self._clip_and_step(self.opt_actor, self.networks.policy)
        stats["critic_grad_norm"] = self._clip_and_step(self.opt_critic, self.networks.critic)
        return stats

    def _clip_and_step(self, opt: torch.optim.Optimizer, module: torch.nn.Module) -> Tensor:
        """Clip the module's gradient (if ``max_grad_norm`` is set), step; -> its norm before clipping."""
        max_norm = self.cfg["max_grad_norm"]
        norm = torch.nn.utils.clip_grad_norm_(module.parameters(), max_norm if max_norm else math.inf)
        opt.step()
        return norm.detach()

    def close(self) -> None:
        """Stop the executor's worker threads and processes (no update afterwards)."""
        self.executor.close()
