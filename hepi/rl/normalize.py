"""Running normalization of node vector features that keeps the policy equivariant.

Each vector feature of each node set gets one isotropic scale, 1 / max(sqrt(E|v|^2), floor),
where E|v|^2 is the running mean of the squared norm over real (unmasked) nodes. A rotation of
the scene leaves |v| unchanged, so the normalized inputs rotate with the scene (the reference's
per-axis mean and std do not). Positions ``pos`` (geometry) are left alone.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from hepi.graph import Graph, NodeSet
from hepi.spec import TaskSpec

NODE_SETS = ("obj", "act", "critic")


class VecNormalizer(nn.Module):
    """Isotropic running scales for the ``vec`` features of the obj, act and critic node sets.

    num_vec: {"obj": V_obj, "act": V_act, "critic": V_critic} vector features per set.
    floor: lower bound of the running RMS (so the scale is at most 1 / floor).
    State (buffers, saved in checkpoints): mean squared norm [V] and sample count per set.
    """

    def __init__(self, num_vec: dict[str, int], floor: float = 0.1) -> None:
        super().__init__()
        if floor <= 0:
            raise ValueError(f"normalizer floor must be > 0; got {floor}")
        self.floor = floor
        for name in NODE_SETS:
            self.register_buffer(f"{name}_mean_sq", torch.ones(num_vec[name], dtype=torch.float64))
            self.register_buffer(f"{name}_count", torch.zeros((), dtype=torch.float64))

    @classmethod
    def for_spec(cls, spec: TaskSpec, floor: float = 0.1) -> VecNormalizer:
        """A normalizer for the vector features of ``spec``'s obj, act and critic node sets."""
        return cls({"obj": len(spec.obj_vec), "act": len(spec.act_vec), "critic": len(spec.critic_vec)},
                   floor=floor)

    @torch.no_grad()
    def update(self, graph: Graph) -> None:
        """Fold the real nodes of ``graph`` into the running mean squared norms."""
        for name in NODE_SETS:
            nodes: NodeSet = getattr(graph, name)
            w = nodes.mask.to(torch.float64)[..., None]              # [B, N, 1]
            n = w.sum()
            if n == 0:
                continue
            sq = (nodes.vec.to(torch.float64) ** 2).sum(-1)           # [B, N, V]
            batch_mean = (sq * w).sum((0, 1)) / n
            mean, count = getattr(self, f"{name}_mean_sq"), getattr(self, f"{name}_count")
            # the first batch replaces the initial guess of 1
            mean.copy_(torch.where(count > 0, mean + (batch_mean - mean) * n / (count + n), batch_mean))
            count.add_(n)

    def scales(self, name: str) -> Tensor:
        """[V] float32 scale per vector feature of node set ``name``."""
        rms = getattr(self, f"{name}_mean_sq").sqrt().clamp_min(self.floor)
        return (1.0 / rms).float()

    def forward(self, graph: Graph, noise_std: float = 0.0, generator: torch.Generator | None = None
                ) -> Graph:
        """The graph with every node set's vectors scaled; optional Gaussian noise (std in
        normalized units, real nodes only) for training."""
        sets = {}
        for name in NODE_SETS:
            nodes: NodeSet = getattr(graph, name)
            vec = nodes.vec * self.scales(name).to(nodes.vec.device)[None, None, :, None]
            if noise_std > 0:
                noise = torch.randn(vec.shape, generator=generator, dtype=vec.dtype)
                vec = vec + noise_std * noise.to(vec.device) * nodes.mask[..., None, None]
            sets[name] = NodeSet(nodes.pos, vec, nodes.scalar, nodes.mask)
        return graph.replace(**sets)
