"""Data parallelism on CPU threads: forward + backward of a batch in shards, one worker thread each.

torch's intra-op threads split every operation. The equivariant kernels work on cache-sized blocks,
where that split costs more than it gains (a barrier per op, blocks that leave the cache); splitting
the *batch* instead runs each shard at single-thread speed on its own core (docs/RESULTS.md,
Networks). Every shard's forward and backward run on its worker; gradients of all shards accumulate
into the same ``.grad`` tensors (autograd's accumulation is thread-safe). Each shard's loss is
weighted by its share of the batch, so the gradient is that of the whole batch's mean loss.

    shards = ShardedBackward(2)
    loss, stats = shards(lambda s: loss_and_stats(batch.index(s)), batch_size)
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import torch
from torch import Tensor

LossFn = Callable[[slice], tuple[Tensor, dict[str, Tensor]]]


def shard_slices(size: int, n: int) -> list[slice]:
    """``n`` contiguous shards of a batch of ``size`` samples."""
    return [slice(i * size // n, (i + 1) * size // n) for i in range(n)]


def weighted_backward(loss_fn: LossFn, s: slice, size: int) -> tuple[Tensor, dict[str, Tensor]]:
    """Backward of shard ``s``'s mean loss weighted by its share of ``size`` samples -> the weighted
    loss and stats, detached (their sum over the shards is the whole batch's mean)."""
    loss, stats = loss_fn(s)
    weight = (s.stop - s.start) / size
    (loss * weight).backward()
    return loss.detach() * weight, {k: v.detach() * weight for k, v in stats.items()}


class ShardedBackward:
    """Run ``loss_fn(shard)`` and its backward for ``workers`` contiguous shards of a batch in parallel.

    workers: worker threads (1 = run in the calling thread, no pool). During a call torch uses one
    intra-op thread (torch's thread count is process-wide); the caller's count is restored afterwards.
    """

    def __init__(self, workers: int):
        if not isinstance(workers, int) or workers < 1:
            raise ValueError(f"shards: must be a positive int, got {workers!r}")
        self.workers = workers
        self.pool = ThreadPoolExecutor(workers, thread_name_prefix="hepi-shard") if workers > 1 else None

    def __call__(self, loss_fn: LossFn, size: int) -> tuple[Tensor, dict[str, Tensor]]:
        """-> (loss, stats) of the whole batch of ``size`` samples: shard values weighted by shard
        size, detached.

        ``loss_fn(s)`` gets a slice of the batch and returns (mean loss, stats) of those samples;
        its backward runs on the same worker.
        """
        if size < 1:
            raise ValueError(f"size: must be >= 1, got {size}")
        shards = shard_slices(size, min(self.workers, size))

        def run(s: slice) -> tuple[Tensor, dict[str, Tensor]]:
            return weighted_backward(loss_fn, s, size)

        if self.pool is None or len(shards) == 1:
            results = [run(s) for s in shards]
        else:
            threads = torch.get_num_threads()
            torch.set_num_threads(1)
            try:
                results = list(self.pool.map(run, shards))
            finally:
                torch.set_num_threads(threads)
        loss = sum(r[0] for r in results)
        stats = {k: sum(r[1][k] for r in results) for k in results[0][1]}
        return loss, stats

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown()
            self.pool = None
