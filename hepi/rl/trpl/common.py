"""Pieces shared by the three projections: the closed-form mean projection."""

from __future__ import annotations

import torch
from torch import Tensor


def maha(mean: Tensor, old_mean: Tensor, old_var: Tensor) -> Tensor:
    """Squared Mahalanobis distance (mu - mu_old)^T Sigma_old^-1 (mu - mu_old); [..., D] -> [...]."""
    return ((mean - old_mean) ** 2 / old_var).sum(-1)


def project_mean(mean: Tensor, old_mean: Tensor, mean_part: Tensor, bound: float) -> Tensor:
    """Interpolate ``mean`` towards ``old_mean`` so that a distance that scales quadratically
    with (mu - mu_old), here ``mean_part`` [...], equals ``bound`` where it exceeds it.

    mu~ = (mu + omega mu_old) / (1 + omega), omega = sqrt(mean_part / bound) - 1, so that
    (mu~ - mu_old) = (mu - mu_old) / (1 + omega) and the distance shrinks by (1 + omega)^2.
    """
    active = mean_part > bound
    # where inactive, omega = 0 (and the sqrt argument is kept >= 1 for a finite gradient)
    omega = torch.where(active, torch.sqrt(torch.where(active, mean_part, bound) / bound) - 1.0, 0.0)
    omega = omega[..., None]
    return (mean + omega * old_mean) / (1.0 + omega)
