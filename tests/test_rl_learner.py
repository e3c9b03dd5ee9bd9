"""The learner's pieces: every executor computes the minibatch loss and gradient of one process
(the loss of ``Losses.of_minibatch``), and the episode totals of training and evaluation."""

import pytest
import torch

from hepi.rl.episodes import EpisodeStats
from hepi.rl.executor import LocalExecutor, ProcessExecutor
from hepi.rl.losses import normalized_advantages
from hepi.rl.trainer import Trainer


def test_every_executor_gives_the_loss_and_gradient_of_the_whole_minibatch(tiny_train_config):
    """This thread, two worker threads and two processes: the minibatch's mean loss, statistics and
    gradients of the loss computed on the whole minibatch at once (bit for bit in this thread, to
    float32 round-off in shards)."""
    trainer = Trainer(tiny_train_config(), progress=False)
    learner, fraction_done = trainer.learner, 0.5
    samples, _ = learner.collect()
    idx = torch.randperm(samples.size, generator=torch.Generator().manual_seed(0))[:64]
    params = learner.networks.parameters()

    def backward(executor):
        for p in params:
            p.grad = None
        executor.load(samples)
        loss, stats = executor.backward(idx, fraction_done)
        return loss, stats, [p.grad.clone() for p in params]

    losses = learner.losses
    loss, stats = losses(samples.index(idx), normalized_advantages(samples.advantages[idx]), fraction_done)
    loss.backward()
    want = [p.grad.clone() for p in params]
    assert isinstance(learner.executor, LocalExecutor)
    executors = [learner.executor, LocalExecutor(losses, shards=2)]
    executors.append(ProcessExecutor(2, losses, trainer.cfg, trainer.spec))
    try:
        for executor in executors:
            got_loss, got_stats, got_grads = backward(executor)
            if executor is learner.executor:  # one shard in this thread: the same operations
                assert torch.equal(got_loss, loss.detach())
                assert all(torch.equal(g, w) for g, w in zip(got_grads, want, strict=True))
            torch.testing.assert_close(got_loss, loss.detach(), rtol=1e-5, atol=1e-6)
            assert got_stats.keys() == stats.keys()
            for k, v in stats.items():
                assert float(got_stats[k]) == pytest.approx(float(v), rel=1e-4, abs=1e-6), k
            for g, w in zip(got_grads, want, strict=True):
                torch.testing.assert_close(g, w, rtol=1e-4, atol=1e-6)
    finally:
        for executor in executors:
            executor.close()


def test_episode_stats_count_each_ended_episode_once():
    """Two envs; env 0's episode ends at step 1 and again at step 3, env 1's at step 3: three
    episodes, each with its own return, success and term sum x dt; none before the first end."""
    stats = EpisodeStats(2, dt=0.5)
    assert stats.summary() == {}
    steps = [  # reward, term, ended, success
        ([1.0, 2.0], [1.0, 0.0], [False, False], [False, False]),
        ([3.0, 2.0], [1.0, 2.0], [True, False], [True, False]),
        ([5.0, 2.0], [2.0, 2.0], [False, False], [False, False]),
        ([7.0, 2.0], [2.0, 2.0], [True, True], [False, True]),
    ]
    for reward, term, ended, success in steps:
        stats.add(
            torch.tensor(reward), {"goal": torch.tensor(term)}, torch.tensor(ended), torch.tensor(success)
        )
    returns = torch.tensor([4.0, 12.0, 8.0], dtype=torch.float64)
    got = stats.summary()
    assert got == {
        "return_mean": pytest.approx(returns.mean().item()),
        "return_std": pytest.approx(returns.std(unbiased=False).item()),
        "success_rate": pytest.approx(2 / 3),
        "num_episodes": 3,
        "term/goal": pytest.approx((2.0 + 4.0 + 6.0) / 3 * 0.5),
    }
