"""Frobenius projection of diagonal Gaussians (Otto et al., 2021):
    mean part = (mu - mu_old)^T Sigma_old^-1 (mu - mu_old)
    cov part  = ||Sigma - Sigma_old||_F^2 = sum_i (var_i - var_old_i)^2
Closed form: Sigma~ = (Sigma + eta Sigma_old) / (1 + eta), eta = sqrt(cov_part / bound) - 1,
a convex combination, so Sigma~ stays positive definite.
"""

from __future__ import annotations

from torch import Tensor

from hepi.rl.trpl.common import maha, project_mean


def cov_part(var: Tensor, old_var: Tensor) -> Tensor:
    """sum_i (var_i - var_old_i)^2; [..., D] -> [...]."""
    return ((var - old_var) ** 2).sum(-1)


def project(mean: Tensor, var: Tensor, old_mean: Tensor, old_var: Tensor,
            mean_bound: float, cov_bound: float) -> tuple[Tensor, Tensor]:
    """Frobenius projection of N(mean, diag var) onto the region around N(old_mean, diag old_var)."""
    proj_mean = project_mean(mean, old_mean, maha(mean, old_mean, old_var), mean_bound)
    return proj_mean, project_mean(var, old_var, cov_part(var, old_var), cov_bound)


def distance(mean: Tensor, var: Tensor, other_mean: Tensor, other_var: Tensor) -> tuple[Tensor, Tensor]:
    """(mean part, cov part) of the Frobenius distance; each [...]."""
    return maha(mean, other_mean, other_var), cov_part(var, other_var)
