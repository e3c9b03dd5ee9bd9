"""Acting and episode statistics: :class:`Actor` (observe -> normalize -> act), :class:`EpisodeStats`
(the totals of the episodes that end while envs step: training's and evaluation's) and
:func:`run_episodes`, the mean-action episodes on a task's fixed scenes (the evaluation of the trainer
and of ``hepi eval``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import torch
from torch import Tensor, nn

from hepi.graph import Graph, by_obj_count
from hepi.rl.normalize import VecNormalizer
from hepi.rl.progress import Tick

if TYPE_CHECKING:
    from hepi.tasks.base import BatchedTask


@dataclass
class Actor:
    """Observe -> normalize -> act: a raw observation's vectors scaled by ``normalizer``, the graph
    moved to ``device``, the policy's mean action from ``mean`` (a normalized graph on ``device`` ->
    [B, *action_shape]: the policy's own, or the trainer's split over its update processes)."""

    normalizer: VecNormalizer
    mean: Callable[[Graph], Tensor]
    device: torch.device | str = "cpu"

    @classmethod
    def of_policy(
        cls, policy: nn.Module, normalizer: VecNormalizer, device: torch.device | str = "cpu"
    ) -> Actor:
        """The actor of ``policy``'s own mean (``policy.mean_std(graph)[0]``)."""
        return cls(normalizer, lambda graph: policy.mean_std(graph)[0], device)

    def observe(self, obs: Graph, noise_std: float = 0.0, generator: torch.Generator | None = None) -> Graph:
        """``obs`` normalized (Gaussian noise of ``noise_std`` in normalized units, from
        ``generator``, for training) and on ``device``: what the networks read."""
        return self.normalizer(obs, noise_std=noise_std, generator=generator).to(self.device)

    @torch.no_grad()
    def __call__(self, obs: Graph) -> Tensor:
        """The mean action [B, *action_shape] (float32, CPU) of a raw observation (computed per
        object-node count where the object nodes are many: :func:`hepi.graph.by_obj_count`)."""
        return by_obj_count(self.mean, self.observe(obs)).float().cpu()


class EpisodeStats:
    """The totals of the episodes of ``num_envs`` envs that end while they step: the return
    (undiscounted), success at the episode's last step and each raw (unweighted) reward term
    summed over the episode; ``dt`` (s) the env's step, the unit of the term sums."""

    def __init__(self, num_envs: int, dt: float) -> None:
        self.dt = dt
        self.running = torch.zeros(num_envs, dtype=torch.float64)  # [B] return so far
        self.running_terms: dict[str, Tensor] = {}  # name -> [B] raw term summed so far
        self.returns: list[Tensor] = []  # per step with ended episodes: their returns
        self.successes: list[Tensor] = []
        self.terms: dict[str, list[Tensor]] = {}

    def add(self, reward: Tensor, reward_terms: dict[str, Tensor], ended: Tensor, success: Tensor) -> None:
        """One step of every env: ``reward`` [B], ``reward_terms`` {name: [B]} (``info["reward_terms"]``),
        ``ended`` [B] bool (the episodes that ended at this step), ``success`` [B] bool."""
        self.running += reward.double()
        for k, v in reward_terms.items():
            self.running_terms[k] = self.running_terms.get(k, torch.zeros_like(self.running)) + v.double()
        if bool(ended.any()):
            self.returns.append(self.running[ended].clone())
            self.successes.append(success[ended].double())
            for k, v in self.running_terms.items():
                self.terms.setdefault(k, []).append(v[ended].clone())
                v[ended] = 0.0
            self.running[ended] = 0.0

    def summary(self) -> dict[str, float]:
        """Over the ended episodes: return_mean, return_std, success_rate, num_episodes and
        term/<name> (the mean term sum x dt); empty while none has ended."""
        if not self.returns:
            return {}
        returns = torch.cat(self.returns)
        out = {
            "return_mean": returns.mean().item(),
            "return_std": returns.std(unbiased=False).item(),
            "success_rate": torch.cat(self.successes).mean().item(),
            "num_episodes": len(returns),
        }
        out.update({f"term/{k}": (torch.cat(v).mean() * self.dt).item() for k, v in self.terms.items()})
        return out


@torch.no_grad()
def run_episodes(
    task: BatchedTask,
    act: Callable[[Graph], Tensor],
    transform: Callable[[Graph], Graph] | None = None,
    tick: Tick | None = None,
) -> dict[str, float]:
    """One episode in each of the task's envs from ``task.reset()`` (fixed scenes), acting with
    ``act`` (a raw observation -> the action [B, *action_shape]: an :class:`Actor`, on frozen
    normalization statistics). ``transform`` maps each raw observation before it (e.g. the
    observation noise of :mod:`hepi.eval.noise`); None: unchanged. ``tick("evaluate", t, horizon)``
    after each step, if given (hepi.rl.progress).

    Returns return_mean, return_std (undiscounted, over envs), success_rate (at the episode's
    last step), num_episodes, term/<name>: each raw (unweighted) reward term summed over the
    episode times dt, averaged over envs, and final/<name>: the raw term at the episode's last
    step, averaged over envs (e.g. the final shape error). An env that blows up and is reset
    mid-way keeps one episode: its return and terms run to the horizon.
    """
    obs = task.reset()
    horizon, B = task.spec.horizon, task.num_envs
    episodes = EpisodeStats(B, task.dt)
    info = {}
    for t in range(horizon):
        seen = obs if transform is None else transform(obs)
        obs, reward, terminated, truncated, info = task.step(act(seen))
        episodes.add(reward, info["reward_terms"], torch.full((B,), t == horizon - 1), info["success"])
        if tick is not None:
            tick("evaluate", t + 1, horizon)
    if not bool((terminated | truncated).all()):
        raise RuntimeError(f"evaluation ran {horizon} steps but the episode did not end")
    out = episodes.summary()
    out.update({f"final/{k}": v.double().mean().item() for k, v in info["reward_terms"].items()})
    return out
