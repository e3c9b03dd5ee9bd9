"""The memory-lean autograd functions equal the plain compositions, in values and gradients."""

import copy
import math

import pytest
import torch
from torch.nn import functional as F

from hepi.nn import kernels
from hepi.nn.kernels import fibre_mix, gelu_mlp, spatial_conv

D64 = torch.float64
KEEP = (kernels.KEEP_BYTES, 0)  # intermediates kept from the forward pass, or recomputed in backward


def _grads(out, inputs, g):
    return torch.autograd.grad(out, inputs, g)


def _conv_modules(P: int, H: int, C: int) -> tuple[torch.nn.Sequential, torch.nn.Linear]:
    """A spatial convolution's basis embedding (Linear, GELU, Linear, GELU) and bias-free kernel, float64."""
    embed = torch.nn.Sequential(torch.nn.Linear(P, H), torch.nn.GELU(), torch.nn.Linear(H, H),
                                torch.nn.GELU())
    return embed.to(D64), torch.nn.Linear(H, C, bias=False).to(D64)


def _reference_conv(poly, embed, kernel, x, idx, valid):
    """Plain autograd: materialized basis, gathered senders, masked sum."""
    basis = embed(poly)
    k = kernel(basis)  # [B, Nd, K, O, C]
    if idx is None:
        xs = x[:, None]
    else:
        B, Nd, K = idx.shape
        src = idx.clamp(max=x.shape[1] - 1)
        xs = x[torch.arange(B)[:, None, None], src]  # advanced indexing, an independent gather
    return (k * xs * valid[..., None, None]).sum(2)


@pytest.mark.parametrize("keep", KEEP)
@pytest.mark.parametrize("complete", (False, True))
@pytest.mark.parametrize("block_rows", (1 << 19, 40))
def test_spatial_conv_matches_plain_autograd(complete, block_rows, keep, monkeypatch):
    monkeypatch.setattr(kernels, "BLOCK_ROWS", block_rows)  # 40 rows: many blocks of one graph
    monkeypatch.setattr(kernels, "KEEP_BYTES", keep)
    g = torch.Generator().manual_seed(0)
    B, Ns, K, O, P, H, C = 5, 7, 3, 4, 6, 8, 5
    embed, kernel = _conv_modules(P, H, C)
    x = torch.randn(B, Ns, O, C, generator=g, dtype=D64, requires_grad=True)
    if complete:
        idx, Nd, K = None, 2, Ns
        valid = (torch.rand(B, Nd, K, generator=g) > 0.3).to(D64)
    else:
        Nd = Ns
        idx = torch.randint(0, Ns, (B, Nd, K), generator=g)
        valid = (torch.rand(B, Nd, K, generator=g) > 0.3).to(D64)
        idx = torch.where(valid > 0, idx, Ns)  # invalid slots point at the zero row
    poly = torch.randn(B, Nd, K, O, P, generator=g, dtype=D64)
    params = [x, *embed.parameters(), kernel.weight]
    out = spatial_conv(poly, embed, kernel, x, idx, valid)
    ref = _reference_conv(poly, embed, kernel, x, idx, valid)
    torch.testing.assert_close(out, ref)
    grad = torch.randn(out.shape, generator=g, dtype=D64)
    for a, b in zip(_grads(out, params, grad), _grads(ref, params, grad), strict=True):
        torch.testing.assert_close(a, b)


@pytest.mark.parametrize("complete", (False, True))
def test_a_second_backward_recomputes_what_the_first_used_from_the_forward_pass(complete, monkeypatch):
    """retain_graph: the first backward reads the kept intermediates, the second recomputes them;
    both give the same gradients."""
    monkeypatch.setattr(kernels, "BLOCK_ROWS", 40)
    g = torch.Generator().manual_seed(5)
    B, Ns, K, O, P, H, C = 4, 6, 3, 4, 6, 8, 5
    embed, kernel = _conv_modules(P, H, C)
    x = torch.randn(B, Ns, O, C, generator=g, dtype=D64, requires_grad=True)
    valid = (torch.rand(B, 2 if complete else Ns, Ns if complete else K, generator=g) > 0.3).to(D64)
    idx = None if complete else torch.where(valid > 0, torch.randint(0, Ns, valid.shape, generator=g), Ns)
    poly = torch.randn(*valid.shape, O, P, generator=g, dtype=D64)
    params = [x, *embed.parameters(), kernel.weight]
    out = spatial_conv(poly, embed, kernel, x, idx, valid)
    assert len(out.grad_fn.kept) > 1  # several blocks kept
    grad = torch.randn(out.shape, generator=g, dtype=D64)
    first = torch.autograd.grad(out, params, grad, retain_graph=True)
    assert out.grad_fn.kept is None
    for a, b in zip(first, torch.autograd.grad(out, params, grad), strict=True):
        torch.testing.assert_close(a, b)


def test_fibre_mix_matches_einsum_and_gradcheck():
    g = torch.Generator().manual_seed(1)
    x = torch.randn(2, 3, 5, 4, generator=g, dtype=D64, requires_grad=True)
    k = torch.randn(5, 5, 4, generator=g, dtype=D64, requires_grad=True)
    bias = torch.randn(4, generator=g, dtype=D64, requires_grad=True)
    ref = torch.einsum("bnoc,poc->bnpc", x, k) / 5 + bias
    torch.testing.assert_close(fibre_mix(x, k, bias), ref)
    assert torch.autograd.gradcheck(fibre_mix, (x, k, bias))


@pytest.mark.parametrize("keep", KEEP)
@pytest.mark.parametrize("out_gelu", (False, True))
@pytest.mark.parametrize("block_rows", (1 << 19, 1))
def test_gelu_mlp_matches_the_sequential_and_gradcheck(out_gelu, block_rows, keep, monkeypatch):
    monkeypatch.setattr(kernels, "BLOCK_ROWS", block_rows)  # 1: blocks of 10 rows
    monkeypatch.setattr(kernels, "KEEP_BYTES", keep)
    g = torch.Generator().manual_seed(2)
    first, second = torch.nn.Linear(3, 6).to(D64), torch.nn.Linear(6, 2).to(D64)
    x = torch.randn(4, 7, 3, generator=g, dtype=D64, requires_grad=True)
    ref = second(F.gelu(first(x)))
    ref = F.gelu(ref) if out_gelu else ref
    torch.testing.assert_close(gelu_mlp(x, first, second, out_gelu), ref)
    params = (x, first.weight, first.bias, second.weight, second.bias)
    assert torch.autograd.gradcheck(lambda *a: kernels.GeluMLP.apply(*a, out_gelu), params)


def _rel(a: torch.Tensor, b: torch.Tensor) -> float:
    return ((a.double() - b.double()).norm() / b.double().norm()).item()


@pytest.mark.parametrize("complete", (False, True))
def test_bfloat16_spatial_conv_is_close_to_float64_and_keeps_float32_gradients(complete, monkeypatch):
    monkeypatch.setattr(kernels, "BLOCK_ROWS", 200)  # several blocks
    g = torch.Generator().manual_seed(3)
    B, Ns, K, O, P, H, C = 6, 9, 3, 8, 6, 32, 16
    embed = torch.nn.Sequential(torch.nn.Linear(P, H), torch.nn.GELU(), torch.nn.Linear(H, H),
                                torch.nn.GELU())
    kernel = torch.nn.Linear(H, C, bias=False)
    x = torch.randn(B, Ns, O, C, generator=g, requires_grad=True)
    valid = (torch.rand(B, Ns if not complete else 2, K if not complete else Ns, generator=g) > 0.3).float()
    idx = None if complete else torch.where(valid > 0, torch.randint(0, Ns, valid.shape, generator=g), Ns)
    poly = torch.randn(*valid.shape, O, P, generator=g)
    params = [x, *embed.parameters(), kernel.weight]
    out = spatial_conv(poly, embed, kernel, x, idx, valid, torch.bfloat16)
    assert out.dtype == torch.bfloat16
    grad = torch.randn(out.shape, generator=g)
    grads = _grads(out, params, grad.bfloat16())
    embed64, kernel64 = copy.deepcopy(embed).double(), copy.deepcopy(kernel).double()
    x64 = x.detach().double().requires_grad_()
    ref = _reference_conv(poly.double(), embed64, kernel64, x64, idx, valid.double())
    assert _rel(out, ref) < 2e-2
    ref_grads = _grads(ref, [x64, *embed64.parameters(), kernel64.weight], grad.double())
    for a, b in zip(grads, ref_grads, strict=True):
        assert a.dtype == torch.float32  # gradients in the parameters' and inputs' dtype
        assert _rel(a, b) < 3e-2


def test_bfloat16_gelu_mlp_and_fibre_mix_are_close_to_float64():
    g = torch.Generator().manual_seed(4)
    first, second = torch.nn.Linear(16, 64), torch.nn.Linear(64, 16)
    x = torch.randn(5, 7, 8, 16, generator=g, requires_grad=True)
    out = gelu_mlp(x, first, second, False, torch.bfloat16)
    (d_x,) = torch.autograd.grad(out.float().square().sum(), [x])
    first, second = copy.deepcopy(first).double(), copy.deepcopy(second).double()
    x64 = x.detach().double().requires_grad_()
    ref = second(F.gelu(first(x64)))
    (d_ref,) = torch.autograd.grad(ref.square().sum(), [x64])
    assert out.dtype == torch.bfloat16 and _rel(out, ref) < 2e-2
    assert d_x.dtype == torch.float32 and _rel(d_x, d_ref) < 3e-2
    # bfloat16 fibre mix: the dense block-diagonal GEMM path, values and all three gradients
    k = torch.randn(8, 8, 16, generator=g, requires_grad=True)
    bias = torch.randn(16, generator=g, requires_grad=True)
    mixed = fibre_mix(x, k, bias, torch.bfloat16)
    x64, k64, bias64 = (t.detach().double().requires_grad_() for t in (x, k, bias))
    ref = torch.einsum("bnoc,poc->bnpc", x64, k64) / 8 + bias64
    assert mixed.dtype == torch.bfloat16 and _rel(mixed, ref) < 2e-2
    grad = torch.randn(ref.shape, generator=g, dtype=D64)
    for a, b in zip(_grads(mixed, [x, k, bias], grad.bfloat16()), _grads(ref, [x64, k64, bias64], grad),
                    strict=True):
        assert a.dtype == torch.float32 and _rel(a, b) < 3e-2


def _knn_neighbourhood(B: int, N: int, K: int, g: torch.Generator):
    """Random 2D kNN neighbourhoods with padded nodes (receivers = senders), in float64."""
    from hepi.graph import knn
    from hepi.nn.ponita import make_neighbours

    pos = torch.randn(B, N, 3, generator=g, dtype=D64)
    pos[..., 2] = 0.0
    mask = torch.arange(N)[None] < torch.randint(2, N + 1, (B, 1), generator=g)
    return make_neighbours(pos, mask, pos, mask, knn(pos, mask, K), 0)


def _poly(nbr, grid):
    from hepi.nn.geometry import pair_invariants, polynomial_features

    return polynomial_features(pair_invariants(nbr.rel, grid.to(nbr.rel.dtype), 2), 2)


def test_circle_grids_of_even_size_hold_each_orientation_and_its_negation_exactly():
    from hepi.nn.geometry import antipodal, orientation_grid

    assert all(antipodal(orientation_grid("circle", n)) for n in (2, 4, 8, 16, 24))
    assert not antipodal(orientation_grid("circle", 7))
    assert not antipodal(orientation_grid("sphere", 16)) and not antipodal(orientation_grid("hemisphere", 16))


def test_reverse_pairs_map_every_edge_to_a_canonical_kernel_row_with_equal_invariants():
    from hepi.nn.geometry import orientation_grid, reverse_pairs

    g = torch.Generator().manual_seed(5)
    B, N, K, O = 7, 9, 3, 8
    nbr = _knn_neighbourhood(B, N, K, g)
    pairs = reverse_pairs(nbr.idx, nbr.valid, O)
    poly = _poly(nbr, orientation_grid("circle", O)).reshape(B * N * K * O, -1)
    valid = (nbr.valid > 0).reshape(-1)
    rows = pairs.rows.view(B * N * K, O)
    # the canonical rows' invariants, with row 0 as the invalid slots' zero row
    table = torch.cat([poly.new_zeros(1, poly.shape[1]),
                       poly.view(B * N * K, O, -1)[pairs.canon].reshape(-1, poly.shape[1])])
    assert torch.equal(table[rows[valid]].reshape(-1, poly.shape[1]),
                       poly.view(B * N * K, O, -1)[valid].reshape(-1, poly.shape[1]))
    assert (rows[~valid] < 0).all()
    # a pair of edges u -> v, v -> u counts once: canonical = valid - mutual / 2
    edges = {(b, v, u) for b, v, k in (nbr.valid > 0).nonzero().tolist() for u in [nbr.idx[b, v, k].item()]}
    mutual = sum((b, u, v) in edges for b, v, u in edges)
    assert mutual > 0 and len(pairs.canon) == valid.sum().item() - mutual // 2
    assert pairs.start[-1] == len(pairs.canon) and pairs.start == sorted(pairs.start)


@pytest.mark.parametrize("degree", (1, 2, 3))
def test_planar_frames_turn_edge_monomials_into_the_invariants_at_every_orientation(degree):
    from hepi.nn.geometry import orientation_grid, pair_invariants, planar_frames, polynomial_features

    g = torch.Generator().manual_seed(7)
    rel = torch.randn(4, 5, 3, generator=g, dtype=D64)
    rel[..., 2] = 0.0
    grid = orientation_grid("circle", 8).double()
    invariants = polynomial_features(pair_invariants(rel, grid, 2), degree)  # [4, 5, O, P]
    frames = planar_frames(grid, degree)
    assert frames.shape == (8, invariants.shape[-1], invariants.shape[-1])
    from_edges = torch.einsum("opq,bnq->bnop", frames, polynomial_features(rel[..., :2], degree))
    torch.testing.assert_close(from_edges, invariants, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("keep", KEEP)
@pytest.mark.parametrize("block_rows", (1 << 19, 40))
@pytest.mark.parametrize(("per_edge", "share"), ((False, True), (True, True), (True, False)))
def test_spatial_conv_with_reverse_pairs_matches_plain_autograd(block_rows, per_edge, share, keep,
                                                                monkeypatch):
    """Shared reverse kernels and/or the invariants per edge (frames) instead of per edge-orientation row."""
    from hepi.nn.geometry import orientation_grid, planar_frames, polynomial_features, reverse_pairs

    monkeypatch.setattr(kernels, "BLOCK_ROWS", block_rows)
    monkeypatch.setattr(kernels, "KEEP_BYTES", keep)
    g = torch.Generator().manual_seed(6)
    B, N, K, O, H, C = 6, 8, 3, 4, 8, 5
    nbr = _knn_neighbourhood(B, N, K, g)
    grid = orientation_grid("circle", O).double()
    poly = _poly(nbr, grid)
    frame = planar_frames(grid, 2) if per_edge else None
    rows = polynomial_features(nbr.rel[..., :2], 2)[..., None, :] if per_edge else poly
    embed, kernel = _conv_modules(poly.shape[-1], H, C)
    x = torch.randn(B, N, O, C, generator=g, dtype=D64, requires_grad=True)
    params = [x, *embed.parameters(), kernel.weight]
    pairs = reverse_pairs(nbr.idx, nbr.valid, O) if share else None
    assert not share or len(pairs.canon) < (nbr.valid > 0).sum()  # some kernels are shared
    out = spatial_conv(rows, embed, kernel, x, nbr.idx, nbr.valid, None, pairs, frame)
    ref = _reference_conv(poly, embed, kernel, x, nbr.idx, nbr.valid)
    torch.testing.assert_close(out, ref)
    grad = torch.randn(out.shape, generator=g, dtype=D64)
    for a, b in zip(_grads(out, params, grad), _grads(ref, params, grad), strict=True):
        torch.testing.assert_close(a, b)


def test_the_handed_invariant_is_kept_by_rotations_about_z_and_flips_under_a_mirror():
    """pair_invariants(handed=True) against a second formula: a3 = det[o, rel, z]."""
    from hepi.nn.geometry import orientation_grid, pair_invariants, resolve_handed

    g = torch.Generator().manual_seed(1)
    rel = torch.randn(6, 3, generator=g, dtype=D64)
    grid = orientation_grid("hemisphere", 8).double()
    a = pair_invariants(rel, grid, 3, handed=True)  # [6, O, 3]
    z = torch.tensor([0.0, 0.0, 1.0], dtype=D64).expand(6, 8, 3)
    det = torch.linalg.det(torch.stack([grid.expand(6, 8, 3), rel[:, None].expand(6, 8, 3), z], -1))
    torch.testing.assert_close(a[..., 2], det, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(a[..., :2], pair_invariants(rel, grid, 3), rtol=0, atol=0)
    c, s = math.cos(0.7), math.sin(0.7)
    Rz = torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=D64)
    torch.testing.assert_close(pair_invariants(rel @ Rz.T, grid @ Rz.T, 3, True), a, rtol=1e-12, atol=1e-12)
    M = torch.diag(torch.tensor([1.0, -1.0, 1.0], dtype=D64))
    mirrored = pair_invariants(rel @ M.T, grid @ M.T, 3, True)
    flipped = a * torch.tensor([1.0, 1.0, -1.0], dtype=D64)
    torch.testing.assert_close(mirrored, flipped, rtol=1e-12, atol=1e-12)
    assert resolve_handed("hemisphere", None) and not resolve_handed("sphere", None)
    with pytest.raises(ValueError, match="handed"):
        resolve_handed("sphere", True)


@pytest.mark.parametrize("kind", ("circle", "sphere", "hemisphere"))
def test_the_vector_readout_ignores_a_constant_over_the_grid_and_is_plain_on_zero_mean_grids(kind):
    """readout's v = mean_o (f(o) - mean f) o: a constant added to f changes nothing on any grid, and
    on the circle (whose orientations sum to zero) v equals the uncentred mean_o f(o) o."""
    from hepi.nn.geometry import orientation_grid
    from hepi.nn.ponita import readout

    grid = orientation_grid(kind, 8).double()
    f = torch.randn(2, 3, 8, 4, generator=torch.Generator().manual_seed(0), dtype=D64)
    c, v = readout(f, grid)
    c2, v2 = readout(f + 5.0, grid)
    torch.testing.assert_close(v2, v, rtol=0, atol=1e-12)
    torch.testing.assert_close(c2, c + 5.0, rtol=0, atol=1e-12)
    plain = torch.einsum("bnok,od->bnkd", f[..., 2:], grid) / 8
    if kind == "circle":
        torch.testing.assert_close(v, plain, rtol=0, atol=1e-12)
    if kind == "hemisphere":  # the constant part of f would have pointed up: mean o = (0, 0, 1/2)
        assert abs(float(grid[:, 2].mean()) - 0.5) < 1e-9
        assert (v - plain).abs().max() > 1e-3
