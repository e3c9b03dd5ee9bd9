"""ShardedBackward: the gradient of the sharded batch equals the whole batch's, on worker threads."""

import pytest
import torch

from hepi.nn import make_policy
from hepi.nn.parallel import ShardedBackward
from hepi.nn.synthetic import SPECS, random_graph


def _loss(policy, graph):
    mean, std = policy.mean_std(graph)
    per_sample = mean.square().flatten(1).sum(1) + std.flatten(1).sum(1)
    return per_sample.mean(), {"mean_abs": mean.abs().mean()}


@pytest.mark.parametrize("workers", (1, 2, 3))
def test_sharded_gradient_equals_the_whole_batch_gradient(workers):
    torch.manual_seed(0)
    spec = SPECS["rigid-sliding"]
    policy = make_policy("hepi", spec, ori_dim=8, hidden=16).double()
    graph = random_graph(spec, 7, seed=1)
    graph = type(graph)(
        *(
            type(n)(n.pos.double(), n.vec.double(), n.scalar.double(), n.mask)
            for n in (graph.obj, graph.act, graph.critic)
        ),
        dict(graph.edges),
    )
    loss, stats = _loss(policy, graph)
    loss.backward()
    expected = [p.grad.clone() for p in policy.parameters()]
    policy.zero_grad(set_to_none=True)
    threads = torch.get_num_threads()
    shards = ShardedBackward(workers)
    got_loss, got_stats = shards(lambda s: _loss(policy, graph.index(s)), graph.batch_size)
    assert torch.get_num_threads() == threads  # the caller's setting is restored
    torch.testing.assert_close(got_loss, loss.detach())
    # per-shard means weighted by shard size: the stat of the whole batch
    torch.testing.assert_close(got_stats["mean_abs"], stats["mean_abs"].detach())
    for p, g in zip(policy.parameters(), expected, strict=True):
        torch.testing.assert_close(p.grad, g)
    shards.close()


def test_bad_worker_counts_and_empty_batches_are_rejected():
    with pytest.raises(ValueError, match="shards: must be a positive int"):
        ShardedBackward(0)
    with pytest.raises(ValueError, match="size: must be >= 1"):
        ShardedBackward(1)(lambda s: (torch.zeros(()), {}), 0)
