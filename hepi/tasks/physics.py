"""Physics backends: what a task asks of its batch of simulations, on MuJoCo or on MuJoCo Warp.

``make_batch(backend, models, nthread, device)`` returns an object with the calls of
``mujoco.batch.Batch`` that tasks make: ``state`` [B, nstate] float64 (MuJoCo's mjSTATE_INTEGRATION
rows, the truth between calls), ``bind(field)`` (a live [B, ...] view of a state field: qpos, qvel,
ctrl, mocap_pos, ...), ``step(ids, nstep)``, ``forward(ids)``, ``reset(ids, stage)``, ``warning``
[B, mjNWARNING, 2] int32, ``get_model(i)``, ``get_data(i, data)``.

Backends
    "mujoco"       MuJoCo's C engine (``mujoco.batch.Batch``), envs on ``nthread`` threads. Default.
    "mujoco-warp"  MuJoCo Warp (``mujoco_warp``): the same MJCF compiled to Warp kernels, float32, on
                   a Warp device ("cuda:0" on an NVIDIA GPU; Warp's "cpu", slow, for parity tests).
                   Envs that share a model (one per shape) form one Warp world group; a step copies
                   the stepped rows of ``state`` to the device once, runs the physics steps there
                   (one CUDA graph per group and step count on a GPU) and copies them back once.
                   Needs the ``warp`` extra: ``pip install -e ".[warp]"``.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

BACKENDS = ("mujoco", "mujoco-warp")
STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
# state components (mjtState bits, in their order within a state row) -> MjData field
_STATE_FIELDS = {
    mujoco.mjtState.mjSTATE_TIME: "time", mujoco.mjtState.mjSTATE_QPOS: "qpos",
    mujoco.mjtState.mjSTATE_QVEL: "qvel", mujoco.mjtState.mjSTATE_ACT: "act",
    mujoco.mjtState.mjSTATE_HISTORY: "history", mujoco.mjtState.mjSTATE_WARMSTART: "qacc_warmstart",
    mujoco.mjtState.mjSTATE_CTRL: "ctrl", mujoco.mjtState.mjSTATE_QFRC_APPLIED: "qfrc_applied",
    mujoco.mjtState.mjSTATE_XFRC_APPLIED: "xfrc_applied", mujoco.mjtState.mjSTATE_EQ_ACTIVE: "eq_active",
    mujoco.mjtState.mjSTATE_MOCAP_POS: "mocap_pos", mujoco.mjtState.mjSTATE_MOCAP_QUAT: "mocap_quat",
    mujoco.mjtState.mjSTATE_USERDATA: "userdata", mujoco.mjtState.mjSTATE_PLUGIN: "plugin_state",
    mujoco.mjtState.mjSTATE_PLASTIC: "plastic",
}
# MuJoCo Warp's overflow flags (a buffer was full: contacts or constraint rows were dropped) -> the
# MuJoCo warning a task counts as an instability (the env is reset and counted)
_OVERFLOW_WARNING = {1: mujoco.mjtWarning.mjWARN_CNSTRFULL, 2: mujoco.mjtWarning.mjWARN_CNSTRFULL,
                     4: mujoco.mjtWarning.mjWARN_CONTACTFULL, 8: mujoco.mjtWarning.mjWARN_CONTACTFULL,
                     16: mujoco.mjtWarning.mjWARN_CONTACTFULL}


def make_batch(backend: str, models: list[mujoco.MjModel], nthread: int = 1, device: str | None = None,
               sizes: dict[str, int] | None = None):
    """A batch of ``len(models)`` simulations, simulation i on ``models[i]`` (one MjData layout).

    backend: one of BACKENDS; nthread: MuJoCo's threads; device and sizes: MuJoCo Warp's device
    (None: "cuda:0" when Warp sees a GPU, else "cpu") and per-world buffer sizes (``naconmax``
    contacts and ``njmax`` constraint rows per world; None: MuJoCo Warp's defaults).
    """
    if backend == "mujoco":
        import mujoco.batch

        batch = mujoco.batch.Batch(models[0], len(models), nthread=nthread)
        if any(m is not models[0] for m in models):
            batch.set_models(models)
        return batch
    if backend == "mujoco-warp":
        return WarpBatch(models, device=device, sizes=sizes)
    raise ValueError(f"unknown physics backend {backend!r}; choose from {list(BACKENDS)}")


def _import_warp():
    try:
        import warp

        warp.config.quiet = True  # no banner, and no line per loaded kernel module:
        warp.config.log_level = warp.LOG_WARNING
        import mujoco_warp
    except ImportError as err:
        raise ImportError('backend "mujoco-warp" needs MuJoCo Warp: pip install -e ".[warp]" '
                          f"(mujoco-warp and warp-lang; {err})") from None
    return warp, mujoco_warp


def state_layout(model: mujoco.MjModel) -> dict[str, tuple[int, tuple[int, ...]]]:
    """MjData field -> (offset in a mjSTATE_INTEGRATION row, shape per simulation)."""
    data = mujoco.MjData(model)
    layout, offset = {}, 0
    for bit, name in _STATE_FIELDS.items():
        if not STATE_SPEC & bit:
            continue
        size = mujoco.mj_stateSize(model, bit)
        shape = np.shape(getattr(data, name)) if name != "time" else ()
        layout[name] = (offset, shape if int(np.prod(shape)) == size else (size,))
        offset += size
    if offset != mujoco.mj_stateSize(model, STATE_SPEC):
        raise RuntimeError("the state layout does not add up to mj_stateSize (a MuJoCo version mismatch?)")
    return layout


class WarpBatch:
    """``len(models)`` simulations on MuJoCo Warp, with the interface of ``mujoco.batch.Batch``
    that tasks use (see the module docstring). Not persistent: ``state`` holds everything."""

    def __init__(self, models: list[mujoco.MjModel], device: str | None = None,
                 sizes: dict[str, int] | None = None):
        wp, mjw = _import_warp()
        self._wp, self._mjw = wp, mjw
        wp.init()
        self.device = wp.get_device(device or ("cuda:0" if wp.is_cuda_available() else "cpu"))
        self.models = tuple(models)
        self.nsim = len(models)
        model = models[0]
        if mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_PLUGIN):
            raise ValueError('backend "mujoco-warp": models with plugin state are not supported')
        self.nstate = mujoco.mj_stateSize(model, STATE_SPEC)
        self._layout = state_layout(model)
        self._reset_state = np.stack([_default_state(m) for m in models])
        self.state = self._reset_state.copy()
        self.warning = np.zeros((self.nsim, mujoco.mjtWarning.mjNWARNING, 2), dtype=np.int32)
        self._bound: dict[str, np.ndarray] = {}
        self._groups = []  # (env ids, Warp model, Warp data, float32 state buffer on the device)
        owners: dict[int, list[int]] = {}
        for i, m in enumerate(models):
            owners.setdefault(id(m), []).append(i)
        with wp.ScopedDevice(self.device):
            for ids in owners.values():
                m = models[ids[0]]
                data = mjw.make_data(m, nworld=len(ids), **(sizes or {}))
                buffer = wp.zeros((len(ids), self.nstate), dtype=wp.float32)
                self._groups.append((np.asarray(ids), mjw.put_model(m), data, buffer))
        self._graphs: dict[tuple[int, int], Any] = {}

    def bind(self, name: str) -> np.ndarray:
        """A live float64 (nsim, ...) view of a state field of ``state``."""
        if name not in self._layout:
            raise ValueError(f'backend "mujoco-warp" binds state fields only: {sorted(self._layout)}; '
                             f"got {name!r}")
        if name not in self._bound:
            offset, shape = self._layout[name]
            size = int(np.prod(shape))
            self._bound[name] = self.state[:, offset:offset + size].reshape(self.nsim, *shape)
        return self._bound[name]

    def step(self, ids: np.ndarray | None = None, nstep: int = 1, stage: Any = None) -> None:
        """Advance simulations ``ids`` (None: all) by ``nstep`` physics steps."""
        wp = self._wp
        chosen = self._chosen(ids)
        for g, (rows, _, data, buffer) in enumerate(self._groups):
            take = chosen[rows]
            if not take.any():
                continue
            buffer.assign(self.state[rows].astype(np.float32))
            with wp.ScopedDevice(self.device):
                if self.device.is_cuda:
                    self._launch_graph(g, nstep)
                else:
                    self._advance(g, nstep)
            out = buffer.numpy()
            self.state[rows[take]] = out[take]
            flags = data.overflow.numpy()  # per world (or one for all): OverflowType bits
            if flags.any():
                flags = np.broadcast_to(flags if flags.size == rows.size else flags.max(), rows.shape)
                for bit, warning in _OVERFLOW_WARNING.items():
                    hit = take & (flags & bit != 0)
                    self.warning[rows[hit], warning, 1] += 1
                data.overflow.zero_()

    def _advance(self, group: int, nstep: int) -> None:
        _, model, data, buffer = self._groups[group]
        mjw = self._mjw
        mjw.set_state(model, data, buffer, int(STATE_SPEC))
        for _ in range(nstep):
            mjw.step(model, data)
        mjw.get_state(model, data, buffer, int(STATE_SPEC))

    def _launch_graph(self, group: int, nstep: int) -> None:
        """On a GPU: the first call runs (and compiles) eagerly, later ones replay a CUDA graph."""
        wp = self._wp
        key = (group, nstep)
        if key not in self._graphs:
            self._advance(group, nstep)
            with wp.ScopedCapture() as capture:
                self._advance(group, nstep)
            self._graphs[key] = capture.graph
            return
        wp.capture_launch(self._graphs[key])

    def forward(self, ids: np.ndarray | None = None, stage: Any = None) -> None:
        """No-op: only state fields are bound, and forward dynamics leave the state as it is."""

    def reset(self, ids: np.ndarray | None = None, keyframe: Any = None, stage: Any = None) -> None:
        """Simulations ``ids`` (None: all) back to their model's defaults (mj_resetData)."""
        if keyframe is not None:
            raise ValueError('backend "mujoco-warp": reset to keyframes is not supported')
        chosen = self._chosen(ids)
        self.state[chosen] = self._reset_state[chosen]

    def get_model(self, sim: int) -> mujoco.MjModel:
        """Simulation ``sim``'s model (the caller's own object)."""
        return self.models[sim]

    def get_data(self, sim: int, data: mujoco.MjData | None = None) -> mujoco.MjData:
        """Simulation ``sim``'s state in an MjData, with mj_forward's derived fields (MuJoCo's)."""
        model = self.models[sim]
        data = data if data is not None else mujoco.MjData(model)
        mujoco.mj_setState(model, data, self.state[sim], STATE_SPEC)
        mujoco.mj_forward(model, data)
        return data

    def _chosen(self, ids: np.ndarray | None) -> np.ndarray:
        chosen = np.zeros(self.nsim, dtype=bool)
        chosen[slice(None) if ids is None else np.asarray(ids)] = True
        return chosen


def _default_state(model: mujoco.MjModel) -> np.ndarray:
    """The mjSTATE_INTEGRATION row of mj_resetData's state of ``model``."""
    data = mujoco.MjData(model)
    state = np.empty(mujoco.mj_stateSize(model, STATE_SPEC))
    mujoco.mj_getState(model, data, state, STATE_SPEC)
    return state
