"""Gymnasium's API over a batched task: ``HepiVectorEnv`` (one task of num_envs envs, what
``gymnasium.make_vec`` builds) and ``HepiEnv`` (one env, what ``gymnasium.make`` builds).

All envs of a task share one episode clock: at the horizon every env is truncated and reset in
the same step, so the vector env declares ``AutoresetMode.SAME_STEP``: the returned obs is the new
episode's first, ``info["final_obs"]`` (batched like obs, rows where ``info["_final_obs"]``) and
``info["final_info"]`` those of the step that ended the episodes. An env whose physics blew up
is truncated (and reset) alone, the same way.

Seeds: ``reset(seed=s)`` gives the scenes of ``hepi.make(task, num_envs, seed=s).reset()``; a
list of num_envs ints seeds the batch with the one int ``numpy.random.SeedSequence(seeds)``
derives; ``reset()`` draws the next scenes of the task's RNG (the first reset: the ``seed`` the
env was made with).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from hepi.gym.spaces import action_space, check_obs_mode, observation_space, to_numpy, unbatch
from hepi.tasks.registry import make


class HepiVectorEnv(VectorEnv):
    """``num_envs`` envs of ``task`` as one batched hepi task (``self.task``).

    obs_mode: "dict" (padded node arrays with masks, edges) or "flat" (one vector per env: MLPs);
    seed: the first reset's; the other keywords (nthread, backend, task options) go to ``hepi.make``.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, task: str, num_envs: int = 1, obs_mode: str = "dict", seed: int = 0,
                 render_mode: str | None = None, **options):
        check_obs_mode(obs_mode)
        check_render_mode(render_mode)
        self.task = make(task, num_envs, seed=seed, **options)
        self.task.keep_final_obs = True
        self.num_envs, self.obs_mode = self.task.num_envs, obs_mode
        self.single_observation_space = observation_space(self.task.spec, obs_mode)
        self.single_action_space = action_space(self.task.spec, obs_mode)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._started = False

    def reset(self, *, seed: int | Sequence[int] | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict | np.ndarray, dict[str, Any]]:
        """-> the first observations of new episodes in every env, and an empty info."""
        seed = batch_seed(seed, self.num_envs)
        check_reset_options(options)
        super().reset(seed=seed)
        if seed is not None or not self._started:
            graph = self.task.reset(seed)
        else:
            graph = self.task.reset_episodes()
        self._started = True
        return to_numpy(graph, self.obs_mode), {}

    def step(self, actions: np.ndarray | torch.Tensor
             ) -> tuple[dict | np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """actions [num_envs, *single_action_space.shape] float32 / float64 ->
        obs, rewards [B] float32, terminations [B] bool, truncations [B] bool, infos."""
        act = as_action(actions, self.action_space.shape, "num_envs, " + action_names(self.obs_mode))
        graph, reward, terminated, truncated, info = self.task.step(act.reshape(self.num_envs,
                                                                              *self.task.action_shape))
        done = (terminated | truncated).numpy()
        infos = vector_info(info, np.ones(self.num_envs, dtype=bool))
        if done.any():
            infos["final_obs"], infos["_final_obs"] = to_numpy(self.task.final_obs, self.obs_mode), done
            infos["final_info"], infos["_final_info"] = vector_info(info, done), done.copy()
        return to_numpy(graph, self.obs_mode), reward.numpy(), terminated.numpy(), truncated.numpy(), infos


class HepiEnv(gym.Env):
    """One env of ``task`` (a batched task of one env, ``self.task``): obs, action spaces and
    keywords as :class:`HepiVectorEnv`'s. At the horizon ``step`` returns the episode's last
    observation with ``truncated=True``; the next ``reset()`` starts the episode the task already
    sampled (no second reset)."""

    metadata = {"render_modes": []}

    def __init__(self, task: str, obs_mode: str = "dict", seed: int = 0, nthread: int = 1,
                 render_mode: str | None = None, **options):
        self._envs = HepiVectorEnv(task, 1, obs_mode, seed, render_mode, nthread=nthread, **options)
        self.task = self._envs.task
        self.observation_space = self._envs.single_observation_space
        self.action_space = self._envs.single_action_space
        self._next_obs = None  # the first obs of the episode the task started at the last truncation

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict | np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        check_reset_options(options)
        obs, self._next_obs = self._next_obs, None
        if obs is None or seed is not None:
            obs, _ = self._envs.reset(seed=seed)
        return unbatch(obs), {}

    def step(self, action: np.ndarray | torch.Tensor
             ) -> tuple[dict | np.ndarray, float, bool, bool, dict[str, Any]]:
        act = as_action(action, self.action_space.shape, action_names(self._envs.obs_mode))
        obs, reward, terminated, truncated, info = self._envs.step(act[None])
        if terminated[0] or truncated[0]:
            self._next_obs, obs, info = obs, info["final_obs"], info["final_info"]
        info = {"success": bool(info["success"][0]), "episode_step": int(info["episode_step"][0]),
                "reward_terms": {k: float(v[0]) for k, v in info["reward_terms"].items() if k[0] != "_"}}
        return unbatch(obs), float(reward[0]), bool(terminated[0]), bool(truncated[0]), info


def action_names(obs_mode: str) -> str:
    return "A * n_vec * dim" if obs_mode == "flat" else "A, n_vec, dim"


def as_action(action: Any, shape: tuple[int, ...], names: str) -> torch.Tensor:
    """An array-like action as a tensor (no copy for arrays), its shape checked; the task checks
    dtype and finiteness."""
    act = torch.as_tensor(action)
    if tuple(act.shape) != tuple(shape):
        raise ValueError(f"action shape must be {tuple(shape)} ({names}), got {tuple(act.shape)}")
    return act


def batch_seed(seed: int | Sequence[int | None] | None, num_envs: int) -> int | None:
    """A reset seed as one int for the batch: an int as is, a list of num_envs ints through
    SeedSequence, None (or a list of Nones) as None."""
    if seed is None or isinstance(seed, int | np.integer):
        return None if seed is None else int(seed)
    seeds = list(seed)
    if len(seeds) != num_envs:
        raise ValueError(f"reset: a list of seeds needs one per env ({num_envs}), got {len(seeds)}")
    if all(s is None for s in seeds):
        return None
    if not all(isinstance(s, int | np.integer) for s in seeds):
        raise ValueError(f"reset: a list of seeds must hold ints (or only None), got {seeds}")
    return int(np.random.SeedSequence([int(s) for s in seeds]).generate_state(1)[0])


def check_render_mode(render_mode: str | None) -> None:
    """A TypeError (as for an argument the env does not take), so that callers which try a render
    mode first and retry without one on TypeError (Stable-Baselines3's make_vec_env) go on."""
    if render_mode is not None:
        raise TypeError(f"render_mode {render_mode!r}: hepi's Gymnasium envs do not render; "
                         f"use `hepi render` (hepi.eval.render) for videos")


def check_reset_options(options: dict[str, Any] | None) -> None:
    if options:
        raise ValueError(f"reset: options {sorted(options)} not supported; give task options to "
                         f"gymnasium.make(id, **options)")


def vector_info(info: dict[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """A task's step info in Gymnasium's vector layout: [B] arrays, each with its ``_key`` mask."""
    terms = {k: v.numpy() for k, v in info["reward_terms"].items()}
    out = {"success": info["success"].numpy(), "episode_step": np.full(mask.shape, info["episode_step"]),
           "reward_terms": {**terms, **{f"_{k}": mask.copy() for k in terms}}}
    out.update({f"_{k}": mask.copy() for k in list(out)})
    return out
