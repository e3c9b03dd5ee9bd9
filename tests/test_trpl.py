"""TRPL projections against independent computations (closed forms, finite differences)."""

import pytest
import torch

from hepi.rl import trpl
from hepi.rl.trpl import distance, project, trust_region_loss

D = 6
KINDS = ("kl", "w2", "frobenius")


def _gaussians(n: int, spread: float, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    old_mean = torch.randn(n, D, generator=g, dtype=torch.float64)
    old_var = torch.rand(n, D, generator=g, dtype=torch.float64) + 0.2
    mean = old_mean + spread * torch.randn(n, D, generator=g, dtype=torch.float64)
    var = old_var * torch.exp(spread * torch.randn(n, D, generator=g, dtype=torch.float64))
    return mean, var, old_mean, old_var


def _kl_full(m, v, om, ov):
    """KL(N(m, v) || N(om, ov)) from torch.distributions, an independent formula."""
    p = torch.distributions.Normal(m, v.sqrt())
    q = torch.distributions.Normal(om, ov.sqrt())
    return torch.distributions.kl_divergence(p, q).sum(-1)


@pytest.mark.parametrize("kind", KINDS)
def test_inside_trust_region_nothing_changes(kind):
    mean, var, om, ov = _gaussians(50, 1e-3)
    pm, pv = project(kind, mean, var, om, ov, mean_bound=0.05, cov_bound=0.001)
    assert torch.equal(pm, mean) and torch.equal(pv, var)
    assert trust_region_loss(kind, mean, var, pm, pv).item() == 0.0


@pytest.mark.parametrize("kind", KINDS)
def test_outside_parts_equal_bounds(kind):
    mean, var, om, ov = _gaussians(200, 0.5)
    m0, c0 = distance(kind, mean, var, om, ov)
    assert (m0 > 0.05).all() and (c0 > 0.001).all()  # all states need both projections
    pm, pv = project(kind, mean, var, om, ov, mean_bound=0.05, cov_bound=0.001)
    m1, c1 = distance(kind, pm, pv, om, ov)
    torch.testing.assert_close(m1, torch.full_like(m1, 0.05), rtol=1e-6, atol=0)
    torch.testing.assert_close(c1, torch.full_like(c1, 0.001), rtol=1e-6, atol=0)
    assert trust_region_loss(kind, mean, var, pm, pv).item() > 0


def test_kl_parts_sum_to_true_kl():
    mean, var, om, ov = _gaussians(30, 0.7)
    m, c = distance("kl", mean, var, om, ov)
    torch.testing.assert_close(m + c, _kl_full(mean, var, om, ov), rtol=1e-12, atol=1e-12)


def test_mixed_states_project_independently():
    inside = _gaussians(10, 1e-3, seed=1)
    outside = _gaussians(10, 0.5, seed=2)
    mean, var, om, ov = (torch.cat([a, b]) for a, b in zip(inside, outside, strict=True))
    pm, pv = project("kl", mean, var, om, ov, 0.05, 0.001)
    assert torch.equal(pm[:10], mean[:10]) and torch.equal(pv[:10], var[:10])
    pm_alone, pv_alone = project("kl", *outside, 0.05, 0.001)
    torch.testing.assert_close(pm[10:], pm_alone)
    torch.testing.assert_close(pv[10:], pv_alone)


def test_kl_precision_is_interpolation():
    """Sigma~^-1 = (eta Sigma_old^-1 + Sigma^-1)/(eta + 1) for one eta >= 0 shared by all dims."""
    mean, var, om, ov = _gaussians(100, 0.5)
    _, pv = project("kl", mean, var, om, ov, 0.05, 0.001)
    # solve the formula for eta per dimension: eta = (1/pv - 1/v) / (1/ov - 1/pv)
    eta = (1 / pv - 1 / var) / (1 / ov - 1 / pv)
    assert (eta > 0).all()
    torch.testing.assert_close(eta, eta[:, :1].expand_as(eta), rtol=1e-8, atol=0)
    # and the bound holds on the full covariance KL with the mean at the old mean
    torch.testing.assert_close(_kl_full(om, pv, om, ov), torch.full((100,), 0.001, dtype=torch.float64),
                               rtol=1e-6, atol=0)


def test_kl_eta_solver_converges_for_extreme_ratios():
    mean, var, om, ov = _gaussians(64, 3.0, seed=3)  # variance ratios up to e^+-9
    _, pv = project("kl", mean, var, om, ov, 0.05, 0.0025)
    c = trpl.kl.cov_part(pv, ov)
    torch.testing.assert_close(c, torch.full_like(c, 0.0025), rtol=1e-6, atol=0)


@pytest.mark.parametrize(("spread", "bound"), [(0.01, 1e-5), (0.3, 1e-4), (0.3, 5e-3), (3.0, 5e-3),
                                               (3.0, 0.1), (8.0, 1e-4), (8.0, 0.1)])
def test_kl_root_matches_plain_bisection(spread, bound):
    """The safeguarded Newton root t of g(t) = bound equals 100 plain bisection steps on [0, 1]
    (an independent root finder: monotone g, no derivative), to round-off."""
    g = torch.Generator().manual_seed(1)
    rho = torch.exp(spread * torch.randn(2048, 3, generator=g, dtype=torch.float64))
    rho = rho[trpl.kl.cov_part(1 / rho, torch.ones_like(rho)) > bound]  # states outside the bound
    assert len(rho) > 100
    lo, hi = torch.zeros(len(rho), dtype=torch.float64), torch.ones(len(rho), dtype=torch.float64)
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        step = mid[:, None] * (rho - 1)
        above = 0.5 * (1 / (1 + step) - 1 + torch.log1p(step)).sum(-1) > bound
        hi, lo = torch.where(above, mid, hi), torch.where(above, lo, mid)
    torch.testing.assert_close(trpl.kl._solve_t(rho, bound), 0.5 * (lo + hi), rtol=1e-9, atol=0)


def test_w2_and_frobenius_closed_forms():
    mean, var, om, ov = _gaussians(40, 0.5)
    # W2: std interpolation; the std ratio shrinks towards 1 by one factor per state
    _, pv = project("w2", mean, var, om, ov, 0.05, 0.001)
    ratio = (pv.sqrt() - ov.sqrt()) / (var.sqrt() - ov.sqrt())
    torch.testing.assert_close(ratio, ratio[:, :1].expand_as(ratio))
    expected = torch.sqrt(0.001 / ((var.sqrt() / ov.sqrt() - 1) ** 2).sum(-1))
    torch.testing.assert_close(ratio[:, 0], expected)
    # Frobenius: covariance interpolation with factor sqrt(bound / ||Sigma - Sigma_old||^2)
    _, pv = project("frobenius", mean, var, om, ov, 0.05, 0.001)
    factor = torch.sqrt(0.001 / ((var - ov) ** 2).sum(-1))
    torch.testing.assert_close(pv, ov + factor[:, None] * (var - ov))
    # mean (W2 and Frobenius): Mahalanobis distance without the 1/2 of the KL
    pm, _ = project("frobenius", mean, var, om, ov, 0.05, 0.001)
    factor = torch.sqrt(0.05 / ((mean - om) ** 2 / ov).sum(-1))
    torch.testing.assert_close(pm, om + factor[:, None] * (mean - om))


@pytest.mark.parametrize("kind", KINDS)
def test_gradients_match_finite_differences(kind):
    mean, var, om, ov = _gaussians(4, 0.5, seed=5)
    args = [x.clone().requires_grad_(True) for x in (mean, var, om, ov)]

    def f(m, v, o_m, o_v):
        return project(kind, m, v, o_m, o_v, 0.05, 0.001)

    assert torch.autograd.gradcheck(f, args, eps=1e-6, atol=1e-5, rtol=1e-4)


def test_float32_input_keeps_dtype_and_batch_shape():
    mean, var, om, ov = (x.float().reshape(2, 5, D)[..., :D] for x in _gaussians(10, 0.5))
    pm, pv = project("kl", mean, var, om, ov, 0.05, 0.001)
    assert pm.dtype == torch.float32 and pv.dtype == torch.float32 and pv.shape == (2, 5, D)
    assert torch.isfinite(pv).all() and (pv > 0).all()


def test_bad_input_names_the_choices():
    mean, var, om, ov = _gaussians(2, 0.1)
    with pytest.raises(ValueError, match="kl, w2, frobenius"):
        project("kld", mean, var, om, ov, 0.05, 0.001)
    with pytest.raises(ValueError, match="share one shape"):
        project("kl", mean, var[:, :2], om, ov, 0.05, 0.001)
    with pytest.raises(ValueError, match="mean_bound"):
        project("kl", mean, var, om, ov, 0.0, 0.001)
