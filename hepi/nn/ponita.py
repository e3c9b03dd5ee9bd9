"""PONITA layers: lifting onto position-orientation space, fibre-bundle convolutions, readout.

Features live on ``[B, N, O, C]``: batch, node, orientation (one per grid point), channel.
Neighbourhoods are dense: each receiver has ``K`` sender slots (kNN indices, or all senders for a
complete graph) with a validity mask, so every operation is a batched gather / broadcast / einsum.

The invariants of an edge and an orientation, and of two orientations, are in
:mod:`hepi.nn.geometry` (Bekkers et al. 2024). Their degree-``d`` polynomial basis is embedded by a
small MLP; the separable convolution applies a depthwise spatial kernel per orientation, then a
depthwise fibre kernel that mixes orientations (averaged over the grid).
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass

import torch
from torch import Tensor, nn

from hepi.nn.geometry import (
    ReversePairs,
    antipodal,
    fibre_invariants,
    pair_invariants,
    planar_frames,
    polynomial_features,
    reverse_pairs,
)
from hepi.nn.kernels import fibre_mix, gather_rows, gelu_mlp, spatial_conv

# precision option -> compute dtype of the convolutions and MLPs (None: the parameters' own dtype)
PRECISIONS: dict[str, torch.dtype | None] = {"float32": None, "bfloat16": torch.bfloat16}


def compute_dtype(precision: str) -> torch.dtype | None:
    """The compute dtype of a ``precision`` option: "float32" (None, the parameters' dtype) or "bfloat16".

    bfloat16 is mixed precision: GEMMs and activations in bfloat16, outputs, sums over blocks,
    weights and their gradients in float32 (see hepi/nn/kernels.py).
    """
    if precision not in PRECISIONS:
        raise ValueError(f"precision: unknown value {precision!r}; allowed: {', '.join(PRECISIONS)}")
    return PRECISIONS[precision]


class BasisEmbedding(nn.Module):
    """Polynomial features embedded by a 2-layer GELU MLP: [..., P] -> [..., basis_dim]."""

    def __init__(self, num_invariants: int, degree: int, hidden: int, basis_dim: int):
        super().__init__()
        self.degree = degree
        poly_dim = sum(num_invariants**d for d in range(1, degree + 1))
        self.mlp = nn.Sequential(
            nn.Linear(poly_dim, hidden), nn.GELU(), nn.Linear(hidden, basis_dim), nn.GELU()
        )

    def forward(self, poly: Tensor) -> Tensor:
        return gelu_mlp(poly, self.mlp[0], self.mlp[2], out_gelu=True)


@dataclass
class EdgeBasis:
    """The spatial basis of one neighbourhood, kept as polynomial invariants until a layer uses it.

    poly [B, Nd, K, O, P] the invariants' polynomial features at every orientation, or, with
    ``frame`` T [O, P, P] (2D), [B, Nd, K, 1, P] those of the relative position, one row per edge
    (T[o] @ poly gives orientation o; see planar_frames). ``embed`` the edge type's BasisEmbedding.
    Fused convolutions evaluate the embedding block by block; ``dense()`` materializes it
    [B, Nd, K, O, D] (attention layers). ``pairs``: reverse edges that share a kernel, or None.
    """

    poly: Tensor
    embed: BasisEmbedding
    pairs: ReversePairs | None = None
    frame: Tensor | None = None

    def invariants(self) -> Tensor:
        """Polynomial features of the invariants at every orientation: [B, Nd, K, O, P]."""
        if self.frame is None:
            return self.poly
        return torch.einsum("opq,bnkq->bnkop", self.frame, self.poly[..., 0, :])

    def dense(self) -> Tensor:
        return self.embed(self.invariants())


@dataclass
class Neighbours:
    """A dense neighbourhood of ``Nd`` receivers with ``K`` sender slots each.

    idx:   [B, Nd, K] long sender indices, invalid slots pointing at index Ns (a zero row appended
           by ``gather``), or None = every sender is in every receiver's slots (K = Ns, complete).
    valid: [B, Nd, K] float 1/0, whether the slot is a real edge.
    rel:   [B, Nd, K, 3] p_sender - p_receiver (finite everywhere, meaningless on invalid slots).
    same_nodes: whether the senders are the receivers (node i of both), so u -> v has a reverse.
    """

    idx: Tensor | None
    valid: Tensor
    rel: Tensor
    same_nodes: bool = False

    def gather(self, x: Tensor) -> Tensor:
        """Sender features per slot, zero on invalid slots of an index neighbourhood.

        x [B, Ns, *F] -> [B, Nd, K, *F]; complete: a broadcast view [B, 1, Ns, *F] (not masked).
        """
        return x[:, None] if self.idx is None else gather_rows(x, self.idx)


def make_neighbours(pos_src: Tensor, mask_src: Tensor, pos_dst: Tensor, mask_dst: Tensor,
                    idx: Tensor | None, self_offset: int | None = None) -> Neighbours:
    """Neighbourhood from indices (or None = complete), excluding padded nodes and self edges.

    pos_*: [B, N, 3], mask_*: [B, N] bool, idx: [B, Nd, K] long or None. ``self_offset``: when the
    receivers are also senders, receiver i is sender ``i + self_offset`` and that slot is dropped.
    """
    B, Nd = mask_dst.shape
    own = None if self_offset is None else torch.arange(Nd, device=mask_dst.device) + self_offset
    if idx is None:
        valid = mask_dst[:, :, None] & mask_src[:, None, :]
        if own is not None:
            valid = valid & (torch.arange(mask_src.shape[1], device=own.device)[None, :] != own[:, None])
        rel = pos_src[:, None, :, :] - pos_dst[:, :, None, :]
    else:
        K = idx.shape[-1]
        flat = idx.reshape(B, -1)
        valid = mask_dst[:, :, None] & mask_src.gather(1, flat).view(B, Nd, K)
        if own is not None:
            valid = valid & (idx != own[None, :, None])
        src_pos = pos_src.gather(1, flat[..., None].expand(B, flat.shape[1], 3)).view(B, Nd, K, 3)
        rel = src_pos - pos_dst[:, :, None, :]
        idx = torch.where(valid, idx, mask_src.shape[1])
    return Neighbours(idx, valid.to(pos_dst.dtype), rel, self_offset == 0)


class Kernel(nn.Module):
    """Spatial and fibre basis of one edge type; its MLP weights are shared by all layers using it."""

    def __init__(self, dim: int, degree: int, hidden: int, basis_dim: int, handed: bool = False):
        super().__init__()
        self.dim, self.handed = dim, handed and dim == 3  # handed: see geometry.pair_invariants
        self.spatial = BasisEmbedding(3 if self.handed else 2, degree, hidden, basis_dim)
        self.fibre = BasisEmbedding(1, degree, hidden, basis_dim)

    def forward(self, nbr: Neighbours, grid: Tensor) -> tuple[EdgeBasis, Tensor]:
        """-> spatial basis (as polynomial invariants), fibre basis [O, O, D]."""
        degree = self.spatial.degree
        if self.dim == 2:  # one row per edge; orientations through the first layer (planar_frames)
            frame = planar_frames(grid, degree)
            poly = polynomial_features(nbr.rel[..., :2], degree)[..., None, :]
        else:
            invariants = pair_invariants(nbr.rel, grid, self.dim, self.handed)
            frame, poly = None, polynomial_features(invariants, degree)
        fibre = self.fibre(polynomial_features(fibre_invariants(grid), degree))
        share = nbr.same_nodes and nbr.idx is not None and antipodal(grid)
        pairs = reverse_pairs(nbr.idx, nbr.valid, grid.shape[0]) if share else None
        return EdgeBasis(poly, self.spatial, pairs, frame), fibre


class FibreBundleConv(nn.Module):
    """Separable depthwise convolution on position-orientation space.

    out[v, o] = 1/O sum_o' Kf(o . o') * sum_u Ks(a(u, v, o')) * x[u, o'] + bias, channel-wise.
    With ``heads`` > 0 the sum over senders is an attention-weighted sum (GAT-style: per receiver,
    orientation and head, softmax over valid senders of LeakyReLU(q(x_v) + s(x_u) + e(basis))).
    ``compute``: the dtype of the work (None = the inputs'; see compute_dtype).
    """

    def __init__(self, channels: int, basis_dim: int, heads: int = 0, compute: torch.dtype | None = None):
        super().__init__()
        self.compute = compute
        self.kernel = nn.Linear(basis_dim, channels, bias=False)
        self.fibre_kernel = nn.Linear(basis_dim, channels, bias=False)
        self.bias = nn.Parameter(torch.zeros(channels))
        self.heads = heads
        if heads:
            if channels % heads:
                raise ValueError(f"heads: {heads} must divide the hidden size {channels}")
            self.att_dst = nn.Linear(channels, heads, bias=False)
            self.att_src = nn.Linear(channels, heads, bias=False)
            self.att_edge = nn.Linear(basis_dim, heads, bias=False)

    def forward(self, x_src: Tensor, nbr: Neighbours, basis: EdgeBasis, fibre_basis: Tensor,
                x_dst: Tensor | None = None) -> Tensor:
        """x_src [B, Ns, O, C], fibre_basis [O, O, D] -> [B, Nd, O, C] in the compute dtype.

        x_dst [B, Nd, O, C] is needed only for attention.
        """
        if self.heads:
            msg = self._attention_message(x_src, nbr, basis, x_dst)
        else:
            msg = spatial_conv(basis.poly, basis.embed.mlp, self.kernel, x_src, nbr.idx, nbr.valid,
                               self.compute, basis.pairs, basis.frame)
        return fibre_mix(msg, self.fibre_kernel(fibre_basis), self.bias, self.compute)

    def _attention_message(self, x_src: Tensor, nbr: Neighbours, basis: EdgeBasis, x_dst: Tensor) -> Tensor:
        """Attention-weighted message [B, Nd, O, C], plain autograd (autocast in ``compute``)."""
        # float32 (compute None) leaves the caller's autocast state as it is
        device = x_src.device.type
        with nullcontext() if self.compute is None else torch.autocast(device, dtype=self.compute):
            dense = basis.dense()
            kernel = self.kernel(dense)  # [B, Nd, K, O, C]
            if nbr.idx is None:  # index neighbourhoods gather zeros on invalid slots
                kernel = kernel * nbr.valid[..., None, None]
            xs = nbr.gather(x_src)
            msg = (kernel * self._attention(xs, nbr, dense, x_dst) * xs).sum(dim=2)
        return msg.to(self.compute or x_src.dtype)

    def _attention(self, xs: Tensor, nbr: Neighbours, basis: Tensor, x_dst: Tensor) -> Tensor:
        """Attention weights expanded to channels: [B, Nd, K, O, C]."""
        logits = self.att_src(xs) + self.att_dst(x_dst)[:, :, None] + self.att_edge(basis)
        logits = nn.functional.leaky_relu(logits, 0.2)  # [B, Nd, K, O, H]
        valid = nbr.valid[..., None, None] > 0
        logits = logits.masked_fill(~valid, float("-inf"))
        alpha = torch.softmax(logits, dim=2).nan_to_num(0.0) * valid  # receivers with no sender -> 0
        C = xs.shape[-1]
        return alpha.repeat_interleave(C // self.heads, dim=-1)


class ConvNeXtBlock(nn.Module):
    """Fibre-bundle convolution, LayerNorm, widened GELU MLP: returns the update (no residual).

    Callers add the residual once, as the HEPi update equations do. ``precision``: see
    compute_dtype (an unknown value is an error here, when the model is built).
    """

    def __init__(self, channels: int, basis_dim: int, widening: int, heads: int = 0,
                 precision: str = "float32"):
        super().__init__()
        self.compute = compute_dtype(precision)
        self.conv = FibreBundleConv(channels, basis_dim, heads, self.compute)
        self.norm = nn.LayerNorm(channels)
        self.mlp = nn.Sequential(
            nn.Linear(channels, widening * channels), nn.GELU(), nn.Linear(widening * channels, channels)
        )

    def forward(self, x_src: Tensor, nbr: Neighbours, basis: EdgeBasis, fibre_basis: Tensor,
                x_dst: Tensor | None = None) -> Tensor:
        h = self.norm(self.conv(x_src, nbr, basis, fibre_basis, x_dst))
        return gelu_mlp(h, self.mlp[0], self.mlp[2], out_gelu=False, compute=self.compute)


def lift(scalar: Tensor, vec: Tensor, grid: Tensor) -> Tensor:
    """Lift node features onto the grid: scalars repeated, vectors as v . o.

    scalar [B, N, S], vec [B, N, V, 3], grid [O, 3] -> [B, N, O, S + V].
    """
    proj = torch.einsum("bnvd,od->bnov", vec, grid)
    rep = scalar[:, :, None, :].expand(*scalar.shape[:2], grid.shape[0], scalar.shape[-1])
    return torch.cat([rep, proj], dim=-1)


def readout(features: Tensor, grid: Tensor) -> tuple[Tensor, Tensor]:
    """Invariant scalars and equivariant vectors from per-orientation outputs.

    features [B, N, O, 2 n] -> scalars c = mean_o f[:n] [B, N, n], vectors
    v = mean_o (f[n:](o) - mean_o' f[n:](o')) o [B, N, n, 3].
    The vector part is centred over the grid: on grids whose orientations average to zero (circle,
    sphere) that changes nothing, while on the upper hemisphere (mean o = (0, 0, 1/2)) it keeps any
    constant part of f, which carries no direction, from becoming a vertical output.
    """
    n = features.shape[-1] // 2
    scalars = features[..., :n].mean(dim=2)
    centred = features[..., n:] - features[..., n:].mean(dim=2, keepdim=True)
    vectors = torch.einsum("bnok,od->bnkd", centred, grid) / grid.shape[0]
    return scalars, vectors
