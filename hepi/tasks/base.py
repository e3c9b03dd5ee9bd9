"""The batched MuJoCo task engine: many envs stepped in lockstep by one ``mujoco.batch.Batch``.

A task subclass supplies the physics and the meaning; this class does the bookkeeping:

Class attributes
    NAME, HORIZON (env steps), DECIMATION (physics steps per env step), WARMUP (zero-action env
    steps after every reset), PHYSICS_DT (s), ACTION_SCALE, N_LAST (the final steps that use the
    "last" reward weights), REWARD_WEIGHTS {term: (weight, last_weight)} (negative = penalty),
    OPTIONS {option: default} (every task has ``features``: "paper" | "assisted"),
    LENGTH_SCALE (m, the unit networks measure edge offsets in).
Hooks
    make_spec(**options) -> TaskSpec           (classmethod; no physics)
    check_options(options) -> None              (raise ValueError on bad values)
    build_models() -> list[MjModel]             one per env, all with the same MjData layout
    setup()                                     after the Batch exists: bind arrays, caches
    sample_scenes(ids, rng)                     write the initial state of envs ``ids`` (numpy
                                                int array) into the bound arrays (after reset)
    apply_action(action)                        action float64 [B, A, n_vec, 3] (clamped, scaled,
                                                z = 0 in 2D) -> write ``ctrl`` (and any other input)
    observe() -> Graph                          the observation of all envs (current state)
    reward_terms(action, prev_action) -> {term: [B] float64}, raw (unweighted, >= 0)
    success() -> [B] bool

Step semantics: reward = dt * sum_k w_k term_k with dt = DECIMATION * PHYSICS_DT and the
"last" weights on the final N_LAST steps of the episode. All envs share one episode clock;
at the horizon ``done`` is all-True and every env is reset (new scenes from the task's RNG,
then the warm-up), so the returned obs is the first obs of the new episodes. ``reset()``
re-seeds the RNG, so it gives the same scenes every time. An env whose physics blows up
(MuJoCo warning, non-finite or huge qpos/qvel) is reset to a new scene in place, keeps the
shared clock, and is counted in ``info["instabilities"]`` and ``self.total_instabilities``.
"""

from __future__ import annotations

import os
from typing import Any

import mujoco
import mujoco.batch
import numpy as np
import torch

from hepi.graph import Graph
from hepi.tasks.spec import TaskSpec

QPOS_LIMIT = 1e3  # |qpos| beyond this counts as a blow-up
QVEL_LIMIT = 1e3  # |qvel| beyond this counts as a blow-up
# Observation feature sets: "paper" (the paper's node features, appendix B) or "assisted" (the
# paper's plus each task's ASSISTED features, which make a task easier; docs/TASKS.md).
FEATURE_SETS = ("paper", "assisted")


class BatchedTask:
    """Base class of every task; see the module docstring for the hooks."""

    NAME: str = ""
    HORIZON: int = 100
    DECIMATION: int = 4
    WARMUP: int = 5
    PHYSICS_DT: float = 0.01
    ACTION_SCALE: float = 1.0
    N_LAST: int = 2
    REWARD_WEIGHTS: dict[str, tuple[float, float]] = {}
    OPTIONS: dict[str, Any] = {"features": "paper"}
    LENGTH_SCALE: float = 1.0  # m, the unit networks measure edge offsets in (TaskSpec.length_scale)

    def __init__(self, num_envs: int, seed: int = 0, nthread: int | None = None, **options):
        if not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.options = self.resolve_options(**options)
        for key, value in self.options.items():
            setattr(self, key, value)
        self.num_envs = int(num_envs)
        self.seed = int(seed)
        self.spec: TaskSpec = self.make_spec(**self.options)
        self.action_shape = self.spec.action_shape
        self.dt = self.DECIMATION * self.PHYSICS_DT
        models = self.build_models()
        if len(models) != self.num_envs:
            raise RuntimeError(f"build_models returned {len(models)} models for {self.num_envs} envs")
        self.model = models[0]
        self.batch = mujoco.batch.Batch(self.model, self.num_envs, nthread=nthread or os.cpu_count() or 1)
        if any(m is not self.model for m in models):
            self.batch.set_models(models)
        self.models = models
        self.qpos = self.batch.bind("qpos")
        self.qvel = self.batch.bind("qvel")
        self.ctrl = self.batch.bind("ctrl")
        self.all_ids = np.arange(self.num_envs)
        self.total_instabilities = 0
        self.episode_step = 0
        self._rng = np.random.default_rng(self.seed)
        self._prev_action = np.zeros((self.num_envs, *self.action_shape))
        self._zero_action = np.zeros((self.num_envs, self.action_shape[0], self.action_shape[1], 3))
        self.setup()
        self._warnings = self._warning_counts()

    # ----------------------------------------------------------------- options / spec
    @classmethod
    def resolve_options(cls, **options) -> dict[str, Any]:
        """Defaults overridden by ``options``; unknown names or bad values raise ValueError."""
        unknown = sorted(set(options) - set(cls.OPTIONS))
        if unknown:
            raise ValueError(
                f"unknown option(s) {unknown} for task {cls.NAME!r}; valid options: {sorted(cls.OPTIONS)}"
            )
        resolved = {**cls.OPTIONS, **options}
        if resolved["features"] not in FEATURE_SETS:
            raise ValueError(f"features {resolved['features']!r} not valid for task {cls.NAME!r}; choose "
                             f"from {list(FEATURE_SETS)} (paper: the paper's features; assisted: aids)")
        cls.check_options(resolved)
        return resolved

    @classmethod
    def check_options(cls, options: dict[str, Any]) -> None:
        """Validate option values (override)."""

    @classmethod
    def make_spec(cls, **options) -> TaskSpec:  # pragma: no cover - abstract
        raise NotImplementedError

    # ----------------------------------------------------------------- hooks
    def build_models(self) -> list[mujoco.MjModel]:  # pragma: no cover - abstract
        raise NotImplementedError

    def setup(self) -> None:
        """Bind arrays and build caches once the Batch exists (override)."""

    def sample_scenes(self, ids: np.ndarray, rng: np.random.Generator) -> None:  # pragma: no cover
        raise NotImplementedError

    def apply_action(self, action: np.ndarray) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def observe(self) -> Graph:  # pragma: no cover - abstract
        raise NotImplementedError

    def reward_terms(self, action: np.ndarray, prev_action: np.ndarray) -> dict[str, np.ndarray]:
        raise NotImplementedError  # pragma: no cover

    def success(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    # ----------------------------------------------------------------- public API
    def reset(self) -> Graph:
        """Reset every env to scenes drawn from a freshly seeded RNG; returns the first obs."""
        self._rng = np.random.default_rng(self.seed)
        self._reset_envs(self.all_ids)
        self.episode_step = 0
        return self.observe()

    def step(self, action: torch.Tensor) -> tuple[Graph, torch.Tensor, torch.Tensor, dict[str, Any]]:
        """Advance every env by one env step.

        action: float32/float64 CPU tensor [num_envs, A, n_vec, dim], clamped to [-1, 1].
        Returns obs (Graph), reward [B] float32, done [B] bool, info with "success" [B] bool,
        "reward_terms" {term: [B] float32 raw values}, "instabilities" (int) and "episode_step".
        """
        act = self._check_action(action)
        act = np.clip(act, -1.0, 1.0) * self.ACTION_SCALE
        self.apply_action(self._to_3d(act))
        self.batch.step(nstep=self.DECIMATION)
        self.episode_step += 1
        unstable = self._recover_instabilities()
        prev = self._prev_action
        prev[unstable] = act[unstable]  # a reset env has no action history
        terms = self.reward_terms(act, prev)
        last = self.episode_step > self.HORIZON - self.N_LAST
        reward = np.zeros(self.num_envs)
        for name, value in terms.items():
            weight = self.REWARD_WEIGHTS[name][1 if last else 0]
            reward += weight * value
        reward *= self.dt
        success = self.success()
        self._prev_action = act
        info = {
            "success": torch.from_numpy(success.copy()),
            "reward_terms": {k: torch.from_numpy(v.astype(np.float32)) for k, v in terms.items()},
            "instabilities": int(unstable.size),
            "episode_step": self.episode_step,
        }
        done_flag = self.episode_step >= self.HORIZON
        if done_flag:
            self._reset_envs(self.all_ids)
            self.episode_step = 0
        obs = self.observe()
        done = torch.full((self.num_envs,), done_flag, dtype=torch.bool)
        return obs, torch.from_numpy(reward.astype(np.float32)), done, info

    # ----------------------------------------------------------------- internals
    def _reset_envs(self, ids: np.ndarray) -> None:
        """MuJoCo reset, new scenes, zero-action warm-up for envs ``ids``."""
        self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        self.sample_scenes(ids, self._rng)
        self._prev_action[ids] = 0.0
        zero = self._zero_action
        self.apply_action(zero)  # zero velocity commands hold every env still
        if self.WARMUP:
            self.batch.step(ids, nstep=self.WARMUP * self.DECIMATION)
        else:
            self.batch.forward(ids)
        self._warnings = self._warning_counts()

    def _warning_counts(self) -> np.ndarray:
        return np.asarray(self.batch.warning)[:, :, 1].sum(axis=1)

    def _recover_instabilities(self) -> np.ndarray:
        """Reset envs that blew up this step; returns their ids."""
        warnings = self._warning_counts()
        bad = warnings != self._warnings
        # NaN compares False, so one bound check per array also catches NaN and inf
        bad |= ~(np.abs(self.qpos) <= QPOS_LIMIT).all(axis=1)
        bad |= ~(np.abs(self.qvel) <= QVEL_LIMIT).all(axis=1)
        ids = np.flatnonzero(bad)
        if ids.size:
            self.total_instabilities += int(ids.size)
            self._reset_envs(ids)
        else:
            self._warnings = warnings
        return ids

    def _check_action(self, action: torch.Tensor) -> np.ndarray:
        expected = (self.num_envs, *self.action_shape)
        if not isinstance(action, torch.Tensor):
            raise TypeError(f"action must be a torch.Tensor of shape {expected}, got {type(action).__name__}")
        if action.device.type != "cpu":
            raise ValueError(f"action must be on the cpu device, got {action.device}")
        if action.dtype not in (torch.float32, torch.float64):
            raise ValueError(f"action dtype must be torch.float32 or torch.float64, got {action.dtype}")
        if tuple(action.shape) != expected:
            raise ValueError(
                f"action shape must be {expected} (num_envs, A, n_vec, dim), got {tuple(action.shape)}"
            )
        act = action.detach().numpy().astype(np.float64)
        if not np.isfinite(act).all():
            raise ValueError("action contains NaN or inf values")
        return act

    def _to_3d(self, act: np.ndarray) -> np.ndarray:
        """[B, A, n_vec, dim] -> [B, A, n_vec, 3] with z = 0 for 2D tasks."""
        if act.shape[-1] == 3:
            return act
        out = np.zeros((*act.shape[:-1], 3))
        out[..., :2] = act
        return out
