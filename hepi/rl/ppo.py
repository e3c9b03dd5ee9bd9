"""PPO's clipped surrogate objective (Schulman et al., 2017) with optional clip annealing."""

from __future__ import annotations

import torch
from torch import Tensor

from hepi.rl.gaussian import entropy, log_prob


class PPOObjective:
    """Policy loss -E[min(r A, clip(r, 1-eps, 1+eps) A)] - entropy_coef * H.

    clip_eps: epsilon in (0, 1); anneal_clip_eps: decay epsilon linearly to 0 over training.
    """

    name = "ppo"

    def __init__(self, clip_eps: float = 0.2, anneal_clip_eps: bool = False, entropy_coef: float = 0.005):
        if not 0 < clip_eps < 1:
            raise ValueError(f"clip_eps must be in (0, 1); got {clip_eps}")
        self.clip_eps, self.anneal, self.entropy_coef = clip_eps, anneal_clip_eps, entropy_coef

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
        """mean, var, action, old_mean, old_var: [N, D]; old_log_prob, adv: [N];
        fraction_done in [0, 1]: the share of total_frames trained. Returns (loss, stats)."""
        eps = self.clip_eps * (1.0 - fraction_done) if self.anneal else self.clip_eps
        logp = log_prob(mean, var, action)
        log_ratio = logp - old_log_prob
        ratio = log_ratio.exp()
        surrogate = torch.min(ratio * adv, ratio.clamp(1 - eps, 1 + eps) * adv)
        ent = entropy(var).mean()
        loss = -surrogate.mean() - self.entropy_coef * ent
        with torch.no_grad():
            stats = {
                "policy_loss": -surrogate.mean(),
                "entropy": ent.detach(),
                "approx_kl": ((ratio - 1) - log_ratio).mean(),
                "clip_fraction": ((ratio - 1).abs() > eps).float().mean(),
                "clip_eps": torch.tensor(eps),
            }
        return loss, stats
