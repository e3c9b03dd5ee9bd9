"""Mean-action episodes on a task's fixed scenes: the evaluation of the trainer and of ``hepi eval``."""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import Tensor, nn

from hepi.graph import Graph
from hepi.rl.normalize import VecNormalizer


@torch.no_grad()
def run_episodes(task, policy: nn.Module, normalizer: VecNormalizer, device: str = "cpu",
                 transform: Callable[[Graph], Graph] | None = None,
                 mean_action: Callable[[Graph], Tensor] | None = None) -> dict[str, float]:
    """One episode in each of the task's envs from ``task.reset()`` (fixed scenes), acting with
    the policy's mean on frozen normalization statistics. ``transform`` maps each raw observation
    before normalization (e.g. the observation noise of :mod:`hepi.eval.noise`); None: unchanged.
    ``mean_action`` maps the normalized graph (on ``device``) to the policy's mean [B, *action_shape]
    (the trainer's: split over its update processes); None: ``policy.mean_std(graph)[0]``.

    Returns return_mean, return_std (undiscounted, over envs), success_rate (at the episode's
    last step), num_episodes, term/<name>: each raw (unweighted) reward term summed over the
    episode times dt, averaged over envs, and final/<name>: the raw term at the episode's last
    step, averaged over envs (e.g. the final shape error).
    """
    was_training = policy.training
    policy.eval()
    obs = task.reset()
    B = task.num_envs
    ret = torch.zeros(B, dtype=torch.float64)
    terms: dict[str, torch.Tensor] = {}
    info = {}
    for _ in range(task.spec.horizon):
        seen = obs if transform is None else transform(obs)
        graph = normalizer(seen).to(device)
        mean = policy.mean_std(graph)[0] if mean_action is None else mean_action(graph)
        obs, reward, terminated, truncated, info = task.step(mean.float().cpu())
        ret += reward.double()
        for k, v in info["reward_terms"].items():
            terms[k] = terms.get(k, torch.zeros(B, dtype=torch.float64)) + v.double()
    if not bool((terminated | truncated).all()):
        raise RuntimeError(f"evaluation ran {task.spec.horizon} steps but the episode did not end")
    policy.train(was_training)
    out = {
        "return_mean": ret.mean().item(),
        "return_std": ret.std(unbiased=False).item(),
        "success_rate": info["success"].double().mean().item(),
        "num_episodes": B,
    }
    out.update({f"term/{k}": (v.mean() * task.dt).item() for k, v in terms.items()})
    out.update({f"final/{k}": v.double().mean().item() for k, v in info["reward_terms"].items()})
    return out
