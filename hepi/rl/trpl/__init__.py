"""Differentiable trust-region projection layers for diagonal Gaussians (Otto et al., 2021).

    mean, var = project("kl", mean, var, old_mean, old_var, mean_bound=0.05, cov_bound=0.001)

All tensors are [..., D] (``var`` holds variances); the result is differentiable in ``mean``
and ``var`` (and in the old parameters). ``kind`` is one of ``kl``, ``w2``, ``frobenius``.
"""

from __future__ import annotations

from types import ModuleType

from torch import Tensor

from hepi.rl.trpl import frobenius, kl, w2

KINDS: dict[str, ModuleType] = {"kl": kl, "w2": w2, "frobenius": frobenius}


def _module(kind: str) -> ModuleType:
    if kind not in KINDS:
        raise ValueError(f"unknown projection kind {kind!r}; choose one of: {', '.join(KINDS)}")
    return KINDS[kind]


def project(kind: str, mean: Tensor, var: Tensor, old_mean: Tensor, old_var: Tensor,
            mean_bound: float, cov_bound: float) -> tuple[Tensor, Tensor]:
    """Project N(mean, diag var) onto the trust region around N(old_mean, diag old_var).

    mean, var, old_mean, old_var: [..., D]; bounds > 0. Returns (mean, var), each [..., D].
    """
    if mean.shape != var.shape or old_mean.shape != mean.shape or old_var.shape != mean.shape:
        raise ValueError(
            f"mean, var, old_mean, old_var must share one shape [..., D]; got {tuple(mean.shape)}, "
            f"{tuple(var.shape)}, {tuple(old_mean.shape)}, {tuple(old_var.shape)}"
        )
    if mean_bound <= 0 or cov_bound <= 0:
        raise ValueError(f"mean_bound and cov_bound must be > 0; got {mean_bound}, {cov_bound}")
    return _module(kind).project(mean, var, old_mean, old_var, mean_bound, cov_bound)


def distance(kind: str, mean: Tensor, var: Tensor, other_mean: Tensor, other_var: Tensor
             ) -> tuple[Tensor, Tensor]:
    """(mean part, cov part) of the projection's distance from N(mean, var) to N(other); [...] each."""
    return _module(kind).distance(mean, var, other_mean, other_var)


def trust_region_loss(kind: str, mean: Tensor, var: Tensor, proj_mean: Tensor, proj_var: Tensor) -> Tensor:
    """Mean over states of distance(pi || stopgrad(projected pi)); zero when nothing was projected."""
    m, c = distance(kind, mean, var, proj_mean.detach(), proj_var.detach())
    return (m + c).mean()


__all__ = ["KINDS", "project", "distance", "trust_region_loss"]
