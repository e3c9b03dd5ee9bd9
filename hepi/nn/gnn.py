"""GNN and HeteroGNN baselines: non-equivariant message passing on relative positions.

    m_v = sum_{u in N(v)} MLP_msg([h_u, h_v, p_u - p_v]),   h_v <- h_v + MLP_upd([h_v, m_v])
over the same edges as HEPi: object-object (kNN or complete), actuator-actuator and
object-to-actuator (complete). GNN shares one message and one update network across edge and
node types (node type only as the one-hot scalar, features zero-padded to one layout);
HeteroGNN has its own embedding per node set, message network per edge type and update network
per node type. Positions enter through their first ``dim`` components, so neither is
rotation-equivariant.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from hepi.graph import Graph
from hepi.nn.heads import INIT_STD, ContextualStd, GaussianPolicy, mean_layer
from hepi.nn.inputs import check_graph, masked, obj_edges, planar
from hepi.nn.ponita import Neighbours, make_neighbours
from hepi.spec import TaskSpec


def _mlp(in_dim: int, hidden: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(in_dim, hidden), nn.GELU(), nn.Linear(hidden, hidden))


def aggregate(mlp: nn.Module, h_src: Tensor, h_dst: Tensor, nbr: Neighbours, dim: int) -> Tensor:
    """sum over valid slots of mlp([h_u, h_v, rel]): h_src [B, Ns, H], h_dst [B, Nd, H] -> [B, Nd, H]."""
    xs = nbr.gather(h_src).expand(*nbr.valid.shape, h_src.shape[-1])
    xd = h_dst[:, :, None].expand_as(xs)
    msg = mlp(torch.cat([xs, xd, nbr.rel[..., :dim]], dim=-1))
    return (msg * nbr.valid[..., None]).sum(dim=2)


class GNN(GaussianPolicy):
    """Message passing with shared (``hetero=False``) or per-type (``hetero=True``) weights."""

    def __init__(self, spec: TaskSpec, hidden: int = 64, k: int | None = None, num_layers: int = 2,
                 hetero: bool = False, init_std: float = INIT_STD, mean_init: float = 1.0):
        super().__init__(spec)
        if num_layers < 1:
            raise ValueError(f"num_layers: must be >= 1, got {num_layers}")
        self.k, self.hetero, self.num_layers = k, hetero, num_layers
        _, n_vec, dim = spec.action_shape
        in_obj = len(spec.obj_scalar) + dim * len(spec.obj_vec)
        in_act = len(spec.act_scalar) + dim * len(spec.act_vec)
        msg_in = 2 * hidden + dim
        if hetero:
            self.embed = nn.ModuleDict({"obj": nn.Linear(in_obj, hidden), "act": nn.Linear(in_act, hidden)})
        else:
            self.num_scalar = max(len(spec.obj_scalar), len(spec.act_scalar))
            self.num_vec = max(len(spec.obj_vec), len(spec.act_vec))
            self.embed = nn.Linear(self.num_scalar + dim * self.num_vec, hidden)

        def layer(last: bool) -> nn.ModuleDict:
            """Message and update networks of one step (hetero: only those whose output is used)."""
            if not hetero:
                return nn.ModuleDict({"msg": _mlp(msg_in, hidden), "upd": _mlp(2 * hidden, hidden)})
            nets = {"obj-act": _mlp(msg_in, hidden), "act": _mlp(2 * hidden, hidden)}
            if spec.num_act > 1:  # one actuator has no actuator neighbours
                nets["act-act"] = _mlp(msg_in, hidden)
            if not last:
                nets |= {"obj-obj": _mlp(msg_in, hidden), "obj": _mlp(2 * hidden, hidden)}
            return nn.ModuleDict(nets)

        self.layers = nn.ModuleList(layer(i == num_layers - 1) for i in range(num_layers))
        self.mean = mean_layer(hidden, n_vec * dim, mean_init)
        self.std = ContextualStd(hidden, n_vec, dim, init_std)

    def _inputs(self, scalar: Tensor, vec: Tensor, node_set: str) -> Tensor:
        dim = self.spec.dim
        if self.hetero:
            return self.embed[node_set](torch.cat([scalar, planar(vec, dim)], -1))
        pad_s = scalar.new_zeros(*scalar.shape[:2], self.num_scalar - scalar.shape[-1])
        pad_v = vec.new_zeros(*vec.shape[:2], self.num_vec - vec.shape[2], 3)
        return self.embed(torch.cat([scalar, pad_s, planar(torch.cat([vec, pad_v], 2), dim)], -1))

    def mean_std(self, graph: Graph) -> tuple[Tensor, Tensor]:
        """-> mean, std: [B, A, n_vec, dim] each."""
        check_graph(graph, self.spec, self.mean.weight)
        unit = self.spec.length_scale  # offsets in the task's length unit
        dim, obj, act = self.spec.dim, masked(graph.obj, unit), masked(graph.act, unit)
        h_obj, h_act = self._inputs(obj.scalar, obj.vec, "obj"), self._inputs(act.scalar, act.vec, "act")
        N = h_obj.shape[1]
        oo = make_neighbours(obj.pos, obj.mask, obj.pos, obj.mask, obj_edges(graph, self.k), 0)
        if self.hetero:
            aa = make_neighbours(act.pos, act.mask, act.pos, act.mask, None, 0)
            oa = make_neighbours(obj.pos, obj.mask, act.pos, act.mask, None)
        else:
            all_pos, all_mask = torch.cat([obj.pos, act.pos], 1), torch.cat([obj.mask, act.mask], 1)
            xa = make_neighbours(all_pos, all_mask, act.pos, act.mask, None, N)
        for i, net in enumerate(self.layers):
            last = i == self.num_layers - 1  # the last object update reaches no actuator
            if self.hetero:
                m_act = aggregate(net["obj-act"], h_obj, h_act, oa, dim)
                if "act-act" in net:
                    m_act = m_act + aggregate(net["act-act"], h_act, h_act, aa, dim)
                new_act = h_act + net["act"](torch.cat([h_act, m_act], -1))
                if not last:
                    m_obj = aggregate(net["obj-obj"], h_obj, h_obj, oo, dim)
                    h_obj = h_obj + net["obj"](torch.cat([h_obj, m_obj], -1))
            else:
                m_act = aggregate(net["msg"], torch.cat([h_obj, h_act], dim=1), h_act, xa, dim)
                new_act = h_act + net["upd"](torch.cat([h_act, m_act], -1))
                if not last:
                    m_obj = aggregate(net["msg"], h_obj, h_obj, oo, dim)
                    h_obj = h_obj + net["upd"](torch.cat([h_obj, m_obj], -1))
            h_act = new_act
        mean = self.mean(h_act).unflatten(-1, tuple(self.spec.action_shape[1:]))
        return mean, self.std(h_act)
