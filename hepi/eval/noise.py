"""Observation noise as in the paper's robustness study: Gaussian noise on the positions and the
velocities of the policy's nodes, each with its own std (m, m/s), before normalization and before
the object graph's kNN edges are built.

A node's position noise d moves everything measured from that position: its geometry ``pos``, its
``pos`` vector (+d) and its offsets to a target or initial point (``d_target``, ``d_initial``: -d).
Velocity noise adds to ``vel`` and ``obj_vel``. 2D tasks get no noise on z. kNN object edges
(``spec.obj_edges == "knn"``) are rebuilt from the noisy positions; fixed and complete edges stay.
"""

from __future__ import annotations

import torch

from hepi.graph import Graph, NodeSet, knn
from hepi.spec import TaskSpec

NOISE_KEYS = ("pos", "vel")
POSITION_SIGNS = {"pos": 1.0, "d_target": -1.0, "d_initial": -1.0}  # feature += sign * d
VELOCITIES = ("vel", "obj_vel")


def parse_noise(items: list[str]) -> dict[str, float]:
    """``["pos=0.01", "vel=0.05"]`` -> {"pos": 0.01, "vel": 0.05}; missing keys are 0.

    Raises ValueError naming the valid keys for an unknown key, a malformed item or a std < 0.
    """
    noise = dict.fromkeys(NOISE_KEYS, 0.0)
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or key not in NOISE_KEYS:
            raise ValueError(f"noise: expected KEY=STD with KEY one of {list(NOISE_KEYS)}, got {item!r}")
        try:
            std = float(value)
        except ValueError:
            raise ValueError(f"noise: the std of {key!r} must be a number, got {value!r}") from None
        if not std >= 0.0:
            raise ValueError(f"noise: the std of {key!r} must be >= 0 (m or m/s), got {std}")
        noise[key] = std
    return noise


def _perturb(nodes: NodeSet, names: tuple[str, ...], dim: int, pos_std: float, vel_std: float,
             generator: torch.Generator) -> NodeSet:
    B, N, V, _ = nodes.vec.shape
    real = nodes.mask[..., None].to(nodes.pos.dtype)  # [B, N, 1]
    d = pos_std * torch.randn(B, N, 3, generator=generator, dtype=nodes.pos.dtype) * real
    e = vel_std * torch.randn(B, N, 3, generator=generator, dtype=nodes.pos.dtype) * real
    if dim == 2:
        d[..., 2] = 0.0
        e[..., 2] = 0.0
    pos_sign = torch.tensor([POSITION_SIGNS.get(n, 0.0) for n in names], dtype=d.dtype)  # [V]
    vel_sign = torch.tensor([float(n in VELOCITIES) for n in names], dtype=d.dtype)
    vec = nodes.vec + pos_sign[:, None] * d[:, :, None] + vel_sign[:, None] * e[:, :, None]
    return NodeSet(nodes.pos + d, vec, nodes.scalar, nodes.mask)


def add_observation_noise(graph: Graph, spec: TaskSpec, pos_std: float, vel_std: float,
                          generator: torch.Generator) -> Graph:
    """The policy's node sets (obj, act) of ``graph`` with position / velocity noise; see the module."""
    if pos_std == 0.0 and vel_std == 0.0:
        return graph
    obj = _perturb(graph.obj, spec.obj_vec, spec.dim, pos_std, vel_std, generator)
    act = _perturb(graph.act, spec.act_vec, spec.dim, pos_std, vel_std, generator)
    edges = dict(graph.edges)
    if spec.obj_edges == "knn":
        edges["obj->obj"] = knn(obj.pos, obj.mask, spec.knn_k)
    return graph.replace(obj=obj, act=act, edges=edges)
