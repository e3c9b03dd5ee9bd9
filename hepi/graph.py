"""The observation graph: one batched structure for every task.

Every task returns a :class:`Graph` with three node sets:

* ``obj``    - object nodes (keypoints, rope links, cloth particles near the hole),
* ``act``    - actuator nodes (grippers, rods),
* ``critic`` - the critic's node set (for most tasks obj and act together; all particles for cloth).

Each :class:`NodeSet` holds raw env-frame positions for geometry, vector features, scalar
features and a padding mask. Edges are given per type as neighbour indices or ``None``
(complete bipartite / complete graph between the two sets, padded nodes excluded by masks).
2D tasks carry ``z = 0`` in every position and vector.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace

import torch
from torch import Tensor

EDGE_TYPES = ("obj->obj", "act->act", "obj->act")
KNN_BLOCK = 1 << 18  # squared distances per block of knn (1 MiB of float32)
KNN_TREE_NODES = 256  # knn of CPU tensors with this many nodes per sample or more: a k-d tree
GROUP_OBJ_NODES = 256  # by_obj_count groups samples from this many object nodes (padded) on


@dataclass
class NodeSet:
    """A batched set of nodes.

    pos:    [B, N, 3] raw env-frame positions (m), used for geometry only.
    vec:    [B, N, V, 3] vector features (rotate with the scene, translation invariant).
    scalar: [B, N, S] scalar features (invariant), e.g. one-hot node type.
    mask:   [B, N] bool, True for real nodes, False for padding.
    """

    pos: Tensor
    vec: Tensor
    scalar: Tensor
    mask: Tensor

    @property
    def num_nodes(self) -> int:
        return self.pos.shape[1]

    def index(self, idx: Tensor | slice) -> NodeSet:
        """Select samples along the batch dimension."""
        return NodeSet(self.pos[idx], self.vec[idx], self.scalar[idx], self.mask[idx])


@dataclass
class Graph:
    """The observation of a batch of environments.

    edges["obj->obj"]: [B, N_obj, K] long, the K source object nodes of each object node
        (kNN, self excluded; rows of padded nodes point at themselves), or None = complete.
    edges["act->act"]: None (complete graph between actuators, self excluded).
    edges["obj->act"]: None (every real object node to every actuator), or [B, N_act, K]
        long indices of object nodes for local variants.
    """

    obj: NodeSet
    act: NodeSet
    critic: NodeSet
    edges: dict[str, Tensor | None] = field(default_factory=dict)

    @property
    def batch_size(self) -> int:
        return self.obj.pos.shape[0]

    def apply(self, fn: Callable[[Tensor], Tensor]) -> Graph:
        """The graph with ``fn`` applied to every tensor (edges that are None stay None)."""
        return Graph(
            obj=_nodes_apply(self.obj, fn),
            act=_nodes_apply(self.act, fn),
            critic=_nodes_apply(self.critic, fn),
            edges={k: (None if v is None else fn(v)) for k, v in self.edges.items()},
        )

    def tensors(self) -> list[Tensor]:
        """Every tensor of the graph in a fixed order (node sets, then edges that are not None)."""
        nodes = [getattr(n, f.name) for n in (self.obj, self.act, self.critic) for f in fields(NodeSet)]
        return nodes + [v for v in self.edges.values() if v is not None]

    def to(self, device: torch.device | str) -> Graph:
        """The graph on ``device``; CPU -> CUDA copies go through pinned memory, non-blocking."""
        return self.apply(_mover(torch.device(device)))

    def index(self, idx: Tensor | slice) -> Graph:
        """Select samples along the batch dimension (for minibatches)."""
        return Graph(
            obj=self.obj.index(idx),
            act=self.act.index(idx),
            critic=self.critic.index(idx),
            edges={k: (None if v is None else v[idx]) for k, v in self.edges.items()},
        )

    def replace(self, **changes) -> Graph:
        return replace(self, **changes)

    def to_pyg(self, k: int | None = None):
        """The graph as a batched ``torch_geometric.data.HeteroData`` (real nodes, the edges networks
        use; k: rebuild the object kNN with it). Needs torch-geometric; see hepi.pyg."""
        from hepi.pyg import to_pyg

        return to_pyg(self, k)

    @staticmethod
    def from_pyg(data) -> Graph:
        """The Graph of a :meth:`to_pyg` HeteroData (padded slots zero); see hepi.pyg."""
        from hepi.pyg import from_pyg

        return from_pyg(data)


def _mover(device: torch.device):
    """Tensor -> tensor on ``device``. To CUDA from the CPU: pinned, then an asynchronous copy (CUDA
    orders it before the kernels that read it on the same stream)."""
    if device.type != "cuda":
        return lambda t: t.to(device)
    return lambda t: t.pin_memory().to(device, non_blocking=True) if t.device.type == "cpu" else t.to(device)


def _nodes_apply(nodes: NodeSet, fn: Callable[[Tensor], Tensor]) -> NodeSet:
    return NodeSet(*(fn(getattr(nodes, f.name)) for f in fields(NodeSet)))


def stack_graphs(graphs: list[Graph]) -> Graph:
    """Concatenate graphs along the batch dimension (e.g. rollout steps -> one buffer)."""
    def cat_nodes(name: str) -> NodeSet:
        sets = [getattr(g, name) for g in graphs]
        return NodeSet(*(torch.cat([getattr(s, f.name) for s in sets]) for f in fields(NodeSet)))

    edges = {}
    for key, value in graphs[0].edges.items():
        edges[key] = None if value is None else torch.cat([g.edges[key] for g in graphs])
    return Graph(cat_nodes("obj"), cat_nodes("act"), cat_nodes("critic"), edges)


def by_obj_count(fn: Callable[[Graph], Tensor], graph: Graph, min_nodes: int | None = None) -> Tensor:
    """``fn(graph)`` [B, ...] computed per group of samples with one count of real object nodes, each
    group's object nodes cut to that count: the padding of the largest shape is not computed.

    Exact for any ``fn`` that ignores padded object nodes (every policy here masks them), when
    every sample's real object nodes come first (the tasks' layout); otherwise, and below
    ``min_nodes`` object nodes (default ``GROUP_OBJ_NODES``: where one call costs less than one
    per group), ``fn(graph)``. The loop runs over groups (the shapes of a batch), not samples.
    """
    mask = graph.obj.mask
    N = mask.shape[1]
    if N < (GROUP_OBJ_NODES if min_nodes is None else min_nodes):  # the common case: nothing to count
        return fn(graph)
    counts = mask.sum(1)  # [B]
    prefix = torch.arange(N, device=mask.device)[None, :] < counts[:, None]
    if not torch.equal(mask, prefix) or bool((counts == N).all()):
        return fn(graph)
    out = None
    for n in counts.unique().tolist():
        idx = (counts == n).nonzero().squeeze(1)
        edges = {k: None if v is None else v[idx] for k, v in graph.edges.items()}
        if edges.get("obj->obj") is not None:
            edges["obj->obj"] = edges["obj->obj"][:, :n]  # real rows: their neighbours are real, < n
        obj = _nodes_apply(graph.obj, lambda t, idx=idx, n=n: t[idx, :n])  # copies only the real nodes
        y = fn(Graph(obj, graph.act.index(idx), graph.critic.index(idx), edges))
        if out is None:
            out = y.new_empty(len(counts), *y.shape[1:])
        out[idx] = y
    return out


def knn(pos: Tensor, mask: Tensor, k: int) -> Tensor:
    """k nearest neighbours within each sample, self excluded, padded nodes never chosen.

    pos: [B, N, 3], mask: [B, N] bool -> [B, N, k] long. Rows of padded nodes (and surplus
    neighbours when a sample has fewer than k + 1 real nodes) point at the node itself.
    CPU tensors with at least ``KNN_TREE_NODES`` nodes per sample query a k-d tree
    (:func:`knn_tree`, O(N log N) per sample: the high-resolution keypoints of every noisy
    evaluation step), the rest compute distances in blocks (:func:`knn_blocks`).
    """
    if pos.device.type == "cpu" and pos.shape[1] >= KNN_TREE_NODES:
        return knn_tree(pos, mask, k)
    return knn_blocks(pos, mask, k)


def knn_blocks(pos: Tensor, mask: Tensor, k: int) -> Tensor:
    """:func:`knn` (the same contract) by squared distances (exact differences) in blocks of about
    ``KNN_BLOCK`` entries (whole samples, or rows of one sample when N is large): no [B, N, N]
    tensor is made. pos: [B, N, 3], mask: [B, N] bool -> [B, N, k] long.
    """
    B, N, _ = pos.shape
    k_eff = min(k, N - 1)
    node = torch.arange(N, device=pos.device)
    own = node[None, :, None].expand(B, N, k)
    if k_eff < 1:
        return own.clone()
    coords = pos.transpose(1, 2).contiguous()  # [B, 3, N]
    padding = torch.zeros(B, N, dtype=pos.dtype, device=pos.device).masked_fill_(~mask, float("inf"))
    d = pos.new_empty(B, N, k_eff)
    idx = torch.empty(B, N, k_eff, dtype=torch.long, device=pos.device)
    samples, rows = max(1, KNN_BLOCK // (N * N)), max(1, min(N, KNN_BLOCK // N))
    for b in range(0, B, samples):
        s = slice(b, b + samples)
        for i in range(0, N, rows):
            r = slice(i, i + rows)
            d2 = padding[s, None, :].repeat(1, min(N, i + rows) - i, 1)  # [b, r, N]: inf at padded senders
            for c in range(3):
                d2.add_((coords[s, c, r, None] - coords[s, c, None, :]).square_())
            d2.diagonal(offset=i, dim1=1, dim2=2).fill_(float("inf"))  # self
            dist, nearest = torch.topk(d2, k_eff, dim=-1, largest=False)
            d[s, r], idx[s, r] = dist, nearest
    idx = torch.where(torch.isinf(d) | ~mask[:, :, None], own[..., :k_eff], idx)
    return torch.cat([idx, own[..., k_eff:]], dim=-1) if k_eff < k else idx


def knn_tree(pos: Tensor, mask: Tensor, k: int) -> Tensor:
    """:func:`knn` (the same contract) by one k-d tree (scipy's cKDTree, float64) over every sample's
    real nodes, the samples set apart along a fourth axis by more than any distance within one, and
    queries bounded below that gap: no neighbour crosses samples, and none is padding.

    pos: [B, N, 3] (CPU), mask: [B, N] bool -> [B, N, k] long.
    """
    from scipy.spatial import cKDTree

    B, N, _ = pos.shape
    own = torch.arange(N)[None, :, None].expand(B, N, k).clone()
    sample, node = mask.nonzero(as_tuple=True)  # the real nodes, [M] each
    k_eff = min(k, N - 1)
    if len(node) < 2 or k_eff < 1:
        return own
    xyz = pos[sample, node].detach().double()  # [M, 3]
    gap = 2.0 * float((xyz.amax(0) - xyz.amin(0)).norm()) + 1.0  # > twice any distance in a sample
    points = torch.cat([xyz, gap * sample[:, None].double()], dim=1).numpy()  # [M, 4]
    _, j = cKDTree(points).query(points, k=k_eff + 1, distance_upper_bound=gap / 2,
                                 workers=torch.get_num_threads())
    j = torch.from_numpy(j.reshape(len(node), k_eff + 1))  # [M, k_eff + 1]; M where none is left
    # drop each query's own point (first if it is there: duplicates may sort before it)
    is_self = j == torch.arange(len(node))[:, None]
    keep = torch.sort(is_self.to(torch.uint8), dim=1, stable=True).indices[:, :k_eff]
    j = j.gather(1, keep)
    found = j < len(node)
    neighbour = torch.where(found, node[j.clamp(max=len(node) - 1)], node[:, None])  # [M, k_eff]
    own[sample, node, :k_eff] = neighbour
    return own
