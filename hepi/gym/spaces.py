"""Gymnasium spaces of a task and the conversion of its observations (a batched Graph) to them.

"dict" observations: {"obj" | "act" | "critic": {"pos" [N, 3], "vec" [N, V, 3], "scalar" [N, S]
float32, "mask" [N] bool}, "edges": {"obj->obj": [N, K] int64}} per env, node sets padded to the
task's fixed node counts (the graph's edge types that are None, i.e. complete, are left out).
"flat" observations: one float32 vector per env, the policy's node sets (obj, then act), each as
pos, vec, scalar, mask (0 / 1) flattened in that order: for MLP libraries.
Actions: a Box [-1, 1] of the task's action shape (A, n_vec, dim), or flattened for "flat".
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from hepi.graph import Graph
from hepi.spec import TaskSpec

OBS_MODES = ("dict", "flat")
NODE_SETS = ("obj", "act", "critic")
FLAT_SETS = ("obj", "act")  # what an MLP policy sees (the critic set is the critic's privilege)
FIELDS = ("pos", "vec", "scalar", "mask")


def check_obs_mode(obs_mode: str) -> None:
    if obs_mode not in OBS_MODES:
        raise ValueError(f"obs_mode {obs_mode!r} not valid; choose from {list(OBS_MODES)}")


def node_shapes(spec: TaskSpec, name: str) -> dict[str, tuple[int, ...]]:
    """Per-env shapes of one node set's fields."""
    n = getattr(spec, f"num_{name}")
    return {"pos": (n, 3), "vec": (n, len(getattr(spec, f"{name}_vec")), 3),
            "scalar": (n, len(getattr(spec, f"{name}_scalar"))), "mask": (n,)}


def edge_shapes(spec: TaskSpec) -> dict[str, tuple[int, int]]:
    """Per-env shapes of the edge index arrays a task's graph carries (obj->obj unless complete)."""
    return {} if spec.obj_edges == "complete" else {"obj->obj": (spec.num_obj, spec.knn_k)}


def flat_size(spec: TaskSpec) -> int:
    return sum(math.prod(s) for name in FLAT_SETS for s in node_shapes(spec, name).values())


def observation_space(spec: TaskSpec, obs_mode: str) -> spaces.Space:
    """One env's observation space."""
    if obs_mode == "flat":
        return spaces.Box(-np.inf, np.inf, (flat_size(spec),), np.float32)
    out = {}
    for name in NODE_SETS:
        shapes = node_shapes(spec, name)
        out[name] = spaces.Dict({f: spaces.Box(0, 1, s, bool) if f == "mask"
                                 else spaces.Box(-np.inf, np.inf, s, np.float32) for f, s in shapes.items()})
    edges = edge_shapes(spec)
    if edges:
        out["edges"] = spaces.Dict({k: spaces.Box(0, spec.num_obj - 1, shape, np.int64)
                                    for k, shape in edges.items()})
    return spaces.Dict(out)


def action_space(spec: TaskSpec, obs_mode: str) -> spaces.Box:
    """One env's action space: [-1, 1] (the task clamps to it)."""
    shape = (math.prod(spec.action_shape),) if obs_mode == "flat" else spec.action_shape
    return spaces.Box(-1.0, 1.0, shape, np.float32)


def to_numpy(graph: Graph, obs_mode: str) -> dict | np.ndarray:
    """A batched Graph -> the batched observation (new arrays: [B, ...] per field, or [B, D] flat)."""
    if obs_mode == "flat":
        B = graph.batch_size
        parts = [getattr(getattr(graph, n), f).numpy().reshape(B, -1) for n in FLAT_SETS for f in FIELDS]
        return np.concatenate(parts, axis=1, dtype=np.float32)  # (numpy: torch.cat is slower here)
    out = {n: {f: getattr(getattr(graph, n), f).numpy().copy() for f in FIELDS} for n in NODE_SETS}
    edges = {k: v.numpy().copy() for k, v in graph.edges.items() if v is not None}
    if edges:
        out["edges"] = edges
    return out


def unbatch(obs: dict | np.ndarray) -> dict | np.ndarray:
    """The first env's observation of a batched one (views into it)."""
    if isinstance(obs, dict):
        return {k: unbatch(v) for k, v in obs.items()}
    return obs[0]

