"""PPO and TRPL objectives on a one-step Gaussian bandit (reward -|a - a*|^2): both move the
policy to the optimum; TRPL's projected policy stays inside the trust region every iteration."""

import pytest
import torch

from hepi.rl.gaussian import entropy, log_prob
from hepi.rl.ppo import PPOObjective
from hepi.rl.trpl import distance
from hepi.rl.trpl.objective import TRPLObjective

D, N, TARGET = 3, 512, torch.tensor([0.8, -0.5, 0.3])


def _train(objective, iterations=25, steps=10, seed=0):
    g = torch.Generator().manual_seed(seed)
    mean_p = torch.zeros(D, requires_grad=True)
    log_std = torch.zeros(D, requires_grad=True)
    opt = torch.optim.Adam([mean_p, log_std], lr=0.05)
    kls = []
    for it in range(iterations):
        with torch.no_grad():
            old_mean, old_var = mean_p.expand(N, D).clone(), (2 * log_std).exp().expand(N, D).clone()
            actions = old_mean + old_var.sqrt() * torch.randn(N, D, generator=g)
            reward = -((actions - TARGET) ** 2).sum(-1)
            adv = (reward - reward.mean()) / reward.std()
            old_logp = log_prob(old_mean, old_var, actions)
        for _ in range(steps):
            loss, stats = objective(
                mean_p.expand(N, D),
                (2 * log_std).exp().expand(N, D),
                actions,
                old_logp,
                old_mean,
                old_var,
                adv,
                it / iterations,
            )
            opt.zero_grad()
            loss.backward()
            opt.step()
        kls.append(stats.get("kl_projected", torch.tensor(0.0)).item())
    return mean_p.detach(), log_std.detach(), kls


@pytest.mark.parametrize(
    "objective",
    [PPOObjective(clip_eps=0.2), TRPLObjective(mean_bound=0.05, cov_bound=0.01)],
    ids=["ppo", "trpl"],
)
def test_objective_solves_gaussian_bandit(objective):
    mean, log_std, _ = _train(objective)
    start_err = TARGET.norm().item()
    assert (mean - TARGET).norm().item() < 0.2 * start_err
    assert (log_std < 0).all()  # the policy narrows around the optimum


def test_trpl_projected_policy_respects_bounds_and_losses():
    obj = TRPLObjective(mean_bound=0.05, cov_bound=0.01, trust_region_coef=1.0)
    _, _, kls = _train(obj, iterations=6, steps=20)
    assert max(kls) <= 0.05 + 0.01 + 1e-5  # KL(projected || old) = mean part + cov part <= bounds
    # one state far outside the region: each part of the projected policy sits on its bound
    old_mean, old_var = torch.zeros(1, D, dtype=torch.float64), torch.ones(1, D, dtype=torch.float64)
    mean = torch.full((1, D), 2.0, dtype=torch.float64, requires_grad=True)
    var = torch.full((1, D), 0.2, dtype=torch.float64, requires_grad=True)
    action = torch.zeros(1, D, dtype=torch.float64)
    loss, stats = obj(
        mean,
        var,
        action,
        log_prob(old_mean, old_var, action),
        old_mean,
        old_var,
        torch.ones(1, dtype=torch.float64),
        0.0,
    )
    assert stats["mean_projected_fraction"] == 1 and stats["cov_projected_fraction"] == 1
    assert stats["kl_projected"].item() == pytest.approx(0.06, rel=1e-6)
    assert stats["trust_region_loss"] > 0
    loss.backward()
    assert torch.isfinite(mean.grad).all() and torch.isfinite(var.grad).all()


def test_ppo_clips_and_anneals():
    obj = PPOObjective(clip_eps=0.2, anneal_clip_eps=True, entropy_coef=0.0)
    mean, var = torch.zeros(4, D), torch.ones(4, D)
    action = torch.ones(4, D)
    old_logp = log_prob(mean, var, action) - 1.0  # ratio e^1 > 1 + eps everywhere
    adv = torch.ones(4)
    loss, stats = obj(mean, var, action, old_logp, mean, var, adv, fraction_done=0.5)
    assert stats["clip_eps"].item() == pytest.approx(0.1)
    assert loss.item() == pytest.approx(-1.1)  # min(r A, clip(r) A) = 1 + 0.1
    assert stats["clip_fraction"] == 1
    assert entropy(var).shape == (4,)
    with pytest.raises(ValueError, match="clip_eps"):
        PPOObjective(clip_eps=1.5)
    with pytest.raises(ValueError, match="kl, w2, frobenius"):
        TRPLObjective(kind="kld")
    # the KL distance helper agrees with the objective's notion of the mean part
    m, _ = distance("kl", torch.ones(1, D), torch.ones(1, D), torch.zeros(1, D), torch.ones(1, D))
    assert m.item() == pytest.approx(0.5 * D)
