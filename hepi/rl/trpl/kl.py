"""KL projection of diagonal Gaussians (Otto et al., 2021).

KL(pi || pi_old) = mean part + covariance part:
    mean part  = 0.5 (mu - mu_old)^T Sigma_old^-1 (mu - mu_old)
    cov part   = 0.5 [tr(Sigma_old^-1 Sigma) - D + log det Sigma_old - log det Sigma]
The mean is projected in closed form. The covariance by the precision interpolation
    Sigma~^-1 = (eta Sigma_old^-1 + Sigma^-1) / (eta + 1),  eta >= 0,
with eta the root of cov_part(Sigma~, Sigma_old) = bound. We solve for t = 1 / (eta + 1) in
(0, 1]: in units of the old precision, the projected precision is 1 + t (rho - 1) with
rho = Sigma_old / Sigma (per dimension), and
    g(t) = 0.5 sum_i [1 / u_i - 1 + log u_i],  u_i = 1 + t (rho_i - 1),
rises monotonically from g(0) = 0 to g(1) = cov part, so [0, 1] brackets the root. Safeguarded
Newton finds it: from t0 = sqrt(4 bound / sum (rho_i - 1)^2) (g's expansion at 0 is
0.25 t^2 sum (rho_i - 1)^2), each step narrows the bracket by the sign of g(t) - bound and takes
the Newton step where it lands inside the bracket, the bracket's midpoint where not (g is not
convex in t, so Newton alone may leave [0, 1]); it stops when every state's g(t) - bound (or its
step) is at round-off, and one more Newton step polishes the root (typically 4-8 steps in all).
The root is differentiated implicitly:
    dt/drho_i = -(dg/drho_i) / (dg/dt) = -t (rho_i - 1) / u_i^2 / sum_j (rho_j - 1)^2 / u_j^2.
The covariance projection (root, implicit gradient) runs in float64, the mean projection in the
inputs' dtype; both batched over states, on any device.
"""

from __future__ import annotations

import torch
from torch import Tensor

from hepi.rl.trpl.common import maha, project_mean

MAX_STEPS = 80  # a bound only: bisection alone would narrow the bracket to 2^-80 (typically 4-8 steps)


def mean_part(mean: Tensor, old_mean: Tensor, old_var: Tensor) -> Tensor:
    """0.5 (mu - mu_old)^T Sigma_old^-1 (mu - mu_old); [..., D] -> [...]."""
    return 0.5 * maha(mean, old_mean, old_var)


def cov_part(var: Tensor, old_var: Tensor) -> Tensor:
    """0.5 [tr(Sigma_old^-1 Sigma) - D + log det Sigma_old - log det Sigma]; [..., D] -> [...]."""
    r = var / old_var
    return 0.5 * (r - 1.0 - torch.log(r)).sum(-1)


def _g(t: Tensor, rho: Tensor) -> Tensor:
    u = 1.0 + t[..., None] * (rho - 1.0)
    return 0.5 * (1.0 / u - 1.0 + torch.log(u)).sum(-1)


def _slope(t: Tensor, rho: Tensor) -> Tensor:
    """dg/dt = 0.5 sum_i t (rho_i - 1)^2 / u_i^2."""
    u = 1.0 + t[..., None] * (rho - 1.0)
    return 0.5 * (t[..., None] * (rho - 1.0) ** 2 / u**2).sum(-1)


def _solve_t(rho: Tensor, bound: float) -> Tensor:
    """The t in (0, 1] with g(t) = bound, for states with g(1) > bound; rho [..., D] float64."""
    lo = torch.zeros(rho.shape[:-1], dtype=rho.dtype, device=rho.device)
    hi = torch.ones_like(lo)
    t = (4.0 * bound / ((rho - 1.0) ** 2).sum(-1)).sqrt().clamp(0.0, 1.0)
    eps = torch.finfo(rho.dtype).eps
    tol = 4 * eps * rho.shape[-1]  # g's round-off: each of its D terms cancels 1 / u against 1
    for _ in range(MAX_STEPS):
        excess = _g(t, rho) - bound
        above = excess > 0
        hi = torch.where(above, t, hi)
        lo = torch.where(above, lo, t)
        newton = t - excess / _slope(t, rho).clamp_min(torch.finfo(rho.dtype).tiny)
        inside = torch.isfinite(newton) & (newton > lo) & (newton < hi)
        step = torch.where(inside, newton, 0.5 * (lo + hi)) - t
        root = excess.abs() <= tol  # t is the root: stays (a bisection step could move it away)
        t = torch.where(root, t, t + step)
        if bool((root | (step.abs() <= 4 * eps * t)).all()):
            break
    polished = t - (_g(t, rho) - bound) / _slope(t, rho).clamp_min(torch.finfo(rho.dtype).tiny)
    return torch.where(torch.isfinite(polished), polished.clamp(lo, hi), t)  # a last Newton step


class _RootT(torch.autograd.Function):
    """t(rho) with g(t, rho) = bound, implicit gradient. rho [..., D] -> t [...]."""

    @staticmethod
    def forward(ctx, rho: Tensor, bound: float) -> Tensor:
        t = _solve_t(rho, bound)
        ctx.save_for_backward(rho, t)
        return t

    @staticmethod
    def backward(ctx, grad_t: Tensor):
        rho, t = ctx.saved_tensors
        u = 1.0 + t[..., None] * (rho - 1.0)
        w = (rho - 1.0) / u**2
        denom = (w * (rho - 1.0)).sum(-1, keepdim=True)
        dt_drho = -t[..., None] * w / denom
        return grad_t[..., None] * dt_drho, None


def project_cov(var: Tensor, old_var: Tensor, bound: float) -> Tensor:
    """Projected variances [..., D]: precision interpolation where cov_part > bound."""
    dtype = var.dtype
    v, ov = var.double(), old_var.double()
    active = cov_part(v, ov) > bound
    # inactive states get rho = 2 (a harmless, well-posed root) and keep their own variance
    rho = torch.where(active[..., None], ov / v, 2.0)
    t = _RootT.apply(rho, bound)
    prec = (1.0 - t[..., None]) / ov + t[..., None] / v
    return torch.where(active[..., None], 1.0 / prec, v).to(dtype)


def project(mean: Tensor, var: Tensor, old_mean: Tensor, old_var: Tensor,
            mean_bound: float, cov_bound: float) -> tuple[Tensor, Tensor]:
    """KL projection of N(mean, diag var) onto the trust region around N(old_mean, diag old_var)."""
    proj_mean = project_mean(mean, old_mean, mean_part(mean, old_mean, old_var), mean_bound)
    return proj_mean, project_cov(var, old_var, cov_bound)


def distance(mean: Tensor, var: Tensor, other_mean: Tensor, other_var: Tensor) -> tuple[Tensor, Tensor]:
    """(mean part, cov part) of KL(N(mean, var) || N(other_mean, other_var)); each [...]."""
    return mean_part(mean, other_mean, other_var), cov_part(var, other_var)
