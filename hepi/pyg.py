"""A batched :class:`~hepi.graph.Graph` as PyTorch Geometric's ``HeteroData``, and back.

``to_pyg(graph)`` keeps the real nodes only (padding dropped), concatenated over the batch:

* node types "obj", "act", "critic", each with ``pos`` [n, 3], ``vec`` [n, V, 3], ``scalar`` [n, S]
  (also as ``x``, the invariant input PyG models read), ``batch`` [n] (its sample), ``slot`` [n]
  (its index in the padded sample) and ``num_slots`` (N, the padded node count);
* edge types ("obj", "to", "obj"), ("act", "to", "act"), ("obj", "to", "act") with ``edge_index``
  [2, E] (row 0 senders, row 1 receivers, indices into the type's concatenated nodes), exactly the
  edges hepi's networks use (hepi.nn.ponita.make_neighbours): kNN / fixed indices (``slot`` [E],
  the edge's neighbour slot, and ``num_slots`` K kept for the way back) or complete (edges that are
  None in the Graph), padded nodes and self edges excluded;
* ``batch_size`` B.

``from_pyg(data)`` rebuilds the Graph: every real node, mask and edge as it was; padded slots
come back as zeros (networks never read them: hepi.nn.inputs.masked) and unused neighbour slots
point at the receiver itself (hepi's convention; graph.knn).
"""

from __future__ import annotations

import torch
from torch import Tensor
from torch_geometric.data import HeteroData

from hepi.graph import EDGE_TYPES, Graph, NodeSet, knn

NODE_TYPES = ("obj", "act", "critic")


def edge_type(key: str) -> tuple[str, str, str]:
    """hepi's edge key -> PyG's edge type: "obj->act" -> ("obj", "to", "act")."""
    src, dst = key.split("->")
    return src, "to", dst


def to_pyg(graph: Graph, k: int | None = None) -> HeteroData:
    """The graph as one batched HeteroData (module docstring). k: rebuild the object kNN with this
    k from the positions (a network's ``k`` option), None: the graph's own obj->obj edges."""
    data = HeteroData()
    data.batch_size = graph.batch_size
    for name in NODE_TYPES:
        nodes = getattr(graph, name)
        batch, slot = nodes.mask.nonzero(as_tuple=True)
        store = data[name]
        store.pos, store.vec = nodes.pos[batch, slot], nodes.vec[batch, slot]
        store.scalar = store.x = nodes.scalar[batch, slot]
        store.batch, store.slot, store.num_slots = batch, slot, nodes.num_nodes
    edges = dict(graph.edges)
    if k is not None:
        edges["obj->obj"] = knn(graph.obj.pos, graph.obj.mask, k)
    for key in EDGE_TYPES:
        src, _, dst = edge_type(key)
        store = data[src, "to", dst]
        idx = edges.get(key)
        masks = getattr(graph, src).mask, getattr(graph, dst).mask
        store.edge_index, slots = _edge_index(*masks, idx, src == dst)
        if idx is not None:
            store.slot, store.num_slots = slots, idx.shape[-1]
    return data


def from_pyg(data: HeteroData) -> Graph:
    """The Graph of a :func:`to_pyg` HeteroData (padded slots zero)."""
    B = int(data.batch_size)
    sets = {name: _nodes(data[name], B) for name in NODE_TYPES}
    edges = {}
    for key in EDGE_TYPES:
        src, _, dst = edge_type(key)
        store = data[src, "to", dst]
        edges[key] = None if "slot" not in store else _indices(store, data[src], data[dst], B, src == dst)
    return Graph(sets["obj"], sets["act"], sets["critic"], edges)


def _edge_index(mask_src: Tensor, mask_dst: Tensor, idx: Tensor | None, same: bool) -> tuple[Tensor, Tensor]:
    """edge_index [2, E] of the valid edges (make_neighbours' rule), and each edge's slot [E]."""
    B, Nd = mask_dst.shape
    gid_src = mask_src.flatten().cumsum(0).view(mask_src.shape) - 1  # node -> index among real nodes
    gid_dst = mask_dst.flatten().cumsum(0).view(B, Nd) - 1
    own = torch.arange(Nd, device=mask_dst.device)[None, :, None]
    if idx is None:
        K = mask_src.shape[1]
        valid = mask_dst[:, :, None] & mask_src[:, None, :]
        senders = torch.arange(K, device=mask_dst.device)[None, None, :].expand(B, Nd, K)
    else:
        K = idx.shape[-1]
        valid = mask_dst[:, :, None] & mask_src.gather(1, idx.reshape(B, -1)).view(B, Nd, K)
        senders = idx
    if same:
        valid = valid & (senders != own)
    b, d, s = valid.nonzero(as_tuple=True)
    src = senders[b, d, s]
    return torch.stack([gid_src[b, src], gid_dst[b, d]]), s


def _nodes(store, B: int) -> NodeSet:
    """A padded NodeSet from a node store."""
    N, batch, slot = int(store.num_slots), store.batch, store.slot

    def padded(x: Tensor) -> Tensor:
        out = x.new_zeros((B, N, *x.shape[1:]))
        out[batch, slot] = x
        return out

    mask = torch.zeros(B, N, dtype=torch.bool, device=batch.device)
    mask[batch, slot] = True
    return NodeSet(padded(store.pos), padded(store.vec), padded(store.scalar), mask)


def _indices(store, src, dst, B: int, same: bool) -> Tensor:
    """Neighbour indices [B, Nd, K] from an edge store; unused slots: the receiver (same node
    type) or node 0."""
    Nd, K = int(dst.num_slots), int(store.num_slots)
    device = dst.slot.device
    fill = torch.arange(Nd, device=device) if same else torch.zeros(Nd, dtype=torch.long, device=device)
    idx = fill[None, :, None].expand(B, Nd, K).clone()
    senders, receivers = store.edge_index
    idx[dst.batch[receivers], dst.slot[receivers], store.slot] = src.slot[senders]
    return idx
