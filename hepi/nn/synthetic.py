"""Synthetic task specs and random observation graphs, for tests and benchmarks of the networks.

The specs mirror the tasks' graph sizes (the real ones come from ``hepi.tasks.registry.spec``).
"""

from __future__ import annotations

from dataclasses import replace

import torch

from hepi.graph import Graph, NodeSet, knn
from hepi.spec import TaskSpec

TYPE = ("type_obj", "type_act")


def _spec(name: str, dim: int, grid: str, action_shape: tuple[int, int, int], num_obj: int,
          obj_vec: tuple[str, ...], act_vec: tuple[str, ...], act_scalar: tuple[str, ...] = (),
          obj_edges: str = "knn", num_critic: int | None = None) -> TaskSpec:
    critic_vec = tuple(dict.fromkeys(obj_vec + act_vec))
    return TaskSpec(
        name=name, dim=dim, grid=grid, action_shape=action_shape, num_obj=num_obj,
        num_act=action_shape[0], num_critic=num_critic or num_obj + action_shape[0],
        obj_vec=obj_vec, obj_scalar=TYPE, act_vec=act_vec, act_scalar=TYPE + act_scalar,
        critic_vec=critic_vec, critic_scalar=TYPE, obj_edges=obj_edges,
    )


SPECS: dict[str, TaskSpec] = {s.name: s for s in (
    _spec("rigid-sliding", 2, "circle", (1, 2, 2), 25, ("pos", "to_target"), ("pos", "vel"), ("yaw_rate",)),
    _spec("rigid-pushing", 2, "circle", (1, 1, 2), 25, ("pos", "to_target", "vel"), ("pos", "vel")),
    _spec("rigid-insertion", 3, "hemisphere", (1, 2, 3), 25, ("pos", "to_target"), ("pos", "vel"),
          ("yaw_rate",)),
    _spec("rigid-insertion-two-agents", 3, "hemisphere", (2, 1, 3), 25, ("pos", "to_target"), ("pos", "vel")),
    _spec("rope-closing", 2, "circle", (2, 1, 2), 40, ("pos", "vel", "to_target"), ("pos", "vel")),
    _spec("rope-shaping", 2, "circle", (2, 1, 2), 80, ("pos", "vel", "to_target"), ("pos", "vel")),
    _spec("cloth-hanging", 3, "sphere", (4, 1, 3), 10, ("pos", "vel", "to_hanger", "to_initial"),
          ("pos", "vel"), obj_edges="complete", num_critic=251),
)}


def high_res(spec: TaskSpec, num_obj: int = 2000) -> TaskSpec:
    """The spec with ``num_obj`` object nodes (high-resolution rigid objects)."""
    return replace(spec, num_obj=num_obj, num_critic=num_obj + spec.num_act)


def _nodes(B: int, N: int, V: int, S: int, dim: int, min_real: int, g: torch.Generator) -> NodeSet:
    pos = torch.randn(B, N, 3, generator=g)
    vec = torch.randn(B, N, V, 3, generator=g)
    if dim == 2:
        pos[..., 2] = 0.0
        vec[..., 2] = 0.0
    scalar = torch.randn(B, N, S, generator=g)
    real = torch.randint(min(min_real, N), N + 1, (B, 1), generator=g)
    mask = torch.arange(N)[None, :] < real
    return NodeSet(pos, vec, scalar, mask)


def random_graph(spec: TaskSpec, batch: int, seed: int = 0, min_real: int = 6,
                 num_obj: int | None = None) -> Graph:
    """A random Graph fitting ``spec``: Gaussian positions and features, random padding per sample.

    Each sample keeps between ``min_real`` and num_obj real object/critic nodes (all actuators real).
    Object edges: kNN with spec.knn_k, or None (complete) when spec.obj_edges == "complete".
    """
    g = torch.Generator().manual_seed(seed)
    N = num_obj or spec.num_obj
    obj = _nodes(batch, N, len(spec.obj_vec), len(spec.obj_scalar), spec.dim, min_real, g)
    act = _nodes(batch, spec.num_act, len(spec.act_vec), len(spec.act_scalar), spec.dim, spec.num_act, g)
    critic = _nodes(batch, spec.num_critic, len(spec.critic_vec), len(spec.critic_scalar), spec.dim,
                    min_real, g)
    edges = {
        "obj->obj": None if spec.obj_edges == "complete" else knn(obj.pos, obj.mask, spec.knn_k),
        "act->act": None,
        "obj->act": None,
    }
    return Graph(obj, act, critic, edges)
