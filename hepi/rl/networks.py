"""A run's policy and critic, built from its config: what the trainer, its update processes and
:func:`hepi.rl.checkpoint.load_policy` construct.

    networks = build_networks(cfg, spec).to(device)
    mean, std, value = networks.outputs(graph)  # [B, *action_shape], [B, *action_shape], [B]
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor, nn

from hepi.graph import Graph
from hepi.nn import make_critic, make_policy
from hepi.nn.heads import GaussianPolicy
from hepi.spec import TaskSpec


class Networks:
    """The policy and critic of a run; with ``autocast`` their forward passes run under torch.autocast
    in bfloat16 on ``device_type`` ("cpu" or "cuda")."""

    def __init__(
        self, policy: GaussianPolicy, critic: nn.Module, device_type: str = "cpu", autocast: bool = False
    ) -> None:
        self.policy, self.critic = policy, critic
        self.device_type, self.use_autocast = device_type, autocast

    def to(self, device: torch.device | str) -> Networks:
        """Move both networks to ``device`` (in place); returns self."""
        self.policy.to(device)
        self.critic.to(device)
        return self

    def parameters(self) -> list[nn.Parameter]:
        """The policy's parameters, then the critic's (the order the update processes share them in)."""
        return [*self.policy.parameters(), *self.critic.parameters()]

    def autocast(self) -> torch.autocast:
        return torch.autocast(self.device_type, dtype=torch.bfloat16, enabled=self.use_autocast)

    def outputs(self, graph: Graph) -> tuple[Tensor, Tensor, Tensor]:
        """Policy mean and std [B, *action_shape] and critic value [B] of a normalized graph, in
        float32 (the objectives stay in float32/64 under autocast)."""
        with self.autocast():
            mean, std = self.policy.mean_std(graph)
            value = self.critic(graph)
        return mean.float(), std.float(), value.float()

    def value(self, graph: Graph) -> Tensor:
        """The critic's value [B] of a normalized graph, in float32."""
        with self.autocast():
            return self.critic(graph).float()


def build_networks(cfg: dict[str, Any], spec: TaskSpec) -> Networks:
    """The policy (``cfg["model"]``: name, options) and critic (``cfg["critic"]``) of a run's config
    for a task's spec, on the CPU, the policy built first (the order the seed draws them in)."""
    policy = make_policy(cfg["model"]["name"], spec, **(cfg["model"].get("options") or {}))
    critic = make_critic(spec, **cfg["critic"])
    return Networks(policy, critic, torch.device(cfg["device"]).type, cfg["autocast"])
