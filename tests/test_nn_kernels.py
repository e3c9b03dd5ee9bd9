"""The memory-lean autograd functions equal the plain compositions, in values and gradients."""

import pytest
import torch
from torch.nn import functional as F

from hepi.nn import kernels
from hepi.nn.kernels import fibre_mix, gelu_mlp, spatial_conv

D64 = torch.float64


def _grads(out, inputs, g):
    return torch.autograd.grad(out, inputs, g)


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


@pytest.mark.parametrize("complete", (False, True))
@pytest.mark.parametrize("block_rows", (1 << 19, 40))
def test_spatial_conv_matches_plain_autograd(complete, block_rows, monkeypatch):
    monkeypatch.setattr(kernels, "BLOCK_ROWS", block_rows)  # 40 rows: many blocks of one graph
    g = torch.Generator().manual_seed(0)
    B, Ns, K, O, P, H, C = 5, 7, 3, 4, 6, 8, 5
    embed = torch.nn.Sequential(torch.nn.Linear(P, H), torch.nn.GELU(), torch.nn.Linear(H, H),
                                torch.nn.GELU()).to(D64)
    kernel = torch.nn.Linear(H, C, bias=False).to(D64)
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


def test_fibre_mix_matches_einsum_and_gradcheck():
    g = torch.Generator().manual_seed(1)
    x = torch.randn(2, 3, 5, 4, generator=g, dtype=D64, requires_grad=True)
    k = torch.randn(5, 5, 4, generator=g, dtype=D64, requires_grad=True)
    ref = torch.einsum("bnoc,poc->bnpc", x, k) / 5
    torch.testing.assert_close(fibre_mix(x, k), ref)
    assert torch.autograd.gradcheck(fibre_mix, (x, k))


@pytest.mark.parametrize("out_gelu", (False, True))
@pytest.mark.parametrize("block_rows", (1 << 19, 1))
def test_gelu_mlp_matches_the_sequential_and_gradcheck(out_gelu, block_rows, monkeypatch):
    monkeypatch.setattr(kernels, "BLOCK_ROWS", block_rows)  # 1: blocks of 10 rows
    g = torch.Generator().manual_seed(2)
    first, second = torch.nn.Linear(3, 6).to(D64), torch.nn.Linear(6, 2).to(D64)
    x = torch.randn(4, 7, 3, generator=g, dtype=D64, requires_grad=True)
    ref = second(F.gelu(first(x)))
    ref = F.gelu(ref) if out_gelu else ref
    torch.testing.assert_close(gelu_mlp(x, first, second, out_gelu), ref)
    params = (x, first.weight, first.bias, second.weight, second.bias)
    assert torch.autograd.gradcheck(lambda *a: kernels.GeluMLP.apply(*a, out_gelu), params)
