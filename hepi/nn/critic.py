"""The DeepSets critic: V = MLP_outer(LayerNorm(sum over real nodes of MLP_inner(s_v)))."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from hepi.graph import Graph
from hepi.nn.inputs import check_graph, masked
from hepi.spec import TaskSpec


def invariant_features(scalar: Tensor, vec: Tensor, z: bool = False) -> Tensor:
    """Per-node rotation-invariant features: scalars and the Gram matrix of the vector features.

    scalar [B, N, S], vec [B, N, V, 3] -> [B, N, S + V (V + 1) / 2] (+ V with ``z``: the vectors'
    z components, invariant only to rotations about z).
    """
    V = vec.shape[2]
    gram = vec @ vec.transpose(-1, -2)  # [B, N, V, V]
    i, j = torch.triu_indices(V, V, device=vec.device)
    feats = [scalar, gram[..., i, j]]
    if z:
        feats.append(vec[..., 2])
    return torch.cat(feats, dim=-1)


class DeepSetsCritic(nn.Module):
    """Value of each graph from its critic node set: critic(graph) -> [B].

    Invariant to permutations of the nodes (sum pooling over real nodes), to translations (only
    vector features are read) and to rotations of the vector features (Gram-matrix inputs): SO(3)
    in 3D and SO(2) about z in 2D. ``z_features=True`` adds the vectors' z components (e.g. for
    gravity), which keeps invariance to rotations about z only.
    """

    def __init__(self, spec: TaskSpec, hidden: int = 64, z_features: bool = False):
        super().__init__()
        self.spec, self.z_features = spec, z_features
        V = len(spec.critic_vec)
        in_dim = len(spec.critic_scalar) + V * (V + 1) // 2 + (V if z_features else 0)
        self.inner = nn.Sequential(nn.Linear(in_dim, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU())
        self.norm = nn.LayerNorm(hidden)
        self.outer = nn.Sequential(nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(),
                                   nn.Linear(hidden, 1))

    def forward(self, graph: Graph) -> Tensor:
        """-> values [B]."""
        check_graph(graph, self.spec, self.norm.weight, node_sets=("critic",))
        nodes = masked(graph.critic)
        h = self.inner(invariant_features(nodes.scalar, nodes.vec, self.z_features))  # [B, N, H]
        pooled = torch.bmm(nodes.mask[:, None, :].to(h.dtype), h).squeeze(1)  # sum over real nodes [B, H]
        return self.outer(self.norm(pooled)).squeeze(-1)
