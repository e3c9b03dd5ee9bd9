"""The Gaussian policy head: a diagonal Gaussian over the action with a state-dependent std."""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn
from torch.distributions import Independent, Normal

from hepi.graph import Graph
from hepi.nn.inputs import check_spec
from hepi.spec import TaskSpec

INIT_STD = 1.0
MIN_STD = 1e-5


class ContextualStd(nn.Module):
    """Per actuator and output vector, one std from the actuator's invariant latent.

    latent [B, A, H] -> std [B, A, n_vec, dim] = softplus(W latent + offset) + MIN_STD, the same for
    every component of a vector (isotropic, so a rotated scene gets the rotated distribution).
    Initially W = 0, so the std starts at ``init_std`` everywhere.
    """

    def __init__(self, hidden: int, n_vec: int, dim: int, init_std: float = INIT_STD):
        super().__init__()
        if not init_std > MIN_STD:
            raise ValueError(f"init_std: must be > {MIN_STD}, got {init_std!r}")
        self.dim = dim
        self.linear = nn.Linear(hidden, n_vec)
        nn.init.zeros_(self.linear.weight)
        nn.init.zeros_(self.linear.bias)
        self.offset = math.log(math.expm1(init_std - MIN_STD))

    def forward(self, latent: Tensor) -> Tensor:
        std = nn.functional.softplus(self.linear(latent) + self.offset) + MIN_STD  # [B, A, n_vec]
        return std[..., None].expand(*std.shape, self.dim)


def mean_layer(hidden: int, n_out: int, init_scale: float = 1.0) -> nn.Linear:
    """The linear mean head of the non-equivariant baselines: latent [.., hidden] -> [.., n_out].

    ``init_scale`` < 1 multiplies the initial weights and zeroes the bias, so the initial mean
    actions start near zero as HEPi's and EMPN's do (0.01: the policy's last layer 100x smaller,
    Andrychowicz et al. 2021, "What matters in on-policy RL"); 1.0 is PyTorch's default init.
    """
    if not init_scale > 0:
        raise ValueError(f"mean_init: must be > 0, got {init_scale!r}")
    layer = nn.Linear(hidden, n_out)
    if init_scale != 1.0:
        with torch.no_grad():
            layer.weight.mul_(init_scale)
            layer.bias.zero_()
    return layer


class GaussianPolicy(nn.Module):
    """Base of every policy: ``mean_std(graph)`` -> (mean, std), both [B, *spec.action_shape].

    ``policy(graph)`` returns Independent(Normal(mean, std), 3): ``.mean`` [B, A, n_vec, dim],
    ``.variance`` the diagonal variances.
    """

    def __init__(self, spec: TaskSpec):
        super().__init__()
        check_spec(spec)
        self.spec = spec

    def mean_std(self, graph: Graph) -> tuple[Tensor, Tensor]:
        raise NotImplementedError

    def forward(self, graph: Graph) -> Independent:
        mean, std = self.mean_std(graph)
        return Independent(Normal(mean, std), 3)
