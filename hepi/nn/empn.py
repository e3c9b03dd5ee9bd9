"""EMPN: one homogeneous PONITA network over the same edges as HEPi (the paper's baseline).

All nodes share one feature layout (scalars and vectors zero-padded to the longer of the object
and actuator lists, the one-hot node type first), one input embedding, one kernel and one set of
layer weights: node type is known only through the one-hot scalar. Edges: object-object (kNN or
complete), actuator-actuator (complete) and object-to-actuator (complete); every layer updates
every node, f_v <- f_v + phi(sum_u k(.) f_u). Output per actuator vector i: c_i * v_i.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from hepi.graph import Graph
from hepi.nn.geometry import orientation_grid, resolve_handed
from hepi.nn.heads import INIT_STD, ContextualStd, GaussianPolicy
from hepi.nn.inputs import check_graph, masked, obj_edges
from hepi.nn.ponita import ConvNeXtBlock, Kernel, lift, make_neighbours, readout
from hepi.spec import TaskSpec


def _pad_last(x: Tensor, size: int, dim: int = -1) -> Tensor:
    """Zero-pad axis ``dim`` of ``x`` to ``size``."""
    pad = list(x.shape)
    pad[dim] = size - x.shape[dim]
    return torch.cat([x, x.new_zeros(pad)], dim=dim)


class EMPN(GaussianPolicy):
    """Homogeneous equivariant message passing (num_layers steps); ``heads`` > 0: attention.

    precision: "float32" or "bfloat16" (mixed precision convolutions and MLPs, as in HEPi); handed:
    the signed invariant about z, as in HEPi.
    """

    def __init__(self, spec: TaskSpec, ori_dim: int = 16, hidden: int = 64, k: int | None = None,
                 num_layers: int = 2, widening: int = 4, degree: int = 2, heads: int = 0,
                 init_std: float = INIT_STD, precision: str = "float32", handed: bool | None = None):
        super().__init__(spec)
        if num_layers < 1:
            raise ValueError(f"num_layers: must be >= 1, got {num_layers}")
        self.k = k
        _, n_vec, dim = spec.action_shape
        self.register_buffer("grid", orientation_grid(spec.grid, ori_dim))
        self.num_scalar = max(len(spec.obj_scalar), len(spec.act_scalar))
        self.num_vec = max(len(spec.obj_vec), len(spec.act_vec))
        self.embed = nn.Linear(self.num_scalar + self.num_vec, hidden, bias=False)
        self.kernel = Kernel(spec.dim, degree, hidden, hidden, resolve_handed(spec.grid, handed))
        self.layers = nn.ModuleList(ConvNeXtBlock(hidden, hidden, widening, heads, precision)
                                    for _ in range(num_layers))
        self.readout = nn.Linear(hidden, 2 * n_vec)
        self.std = ContextualStd(hidden, n_vec, dim, init_std)

    def _embed(self, scalar: Tensor, vec: Tensor) -> Tensor:
        scalar, vec = _pad_last(scalar, self.num_scalar), _pad_last(vec, self.num_vec, dim=2)
        return self.embed(lift(scalar, vec, self.grid))

    def mean_std(self, graph: Graph) -> tuple[Tensor, Tensor]:
        """-> mean, std: [B, A, n_vec, dim] each."""
        check_graph(graph, self.spec, self.grid)
        unit = self.spec.length_scale  # offsets in the task's length unit
        grid, obj, act = self.grid, masked(graph.obj, unit), masked(graph.act, unit)
        f_obj, f_act = self._embed(obj.scalar, obj.vec), self._embed(act.scalar, act.vec)
        N = f_obj.shape[1]
        # receivers: objects (from objects), actuators (from all nodes, self excluded)
        to_obj = make_neighbours(obj.pos, obj.mask, obj.pos, obj.mask, obj_edges(graph, self.k), 0)
        all_pos, all_mask = torch.cat([obj.pos, act.pos], 1), torch.cat([obj.mask, act.mask], 1)
        to_act = make_neighbours(all_pos, all_mask, act.pos, act.mask, None, N)
        basis_obj, fibre = self.kernel(to_obj, grid)
        basis_act, _ = self.kernel(to_act, grid)
        for i, layer in enumerate(self.layers):
            f_all = torch.cat([f_obj, f_act], dim=1)
            if i < len(self.layers) - 1:  # the last layer's object update reaches no actuator
                f_obj = f_obj + layer(f_obj, to_obj, basis_obj, fibre, f_obj)
            f_act = f_act + layer(f_all, to_act, basis_act, fibre, f_act)
        c, v = readout(self.readout(f_act), grid)
        mean = (c[..., None] * v)[..., : self.spec.dim]
        return mean, self.std(f_act.mean(dim=2))
