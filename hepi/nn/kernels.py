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
from torch.profiler import record_function

# Edge-orientation rows per block. One thread: cache-sized blocks (2 MiB of float32 at 64 channels)
# are fastest. Several threads: every op is a parallel region whose barrier costs a scheduler slice
# when the cores are oversubscribed, so fewer, larger blocks win (docs/RESULTS.md, Networks).
BLOCK_ROWS = 1 << 17
SERIAL_BLOCK_ROWS = 1 << 13
# Every block writes into buffers allocated once per call (``out=`` / in-place ops): fresh large
# temporaries cost more in page faults than the arithmetic on them (glibc returns them to the OS).


def gather_rows(x: Tensor, idx: Tensor) -> Tensor:
    """Sender rows per slot: x [B, Ns, *F], idx [B, Nd, K] into x with a zero row at Ns -> [B, Nd, K, *F]."""
    B, Ns = x.shape[:2]
    Nd, K = idx.shape[1:]
    return _padded_rows(x).index_select(0, _flat_index(idx, Ns)).view(B, Nd, K, *x.shape[2:])


def _padded_rows(x: Tensor) -> Tensor:
    """x [B, Ns, *F] with a zero row appended per graph, as rows [B (Ns + 1), prod F]."""
    B = x.shape[0]
    return torch.cat([x, x.new_zeros(B, 1, *x.shape[2:])], dim=1).reshape(B * (x.shape[1] + 1), -1)


def _flat_index(idx: Tensor, Ns: int) -> Tensor:
    """Row indices into _padded_rows: idx [B, Nd, K] -> [B Nd K]."""
    offset = torch.arange(idx.shape[0], device=idx.device)[:, None, None] * (Ns + 1)
    return (idx + offset).reshape(-1)


def _block_rows() -> int:
    return min(BLOCK_ROWS, SERIAL_BLOCK_ROWS) if torch.get_num_threads() == 1 else BLOCK_ROWS


def _blocks(batch: int, rows_per_graph: int) -> list[slice]:
    size = max(1, _block_rows() // max(1, rows_per_graph))
    return [slice(i, min(i + size, batch)) for i in range(0, batch, size)]


def _gelu(x: Tensor, out: Tensor) -> Tensor:
    return torch._C._nn.gelu(x, out=out)


def _gelu_backward(grad: Tensor, pre: Tensor, out: Tensor) -> Tensor:
    return torch.ops.aten.gelu_backward.grad_input(grad, pre, grad_input=out)


class _Workspace:
    """Reusable [rows, width] buffers for the blocks of one call: ``take(name, rows, width)``."""

    def __init__(self, like: Tensor, rows: int):
        self.like, self.rows, self.buffers = like, rows, {}

    def take(self, name: str, rows: int, width: int) -> Tensor:
        buf = self.buffers.get(name)
        if buf is None or buf.shape[1] != width:
            buf = self.buffers[name] = self.like.new_empty(self.rows, width)
        return buf[:rows]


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
        B, Nd, K, O, P = poly.shape
        C, Ns = x.shape[-1], x.shape[1]
        out = x.new_empty(B, Nd, O, C)
        blocks = _blocks(B, Nd * K * O)
        ws = _Workspace(x, (blocks[0].stop - blocks[0].start) * Nd * K * O)
        x_rows = None if idx is None else _padded_rows(x)
        for s in blocks:
            n = s.stop - s.start
            rows = n * Nd * K * O
            basis = _SpatialBasis.forward(ws, poly[s].reshape(rows, P), w1, b1, w2, b2)
            with record_function("kernel_projection"):
                kernel = torch.mm(basis, wk.T, out=ws.take("kernel", rows, C)).view(n, Nd, K, O, C)
            with record_function("spatial_aggregation"):
                if idx is None:
                    kernel.mul_(valid[s, :, :, None, None]).mul_(x[s, None])
                else:
                    xs = torch.index_select(x_rows, 0, _flat_index(idx[s], Ns) + s.start * (Ns + 1),
                                            out=ws.take("xs", n * Nd * K, O * C))
                    kernel.mul_(xs.view(n, Nd, K, O, C))
                torch.sum(kernel, dim=2, out=out[s])
        ctx.save_for_backward(poly, w1, b1, w2, b2, wk, x, idx, valid)
        return out

    @staticmethod
    def backward(ctx, grad: Tensor):
        poly, w1, b1, w2, b2, wk, x, idx, valid = ctx.saved_tensors
        B, Nd, K, O, P = poly.shape
        D, C, Ns = w2.shape[0], wk.shape[0], x.shape[1]
        d_w1, d_b1, d_w2, d_b2, d_wk = (torch.zeros_like(t) for t in (w1, b1, w2, b2, wk))
        need_x = ctx.needs_input_grad[6]
        blocks = _blocks(B, Nd * K * O)
        ws = _Workspace(x, (blocks[0].stop - blocks[0].start) * Nd * K * O)
        x_rows = None if idx is None else _padded_rows(x)
        d_x_rows = x.new_zeros(B * (Ns + 1), O * C) if need_x and idx is not None else None
        d_x = torch.zeros_like(x) if need_x and idx is None else None
        grad = grad.contiguous()
        for s in blocks:
            n = s.stop - s.start
            rows = n * Nd * K * O
            p = poly[s].reshape(rows, P)
            basis = _SpatialBasis.forward(ws, p, w1, b1, w2, b2)
            g = grad[s, :, None]  # [n, Nd, 1, O, C]
            with record_function("spatial_aggregation"):
                gv = g if idx is not None else g * valid[s, :, :, None, None]
                if idx is None:
                    d_kernel = torch.mul(x[s, None], gv, out=ws.take("xs", rows, C).view(n, Nd, K, O, C))
                else:
                    flat = _flat_index(idx[s], Ns) + s.start * (Ns + 1)
                    xs = torch.index_select(x_rows, 0, flat, out=ws.take("xs", n * Nd * K, O * C))
                    d_kernel = xs.view(n, Nd, K, O, C).mul_(gv)
                d_kernel = d_kernel.view(rows, C)
            with record_function("kernel_projection"):
                d_wk.addmm_(d_kernel.T, basis)
                d_basis = torch.mm(d_kernel, wk, out=ws.take("d_basis", rows, D))
                d_xs = torch.mm(basis, wk.T, out=ws.take("kernel", rows, C)) if need_x else None
            if need_x:
                with record_function("spatial_aggregation"):
                    d_xs = d_xs.view(n, Nd, K, O, C).mul_(gv)
                    if idx is None:
                        torch.sum(d_xs, dim=1, out=d_x[s])
                    else:
                        d_x_rows.index_add_(0, flat, d_xs.view(n * Nd * K, O * C))
            _SpatialBasis.backward(ws, p, d_basis, w2, (d_w1, d_b1, d_w2, d_b2))
        if d_x_rows is not None:
            d_x = d_x_rows.view(B, Ns + 1, O, C)[:, :Ns]
        return None, d_w1, d_b1, d_w2, d_b2, d_wk, d_x, None, None


class _SpatialBasis:
    """The basis MLP gelu(W2 gelu(W1 p + b1) + b2) on one block of rows, in workspace buffers."""

    @staticmethod
    @record_function("basis_mlp")
    def forward(ws: _Workspace, p: Tensor, w1: Tensor, b1: Tensor, w2: Tensor, b2: Tensor) -> Tensor:
        rows = p.shape[0]
        h1 = torch.addmm(b1, p, w1.T, out=ws.take("h1", rows, w1.shape[0]))
        a1 = _gelu(h1, ws.take("a1", rows, w1.shape[0]))
        h2 = torch.addmm(b2, a1, w2.T, out=ws.take("h2", rows, w2.shape[0]))
        return _gelu(h2, ws.take("basis", rows, w2.shape[0]))

    @staticmethod
    @record_function("basis_mlp")
    def backward(ws: _Workspace, p: Tensor, d_basis: Tensor, w2: Tensor, grads: tuple) -> None:
        """Accumulate the weight gradients of the block last run by ``forward`` (its buffers)."""
        d_w1, d_b1, d_w2, d_b2 = grads
        rows = p.shape[0]
        h1, a1, h2 = ws.take("h1", rows, w2.shape[1]), ws.take("a1", rows, w2.shape[1]), \
            ws.take("h2", rows, w2.shape[0])
        d_h2 = _gelu_backward(d_basis, h2, ws.take("basis", rows, w2.shape[0]))
        d_w2.addmm_(d_h2.T, a1)
        d_b2 += d_h2.sum(0)
        d_h1 = _gelu_backward(torch.mm(d_h2, w2, out=ws.take("d_a1", rows, w2.shape[1])), h1, a1)
        d_w1.addmm_(d_h1.T, p)
        d_b1 += d_h1.sum(0)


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
        h1 = rows.new_empty(rows.shape[0], w1.shape[0])
        y = rows.new_empty(rows.shape[0], w2.shape[0])
        blocks = _row_blocks(rows.shape[0], w1.shape[0])
        ws = _Workspace(x, blocks[0].stop - blocks[0].start)
        for s in blocks:
            torch.addmm(b1, rows[s], w1.T, out=h1[s])
            torch.addmm(b2, _gelu(h1[s], ws.take("a1", s.stop - s.start, w1.shape[0])), w2.T, out=y[s])
        ctx.out_gelu = out_gelu
        ctx.save_for_backward(rows, w1, w2, h1, y if out_gelu else None)
        ctx.shape = x.shape
        out = F.gelu(y) if out_gelu else y
        return out.view(*x.shape[:-1], w2.shape[0])

    @staticmethod
    def backward(ctx, grad: Tensor):
        rows, w1, w2, h1, y = ctx.saved_tensors
        H, D = w1.shape[0], w2.shape[0]
        grad = grad.reshape(-1, grad.shape[-1])
        d_w1, d_w2 = torch.zeros_like(w1), torch.zeros_like(w2)
        d_b1, d_b2 = h1.new_zeros(H), h1.new_zeros(D)
        d_x = torch.empty_like(rows) if ctx.needs_input_grad[0] else None
        blocks = _row_blocks(rows.shape[0], H)
        ws = _Workspace(rows, blocks[0].stop - blocks[0].start)
        for s in blocks:
            n = s.stop - s.start
            g2 = _gelu_backward(grad[s], y[s], ws.take("g2", n, D)) if ctx.out_gelu else grad[s]
            d_b2 += g2.sum(0)
            a1 = _gelu(h1[s], ws.take("a1", n, H))
            d_w2.addmm_(g2.T, a1)
            d_h1 = _gelu_backward(torch.mm(g2, w2, out=ws.take("d_a1", n, H)), h1[s], a1)
            d_w1.addmm_(d_h1.T, rows[s])
            d_b1 += d_h1.sum(0)
            if d_x is not None:
                torch.mm(d_h1, w1, out=d_x[s])
        d_x = None if d_x is None else d_x.view(ctx.shape)
        return d_x, d_w1, d_b1, d_w2, d_b2, None


def _row_blocks(num_rows: int, width: int) -> list[slice]:
    """Row blocks of about _block_rows() * 64 elements of a ``width``-wide activation."""
    size = max(1, _block_rows() * 64 // width)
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
