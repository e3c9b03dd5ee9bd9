"""Rollout storage for on-policy training and generalized advantage estimation (GAE)."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from hepi.graph import Graph, stack_graphs


def gae(
    rewards: Tensor, values: Tensor, dones: Tensor, last_value: Tensor, gamma: float, lam: float
) -> tuple[Tensor, Tensor]:
    """Generalized advantage estimation over a [T, B] rollout.

    rewards, values: [T, B] float; dones: [T, B] bool (True: the episode ended at that step,
    terminated or truncated by the time limit alike, and the next value is not bootstrapped);
    last_value: [B], the value of the observation after step T-1.
    Returns (advantages, returns), each [T, B], with returns = advantages + values.
    """
    T = rewards.shape[0]
    not_done = (~dones).to(rewards.dtype)
    next_values = torch.cat([values[1:], last_value[None]], dim=0)
    deltas = rewards + gamma * next_values * not_done - values
    adv = torch.zeros_like(rewards)
    running = torch.zeros_like(last_value)
    for t in reversed(range(T)):  # a loop over time steps, vectorized over envs
        running = deltas[t] + gamma * lam * not_done[t] * running
        adv[t] = running
    return adv, adv + values


@dataclass
class Samples:
    """A collected rollout of T steps of B envs, flattened to N = T * B samples (index i = t * B + b)."""

    obs: Graph
    actions: Tensor  # [N, A, n_vec, dim]
    log_probs: Tensor  # [N]
    means: Tensor  # [N, A, n_vec, dim], the behaviour policy's mean
    variances: Tensor  # [N, A, n_vec, dim]
    values: Tensor  # [N]
    advantages: Tensor  # [N]
    returns: Tensor  # [N]

    @property
    def size(self) -> int:
        return self.actions.shape[0]

    def index(self, idx: Tensor) -> Samples:
        """The samples ``idx`` [M] (a minibatch)."""
        return Samples(
            self.obs.index(idx),
            *(
                getattr(self, k)[idx]
                for k in ("actions", "log_probs", "means", "variances", "values", "advantages", "returns")
            ),
        )

    def minibatch_indices(self, size: int, generator: torch.Generator):
        """Yield the indices [size] of random disjoint minibatches (the remainder is dropped)."""
        if not 0 < size <= self.size:
            raise ValueError(f"minibatch_size must be in [1, {self.size}] (frames per iteration); got {size}")
        perm = torch.randperm(self.size, generator=generator)
        for start in range(0, self.size - size + 1, size):
            yield perm[start : start + size]


class Rollout:
    """Collects T steps of B envs, then :meth:`finish` returns them flattened, as :class:`Samples`."""

    def __init__(self) -> None:
        self.steps: list[dict] = []

    def add(
        self,
        obs: Graph,
        action: Tensor,
        log_prob: Tensor,
        mean: Tensor,
        var: Tensor,
        value: Tensor,
        reward: Tensor,
        done: Tensor,
    ) -> None:
        """Store one step; obs is the graph the action was taken in, done whether the episode ended
        at this step (terminated | truncated: no bootstrap, see :func:`gae`). Shapes [B, ...]."""
        self.steps.append(
            dict(
                obs=obs,
                action=action,
                log_prob=log_prob,
                mean=mean,
                var=var,
                value=value,
                reward=reward,
                done=done,
            )
        )

    def finish(self, last_value: Tensor, gamma: float, lam: float) -> Samples:
        """GAE over the stored steps; last_value [B] is the value of the obs after the last step."""
        col = {k: torch.stack([s[k] for s in self.steps]) for k in self.steps[0] if k != "obs"}
        adv, ret = gae(col["reward"], col["value"], col["done"], last_value, gamma, lam)
        flat = {k: v.reshape(-1, *v.shape[2:]) for k, v in col.items()}
        samples = Samples(
            stack_graphs([s["obs"] for s in self.steps]),
            flat["action"],
            flat["log_prob"],
            flat["mean"],
            flat["var"],
            flat["value"],
            adv.reshape(-1),
            ret.reshape(-1),
        )
        self.steps = []
        return samples
