"""The contract every policy of ``hepi.nn.factory.POLICIES`` keeps, on every registered task's real
observation (a MuJoCo reset and a few random steps): it builds on the task's spec, its mean and
std have the action's shape and are finite (std > 0), and a loss of its distribution backpropagates
finite gradients into every parameter. The critic serves every task too. A new name in POLICIES
is checked here without an entry (docs/ARCHITECTURE.md, "Add a model")."""

import pytest
import torch

import hepi
from hepi.nn import POLICIES, make_critic, make_policy

pytestmark = pytest.mark.usefixtures("one_thread")


@pytest.fixture(scope="module")
def observations():
    """{task id: (spec, obs)}: a real observation of 2 envs of every task, after 3 random steps."""
    out = {}
    g = torch.Generator().manual_seed(0)
    for task_id in hepi.list_tasks():
        task = hepi.make(task_id, 2, seed=0)
        obs = task.reset()
        for _ in range(3):
            obs, *_ = task.step(torch.rand(2, *task.action_shape, generator=g) * 2 - 1)
        out[task_id] = (task.spec, obs)
    return out


@pytest.mark.parametrize("name", list(POLICIES))
def test_policy_serves_every_task_and_trains(name, observations):
    for task_id, (spec, obs) in observations.items():
        torch.manual_seed(0)
        policy = make_policy(name, spec)
        mean, std = policy.mean_std(obs)
        shape = (obs.batch_size, *spec.action_shape)
        assert mean.shape == shape and std.shape == shape, task_id
        assert torch.isfinite(mean).all() and torch.isfinite(std).all() and (std > 0).all(), task_id
        dist = policy(obs)
        action = dist.sample()
        assert action.shape == shape and dist.log_prob(action).shape == (obs.batch_size,), task_id
        loss = -dist.log_prob(action + 0.1).mean() + mean.square().mean()
        loss.backward()
        grads = {n: p.grad for n, p in policy.named_parameters()}
        missing = [n for n, g in grads.items() if g is None]
        assert not missing, (task_id, missing)
        assert all(torch.isfinite(g).all() for g in grads.values()), task_id
        assert sum(g.abs().sum() for g in grads.values()) > 0, task_id


def test_the_critic_serves_every_task(observations):
    for task_id, (spec, obs) in observations.items():
        critic = make_critic(spec)
        values = critic(obs)
        assert values.shape == (obs.batch_size,) and torch.isfinite(values).all(), task_id
        values.sum().backward()
        assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in critic.parameters()), task_id
