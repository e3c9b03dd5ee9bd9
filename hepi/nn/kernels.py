"""Memory-lean autograd functions for the hot path of the fibre-bundle convolution.

Plain autograd keeps every [B, Nd, K, O, C] intermediate of a convolution (the per-edge kernel,
the gathered sender features, activations) alive until the backward pass. These functions save
only their inputs and recompute the cheap intermediates in backward, in blocks of graphs, so the
largest temporaries are ``block`` graphs wide. Each matches the plain composition exactly
(tests/test_nn_kernels.py checks values and gradients against it).
"""

from __future__ import annotations

import torch
from torch import Tensor
from torch.autograd import Function
from torch.nn import functional as F

BLOCK_ROWS = 1 << 19  # edge-orientation rows per block (about 128 MiB of float32 at 64 channels)


def gather_rows(x: Tensor, idx: Tensor) -> Tensor:
    """Sender rows per slot: x [B, Ns, *F], idx [B, Nd, K] into x with a zero row at Ns -> [B, Nd, K, *F]."""
    B, Ns = x.shape[:2]
    Nd, K = idx.shape[1:]
    flat = torch.cat([x, x.new_zeros(B, 1, *x.shape[2:])], dim=1).reshape(B * (Ns + 1), -1)
    offset = torch.arange(B, device=idx.device)[:, None, None] * (Ns + 1)
    return flat.index_select(0, (idx + offset).reshape(-1)).view(B, Nd, K, *x.shape[2:])


def _scatter_rows(grad: Tensor, idx: Tensor, Ns: int) -> Tensor:
    """Adjoint of gather_rows: grad [B, Nd, K, O, C] -> [B, Ns, O, C]."""
    B = grad.shape[0]
    offset = torch.arange(B, device=idx.device)[:, None, None] * (Ns + 1)
    out = grad.new_zeros(B * (Ns + 1), grad.shape[3] * grad.shape[4])
    out.index_add_(0, (idx + offset).reshape(-1), grad.reshape(-1, out.shape[1]))
    return out.view(B, Ns + 1, *grad.shape[3:])[:, :Ns]


def _blocks(batch: int, rows_per_graph: int) -> list[slice]:
    size = max(1, BLOCK_ROWS // max(1, rows_per_graph))
    return [slice(i, min(i + size, batch)) for i in range(0, batch, size)]


class SpatialConv(Function):
    """Basis MLP, spatial kernel and message sum in one pass over blocks of graphs.

    msg[b, v, o, c] = sum_k kernel[b, v, k, o, c] * x_k[b, v, o, c] * valid[b, v, k], with
    kernel = gelu(W2 gelu(W1 poly + b1) + b2) @ Wk.T on each edge-orientation row.

    poly [B, Nd, K, O, P] polynomial invariants; w1 [H, P], b1 [H], w2 [D, H], b2 [D], wk [C, D];
    x [B, Ns, O, C]; idx [B, Nd, K] long indices into x (Ns = a zero row; ``valid`` None), or
    None = complete (K = Ns, ``valid`` [B, Nd, K] float). Saves only its inputs.
    """

    @staticmethod
    def forward(ctx, poly: Tensor, w1: Tensor, b1: Tensor, w2: Tensor, b2: Tensor, wk: Tensor, x: Tensor,
                idx: Tensor | None, valid: Tensor | None) -> Tensor:
        B, Nd, K, O, _ = poly.shape
        out = x.new_empty(B, Nd, O, x.shape[-1])
        for s in _blocks(B, Nd * K * O):
            basis = F.gelu(F.linear(F.gelu(F.linear(poly[s], w1, b1)), w2, b2))
            kernel = basis @ wk.T
            del basis
            if valid is not None:
                kernel.mul_(valid[s, :, :, None, None])
            xs = x[s, None] if idx is None else gather_rows(x[s], idx[s])
            torch.sum(kernel.mul_(xs), dim=2, out=out[s])
        ctx.save_for_backward(poly, w1, b1, w2, b2, wk, x, idx, valid)
        return out

    @staticmethod
    def backward(ctx, grad: Tensor):
        poly, w1, b1, w2, b2, wk, x, idx, valid = ctx.saved_tensors
        B, Nd, K, O, P = poly.shape
        C, Ns = wk.shape[0], x.shape[1]
        d_w1, d_b1, d_w2, d_b2, d_wk = (torch.zeros_like(t) for t in (w1, b1, w2, b2, wk))
        d_x = torch.zeros_like(x) if ctx.needs_input_grad[6] else None
        for s in _blocks(B, Nd * K * O):
            p = poly[s].reshape(-1, P)
            h1 = F.linear(p, w1, b1)
            a1 = F.gelu(h1)
            h2 = F.linear(a1, w2, b2)
            basis = F.gelu(h2)
            g = grad[s, :, None]  # [b, Nd, 1, O, C]
            gv = g if valid is None else g * valid[s, :, :, None, None]
            xs = x[s, None] if idx is None else gather_rows(x[s], idx[s])
            d_kernel = (xs * gv).reshape(-1, C)  # [rows, C]
            del xs
            d_wk += d_kernel.T @ basis
            d_basis = d_kernel @ wk
            del d_kernel
            if d_x is not None:
                d_xs = (basis @ wk.T).view(*gv.shape[:2], K, O, C).mul_(gv)
                d_x[s] = d_xs.sum(dim=1) if idx is None else _scatter_rows(d_xs, idx[s], Ns)
                del d_xs
            del basis
            d_h2 = torch.ops.aten.gelu_backward(d_basis, h2)
            del d_basis, h2
            d_w2 += d_h2.T @ a1
            d_b2 += d_h2.sum(0)
            d_h1 = torch.ops.aten.gelu_backward(d_h2 @ w2, h1)
            del d_h2, a1, h1
            d_w1 += d_h1.T @ p
            d_b1 += d_h1.sum(0)
        return None, d_w1, d_b1, d_w2, d_b2, d_wk, d_x, None, None


def _channels_first(x: Tensor) -> Tensor:
    """[B, N, O, C] -> contiguous [C, B N, O], in two copies (about twice as fast as one here)."""
    B, N, O, C = x.shape
    return x.transpose(2, 3).contiguous().permute(2, 0, 1, 3).reshape(C, B * N, O).contiguous()


class FibreMix(Function):
    """out[b, n, p, c] = 1/O sum_o kernel[p, o, c] x[b, n, o, c]: x [B, N, O, C], kernel [O, O, C].

    Batched matmuls over channels with every operand contiguous (torch's CPU bmm copies each
    batch matrix of a transposed operand, which costs more than the product here).
    """

    @staticmethod
    def forward(ctx, x: Tensor, kernel: Tensor) -> Tensor:
        B, N, O, C = x.shape
        xc = _channels_first(x)  # [C, BN, o]
        kt = kernel.permute(2, 1, 0) / O  # [C, o, p]
        ctx.save_for_backward(xc.transpose(1, 2).contiguous(), kt.transpose(1, 2).contiguous())
        ctx.shape = x.shape
        return torch.bmm(xc, kt.contiguous()).view(C, B, N, O).permute(1, 2, 3, 0).contiguous()

    @staticmethod
    def backward(ctx, grad: Tensor):
        xc_t, kt_t = ctx.saved_tensors  # [C, o, BN], [C, p, o]
        B, N, O, C = ctx.shape
        gc = _channels_first(grad)  # [C, BN, p]
        d_x = torch.bmm(gc, kt_t).view(C, B, N, O).permute(1, 2, 3, 0).contiguous()
        d_kernel = torch.bmm(xc_t, gc).permute(2, 1, 0) / O  # [p, o, C]
        return d_x, d_kernel


class GeluMLP(Function):
    """y = W2 gelu(W1 x + b1) + b2, then gelu(y) if ``out_gelu``; saves x and pre-activations only.

    Rows are processed in blocks, so the hidden activations exist only one block at a time.
    """

    @staticmethod
    def forward(ctx, x: Tensor, w1: Tensor, b1: Tensor, w2: Tensor, b2: Tensor, out_gelu: bool) -> Tensor:
        rows = x.reshape(-1, x.shape[-1])
        h1 = F.linear(rows, w1, b1)
        y = rows.new_empty(rows.shape[0], w2.shape[0])
        for s in _row_blocks(rows.shape[0], w1.shape[0]):
            torch.addmm(b2, F.gelu(h1[s]), w2.T, out=y[s])
        ctx.out_gelu = out_gelu
        ctx.save_for_backward(rows, w1, w2, h1, y if out_gelu else None)
        ctx.shape = x.shape
        out = F.gelu(y) if out_gelu else y
        return out.view(*x.shape[:-1], w2.shape[0])

    @staticmethod
    def backward(ctx, grad: Tensor):
        rows, w1, w2, h1, y = ctx.saved_tensors
        grad = grad.reshape(-1, grad.shape[-1])
        if ctx.out_gelu:
            grad = torch.ops.aten.gelu_backward(grad, y)
        d_w1, d_w2 = torch.zeros_like(w1), torch.zeros_like(w2)
        d_b1 = h1.new_zeros(w1.shape[0])
        d_x = torch.empty_like(rows) if ctx.needs_input_grad[0] else None
        for s in _row_blocks(rows.shape[0], w1.shape[0]):
            g2 = grad[s]
            d_w2 += g2.T @ F.gelu(h1[s])
            d_h1 = torch.ops.aten.gelu_backward(g2 @ w2, h1[s])
            d_w1 += d_h1.T @ rows[s]
            d_b1 += d_h1.sum(0)
            if d_x is not None:
                torch.mm(d_h1, w1, out=d_x[s])
        d_x = None if d_x is None else d_x.view(ctx.shape)
        return d_x, d_w1, d_b1, d_w2, grad.sum(0), None


def _row_blocks(num_rows: int, width: int) -> list[slice]:
    """Row blocks of about BLOCK_ROWS * 64 elements of a ``width``-wide activation."""
    size = max(1, BLOCK_ROWS * 64 // width)
    return [slice(i, min(i + size, num_rows)) for i in range(0, num_rows, size)]


def spatial_conv(poly: Tensor, embed: torch.nn.Sequential, kernel: torch.nn.Linear, x: Tensor,
                 idx: Tensor | None, valid: Tensor) -> Tensor:
    """See SpatialConv: ``embed`` = (Linear, GELU, Linear, GELU), ``kernel`` the bias-free Linear.

    ``valid`` is used only for complete neighbourhoods (idx None).
    """
    first, second = embed[0], embed[2]
    return SpatialConv.apply(poly, first.weight, first.bias, second.weight, second.bias, kernel.weight, x,
                             idx, valid if idx is None else None)


def fibre_mix(x: Tensor, kernel: Tensor) -> Tensor:
    """See FibreMix."""
    return FibreMix.apply(x, kernel)


def gelu_mlp(x: Tensor, first: torch.nn.Linear, second: torch.nn.Linear, out_gelu: bool) -> Tensor:
    """See GeluMLP: ``first`` and ``second`` are the two nn.Linear layers."""
    return GeluMLP.apply(x, first.weight, first.bias, second.weight, second.bias, out_gelu)
