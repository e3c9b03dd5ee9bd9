"""The actor + critic loss of a minibatch (shard): what the learner's every way of running a
minibatch step computes (this thread, worker threads, update processes).

    losses = Losses(networks, objective, cfg)
    loss_of = losses.of_minibatch(samples, idx, fraction_done)
    loss, stats = loss_of(slice(0, len(idx)))  # the whole minibatch
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

import torch
from torch import Tensor

from hepi.rl.gaussian import flat
from hepi.rl.networks import Networks
from hepi.rl.ppo import PPOObjective
from hepi.rl.rollout import Samples
from hepi.rl.trpl.objective import TRPLObjective

# a shard (slice) of a minibatch -> its mean loss and statistics
ShardLoss = Callable[[slice], tuple[Tensor, dict[str, Tensor]]]
ALGOS = {"ppo": PPOObjective, "trpl": TRPLObjective}


def make_objective(algo: dict[str, Any]):
    """The policy objective of ``algo`` = {"name": "ppo" | "trpl", **its options}."""
    name = algo.get("name")
    if name not in ALGOS:
        raise ValueError(f"algo: unknown algorithm {name!r}; choose one of: {', '.join(ALGOS)}")
    cls = ALGOS[name]
    options = {k: v for k, v in algo.items() if k != "name"}
    allowed = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ValueError(
            f"algo {name!r}: unknown option(s) {', '.join(unknown)}; allowed: {', '.join(allowed)}"
        )
    return cls(**options)


def normalized_advantages(adv: Tensor) -> Tensor:
    """[N] advantages of a minibatch with zero mean and unit std (over the minibatch)."""
    return (adv - adv.mean()) / (adv.std() + 1e-8)


class Losses:
    """Policy objective + ``critic_coef`` x value loss (clipped at ``value_clip`` if set) of the
    networks on a (shard of a) minibatch."""

    def __init__(self, networks: Networks, objective: Any, cfg: dict[str, Any]):
        self.networks, self.objective = networks, objective
        self.critic_coef, self.value_clip = cfg["critic_coef"], cfg["value_clip"]

    def value_loss(self, values: Tensor, old_values: Tensor, returns: Tensor) -> Tensor:
        loss = (values - returns) ** 2
        if self.value_clip:
            clipped = old_values + (values - old_values).clamp(-self.value_clip, self.value_clip)
            loss = torch.max(loss, (clipped - returns) ** 2)
        return 0.5 * loss.mean()

    def __call__(self, mb: Samples, adv: Tensor, fraction_done: float) -> tuple[Tensor, dict[str, Tensor]]:
        """Actor + critic loss of ``mb`` with normalized advantages ``adv`` [N]; ``fraction_done`` in
        [0, 1] is the run's share of total_frames (schedules). The two losses have disjoint
        parameters, so one backward of their sum gives each its gradient; both are also returned
        (detached) in the stats."""
        mean, std, values = self.networks.outputs(mb.obs)
        pi_loss, stats = self.objective(
            flat(mean),
            flat(std**2),
            flat(mb.actions),
            mb.log_probs,
            flat(mb.means),
            flat(mb.variances),
            adv,
            fraction_done,
        )
        v_loss = self.value_loss(values, mb.values, mb.returns)
        critic_loss = self.critic_coef * v_loss
        stats.update(
            value_loss=v_loss.detach(), actor_loss=pi_loss.detach(), critic_loss=critic_loss.detach()
        )
        return pi_loss + critic_loss, stats

    def of_minibatch(self, samples: Samples, idx: Tensor, fraction_done: float) -> ShardLoss:
        """The loss of shards of the minibatch ``idx`` [M] (indices into ``samples``): a function of
        a slice of the M samples, with the advantages normalized over the whole minibatch."""
        adv = normalized_advantages(samples.advantages[idx])

        def loss_of(s: slice) -> tuple[Tensor, dict[str, Tensor]]:
            return self(samples.index(idx[s]), adv[s], fraction_done)

        return loss_of
