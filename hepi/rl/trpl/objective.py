"""The TRPL policy objective (Otto et al., 2021): the unclipped importance-weighted advantage
of the projected policy, plus the trust-region loss, minus the entropy bonus."""

from __future__ import annotations

import torch
from torch import Tensor

from hepi.rl.gaussian import entropy, log_prob
from hepi.rl.trpl import distance, project, trust_region_loss


class TRPLObjective:
    """loss = -E[r~ A] + trust_region_coef * d(pi, stopgrad(pi~)) - entropy_coef * H(pi~),
    with pi~ the projection of pi onto the trust region around the behaviour policy and r~ its
    importance ratio. kind: "kl", "w2" or "frobenius"."""

    name = "trpl"

    def __init__(
        self,
        kind: str = "kl",
        mean_bound: float = 0.05,
        cov_bound: float = 0.001,
        trust_region_coef: float = 4.0,
        entropy_coef: float = 0.005,
    ):
        self.kind, self.mean_bound, self.cov_bound = kind, mean_bound, cov_bound
        self.trust_region_coef, self.entropy_coef = trust_region_coef, entropy_coef
        # fail early on a bad kind or bound
        one = torch.ones(1, 1)
        project(kind, one, one, one, one, mean_bound, cov_bound)

    def __call__(
        self,
        mean: Tensor,
        var: Tensor,
        action: Tensor,
        old_log_prob: Tensor,
        old_mean: Tensor,
        old_var: Tensor,
        adv: Tensor,
        fraction_done: float,
    ) -> tuple[Tensor, dict[str, Tensor]]:
        """Same signature as :class:`hepi.rl.ppo.PPOObjective`; ``fraction_done`` is unused."""
        proj_mean, proj_var = project(
            self.kind, mean, var, old_mean, old_var, self.mean_bound, self.cov_bound
        )
        ratio = (log_prob(proj_mean, proj_var, action) - old_log_prob).exp()
        surrogate = (ratio * adv).mean()
        tr_loss = trust_region_loss(self.kind, mean, var, proj_mean, proj_var)
        ent = entropy(proj_var).mean()
        loss = -surrogate + self.trust_region_coef * tr_loss - self.entropy_coef * ent
        with torch.no_grad():
            mean_part, cov_part = distance(self.kind, mean, var, old_mean, old_var)
            kl_mean, kl_cov = distance("kl", proj_mean, proj_var, old_mean, old_var)
            stats = {
                "policy_loss": -surrogate,
                "trust_region_loss": tr_loss.detach(),
                "entropy": ent.detach(),
                "kl_projected": (kl_mean + kl_cov).mean(),
                "mean_projected_fraction": (mean_part > self.mean_bound).float().mean(),
                "cov_projected_fraction": (cov_part > self.cov_bound).float().mean(),
                "mean_distance": mean_part.mean(),
                "cov_distance": cov_part.mean(),
            }
        return loss, stats
