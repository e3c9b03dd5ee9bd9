"""Checking an observation graph against a task spec, and the edge sets networks read from it."""

from __future__ import annotations

import torch
from torch import Tensor

from hepi.graph import Graph, NodeSet, knn
from hepi.spec import TaskSpec

NODE_SETS = ("obj", "act", "critic")


GRID_OF_DIM = {2: ("circle",), 3: ("sphere", "hemisphere")}


def check_spec(spec: TaskSpec) -> None:
    """Raise ValueError naming the field if a policy cannot serve ``spec``."""
    if spec.dim not in GRID_OF_DIM:
        raise ValueError(f"spec.dim: {spec.dim} is not supported; allowed: 2, 3")
    if spec.grid not in GRID_OF_DIM[spec.dim]:
        raise ValueError(f"spec.grid: {spec.grid!r} does not fit dim {spec.dim}; "
                         f"allowed: {GRID_OF_DIM[spec.dim]}")
    A, n_vec, dim = spec.action_shape
    if dim != spec.dim or A != spec.num_act or n_vec < 1:
        raise ValueError(f"spec.action_shape: {spec.action_shape} must be "
                         f"(num_act={spec.num_act}, n_vec >= 1, dim={spec.dim})")
    if spec.num_act < 1 or spec.num_obj < 1:
        raise ValueError(f"spec.num_act / spec.num_obj: policies need at least one actuator and one object "
                         f"node, got {spec.num_act} / {spec.num_obj}")


def check_graph(graph: Graph, spec: TaskSpec, like: Tensor,
                node_sets: tuple[str, ...] = ("obj", "act")) -> None:
    """Raise ValueError naming the field if ``graph`` does not fit ``spec`` or ``like``'s dtype/device.

    Checks, per node set: presence, pos [B, N, 3], vec [B, N, V, 3] with V = len(spec.<set>_vec),
    scalar [B, N, S] with S = len(spec.<set>_scalar), mask [B, N] bool, one batch size throughout,
    floating fields of ``like``'s dtype and every field on ``like``'s device.
    """
    if not isinstance(graph, Graph):
        raise ValueError(f"graph: expected a hepi.graph.Graph, got {type(graph).__name__}")
    batch = None
    for name in node_sets:
        nodes = getattr(graph, name, None)
        if not isinstance(nodes, NodeSet):
            raise ValueError(f"graph.{name}: missing node set (expected a NodeSet; node sets: {NODE_SETS})")
        num_vec, num_scalar = len(getattr(spec, f"{name}_vec")), len(getattr(spec, f"{name}_scalar"))
        for field, tensor in (("pos", nodes.pos), ("vec", nodes.vec), ("scalar", nodes.scalar),
                              ("mask", nodes.mask)):
            if not isinstance(tensor, Tensor):
                raise ValueError(f"graph.{name}.{field}: expected a torch.Tensor, "
                                 f"got {type(tensor).__name__}")
            if tensor.device != like.device:
                raise ValueError(f"graph.{name}.{field}: on device {tensor.device}, "
                                 f"the network is on {like.device}")
        B, N = nodes.mask.shape[:2] if nodes.mask.dim() == 2 else (None, None)
        expected = {
            "pos": (B, N, 3),
            "vec": (B, N, num_vec, 3),
            "scalar": (B, N, num_scalar),
            "mask": (B, N),
        }
        names = {"vec": f"{name}_vec={getattr(spec, f'{name}_vec')}",
                 "scalar": f"{name}_scalar={getattr(spec, f'{name}_scalar')}"}
        for field, shape in expected.items():
            tensor = getattr(nodes, field)
            if B is None or tuple(tensor.shape) != shape:
                hint = f" (task {spec.name!r}: {names[field]})" if field in names else ""
                raise ValueError(
                    f"graph.{name}.{field}: expected shape {_fmt(shape)}{hint}, got {list(tensor.shape)}"
                )
        if nodes.mask.dtype != torch.bool:
            raise ValueError(f"graph.{name}.mask: expected dtype torch.bool, got {nodes.mask.dtype}")
        for field in ("pos", "vec", "scalar"):
            dtype = getattr(nodes, field).dtype
            if dtype != like.dtype:
                raise ValueError(f"graph.{name}.{field}: dtype {dtype}, the network uses {like.dtype}")
        if batch is not None and B != batch:
            raise ValueError(f"graph.{name}: batch size {B} differs from graph.obj's {batch}")
        batch = B


def _fmt(shape: tuple) -> str:
    return "[" + ", ".join("B" if i == 0 else ("N" if i == 1 else str(s)) for i, s in enumerate(shape)) + "]"


def obj_edges(graph: Graph, k: int | None) -> Tensor | None:
    """Object-object sender indices [B, N, K], or None = complete graph.

    k None: take graph.edges["obj->obj"] (None there means complete); an int: rebuild the kNN graph
    from graph.obj.pos with that k.
    """
    if k is not None:
        if not isinstance(k, int) or k < 1:
            raise ValueError(f"k: expected None or a positive int, got {k!r}")
        return knn(graph.obj.pos, graph.obj.mask, k)
    if "obj->obj" not in graph.edges:
        raise ValueError('graph.edges["obj->obj"]: missing (give kNN indices [B, N, K], None = complete, '
                         "or pass the option k=int to rebuild kNN)")
    idx = graph.edges["obj->obj"]
    if idx is not None:
        B, N = graph.obj.mask.shape
        if idx.dim() != 3 or tuple(idx.shape[:2]) != (B, N) or idx.dtype != torch.long:
            raise ValueError(f'graph.edges["obj->obj"]: expected long [B, N, K] = [{B}, {N}, K], got '
                             f"{idx.dtype} {list(idx.shape)}")
        if idx.device != graph.obj.pos.device:
            raise ValueError(f'graph.edges["obj->obj"]: on device {idx.device}, '
                             f"positions on {graph.obj.pos.device}")
    return idx


def nearest_obj(graph: Graph, k: int) -> Tensor:
    """The k nearest object nodes of each actuator: [B, A, k] long (padded nodes last; masked later)."""
    dist = torch.cdist(graph.act.pos, graph.obj.pos).masked_fill(~graph.obj.mask[:, None, :], float("inf"))
    k_eff = min(k, dist.shape[-1])
    _, idx = dist.topk(k_eff, dim=-1, largest=False)
    return idx


def planar(vec: Tensor, dim: int) -> Tensor:
    """The first ``dim`` components of vector features, flattened: [B, N, V, 3] -> [B, N, V * dim]."""
    return vec[..., :dim].flatten(-2)


def masked(nodes: NodeSet, length_scale: float = 1.0) -> NodeSet:
    """The node set with padded entries of pos, vec and scalar zeroed (garbage there cannot leak),
    positions in units of ``length_scale`` (m; TaskSpec.length_scale for networks reading offsets)."""
    m = nodes.mask
    pos = nodes.pos if length_scale == 1.0 else nodes.pos / length_scale
    return NodeSet(
        pos=torch.where(m[..., None], pos, 0.0),
        vec=torch.where(m[..., None, None], nodes.vec, 0.0),
        scalar=torch.where(m[..., None], nodes.scalar, 0.0),
        mask=m,
    )
