"""Wasserstein-2 projection of diagonal Gaussians (commuting covariances), scaled by the old
precision as in Otto et al. (2021):
    mean part = (mu - mu_old)^T Sigma_old^-1 (mu - mu_old)
    cov part  = sum_i (sigma_i / sigma_old_i - 1)^2      (sigma = standard deviation)
Both parts are quadratic in their differences, so both projections are closed-form
interpolations: sigma~ = (sigma + eta sigma_old) / (1 + eta), eta = sqrt(cov_part / bound) - 1.
"""

from __future__ import annotations

import torch
from torch import Tensor

from hepi.rl.trpl.common import maha, project_mean


def cov_part(var: Tensor, old_var: Tensor) -> Tensor:
    """sum_i (sigma_i / sigma_old_i - 1)^2; [..., D] -> [...]."""
    return ((torch.sqrt(var / old_var) - 1.0) ** 2).sum(-1)


def project(mean: Tensor, var: Tensor, old_mean: Tensor, old_var: Tensor,
            mean_bound: float, cov_bound: float) -> tuple[Tensor, Tensor]:
    """W2 projection of N(mean, diag var) onto the trust region around N(old_mean, diag old_var)."""
    proj_mean = project_mean(mean, old_mean, maha(mean, old_mean, old_var), mean_bound)
    c = cov_part(var, old_var)
    proj_std = project_mean(torch.sqrt(var), torch.sqrt(old_var), c, cov_bound)
    # keep var bit-exact where nothing is projected (sqrt(var)^2 may round)
    return proj_mean, torch.where((c > cov_bound)[..., None], proj_std**2, var)


def distance(mean: Tensor, var: Tensor, other_mean: Tensor, other_var: Tensor) -> tuple[Tensor, Tensor]:
    """(mean part, cov part) of the scaled W2 distance; each [...]."""
    return maha(mean, other_mean, other_var), cov_part(var, other_var)
