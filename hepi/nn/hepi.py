"""HEPi: the heterogeneous equivariant policy (section 3 of the paper, update equations).

    f_obj     <- f_obj + phi_obj(sum_{u in kNN(v)} k(.; theta_obj-obj) f_u)         (num_layers - 1 times)
    f_act_new  = f_act + phi_act-local(sum_{w in act, w != v} k(.; theta_act-act) f_w)
    f_act_fin  = f_act_new + phi_act-global(sum_{u in obj} k(.; theta_obj-act) f_u^obj)
Each phi is LayerNorm + widened GELU MLP (a ConvNeXt block); each edge type has its own kernels
and basis MLP; residuals are added once. Actuator output per vector i: c_i * v_i.

Options: ``heads`` > 0 makes every aggregation attention-weighted (HEPi+Attention);
``vn_k`` connects each actuator to its vn_k nearest object nodes only (MPNN + VN_local).
"""

from __future__ import annotations

from torch import Tensor, nn

from hepi.graph import Graph
from hepi.nn.geometry import orientation_grid, resolve_handed
from hepi.nn.heads import INIT_STD, ContextualStd, GaussianPolicy
from hepi.nn.inputs import check_graph, masked, nearest_obj, obj_edges
from hepi.nn.ponita import ConvNeXtBlock, Kernel, lift, make_neighbours, readout
from hepi.spec import TaskSpec


class HEPi(GaussianPolicy):
    """Heterogeneous equivariant policy over a Graph; see the module docstring.

    ori_dim: orientations in the grid; hidden: channels; k: kNN override (None = graph edges);
    num_layers: message-passing steps (num_layers - 1 object-object layers, then the actuator
    layer); widening: ConvNeXt factor; degree: polynomial basis degree; precision: "float32" or
    "bfloat16" (mixed precision convolutions and MLPs, see ponita.compute_dtype); handed (3D):
    the signed invariant (o x rel) . z in every kernel (geometry.pair_invariants; None = on for the
    hemisphere grid, whose rotations are about z only).
    """

    def __init__(self, spec: TaskSpec, ori_dim: int = 16, hidden: int = 64, k: int | None = None,
                 num_layers: int = 2, widening: int = 4, degree: int = 2, heads: int = 0,
                 vn_k: int | None = None, init_std: float = INIT_STD, precision: str = "float32",
                 handed: bool | None = None):
        super().__init__(spec)
        if num_layers < 1:
            raise ValueError(f"num_layers: must be >= 1, got {num_layers}")
        if vn_k is not None and vn_k < 1:
            raise ValueError(f"vn_k: must be a positive int, got {vn_k}")
        self.k, self.vn_k = k, vn_k
        _, n_vec, dim = spec.action_shape
        handed = resolve_handed(spec.grid, handed)
        self.register_buffer("grid", orientation_grid(spec.grid, ori_dim))

        def kernel() -> Kernel:
            return Kernel(spec.dim, degree, hidden, hidden, handed)

        def block(attention: bool = True) -> ConvNeXtBlock:
            return ConvNeXtBlock(hidden, hidden, widening, heads if attention else 0, precision)

        self.embed_obj = nn.Linear(len(spec.obj_scalar) + len(spec.obj_vec), hidden, bias=False)
        self.embed_act = nn.Linear(len(spec.act_scalar) + len(spec.act_vec), hidden, bias=False)
        self.obj_kernel = kernel() if num_layers > 1 else None
        self.obj_layers = nn.ModuleList(block() for _ in range(num_layers - 1))
        # one actuator has no actuator neighbours: the local update would only learn a constant
        self.act_kernel = kernel() if spec.num_act > 1 else None
        # with two actuators each has one neighbour: attention weights would be constant 1
        self.act_local = block(spec.num_act > 2) if spec.num_act > 1 else None
        self.global_kernel = kernel()
        self.act_global = block()
        self.readout = nn.Linear(hidden, 2 * n_vec)
        self.std = ContextualStd(hidden, n_vec, dim, init_std)

    def actuator_features(self, graph: Graph) -> Tensor:
        """Final actuator features on the grid: [B, A, O, hidden]."""
        check_graph(graph, self.spec, self.grid)
        unit = self.spec.length_scale  # offsets in the task's length unit
        grid, obj, act = self.grid, masked(graph.obj, unit), masked(graph.act, unit)
        f_obj = self.embed_obj(lift(obj.scalar, obj.vec, grid))
        f_act = self.embed_act(lift(act.scalar, act.vec, grid))
        if self.obj_kernel is not None:
            nbr = make_neighbours(obj.pos, obj.mask, obj.pos, obj.mask, obj_edges(graph, self.k), 0)
            basis, fibre = self.obj_kernel(nbr, grid)
            for layer in self.obj_layers:
                f_obj = f_obj + layer(f_obj, nbr, basis, fibre, f_obj)
        f_new = f_act
        if self.act_local is not None:
            nbr = make_neighbours(act.pos, act.mask, act.pos, act.mask, None, 0)
            basis, fibre = self.act_kernel(nbr, grid)
            f_new = f_act + self.act_local(f_act, nbr, basis, fibre, f_act)
        idx = None if self.vn_k is None else nearest_obj(graph, self.vn_k)
        nbr = make_neighbours(obj.pos, obj.mask, act.pos, act.mask, idx)
        basis, fibre = self.global_kernel(nbr, grid)
        return f_new + self.act_global(f_obj, nbr, basis, fibre, f_act)

    def mean_std(self, graph: Graph) -> tuple[Tensor, Tensor]:
        """-> mean, std: [B, A, n_vec, dim] each."""
        f_act = self.actuator_features(graph)
        c, v = readout(self.readout(f_act), self.grid)
        mean = (c[..., None] * v)[..., : self.spec.dim]
        return mean, self.std(f_act.mean(dim=2))

