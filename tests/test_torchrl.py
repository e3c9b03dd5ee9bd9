"""The TorchRL environment (hepi.torchrl): specs of every task, seeded resets equal to the native
task's, the horizon (last obs in "next", the started episodes after the reset), HEPi and the critic
as TensorDict modules in a collector and PPO's loss."""

import pytest
import torch
from torchrl.collectors import Collector
from torchrl.envs.utils import check_env_specs
from torchrl.objectives import ClipPPOLoss

import hepi
from hepi.nn import make_critic, make_policy
from hepi.torchrl import HepiTorchRLEnv, actor, graph_tensordict, value


def same_graph(td, graph) -> bool:
    expected = graph_tensordict(graph, torch.zeros(graph.batch_size, 1, dtype=torch.bool))
    return all(torch.equal(td[key], expected[key]) for key in expected.keys(True, True) if key != "success")


@pytest.mark.parametrize("task", hepi.list_tasks())
def test_check_env_specs(task):
    env = hepi.make_torchrl(task, 2, seed=0, nthread=1)
    assert isinstance(env, HepiTorchRLEnv) and env.batch_size == torch.Size([2])
    check_env_specs(env)


def test_seeded_reset_and_the_horizon_match_the_native_task():
    B, task = 2, "rope-closing"
    env = hepi.make_torchrl(task, B, seed=0, nthread=1)
    env.set_seed(5)
    td = env.reset()
    native = hepi.make(task, B, seed=5, nthread=1)
    ahead = hepi.make(task, B, seed=5, nthread=1)
    ahead.HORIZON = 10**6  # never resets: its obs at the horizon is the one before the reset
    assert same_graph(td, native.reset()) and same_graph(td, ahead.reset())
    action = torch.full(env.action_spec.shape, 0.4)
    for t in range(1, native.HORIZON + 1):
        td["action"] = action
        stepped, td = env.step_and_maybe_reset(td)
        graph, *_ = native.step(action)
        a_graph = ahead.step(action)[0]
        assert bool(stepped["next", "truncated"].all()) == (t == native.HORIZON)
        if t < native.HORIZON:
            assert same_graph(td, graph)
    assert same_graph(stepped["next"], a_graph)  # the episodes' last obs
    assert same_graph(td, graph)  # the reset that followed gave the episodes the task started
    assert not same_graph(td, a_graph) and env.task.episode_step == 0 and not td["done"].any()


def test_a_partial_reset_mid_episode_is_one_clear_line():
    env = hepi.make_torchrl("rigid-sliding", 2, seed=0, nthread=1)
    env.reset()
    with pytest.raises(ValueError) as err:
        env.reset(env.reset().set("_reset", torch.tensor([[True], [False]])))
    assert len(str(err.value).splitlines()) == 1 and "one episode clock" in str(err.value)


def test_hepi_and_the_critic_in_a_collector_and_ppo_loss():
    env = hepi.make_torchrl("rigid-sliding", 3, seed=0, nthread=1)
    policy, critic = make_policy("hepi", env.task), make_critic(env.task)
    pi, v = actor(policy, env), value(critic, env)
    assert {id(p) for p in pi.parameters()} == {id(p) for p in policy.parameters()}
    collector = Collector(env, pi, frames_per_batch=12, total_frames=12,
                          auto_register_policy_transforms=False)
    batch = next(iter(collector))
    assert batch.batch_size == torch.Size([3, 4]) and batch["action"].shape == (3, 4, 1, 2, 2)
    loss = ClipPPOLoss(pi, v)
    loss.make_value_estimator(gamma=0.99, lmbda=0.95)
    with torch.no_grad():
        loss.value_estimator(batch)
    terms = loss(batch)
    total = terms["loss_objective"] + terms["loss_critic"] + terms["loss_entropy"]
    total.backward()
    assert all(p.grad is not None for p in policy.parameters() if p.requires_grad)
    assert next(critic.parameters()).grad is not None
    collector.shutdown()
