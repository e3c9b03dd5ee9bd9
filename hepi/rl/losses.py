"""The actor + critic loss of a minibatch: what the trainer and its update processes compute.

    losses = Losses(policy, critic, objective, cfg)
    loss, stats = losses(mb, normalized_advantages(mb.advantages), progress)
"""

from __future__ import annotations

import inspect
from typing import Any

import torch
from torch import Tensor

from hepi.graph import Graph
from hepi.rl.gaussian import flat
from hepi.rl.ppo import PPOObjective
from hepi.rl.rollout import Batch
from hepi.rl.trpl.objective import TRPLObjective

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
        raise ValueError(f"algo {name!r}: unknown option(s) {', '.join(unknown)}; "
                         f"allowed: {', '.join(allowed)}")
    return cls(**options)


def normalized_advantages(adv: Tensor) -> Tensor:
    """[N] advantages of a minibatch with zero mean and unit std (over the minibatch)."""
    return (adv - adv.mean()) / (adv.std() + 1e-8)


class Losses:
    """Policy objective + ``critic_coef`` x value loss (clipped at ``value_clip`` if set) of
    ``policy`` and ``critic`` on a (shard of a) minibatch, with the cfg's ``autocast``."""

    def __init__(self, policy: torch.nn.Module, critic: torch.nn.Module, objective: Any, cfg: dict[str, Any]):
        self.policy, self.critic, self.objective = policy, critic, objective
        self.critic_coef, self.value_clip = cfg["critic_coef"], cfg["value_clip"]
        self.device_type = torch.device(cfg["device"]).type
        self.use_autocast = cfg["autocast"]

    def autocast(self) -> torch.autocast:
        return torch.autocast(self.device_type, dtype=torch.bfloat16, enabled=self.use_autocast)

    def forward(self, obs: Graph) -> tuple[Tensor, Tensor, Tensor]:
        """Policy mean and std [B, *action_shape] and critic value [B], in float32; with ``autocast``
        the networks run under torch.autocast in bfloat16 (the objectives stay in float32/64)."""
        with self.autocast():
            mean, std = self.policy.mean_std(obs)
            value = self.critic(obs)
        return mean.float(), std.float(), value.float()

    def value_loss(self, values: Tensor, old_values: Tensor, returns: Tensor) -> Tensor:
        loss = (values - returns) ** 2
        if self.value_clip:
            clipped = old_values + (values - old_values).clamp(-self.value_clip, self.value_clip)
            loss = torch.max(loss, (clipped - returns) ** 2)
        return 0.5 * loss.mean()

    def __call__(self, mb: Batch, adv: Tensor, progress: float) -> tuple[Tensor, dict[str, Tensor]]:
        """Actor + critic loss of ``mb`` with normalized advantages ``adv`` [N]; ``progress`` in
        [0, 1] is the run's share of total_frames (schedules). The two losses have disjoint
        parameters, so one backward of their sum gives each its gradient; both are also returned
        (detached) in the stats."""
        mean, std, values = self.forward(mb.obs)
        pi_loss, stats = self.objective(flat(mean), flat(std**2), flat(mb.actions), mb.log_probs,
                                        flat(mb.means), flat(mb.variances), adv, progress)
        v_loss = self.value_loss(values, mb.values, mb.returns)
        critic_loss = self.critic_coef * v_loss
        stats.update(value_loss=v_loss.detach(), actor_loss=pi_loss.detach(),
                     critic_loss=critic_loss.detach())
        return pi_loss + critic_loss, stats
