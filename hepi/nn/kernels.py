"""Fused autograd functions for the hot path of the fibre-bundle convolution.

Work runs in blocks of graphs (rows), so that the temporaries of a block stay in cache. What
backward needs of a block (the per-edge kernel, the gathered sender features, activations) is kept
from the forward pass when a call's intermediates fit ``KEEP_BYTES``, and otherwise recomputed in
backward from the saved inputs, so that large batches (the paper's) need memory for one block at a
time only. Each function matches the plain composition exactly either way (tests/test_nn_kernels.py
checks values and gradients against it).

Precision: each function takes ``compute``, the dtype of its GEMMs and elementwise work (None =
the input's dtype). With ``torch.bfloat16`` the inputs and weights are rounded to bfloat16 block by
block (AMX / tensor-core GEMMs accumulate in float32 inside each product); outputs are in the compute
dtype (callers add them to a float32 residual stream), while the gradients of weights and inputs are
returned in their own dtypes, summed over blocks in that dtype.

Memory: every block writes into buffers allocated once per call (``out=`` / in-place ops): fresh
large temporaries cost more in page faults than the arithmetic on them (glibc returns them to the
OS unless told otherwise: :func:`hepi.rl.memory.keep_freed_memory`).
"""

from __future__ import annotations

import torch
from torch import Tensor
from torch.autograd import Function
from torch.nn import functional as F
from torch.profiler import record_function

# Edge-orientation rows per block. One thread (also each worker of ShardedBackward): blocks whose
# [rows, 64] activations take 2 MiB (8192 float32 rows, 16384 bfloat16) are fastest. Several
# threads: every op is a parallel region whose barrier costs a scheduler slice when the cores are
# oversubscribed, so fewer, larger blocks win (docs/RESULTS.md, Networks).
BLOCK_ROWS = 1 << 17
SERIAL_BLOCK_BYTES = 1 << 21
# On a GPU, blocks only bound the memory (each block is a few kernel launches; a launch of fewer
# rows leaves the device idle): 2^21 rows of 64 float32 take 512 MiB.
CUDA_BLOCK_ROWS = 1 << 21
# A call keeps its intermediates for backward (instead of recomputing them) when they take at most
# this many bytes: a convolution keeps about 5 [rows, C] float32 tensors per edge-orientation row.
KEEP_BYTES = 1 << 29
SLOT_ADDS = 8  # neighbourhoods of up to this many slots sum their messages by adds (_sum_slots)
ROW_QUANTUM = 256  # shared-kernel rows are padded to a multiple of this (see _KernelRows)


def gather_rows(x: Tensor, idx: Tensor) -> Tensor:
    """Sender rows per slot: x [B, Ns, *F], idx [B, Nd, K] into x with a zero row at Ns -> [B, Nd, K, *F]."""
    B, Ns = x.shape[:2]
    Nd, K = idx.shape[1:]
    return _padded_rows(x).index_select(0, _flat_index(idx, Ns)).view(B, Nd, K, *x.shape[2:])


def _padded_rows(x: Tensor, dtype: torch.dtype | None = None) -> Tensor:
    """x [B, Ns, *F] with a zero row appended per graph, as rows [B (Ns + 1), prod F], in one pass."""
    B, Ns = x.shape[:2]
    rows = x.new_empty(B, Ns + 1, *x.shape[2:], dtype=dtype or x.dtype)
    rows[:, :Ns].copy_(x)
    rows[:, Ns].zero_()
    return rows.view(B * (Ns + 1), -1)


def _flat_index(idx: Tensor, Ns: int) -> Tensor:
    """Row indices into _padded_rows: idx [B, Nd, K] -> [B Nd K]."""
    offset = torch.arange(idx.shape[0], device=idx.device)[:, None, None] * (Ns + 1)
    return (idx + offset).reshape(-1)


def _block_rows(dtype: torch.dtype, device: torch.device) -> int:
    if device.type == "cuda":
        return CUDA_BLOCK_ROWS
    if torch.get_num_threads() > 1:
        return BLOCK_ROWS
    return min(BLOCK_ROWS, SERIAL_BLOCK_BYTES // (64 * dtype.itemsize))


def _blocks(batch: int, rows_per_graph: int, dtype: torch.dtype, device: torch.device) -> list[slice]:
    size = max(1, _block_rows(dtype, device) // max(1, rows_per_graph))
    return [slice(i, min(i + size, batch)) for i in range(0, batch, size)]


def _gelu(x: Tensor, out: Tensor) -> Tensor:
    return torch._C._nn.gelu(x, out=out)


def _gelu_backward(grad: Tensor, pre: Tensor, out: Tensor) -> Tensor:
    return torch.ops.aten.gelu_backward.grad_input(grad, pre, grad_input=out)


def _cast(dtype: torch.dtype, *tensors: Tensor) -> tuple[Tensor, ...]:
    """The tensors in ``dtype`` (the same objects where they already are)."""
    return tuple(t.to(dtype) for t in tensors)


def _acc_mm(acc: Tensor, a: Tensor, b: Tensor) -> None:
    """acc += a @ b; ``a`` and ``b`` may be in a lower precision than the accumulator."""
    if a.dtype == acc.dtype:
        acc.addmm_(a, b)
    else:
        acc += torch.mm(a, b)


def _acc_colsum(acc: Tensor, a: Tensor) -> None:
    """acc += a.sum(0). CPU sums accumulate low precision in float32 and round once; asking for a
    float32 result instead takes a much slower path for bfloat16."""
    acc += a.sum(0)


def _sum_slots(x: Tensor, out: Tensor) -> None:
    """out = x.sum(2) for x [n, Nd, K, O, C]: K - 1 adds when K is small (a bfloat16 sum over a
    middle axis of a few slots is slower than the adds, in float32 a little)."""
    K = x.shape[2]
    if K < 2 or K > SLOT_ADDS:
        torch.sum(x, dim=2, out=out)
        return
    torch.add(x[:, :, 0], x[:, :, 1], out=out)
    for k in range(2, K):
        out.add_(x[:, :, k])


class _Workspace:
    """Reusable [rows, width] buffers for the blocks of one call: ``take(name, rows, width)``.

    A buffer is allocated at its first use, reused by later blocks, and replaced by a larger one if a
    block needs more rows (blocks of shared kernels vary in size).
    """

    def __init__(self, dtype: torch.dtype, device: torch.device):
        self.dtype, self.device, self.buffers = dtype, device, {}

    def take(self, name: str, rows: int, width: int, dtype: torch.dtype | None = None,
             zeros: bool = False) -> Tensor:
        """[rows, width] of buffer ``name``; a new one is zero-filled if ``zeros``."""
        buf = self.buffers.get(name)
        if buf is None or buf.shape[1] != width or buf.shape[0] < rows:
            new = torch.zeros if zeros else torch.empty
            buf = self.buffers[name] = new(rows, width, dtype=dtype or self.dtype, device=self.device)
        return buf[:rows]


class SpatialConv(Function):
    """Basis MLP, spatial kernel and message sum in one pass over blocks of graphs.

    msg[b, v, o, c] = sum_k kernel[b, v, k, o, c] * x_k[b, v, o, c] * valid[b, v, k], with
    kernel = gelu(W2 gelu(W1 poly + b1) + b2) @ Wk.T on each edge-orientation row.

    poly [B, Nd, K, Q, P] polynomial invariants, Q rows per edge of R = O / Q orientations each:
    w1 [R H, P], b1 [R H] (the first layer of all R at once), w2 [D, H], b2 [D], wk [C, D];
    x [B, Ns, O, C]; idx [B, Nd, K] long indices into x (Ns = a zero row; ``valid`` None), or
    None = complete (K = Ns, ``valid`` [B, Nd, K] float). ``compute``: see the module docstring.
    ``pairs``: a hepi.nn.geometry.ReversePairs of idx (kernels evaluated on its canonical rows only).
    Saves its inputs, and each block's activations, kernel and senders when they fit KEEP_BYTES.
    """

    @staticmethod
    def forward(ctx, poly: Tensor, w1: Tensor, b1: Tensor, w2: Tensor, b2: Tensor, wk: Tensor, x: Tensor,
                idx: Tensor | None, valid: Tensor | None, compute: torch.dtype | None = None,
                pairs=None) -> Tensor:
        B, Nd, K = poly.shape[:3]
        O, C = x.shape[2:]
        cdt = compute or x.dtype
        out = x.new_empty(B, Nd, O, C, dtype=cdt)
        ws = _Workspace(cdt, x.device)
        mlp, wk_c = _SpatialBasis(ws, w1, b1, w2, b2, cdt), wk.to(cdt)
        senders, rows = _Senders(x, idx, valid, ws), _KernelRows(poly, O, pairs, ws)
        widths = 2 * w2.shape[1] + 2 * w2.shape[0] + 2 * C  # h1, a1, h2, basis, kernel, senders
        keep = _keeps(B * Nd * K * O * widths * cdt.itemsize, w1, b1, w2, b2, wk, x)
        ctx.kept = [] if keep else None
        for s in _blocks(B, Nd * K * O, cdt, x.device):
            n = s.stop - s.start
            if keep:  # this block's buffers stay with it
                mlp.ws = rows.ws = senders.ws = _Workspace(cdt, x.device)
            basis = mlp.forward(rows.poly(s))
            with record_function("kernel_projection"):
                kernel = rows.expand(torch.mm(basis, wk_c.T, out=rows.own(C))).view(n, Nd, K, O, C)
            with record_function("spatial_aggregation"):
                xs = senders.block(s)
                if keep:
                    ctx.kept.append((mlp.state(), rows.state(), kernel, xs))
                    message = torch.mul(kernel, xs, out=ws.take("message", n * Nd * K * O, C).view_as(xs))
                else:
                    message = kernel.mul_(xs)
                _sum_slots(message, out[s])
        ctx.save_for_backward(poly, w1, b1, w2, b2, wk, x, idx, valid)
        ctx.compute, ctx.pairs = cdt, pairs
        return out

    @staticmethod
    def backward(ctx, grad: Tensor):
        poly, w1, b1, w2, b2, wk, x, idx, valid = ctx.saved_tensors
        cdt, kept, ctx.kept = ctx.compute, ctx.kept, None  # a second backward recomputes
        B, Nd, K = poly.shape[:3]
        O, (C, D) = x.shape[2], wk.shape
        d_wk = torch.zeros_like(wk)
        ws = _Workspace(cdt, x.device)
        mlp, wk_c = _SpatialBasis(ws, w1, b1, w2, b2, cdt), wk.to(cdt)
        senders = _Senders(x, idx, valid, ws, need_grad=ctx.needs_input_grad[6])
        rows = _KernelRows(poly, O, ctx.pairs, ws)
        grad = grad.contiguous()
        blocks = _blocks(B, Nd * K * O, cdt, x.device)
        for s, block in zip(blocks, kept or [None] * len(blocks), strict=True):
            n = s.stop - s.start
            if block is None:
                basis, kernel, xs = mlp.forward(rows.poly(s)), None, senders.block(s)
            else:
                mlp_state, rows_state, kernel, xs = block
                mlp.load(mlp_state)
                rows.load(rows_state)
                senders.select(s)
                basis = mlp.basis
            g = grad[s, :, None].to(cdt)  # [n, Nd, 1, O, C]
            with record_function("spatial_aggregation"):
                d_kernel = torch.mul(xs, g, out=ws.take("d_kernel", n * Nd * K * O, C).view_as(xs))
            with record_function("kernel_projection"):
                d_kernel = rows.reduce(d_kernel.view(-1, C))
                _acc_mm(d_wk, d_kernel.T, basis)
                d_basis = torch.mm(d_kernel, wk_c, out=ws.take("d_basis", basis.shape[0], D))
                if senders.need_grad and kernel is None:
                    kernel = rows.expand(torch.mm(basis, wk_c.T, out=rows.own(C))).view(n, Nd, K, O, C)
            if senders.need_grad:
                with record_function("spatial_aggregation"):
                    senders.add_grad(s, kernel.mul_(g))  # a kept kernel is not read again
            mlp.backward(d_basis)
        return None, *mlp.grads(), d_wk, senders.grad(), None, None, None, None


def _keeps(nbytes: int, *params: Tensor) -> bool:
    """Whether a call keeps ``nbytes`` of intermediates for backward: some input needs a gradient
    and they fit KEEP_BYTES."""
    return nbytes <= KEEP_BYTES and any(p.requires_grad for p in params)


class _KernelRows:
    """Which edge-orientation rows of a block evaluate the kernel, and how every row reads it.

    Without pairs each row evaluates its own. With ReversePairs only the canonical slots' rows do
    (``poly``, ``own``), padded with zero rows to about a multiple of ROW_QUANTUM: GEMM libraries
    build a kernel per new shape, and the canonical count changes with every batch.
    ``expand`` gathers the kernel of every row (a zero row for invalid slots) and ``reduce`` sums
    the gradients of a pair's two rows onto the canonical one.
    """

    def __init__(self, poly: Tensor, O: int, pairs, ws: _Workspace):
        self.poly_all, self.O, self.pairs, self.ws = poly, O, pairs, ws
        _, Nd, K, self.Q, self.P = poly.shape
        self.slots_per_graph, self.quantum = Nd * K, max(1, ROW_QUANTUM // O)  # quantum in slots

    def poly(self, s: slice) -> Tensor:
        """Select block ``s``; the invariants of its slots that evaluate the kernel: [slots Q, P]."""
        SG, O, Q, P = self.slots_per_graph, self.O, self.Q, self.P
        block = self.poly_all[s].reshape(-1, Q * P)  # one row per slot
        self.full = block.shape[0] * O
        if self.pairs is None:
            self.num = self.full
            return block.view(-1, P)
        c0, c1 = self.pairs.start[s.start], self.pairs.start[s.stop]
        slots = -(-(c1 - c0) // self.quantum) * self.quantum
        self.num = slots * O
        canon = self.pairs.canon[c0:c1] - s.start * SG
        # rows of the kernel table (row 0: zeros) per edge-orientation row of the block
        self.map = torch.sub(self.pairs.rows[s.start * SG * O: s.stop * SG * O], c0 * O,
                             out=self.ws.take("map", self.full, 1, torch.long).view(-1)).clamp_(min=0)
        # padding rows keep zeros or an earlier block's (finite) rows: their kernels are never read
        rows = self.ws.take("canon", slots, Q * P, block.dtype, zeros=True)
        torch.index_select(block, 0, canon, out=rows[: c1 - c0])
        return rows.view(-1, P)

    def state(self) -> tuple:
        """What ``expand`` and ``reduce`` read of the block last selected by ``poly``."""
        return self.full, self.num, getattr(self, "map", None)

    def load(self, state: tuple) -> None:
        self.full, self.num, self.map = state

    def own(self, C: int) -> Tensor:
        """The kernel buffer of the evaluated rows: [num, C]."""
        if self.pairs is None:
            return self.ws.take("kernel", self.num, C)
        return self.ws.take("table", self.num + 1, C, zeros=True)[1:]  # row 0 stays zero

    def expand(self, kernel: Tensor) -> Tensor:
        """Evaluated rows [num, C] -> every row of the block [full, C]."""
        if self.pairs is None:
            return kernel
        table = self.ws.take("table", self.num + 1, kernel.shape[1])
        return torch.index_select(table, 0, self.map, out=self.ws.take("kernel", self.full, kernel.shape[1]))

    def reduce(self, d_kernel: Tensor) -> Tensor:
        """Gradient on every row [full, C] -> on the evaluated rows [num, C]."""
        if self.pairs is None:
            return d_kernel
        d_table = self.ws.take("d_table", self.num + 1, d_kernel.shape[1]).zero_()
        return d_table.index_add_(0, self.map, d_kernel)[1:]


class _Senders:
    """Sender features per block of graphs, in the workspace's dtype, and their gradient.

    Index neighbourhoods gather from x as padded rows (a zero row per graph for invalid slots);
    complete neighbourhoods broadcast each graph's senders, times the validity mask.
    """

    def __init__(self, x: Tensor, idx: Tensor | None, valid: Tensor | None, ws: _Workspace,
                 need_grad: bool = False):
        self.x, self.idx, self.ws, self.need_grad = x, idx, ws, need_grad
        if idx is None:
            self.valid = valid.to(ws.dtype)[..., None, None]  # [B, Nd, K, 1, 1]
            self.d_x = torch.empty_like(x) if need_grad else None  # every block writes its graphs
        else:
            self.rows = _padded_rows(x, ws.dtype)
            self.d_rows = torch.zeros_like(self.rows) if need_grad else None
            self.flat_all = _flat_index(idx, x.shape[1])

    def block(self, s: slice) -> Tensor:
        """Senders of graphs ``s`` per slot: [n, Nd, K, O, C] (zero on invalid slots), a workspace buffer."""
        n, (_, Ns, O, C) = s.stop - s.start, self.x.shape
        if self.idx is None:
            Nd = self.valid.shape[1]
            x = self.ws.take("x", n * Ns, O * C).view(n, 1, Ns, O, C).copy_(self.x[s, None])  # cast
            out = self.ws.take("xs", n * Nd * Ns, O * C).view(n, Nd, Ns, O, C)
            return torch.mul(x, self.valid[s], out=out)
        self.select(s)
        Nd, K = self.idx.shape[1:]
        xs = torch.index_select(self.rows, 0, self.flat, out=self.ws.take("xs", n * Nd * K, O * C))
        return xs.view(n, Nd, K, O, C)

    def select(self, s: slice) -> None:
        """Make block ``s`` the one ``add_grad`` adds to (``block`` does it too)."""
        if self.idx is not None:
            Nd, K = self.idx.shape[1:]
            self.flat = self.flat_all[s.start * Nd * K: s.stop * Nd * K]

    def add_grad(self, s: slice, d_xs: Tensor) -> None:
        """Accumulate the gradient of block ``s``'s slots, d_xs [n, Nd, K, O, C] (unmasked)."""
        if self.idx is None:
            d_xs = d_xs.mul_(self.valid[s])
            self.d_x[s].copy_(d_xs[:, 0] if d_xs.shape[1] == 1 else d_xs.sum(1))
        else:
            self.d_rows.index_add_(0, self.flat, d_xs.view(-1, self.rows.shape[1]))

    def grad(self) -> Tensor | None:
        if not self.need_grad:
            return None
        if self.idx is None:
            return self.d_x
        B, Ns, O, C = self.x.shape
        return self.d_rows.view(B, Ns + 1, O, C)[:, :Ns].to(self.x.dtype)


class _SpatialBasis:
    """The basis MLP gelu(W2 gelu(W1 p + b1) + b2) on blocks of rows, in workspace buffers.

    The first layer may hold R stacked layers (w1 [R H, P]): each input row then gives R rows.
    The first bias rides in its GEMM: p gets a ones column (and a zero column: an even inner size
    for the bfloat16 kernels), W1 the column b1. ``backward`` accumulates the weight gradients of
    the block last run by ``forward`` (or restored by ``load``); ``grads()`` returns d_w1, d_b1,
    d_w2, d_b2.
    """

    def __init__(self, ws: _Workspace, w1: Tensor, b1: Tensor, w2: Tensor, b2: Tensor, dtype: torch.dtype):
        self.ws, self.P, self.H = ws, w1.shape[1], w2.shape[1]
        zero = torch.zeros_like(b1)[:, None]
        self.w1 = torch.cat([w1, b1[:, None], zero], dim=1).to(dtype)  # [R H, P + 2]
        self.w2, self.b2 = w2.to(dtype), b2.to(dtype)
        self.d_w1 = torch.zeros(self.w1.shape, dtype=w1.dtype, device=w1.device)
        self.d_w2, self.d_b2 = torch.zeros_like(w2), torch.zeros_like(b2)

    @record_function("basis_mlp")
    def forward(self, poly: Tensor) -> Tensor:
        """poly [n, P] -> basis [n R, D] (a workspace buffer)."""
        ws, n, H, D = self.ws, poly.shape[0], self.H, self.w2.shape[0]
        rows = n * (self.w1.shape[0] // H)
        buffer = ws.buffers.get("p")
        p = self.p = ws.take("p", n, self.P + 2)
        if ws.buffers["p"] is not buffer:  # a new buffer: set its constant columns once
            ws.buffers["p"][:, self.P:] = torch.tensor([1.0, 0.0], dtype=p.dtype, device=p.device)
        p[:, : self.P].copy_(poly)
        self.h1 = torch.mm(p, self.w1.T, out=ws.take("h1", rows, H).view(n, -1)).view(rows, H)
        self.a1 = _gelu(self.h1, ws.take("a1", rows, H))
        self.h2 = torch.addmm(self.b2, self.a1, self.w2.T, out=ws.take("h2", rows, D))
        self.basis = _gelu(self.h2, ws.take("basis", rows, D))
        return self.basis

    def state(self) -> dict[str, Tensor]:
        """The activations of the block last run by ``forward`` (what ``backward`` reads)."""
        return {name: getattr(self, name) for name in ("p", "h1", "a1", "h2", "basis")}

    def load(self, state: dict[str, Tensor]) -> None:
        self.__dict__.update(state)

    @record_function("basis_mlp")
    def backward(self, d_basis: Tensor) -> None:
        ws, rows, H = self.ws, d_basis.shape[0], self.H
        d_h2 = _gelu_backward(d_basis, self.h2, d_basis)  # in place: d_basis is not needed after this
        _acc_mm(self.d_w2, d_h2.T, self.a1)
        _acc_colsum(self.d_b2, d_h2)
        d_a1 = torch.mm(d_h2, self.w2, out=ws.take("d_a1", rows, H))
        d_h1 = _gelu_backward(d_a1, self.h1, d_a1)
        # as p.T @ d_h1, not d_h1.T @ p: the faster GEMM layout for the short K = P + 2
        _acc_mm(self.d_w1.T, self.p.T, d_h1.view(self.p.shape[0], -1))

    def grads(self) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        return self.d_w1[:, : self.P].contiguous(), self.d_w1[:, self.P].contiguous(), self.d_w2, self.d_b2


class FibreMix(Function):
    """out[b, n, p, c] = 1/O sum_o kernel[p, o, c] x[b, n, o, c] + bias[c]: x [B, N, O, C], kernel [O, O, C].

    Per block of nodes: a channels-first copy of the block (in cache), one batched matmul over
    channels with every operand contiguous (torch's CPU bmm copies each batch matrix of a transposed
    operand), and the bias added while writing the block back, all in ``compute``.
    In bfloat16 the mix and its input gradient are instead one dense GEMM each with the block-diagonal
    weight W[(o, c), (p, c')] = kernel[p, o, c] delta(c, c') / O: C times the multiply-adds, no layout
    copies, which AMX / tensor cores run faster than the per-channel bmm. The kernel gradient stays per
    channel.
    """

    @staticmethod
    def forward(ctx, x: Tensor, kernel: Tensor, bias: Tensor, compute: torch.dtype | None = None) -> Tensor:
        B, N, O, C = x.shape
        cdt = compute or x.dtype
        rows = x.reshape(B * N, O, C)
        kt = (kernel.permute(2, 1, 0) / O).to(cdt).contiguous()  # [C, o, p]
        bias_c = bias.to(cdt)
        ctx.dense = cdt == torch.bfloat16
        w = _block_diagonal(kt) if ctx.dense else None  # [O C, O C], kept for the input gradient
        if ctx.dense:
            out = torch.addmm(bias_c.repeat(O), rows.view(B * N, O * C).to(cdt), w)
        else:
            out = x.new_empty(B * N, O, C, dtype=cdt)
            blocks = _row_blocks(B * N, O * C, torch.float32, x.device)  # see backward
            xc = x.new_empty(C, blocks[0].stop - blocks[0].start, O, dtype=cdt)
            y = torch.empty_like(xc)
            for s in blocks:
                m = s.stop - s.start
                xb = xc[:, :m].copy_(rows[s].permute(2, 0, 1))  # [C, m, o]
                yb = torch.bmm(xb, kt, out=y[:, :m])  # [C, m, p]
                torch.add(yb.permute(1, 2, 0), bias_c, out=out[s])
        ctx.save_for_backward(rows, kt, w)
        ctx.shape, ctx.dtypes = x.shape, (x.dtype, kernel.dtype)
        return out.view(B, N, O, C)

    @staticmethod
    def backward(ctx, grad: Tensor):
        rows, kt, w = ctx.saved_tensors  # [BN, o, C], [C, o, p], dense weight or None
        B, N, O, C = ctx.shape
        x_dtype, k_dtype = ctx.dtypes
        g_rows = grad.reshape(B * N, O, C)
        if ctx.dense:
            d_x = torch.mm(g_rows.view(B * N, O * C).to(kt.dtype), w.T).to(x_dtype)
        else:
            d_x = rows.new_empty(B * N, O, C, dtype=x_dtype)
            kt_t = kt.transpose(1, 2).contiguous()  # [C, p, o]
        d_kt = torch.zeros(kt.shape, dtype=k_dtype, device=kt.device)
        # float32-sized node blocks in either dtype: the layout copies stay in cache (512 nodes of O C = 1024)
        blocks = _row_blocks(B * N, O * C, torch.float32, rows.device)
        size = blocks[0].stop - blocks[0].start
        gc, xt = kt.new_empty(C, size, O), kt.new_empty(C, O, size)
        dxc = None if ctx.dense else torch.empty_like(gc)
        for s in blocks:
            m = s.stop - s.start
            gb = gc[:, :m].copy_(g_rows[s].permute(2, 0, 1))  # [C, m, p]
            if not ctx.dense:
                d_x[s].copy_(torch.bmm(gb, kt_t, out=dxc[:, :m]).permute(1, 2, 0))
            xb = xt[:, :, :m].copy_(rows[s].permute(2, 1, 0))  # [C, o, m]
            d_kt += torch.bmm(xb, gb)  # [C, o, p]
        d_kernel = d_kt.permute(2, 1, 0) / O  # [p, o, C]
        d_bias = grad.reshape(-1, C).sum(0).to(k_dtype)  # one sum over rows, not over the axes (0, 1, 2)
        return d_x.view(B, N, O, C), d_kernel, d_bias, None


def _block_diagonal(kt: Tensor) -> Tensor:
    """The dense fibre-mix weight of kt [C, o, p]: W [(o, c), (p, c')] = kt[c, o, p] delta(c, c')."""
    C, O, _ = kt.shape
    w = kt.new_zeros(O, C, O, C)
    w.diagonal(0, 1, 3).copy_(kt.permute(1, 2, 0))  # w[o, c, p, c] = kt[c, o, p]
    return w.view(O * C, O * C)


class GeluMLP(Function):
    """y = W2 gelu(W1 x + b1) + b2, then gelu(y) if ``out_gelu``; saves its inputs (and y) only.

    Rows are processed in blocks. The hidden pre-activations and activations are kept for backward
    when they fit KEEP_BYTES, else they exist one block at a time and backward recomputes them.
    """

    @staticmethod
    def forward(ctx, x: Tensor, w1: Tensor, b1: Tensor, w2: Tensor, b2: Tensor, out_gelu: bool,
                compute: torch.dtype | None = None) -> Tensor:
        cdt = compute or x.dtype
        rows = x.reshape(-1, x.shape[-1])
        w1_c, b1_c, w2_c, b2_c = _cast(cdt, w1, b1, w2, b2)
        H = w1.shape[0]
        y = rows.new_empty(rows.shape[0], w2.shape[0], dtype=cdt)
        blocks = _row_blocks(rows.shape[0], H, cdt, rows.device)
        ws = _Workspace(cdt, x.device)
        keep = _keeps(2 * rows.shape[0] * H * cdt.itemsize, rows, w1, b1, w2, b2)
        hidden = [rows.new_empty(rows.shape[0], H, dtype=cdt) for _ in range(2)] if keep else None
        for s in blocks:
            n = s.stop - s.start
            h1, a1 = (t[s] for t in hidden) if keep else (ws.take("h1", n, H), ws.take("a1", n, H))
            torch.addmm(b1_c, rows[s].to(cdt), w1_c.T, out=h1)
            torch.addmm(b2_c, _gelu(h1, a1), w2_c.T, out=y[s])
        ctx.out_gelu, ctx.compute, ctx.hidden = out_gelu, cdt, hidden
        ctx.save_for_backward(rows, w1, b1, w2, y if out_gelu else None)
        ctx.shape = x.shape
        out = F.gelu(y) if out_gelu else y
        return out.view(*x.shape[:-1], w2.shape[0])

    @staticmethod
    def backward(ctx, grad: Tensor):
        rows, w1, b1, w2, y = ctx.saved_tensors
        cdt, hidden, ctx.hidden = ctx.compute, ctx.hidden, None  # a second backward recomputes
        H, D = w1.shape[0], w2.shape[0]
        w1_c, b1_c, w2_c = _cast(cdt, w1, b1, w2)
        grad = grad.reshape(-1, grad.shape[-1])
        d_w1, d_w2 = torch.zeros_like(w1), torch.zeros_like(w2)
        d_b1, d_b2 = w1.new_zeros(H), w1.new_zeros(D)
        d_x = rows.new_empty(rows.shape, dtype=cdt) if ctx.needs_input_grad[0] else None
        blocks = _row_blocks(rows.shape[0], H, cdt, rows.device)
        ws = _Workspace(cdt, rows.device)
        for s in blocks:
            n = s.stop - s.start
            g = grad[s].to(cdt)
            g2 = _gelu_backward(g, y[s], ws.take("g2", n, D)) if ctx.out_gelu else g
            _acc_colsum(d_b2, g2)
            x_s = rows[s].to(cdt)
            if hidden is None:
                h1 = torch.addmm(b1_c, x_s, w1_c.T, out=ws.take("h1", n, H))
                a1 = _gelu(h1, ws.take("a1", n, H))
            else:
                h1, a1 = (t[s] for t in hidden)
            _acc_mm(d_w2, g2.T, a1)
            d_a1 = torch.mm(g2, w2_c, out=ws.take("d_a1", n, H))
            d_h1 = _gelu_backward(d_a1, h1, d_a1)
            _acc_mm(d_w1, d_h1.T, x_s)
            _acc_colsum(d_b1, d_h1)
            if d_x is not None:
                torch.mm(d_h1, w1_c, out=d_x[s])
        d_x = None if d_x is None else d_x.to(rows.dtype).view(ctx.shape)
        return d_x, d_w1, d_b1, d_w2, d_b2, None, None


def _row_blocks(num_rows: int, width: int, dtype: torch.dtype, device: torch.device) -> list[slice]:
    """Row blocks of about _block_rows(dtype, device) * 64 elements of a ``width``-wide activation."""
    size = max(1, _block_rows(dtype, device) * 64 // width)
    return [slice(i, min(i + size, num_rows)) for i in range(0, num_rows, size)]


def spatial_conv(poly: Tensor, embed: torch.nn.Sequential, kernel: torch.nn.Linear, x: Tensor,
                 idx: Tensor | None, valid: Tensor, compute: torch.dtype | None = None, pairs=None,
                 frame: Tensor | None = None) -> Tensor:
    """See SpatialConv: ``embed`` = (Linear, GELU, Linear, GELU), ``kernel`` the bias-free Linear.

    ``valid`` is used only for complete neighbourhoods (idx None); ``pairs`` only with idx.
    ``frame`` T [O, P, P] (hepi.nn.geometry.planar_frames): poly [B, Nd, K, 1, P] holds one row per
    edge and the first layer at orientation o is W1 T[o].
    """
    first, second = embed[0], embed[2]
    w1, b1 = first.weight, first.bias
    if frame is not None:
        w1 = torch.einsum("hp,opq->ohq", w1, frame).reshape(-1, w1.shape[1])  # [O H, P]
        b1 = b1.repeat(frame.shape[0])
    return SpatialConv.apply(poly, w1, b1, second.weight, second.bias, kernel.weight, x,
                             idx, valid if idx is None else None, compute, pairs)


def fibre_mix(x: Tensor, kernel: Tensor, bias: Tensor, compute: torch.dtype | None = None) -> Tensor:
    """See FibreMix."""
    return FibreMix.apply(x, kernel, bias, compute)


def gelu_mlp(x: Tensor, first: torch.nn.Linear, second: torch.nn.Linear, out_gelu: bool,
             compute: torch.dtype | None = None) -> Tensor:
    """See GeluMLP: ``first`` and ``second`` are the two nn.Linear layers."""
    return GeluMLP.apply(x, first.weight, first.bias, second.weight, second.bias, out_gelu, compute)
