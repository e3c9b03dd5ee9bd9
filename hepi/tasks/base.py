"""The batched MuJoCo task engine: many envs stepped in lockstep by one ``mujoco.batch.Batch``
(or its MuJoCo Warp counterpart, ``backend="mujoco-warp"``: hepi.tasks.physics).

A task subclass supplies the physics and the meaning; this class does the bookkeeping:

Class attributes
    NAME, HORIZON (env steps), DECIMATION (physics steps per env step), WARMUP (zero-action env
    steps after every reset), PHYSICS_DT (s, the timestep every model of the task is built with),
    ACTION_SCALE, N_LAST (the final steps that use the "last" reward weights), REWARD_WEIGHTS
    {term: (weight, last_weight)} (negative = penalty), OPTIONS {option: default} (every task has
    ``features``: "paper" | "assisted"; a task reads ``self.options[name]``, resolved and checked;
    an option may not take the name of a BatchedTask attribute), LENGTH_SCALE (m, the unit
    networks measure edge offsets in), SCENE_STATE (names of the per-env array attributes that
    sample_scenes writes besides the physics state, e.g. the target).
Hooks
    make_spec(**options) -> TaskSpec           (classmethod; no physics; dt = cls.env_dt())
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
    restore_scene()                             after set_state: rebuild what derives from the
                                                SCENE_STATE arrays (caches, target keypoints)

Step semantics: ``step`` returns ``obs, reward, terminated, truncated, info`` (Gymnasium 1.x's
order). reward = dt * sum_k w_k term_k with dt = env_dt() = DECIMATION * PHYSICS_DT and the
"last" weights on the final N_LAST steps of the episode. No task ends an episode early, so
``terminated`` is all-False; all envs share one episode clock, and at the horizon (a time limit)
``truncated`` is all-True and every env is reset (new scenes from the task's RNG, then the
warm-up), so the returned obs is the first obs of the new episodes (with ``keep_final_obs`` set,
``final_obs`` holds the observation of the step before that reset: the Gymnasium and TorchRL
adapters hand it out). ``reset()`` re-seeds the RNG, so it gives the same scenes every time;
``reset_episodes()`` draws the next scenes of the RNG as it stands. An env whose physics blows up
(MuJoCo warning, non-finite or huge qpos/qvel) is reset to a new scene in place, keeps the
shared clock, has ``truncated`` True at that step, and is counted in ``info["instabilities"]`` and
``self.total_instabilities``.

Scenes: ``get_state()`` returns every env's physics state (MuJoCo's mjSTATE_INTEGRATION row, solver
warm start included), the scene arrays, the episode clock, the previous action and the RNG state;
``set_state(state)`` restores it, so the following observations and rewards equal the saved run's
bit for bit (a user's own scenes, exact resume of training).
"""

from __future__ import annotations

import copy
import os
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import mujoco
import mujoco.batch
import numpy as np
import torch

from hepi.graph import Graph
from hepi.spec import TaskSpec
from hepi.tasks.physics import make_batch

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
    SCENE_STATE: tuple[str, ...] = ()  # per-env array attributes sampled with the scene
    # Set by __init__ (with the methods and constants above, names no option may take):
    options: Mapping[str, Any]  # the resolved options (read-only), checked against OPTIONS
    num_envs: int
    seed: int
    spec: TaskSpec
    action_shape: tuple[int, int, int]
    dt: float  # s, one env step (env_dt())
    models: list[mujoco.MjModel]  # one per env
    model: mujoco.MjModel  # env 0's
    backend: str  # the physics: "mujoco" | "mujoco-warp"
    batch: mujoco.batch.Batch  # or hepi.tasks.physics.WarpBatch, with the same calls
    qpos: np.ndarray  # [B, nq], qvel [B, nv], ctrl [B, nu]: bound views of the Batch's arrays
    qvel: np.ndarray
    ctrl: np.ndarray
    all_ids: np.ndarray
    total_instabilities: int
    episode_step: int
    # Set keep_final_obs to True to have step observe every env before an auto-reset (at the horizon or
    # after a blow-up): final_obs is then that observation, or None in a step where no episode ended.
    keep_final_obs: bool = False
    final_obs: Graph | None = None

    def __init_subclass__(cls, **kwargs) -> None:
        """Reject OPTIONS whose names are BatchedTask attributes (or private), at class definition."""
        super().__init_subclass__(**kwargs)
        taken = set(dir(BatchedTask)) | set(BatchedTask.__annotations__)
        clash = sorted(name for name in cls.OPTIONS if name in taken or name.startswith("_"))
        if clash:
            raise TypeError(f"{cls.__name__}.OPTIONS: option name(s) {clash} are BatchedTask attributes "
                            f"or private; give the option another name")

    def __init__(self, num_envs: int, seed: int = 0, nthread: int | None = None, backend: str = "mujoco",
                 warp_device: str | None = None, **options):
        """``num_envs`` envs; nthread: MuJoCo's threads (None: every CPU); backend: the physics,
        "mujoco" or "mujoco-warp" (hepi.tasks.physics), warp_device: MuJoCo Warp's device."""
        if not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.options = MappingProxyType(self.resolve_options(**options))
        self.num_envs = int(num_envs)
        self.seed = int(seed)
        self.spec = self.make_spec(**self.options)
        self.action_shape = self.spec.action_shape
        self.dt = self.env_dt()
        models = self.build_models()
        if len(models) != self.num_envs:
            raise RuntimeError(f"build_models returned {len(models)} models for {self.num_envs} envs")
        self.model = models[0]
        self.backend = backend
        self.batch = make_batch(backend, models, nthread=nthread or os.cpu_count() or 1, device=warp_device)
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
    def env_dt(cls) -> float:
        """Seconds of one env step: DECIMATION physics steps of PHYSICS_DT."""
        return cls.DECIMATION * cls.PHYSICS_DT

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

    def restore_scene(self) -> None:
        """Rebuild what derives from the SCENE_STATE arrays after ``set_state`` (override)."""

    # ----------------------------------------------------------------- public API
    def reset(self, seed: int | None = None) -> Graph:
        """Reset every env to scenes drawn from a freshly seeded RNG; returns the first obs.

        seed: replaces ``self.seed`` (for this and later resets); None keeps it.
        """
        if seed is not None:
            self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)
        return self.reset_episodes()

    def reset_episodes(self) -> Graph:
        """Start new episodes in every env with the next scenes of the RNG (no re-seed); the first obs."""
        self._reset_envs(self.all_ids)
        self.episode_step = 0
        return self.observe()

    def step(self, action: torch.Tensor
             ) -> tuple[Graph, torch.Tensor, torch.Tensor, torch.Tensor, dict[str, Any]]:
        """Advance every env by one env step.

        action: float32/float64 CPU tensor [num_envs, A, n_vec, dim], clamped to [-1, 1].
        Returns obs (Graph; after the horizon, the first obs of the new episodes), reward [B]
        float32, terminated [B] bool (all False: no task ends an episode early), truncated [B] bool
        (all True at the horizon, the time limit; and True for an env whose physics blew up this
        step: it was reset to a new scene, which runs to the shared horizon), info with "success"
        [B] bool, "reward_terms" {term: [B] float32 raw values}, "instabilities" (int) and
        "episode_step".
        """
        act = self._check_action(action)
        act = np.clip(act, -1.0, 1.0) * self.ACTION_SCALE
        self.apply_action(self._to_3d(act))
        self.batch.step(nstep=self.DECIMATION)
        self.episode_step += 1
        time_limit = self.episode_step >= self.HORIZON
        unstable = self._recover_instabilities(time_limit)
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
        self._prev_action = act.copy()
        self._prev_action[unstable] = 0.0  # a_{-1} = 0 on the reset env's new scene
        info = {
            "success": torch.from_numpy(success.copy()),
            "reward_terms": {k: torch.from_numpy(v.astype(np.float32)) for k, v in terms.items()},
            "instabilities": int(unstable.size),
            "episode_step": self.episode_step,
        }
        if time_limit:
            self._reset_envs(self.all_ids)
            self.episode_step = 0
        obs = self.observe()
        terminated = torch.zeros(self.num_envs, dtype=torch.bool)
        truncated = torch.full((self.num_envs,), time_limit, dtype=torch.bool)
        truncated[torch.from_numpy(unstable)] = True  # the blown-up episode ended here
        return obs, torch.from_numpy(reward.astype(np.float32)), terminated, truncated, info

    def get_state(self) -> dict[str, Any]:
        """The state of every env: a dict of copies (numpy arrays [num_envs, ...] and counters).

        Keys: task, num_envs, options (what the state fits), physics [B, nstate] (MuJoCo's
        integration state), scene {name: [B, ...]} (SCENE_STATE), prev_action, episode_step,
        total_instabilities, rng (the scene sampler's bit-generator state).
        """
        return copy.deepcopy({
            "task": self.NAME,
            "num_envs": self.num_envs,
            "options": dict(self.options),
            "physics": np.array(self.batch.state),
            "scene": {name: np.array(getattr(self, name)) for name in self.SCENE_STATE},
            "prev_action": self._prev_action,
            "episode_step": self.episode_step,
            "total_instabilities": self.total_instabilities,
            "rng": self._rng.bit_generator.state,
        })

    def set_state(self, state: dict[str, Any]) -> Graph:
        """Restore a :meth:`get_state` of this task with the same num_envs and options; returns
        the observation. Raises ValueError naming the mismatch for a state of another task."""
        if not isinstance(state, dict) or "physics" not in state:
            raise ValueError("set_state expects a dict from task.get_state()")
        if state.get("task") != self.NAME:
            raise ValueError(f"set_state: the state is of task {state.get('task')!r}, "
                             f"this task is {self.NAME!r}")
        if state.get("num_envs") != self.num_envs:
            raise ValueError(f"set_state: the state holds {state.get('num_envs')} envs, this task has "
                             f"{self.num_envs}; make the task with num_envs={state.get('num_envs')}")
        differ = sorted(k for k in self.options if _differs(state["options"].get(k), self.options[k]))
        if differ:
            raise ValueError(f"set_state: the state was made with other task options {differ}: "
                             f"{ {k: state['options'].get(k) for k in differ} }; make the task with them")
        physics = np.asarray(state["physics"], dtype=np.float64)
        if physics.shape != self.batch.state.shape:
            raise ValueError(f"set_state: physics state shape {physics.shape}, "
                             f"expected {self.batch.state.shape}")
        scene = state.get("scene", {})
        given = {name: scene.get(name) for name in self.SCENE_STATE}
        given["prev_action"] = state.get("prev_action")
        own = {name: getattr(self, name) for name in self.SCENE_STATE}
        own["prev_action"] = self._prev_action
        for name, value in given.items():
            if value is None or np.shape(value) != own[name].shape:
                shape = "missing" if value is None else f"shape {np.shape(value)}"
                raise ValueError(f"set_state: {name} is {shape}, expected shape {own[name].shape}")
        self.batch.state[:] = physics
        for name in self.SCENE_STATE:
            getattr(self, name)[...] = scene[name]
        self._prev_action = np.array(state["prev_action"], dtype=np.float64)
        self.episode_step = int(state["episode_step"])
        self.total_instabilities = int(state["total_instabilities"])
        self._rng = np.random.default_rng()
        self._rng.bit_generator.state = copy.deepcopy(state["rng"])
        self.restore_scene()
        self.batch.forward(self.all_ids)  # derived quantities (site and vertex positions) of the state
        self._warnings = self._warning_counts()
        return self.observe()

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

    def _recover_instabilities(self, time_limit: bool = False) -> np.ndarray:
        """Reset envs that blew up this step; returns their ids. With keep_final_obs, first observe
        every env into final_obs when an episode ends this step (a blow-up, or ``time_limit``)."""
        warnings = self._warning_counts()
        bad = warnings != self._warnings
        # NaN compares False, so one bound check per array also catches NaN and inf
        bad |= ~(np.abs(self.qpos) <= QPOS_LIMIT).all(axis=1)
        bad |= ~(np.abs(self.qvel) <= QVEL_LIMIT).all(axis=1)
        ids = np.flatnonzero(bad)
        if self.keep_final_obs:
            self.final_obs = self.observe() if time_limit or ids.size else None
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


def _differs(a: Any, b: Any) -> bool:
    """Whether two option values differ (lists and tuples compare by their items)."""
    norm = lambda v: tuple(v) if isinstance(v, list | tuple) else v  # noqa: E731
    return norm(a) != norm(b)
