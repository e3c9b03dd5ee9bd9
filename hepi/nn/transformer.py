"""Transformer baseline: self-attention over all object and actuator nodes (no positional encoding).

Each node's input is its scalars and its vector features' first ``dim`` components, embedded per
node set; padded nodes are masked out of attention. Not rotation-equivariant.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from hepi.graph import Graph
from hepi.nn.heads import INIT_STD, ContextualStd, GaussianPolicy, mean_layer
from hepi.nn.inputs import check_graph, masked, planar
from hepi.spec import TaskSpec


class Transformer(GaussianPolicy):
    """num_layers encoder layers (hidden, heads, feed-forward widening * hidden, ReLU)."""

    def __init__(self, spec: TaskSpec, hidden: int = 64, num_layers: int = 2, heads: int = 2,
                 widening: int = 4, init_std: float = INIT_STD, mean_init: float = 1.0):
        super().__init__(spec)
        if hidden % heads:
            raise ValueError(f"heads: {heads} must divide the hidden size {hidden}")
        _, n_vec, dim = spec.action_shape
        self.embed_obj = nn.Linear(len(spec.obj_scalar) + dim * len(spec.obj_vec), hidden)
        self.embed_act = nn.Linear(len(spec.act_scalar) + dim * len(spec.act_vec), hidden)
        layer = nn.TransformerEncoderLayer(hidden, heads, widening * hidden, dropout=0.0, activation="relu",
                                           batch_first=True)
        self.encoder = nn.TransformerEncoder(layer, num_layers, enable_nested_tensor=False)
        self.mean = mean_layer(hidden, n_vec * dim, mean_init)
        self.std = ContextualStd(hidden, n_vec, dim, init_std)

    def mean_std(self, graph: Graph) -> tuple[Tensor, Tensor]:
        """-> mean, std: [B, A, n_vec, dim] each."""
        check_graph(graph, self.spec, self.mean.weight)
        dim = self.spec.dim
        obj, act = masked(graph.obj), masked(graph.act)
        tokens = torch.cat([
            self.embed_obj(torch.cat([obj.scalar, planar(obj.vec, dim)], -1)),
            self.embed_act(torch.cat([act.scalar, planar(act.vec, dim)], -1)),
        ], dim=1)
        padding = ~torch.cat([obj.mask, act.mask], dim=1)
        h_act = self.encoder(tokens, src_key_padding_mask=padding)[:, obj.mask.shape[1]:]  # [B, A, H]
        mean = self.mean(h_act).unflatten(-1, tuple(self.spec.action_shape[1:]))
        return mean, self.std(h_act)
