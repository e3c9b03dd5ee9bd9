"""PONITA's geometry: orientation grids, the invariants of edges and orientations, their
polynomial features, and the reverse edges that share a kernel.

Maths (Bekkers et al. 2024): for a sender u, receiver v and orientation o,
    a1 = (p_u - p_v) . o,   a2 = |(p_u - p_v) - a1 o| (3D) or the signed perpendicular part (2D),
    fibre invariant o . o'.
The layers that read them are in :mod:`hepi.nn.ponita`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

GRIDS = ("circle", "sphere", "hemisphere")
VERTICAL_GRIDS = ("hemisphere",)  # grids of the rotations about z only: a handed invariant is allowed
GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


def orientation_grid(kind: str, n: int) -> Tensor:
    """``n`` unit orientations [n, 3].

    circle: regular angles 2 pi i / n in the x-y plane (z = 0); sphere: Fibonacci lattice on S^2;
    hemisphere: Fibonacci lattice on the upper hemisphere (z > 0).
    """
    if kind not in GRIDS:
        raise ValueError(f"grid: unknown orientation grid {kind!r}; allowed: {', '.join(GRIDS)}")
    if n < 1:
        raise ValueError(f"ori_dim: must be a positive integer, got {n}")
    i = torch.arange(n, dtype=torch.float64)
    if kind == "circle":
        angle = 2.0 * math.pi * i / n
        grid = torch.stack([angle.cos(), angle.sin(), torch.zeros_like(angle)], dim=-1)
        if n % 2 == 0:  # o_{i + n/2} = -o_i exactly (reverse edges share kernels, see ReversePairs)
            grid[n // 2:] = -grid[: n // 2]
    else:
        z = 1.0 - (2.0 * i + 1.0) / n if kind == "sphere" else 1.0 - (i + 0.5) / n
        r = (1.0 - z**2).clamp_min(0.0).sqrt()
        phi = GOLDEN_ANGLE * i
        grid = torch.stack([r * phi.cos(), r * phi.sin(), z], dim=-1)
    return grid.float()


def resolve_handed(grid: str, handed: bool | None) -> bool:
    """A model's ``handed`` option (3D): None = on for the grids of rotations about z only."""
    if handed is None:
        return grid in VERTICAL_GRIDS
    if handed and grid not in VERTICAL_GRIDS + ("circle",):
        raise ValueError(f"handed: a handed invariant breaks the rotations of the {grid!r} grid; "
                         f"allowed on {', '.join(VERTICAL_GRIDS)} (or leave it None)")
    return handed


def pair_invariants(rel: Tensor, grid: Tensor, dim: int, handed: bool = False) -> Tensor:
    """Invariants of a relative position and each grid orientation.

    rel: [..., 3] (p_sender - p_receiver), grid: [O, 3] -> [..., O, 2] holding
    (a1, a2) = (rel . o, |rel - a1 o|) in 3D, or (rel . o, o x rel) (signed, z part) in 2D.
    ``handed`` (3D): a third invariant a3 = (o x rel) . z -> [..., O, 3]. It is invariant to the
    rotations about z only (the group of a hemisphere grid) and changes sign under a mirror image,
    which a1 and a2 do not tell apart: without it a policy cannot turn one way for a shape and the
    other way for its mirror image (a yaw rate about z is a pseudoscalar).
    """
    a1 = rel @ grid.T  # [..., O]
    invariants = [a1]
    if dim == 3:
        invariants.append((rel[..., None, :] - a1[..., None] * grid).norm(dim=-1))
    if dim == 2 or handed:  # (o x rel) . z
        invariants.append(rel[..., None, 1] * grid[:, 0] - rel[..., None, 0] * grid[:, 1])
    return torch.stack(invariants, dim=-1)


def planar_frames(grid: Tensor, degree: int) -> Tensor:
    """T [O, P, P] with polynomial_features(a(rel, o)) = T[o] @ polynomial_features(rel[:2]), in 2D.

    The invariants a = (rel . o, o x rel) = R_o rel are linear in rel (R_o = [[c, s], [-s, c]]), so
    the degree-k monomials of a are the k-fold Kronecker power of R_o applied to those of rel: T is
    block-diagonal. A first layer W1 at every orientation is then W1 T[o] on one row per edge.
    """
    O, (c, s) = grid.shape[0], (grid[:, 0], grid[:, 1])
    rot = torch.stack([torch.stack([c, s], -1), torch.stack([-s, c], -1)], -2)  # [O, 2, 2]
    blocks, cur = [rot], rot
    for _ in range(degree - 1):
        n, m = cur.shape[1:]
        cur = torch.einsum("oab,ocd->oacbd", cur, rot).reshape(O, 2 * n, 2 * m)
        blocks.append(cur)
    P = sum(b.shape[1] for b in blocks)
    frames, i = grid.new_zeros(O, P, P), 0
    for b in blocks:
        frames[:, i: i + b.shape[1], i: i + b.shape[1]] = b
        i += b.shape[1]
    return frames


def fibre_invariants(grid: Tensor) -> Tensor:
    """o . o' for every pair of grid orientations: [O, O, 1] (receiver orientation first)."""
    return (grid @ grid.T)[..., None]


def polynomial_features(x: Tensor, degree: int) -> Tensor:
    """All monomials of the last axis up to ``degree``: [..., n] -> [..., n + n^2 + ... + n^degree]."""
    feats, cur = [x], x
    for _ in range(degree - 1):
        cur = (cur[..., :, None] * x[..., None, :]).flatten(-2)
        feats.append(cur)
    return torch.cat(feats, dim=-1)


@dataclass
class ReversePairs:
    """Slots of an index neighbourhood (receivers = senders) that read their reverse edge's kernel.

    When the grid holds -o for every o (o_{i + O/2} = -o_i: even circle grids), the invariants of
    u -> v at orientation i + O/2 equal those of v -> u at i, in 2D and 3D alike ((-rel) . (-o) =
    rel . o). A mutual pair's spatial kernel is then evaluated once, at its canonical slot (the
    receiver with the smaller index), and read by the other slot shifted by O/2.

    canon: [U] long flat slots (b Nd K + v K + k) whose kernel is evaluated, increasing;
    rows:  [B Nd K O] long, for each edge-orientation row, 1 + the row of its kernel among the
           canonical rows (U O of them, graph-major), or a large negative number on invalid slots;
    start: [B + 1] ints, the first canonical slot of each graph (start[B] = U).
    """

    canon: Tensor
    rows: Tensor
    start: list[int]


def antipodal(grid: Tensor) -> bool:
    """Whether the grid [O, 3] is its own negation as o_{i + O/2} = -o_i (O even)."""
    O = grid.shape[0]
    return O % 2 == 0 and torch.equal(grid[O // 2:], -grid[: O // 2])


def reverse_pairs(idx: Tensor, valid: Tensor, O: int) -> ReversePairs:
    """The kernel sharing of a neighbourhood whose senders are its receivers; see ReversePairs.

    idx [B, N, K] long (invalid slots = N), valid [B, N, K] float 1/0, O even grid size.
    """
    B, N, K = idx.shape
    dev = idx.device
    ok = valid > 0
    u = idx.clamp(max=N - 1)
    back = idx.gather(1, u.reshape(B, N * K, 1).expand(B, N * K, K)).view(B, N, K, K)  # u's slots
    v = torch.arange(N, device=dev).view(1, N, 1)
    hit = (back == v[..., None]) & ok[..., None]  # [B, N, K, K']: u's slot k' holds v
    mutual = hit.any(-1)
    canonical = ok & (~mutual | (v < u))
    flat = canonical.reshape(-1)
    position = flat.cumsum(0) - 1  # index in canon of each canonical slot
    graph = torch.arange(B, device=dev).view(B, 1, 1)
    reverse = (graph * N + u) * K + hit.int().argmax(-1)  # flat slot of u -> v
    source = torch.where(canonical, position.view(B, N, K), position[reverse])
    shift = torch.where(canonical, 0, O // 2)
    orient = torch.arange(O, device=dev)
    rows = 1 + source[..., None] * O + (orient + shift[..., None]) % O  # [B, N, K, O]
    rows = torch.where(ok[..., None], rows, -(1 << 62))
    start = [0, *canonical.view(B, -1).sum(1).cumsum(0).tolist()]
    return ReversePairs(flat.nonzero().squeeze(1), rows.reshape(-1), start)
