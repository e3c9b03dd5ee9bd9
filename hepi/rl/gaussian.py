"""Diagonal Gaussian helpers over whole actions [..., A, n_vec, dim] (flattened to one vector)."""

from __future__ import annotations

import math

from torch import Tensor

LOG_2PI = math.log(2 * math.pi)


def flat(x: Tensor) -> Tensor:
    """[N, A, n_vec, dim] -> [N, D] with D = A * n_vec * dim."""
    return x.reshape(x.shape[0], -1)


def log_prob(mean: Tensor, var: Tensor, action: Tensor) -> Tensor:
    """log N(action; mean, diag var) summed over the action; [N, D] each -> [N]."""
    return -0.5 * (((action - mean) ** 2) / var + var.log() + LOG_2PI).sum(-1)


def entropy(var: Tensor) -> Tensor:
    """Differential entropy of N(., diag var); [N, D] -> [N] (nats)."""
    return 0.5 * (var.log() + LOG_2PI + 1.0).sum(-1)
