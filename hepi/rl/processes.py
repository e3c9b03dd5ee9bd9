"""Data parallelism over processes: each minibatch's forward + backward, and each collection step's
forward, split between the trainer's process and worker processes, for the cores that threads use
poorly (the config's ``processes``; :class:`hepi.rl.executor.ProcessExecutor` drives them).

Thread shards (``hepi.nn.parallel``) serialize on the interpreter's lock wherever Python runs
between the kernels; at the CPU preset's 128-graph minibatches two shards gave 1.19x on a host that
gave two processes 1.9x (docs/RESULTS.md). Here every worker is a process of its own:

- it builds replicas of the policy and critic whose parameters *are* the trainer's (shared memory:
  the optimizer's in-place steps reach them, nothing is copied per step);
- it gets the iteration's samples once (their tensors move to shared memory), then per minibatch
  only the minibatch's indices;
- it computes its shard's loss (``Losses.of_minibatch``, as the trainer's process does for its
  own shard) and backward, writes its gradients into a shared buffer, which the trainer adds to
  its own, and returns its (detached) statistics;
- in collection and the trainer's evaluations, it computes the policy and critic of its shard of
  the envs' observation each step (``forward``): the trainer copies the shard into a shared graph,
  the worker writes the mean, std and value into shared outputs (allocated once, again only if the
  observation's shapes change: collection's and evaluation's env counts each re-share them).

Shards and their loss weights are those of ShardedBackward (contiguous, weighted by size), so the
summed gradient is that of the minibatch's mean loss. CPU only.
"""

from __future__ import annotations

import os
import traceback
from collections.abc import Callable
from multiprocessing.connection import Connection, wait
from typing import Any

import torch
import torch.multiprocessing as mp
from torch import Tensor

from hepi.graph import Graph
from hepi.nn.parallel import shard_slices, weighted_backward
from hepi.rl.losses import Losses, ShardLoss, make_objective
from hepi.rl.memory import keep_freed_memory
from hepi.rl.networks import Networks, build_networks
from hepi.rl.rollout import Samples
from hepi.spec import TaskSpec

LocalForward = Callable[[Graph], tuple[Tensor, Tensor, Tensor]]
POLL_S = 1.0  # s between checks that the workers are alive while waiting for them


def flat_views(flat: Tensor, params: list[Tensor]) -> list[Tensor]:
    """Views of the flat gradient buffer [sum numel] shaped like each of ``params``, in order."""
    return [g.view_as(p) for g, p in zip(flat.split([p.numel() for p in params]), params, strict=True)]


class UpdateProcesses:
    """``processes - 1`` worker processes that compute the later shards of every minibatch (and of
    every collection step's observation: ``forward``).

    networks: the trainer's (their parameters are moved to shared memory); cfg: the run's
    validated config (model, critic, algo and loss keys); spec: the task's TaskSpec.
    """

    def __init__(self, processes: int, networks: Networks, cfg: dict[str, Any], spec: TaskSpec):
        if processes < 2:
            raise ValueError(f"processes: UpdateProcesses needs 2 or more, got {processes}")
        self.n, self.spec = processes, spec
        self.params = networks.parameters()
        for p in self.params:
            p.data.share_memory_()
        numel = sum(p.numel() for p in self.params)
        ctx = mp.get_context("spawn")
        self.grads = [torch.zeros(numel).share_memory_() for _ in range(processes - 1)]
        # one pipe each way per worker: a Connection writes in the sending thread (a Queue hands each
        # message to a feeder thread), and a closed end tells that the other process is gone
        to_workers = [ctx.Pipe(duplex=False) for _ in range(processes - 1)]
        from_workers = [ctx.Pipe(duplex=False) for _ in range(processes - 1)]
        self.commands = [send for _, send in to_workers]
        self.results = [recv for recv, _ in from_workers]
        self.workers = [
            ctx.Process(
                target=_worker,
                daemon=True,
                name=f"hepi-update-{rank}",
                args=(
                    rank,
                    processes,
                    cfg,
                    spec,
                    self.params,
                    self.grads[rank - 1],
                    to_workers[rank - 1][0],
                    from_workers[rank - 1][1],
                    os.getpid(),
                ),
            )
            for rank in range(1, processes)
        ]
        for w in self.workers:
            w.start()
        self._wait()  # each worker reports once it has built its replicas
        self.inboxes: list[Graph] = []  # per worker: its shard of the observation, shared memory
        self.outboxes: list[tuple[Tensor, Tensor, Tensor]] = []  # per worker: mean, std, value
        self.inbox_shapes: list[list[torch.Size]] = []  # the inboxes' tensor shapes, per worker

    def load(self, samples: Samples) -> None:
        """The iteration's samples, for the workers' minibatches (sent once; shared memory)."""
        for conn in self.commands:
            conn.send(("samples", samples))

    def backward(
        self, idx: Tensor, fraction_done: float, loss_of: ShardLoss
    ) -> tuple[Tensor, dict[str, Tensor]]:
        """Forward + backward of the minibatch ``idx`` [M] (indices into the samples): shard 0 here
        by ``loss_of(slice)`` (its mean loss and stats), the others in the workers; gradients summed
        into the parameters' ``.grad``. -> (loss, stats) of the whole minibatch, detached."""
        shards = shard_slices(len(idx), self.n)
        for conn in self.commands:
            conn.send(("minibatch", (idx.numpy(), fraction_done)))  # by value: no shared segment per step
        loss, stats = weighted_backward(loss_of, shards[0], len(idx))
        for rank, worker_stats in sorted(self._wait(), key=lambda r: r[0]):  # a fixed order of sums
            self._add_grads(self.grads[rank - 1])
            loss = loss + worker_stats.pop("loss")
            stats = {k: v + worker_stats[k] for k, v in stats.items()}  # tensor + float
        return loss, stats

    @torch.no_grad()
    def forward(self, obs: Graph, local: LocalForward) -> tuple[Tensor, Tensor, Tensor]:
        """Policy mean and std [B, *action_shape] and value [B] of every env's graph in ``obs``:
        shard 0 here by ``local(graph)``, the later shards in the workers, concatenated."""
        if obs.batch_size < self.n:  # a shard per process needs a graph each
            return local(obs)
        shards = shard_slices(obs.batch_size, self.n)
        parts = [obs.index(s) for s in shards[1:]]
        shapes = [[t.shape for t in g.tensors()] for g in parts]
        if shapes != self.inbox_shapes:
            self._share_inboxes(parts)
            self.inbox_shapes = shapes
        for inbox, part, conn in zip(self.inboxes, parts, self.commands, strict=True):
            for dst, src in zip(inbox.tensors(), part.tensors(), strict=True):
                dst.copy_(src)
            conn.send(("forward", None))
        own = local(obs.index(shards[0]))
        self._wait()
        return tuple(torch.cat([o, *(box[i] for box in self.outboxes)]) for i, o in enumerate(own))

    def _share_inboxes(self, parts: list[Graph]) -> None:
        """Shared graphs and outputs shaped like each worker's shard, sent to it once."""
        action = tuple(self.spec.action_shape)
        self.inboxes = [p.apply(lambda t: t.clone().share_memory_()) for p in parts]
        self.outboxes = [
            tuple(
                torch.zeros(shape).share_memory_()
                for shape in ((p.batch_size, *action), (p.batch_size, *action), (p.batch_size,))
            )
            for p in parts
        ]
        for conn, inbox, outbox in zip(self.commands, self.inboxes, self.outboxes, strict=True):
            conn.send(("inbox", (inbox, outbox)))

    def _add_grads(self, flat: Tensor) -> None:
        for p, g in zip(self.params, flat_views(flat, self.params), strict=True):
            if p.grad is None:
                p.grad = g.clone()
            else:
                p.grad.add_(g)

    def _wait(self) -> list[tuple[int, dict[str, Tensor]]]:
        """One message from every worker: (rank, stats); a worker's error or death raised here."""
        got, pending = [], list(self.results)
        while pending:
            ready = wait(pending, timeout=POLL_S)
            if not ready:
                if all(w.is_alive() for w in self.workers):
                    continue
                raise self._died()
            for conn in ready:
                try:
                    rank, kind, payload = conn.recv()
                except EOFError:  # the worker's end of its pipe closed: it is gone
                    raise self._died() from None
                if kind == "error":
                    raise RuntimeError(f"update process {rank} failed:\n{payload}")
                pending.remove(conn)
                got.append((rank, payload))
        return got

    def _died(self) -> RuntimeError:
        for w in self.workers:
            w.join(timeout=POLL_S)  # an exit code once it has ended
        dead = [w.name for w in self.workers if not w.is_alive()]
        return RuntimeError(
            f"update process(es) {', '.join(dead)} died (exit codes "
            f"{[w.exitcode for w in self.workers]}); processes=1 runs without"
        )

    def close(self) -> None:
        """Stop the workers (again: a no-op)."""
        for conn in self.commands:
            conn.send(("stop", None))
        for w in self.workers:
            w.join(timeout=10)
            if w.is_alive():
                w.terminate()
        self.commands, self.workers = [], []


def _worker(
    rank: int,
    n: int,
    cfg: dict[str, Any],
    spec: TaskSpec,
    params: list[Tensor],
    grads: Tensor,
    commands: Connection,
    results: Connection,
    parent: int,
) -> None:
    """A worker's loop: build the replicas on the shared parameters, then serve minibatches; it ends
    on "stop" or when the trainer's process ``parent`` is gone (killed: no "stop" comes)."""
    try:
        torch.set_num_threads(1)
        if cfg["keep_freed_memory"]:  # as the trainer's process: no page faults on fresh temporaries
            keep_freed_memory()
        networks = build_networks(cfg, spec)
        own = networks.parameters()
        if [p.shape for p in own] != [p.shape for p in params]:
            raise ValueError("the replicas' parameters do not match the trainer's")
        for p, shared in zip(own, params, strict=True):
            p.data = shared
        losses = Losses(networks, make_objective(dict(cfg["algo"])), cfg)
        results.send((rank, "ready", {}))
        samples = inbox = outbox = None
        while True:
            if not commands.poll(POLL_S):
                if os.getppid() != parent:
                    return
                continue
            try:
                kind, payload = commands.recv()
            except EOFError:  # the trainer's end closed: it is gone
                return
            if kind == "stop":
                return
            if kind == "samples":
                samples = payload
                continue
            if kind == "inbox":
                inbox, outbox = payload
                continue
            if kind == "forward":
                with torch.no_grad():
                    for out, value in zip(outbox, networks.outputs(inbox), strict=True):
                        out.copy_(value)
                results.send((rank, "forward", {}))
                continue
            idx, fraction_done = payload
            idx = torch.from_numpy(idx)
            loss_of = losses.of_minibatch(samples, idx, fraction_done)
            for p in own:
                p.grad = None
            loss, stats = weighted_backward(loss_of, shard_slices(len(idx), n)[rank], len(idx))
            for p, view in zip(own, flat_views(grads, own), strict=True):
                if p.grad is None:
                    view.zero_()
                else:
                    view.copy_(p.grad)
            out = {k: float(v) for k, v in stats.items()}  # floats: no shared segments
            results.send((rank, "minibatch", {"loss": float(loss), **out}))
    except Exception:  # noqa: BLE001 - reported to the trainer, which raises it
        results.send((rank, "error", traceback.format_exc()))
