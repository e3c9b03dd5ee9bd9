"""Where the networks' forward and backward passes run: in this process, each minibatch in
``shards`` shards on worker threads (:class:`LocalExecutor`, ``hepi.nn.parallel``), or split over
``processes`` update processes (:class:`ProcessExecutor`, :mod:`hepi.rl.processes`). The learner
calls the same methods on either; every shard's loss is ``Losses.of_minibatch``'s.

    executor = make_executor(cfg, losses, spec, device)
    mean, std, value = executor.forward(graph)        # collection
    executor.load(samples)                            # once per update
    loss, stats = executor.backward(idx, fraction_done)  # each minibatch: gradients in .grad
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import torch
from torch import Tensor

from hepi.graph import Graph
from hepi.nn.parallel import ShardedBackward
from hepi.rl.losses import Losses
from hepi.rl.processes import UpdateProcesses
from hepi.rl.rollout import Samples
from hepi.spec import TaskSpec


class Executor(ABC):
    """Runs the forward and backward passes of ``losses.networks``: holds the samples that
    minibatches index (:meth:`load`)."""

    def __init__(self, losses: Losses) -> None:
        self.losses, self.networks = losses, losses.networks
        self.samples: Samples | None = None

    @abstractmethod
    def forward(self, graph: Graph) -> tuple[Tensor, Tensor, Tensor]:
        """Policy mean, std [B, *action_shape] and value [B] (float32) of a normalized graph."""

    @abstractmethod
    def mean_action(self, graph: Graph) -> Tensor:
        """The policy's mean [B, *action_shape] of a normalized graph."""

    def load(self, samples: Samples) -> None:
        """The samples the next minibatches index (an update's)."""
        self.samples = samples

    @abstractmethod
    def backward(self, idx: Tensor, fraction_done: float) -> tuple[Tensor, dict[str, Tensor]]:
        """Forward + backward of the minibatch ``idx`` [M] of the loaded samples, gradients added to
        the parameters' ``.grad``; ``fraction_done`` in [0, 1] of total_frames. -> (mean loss,
        stats) of the minibatch, detached."""

    @abstractmethod
    def close(self) -> None:
        """Stop the worker threads or processes."""


class LocalExecutor(Executor):
    """Forward and backward in this process; each minibatch's backward in ``shards`` contiguous
    shards on worker threads (1: in the calling thread)."""

    def __init__(self, losses: Losses, shards: int = 1) -> None:
        super().__init__(losses)
        self.threads = ShardedBackward(shards)

    @torch.no_grad()
    def forward(self, graph: Graph) -> tuple[Tensor, Tensor, Tensor]:
        return self.networks.outputs(graph)

    @torch.no_grad()
    def mean_action(self, graph: Graph) -> Tensor:
        """The policy alone (no critic, no autocast): ``policy.mean_std(graph)[0]``."""
        return self.networks.policy.mean_std(graph)[0]

    def backward(self, idx: Tensor, fraction_done: float) -> tuple[Tensor, dict[str, Tensor]]:
        return self.threads(self.losses.of_minibatch(self.samples, idx, fraction_done), len(idx))

    def close(self) -> None:
        self.threads.close()


class ProcessExecutor(Executor):
    """Forward and backward split over ``processes`` processes: this one computes the first shard
    of every minibatch and observation, :class:`UpdateProcesses` the others (CPU only)."""

    def __init__(self, processes: int, losses: Losses, cfg: dict[str, Any], spec: TaskSpec) -> None:
        super().__init__(losses)
        self.processes = UpdateProcesses(processes, losses.networks, cfg, spec)

    def forward(self, graph: Graph) -> tuple[Tensor, Tensor, Tensor]:
        return self.processes.forward(graph, self.networks.outputs)

    def mean_action(self, graph: Graph) -> Tensor:
        """The mean of the split :meth:`forward`."""
        return self.forward(graph)[0]

    def load(self, samples: Samples) -> None:
        super().load(samples)
        self.processes.load(samples)

    def backward(self, idx: Tensor, fraction_done: float) -> tuple[Tensor, dict[str, Tensor]]:
        loss_of = self.losses.of_minibatch(self.samples, idx, fraction_done)
        return self.processes.backward(idx, fraction_done, loss_of)

    def close(self) -> None:
        self.processes.close()


def make_executor(cfg: dict[str, Any], losses: Losses, spec: TaskSpec, device: torch.device) -> Executor:
    """The executor of a run's ``shards`` and ``processes``; a setting it cannot serve is named."""
    n = cfg["processes"]
    if n == 1:
        return LocalExecutor(losses, cfg["shards"])
    if device.type != "cpu":
        raise ValueError(
            f"processes={n} splits updates over CPU processes; device={cfg['device']} "
            "runs them on the accelerator: use processes=1 there"
        )
    if cfg["shards"] > 1:
        raise ValueError(
            f"processes={n} and shards={cfg['shards']}: choose one way to split the "
            "minibatches (processes for the CPU's cores)"
        )
    if cfg["minibatch_size"] < n:
        raise ValueError(
            f"minibatch_size must be >= {n} (each of the {n} processes takes a shard of a "
            f"minibatch); got {cfg['minibatch_size']}"
        )
    return ProcessExecutor(n, losses, cfg, spec)
