"""The Gymnasium environments (hepi.gym): registration, check_env on every task, seeded resets equal
to the native task's, the batched vector env and its same-step autoreset at the horizon, bad input."""

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import hepi
from hepi.gym import env_id
from hepi.gym.env import HepiEnv, HepiVectorEnv, batch_seed
from hepi.gym.spaces import to_numpy


def assert_same(a, b):
    """Two observations (nested dicts of arrays, or arrays) are equal, key for key."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys()
        for key in a:
            assert_same(a[key], b[key])
    else:
        assert a.dtype == b.dtype and a.shape == b.shape
        np.testing.assert_array_equal(a, b)


def one_line(excinfo) -> str:
    message = str(excinfo.value)
    assert len(message.splitlines()) == 1, message
    return message


def test_every_task_is_registered_and_import_hepi_does_not_import_gymnasium():
    assert {env_id(t) for t in hepi.list_tasks()} <= set(gym.registry)
    assert env_id("rigid-insertion-two-agents") == "hepi/RigidInsertionTwoAgents-v0"
    code = ("import sys, hepi; assert 'gymnasium' not in sys.modules; import gymnasium; "
            "assert 'hepi/RopeClosing-v0' in gymnasium.registry, 'not registered after the import'")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


@pytest.mark.parametrize("task", hepi.list_tasks())
def test_check_env(task):
    env = gym.make(env_id(task))
    with warnings.catch_warnings():
        warnings.filterwarnings("error")
        warnings.filterwarnings("ignore", message=".*infinity")  # positions and vectors are unbounded
        check_env(env.unwrapped)
        if task in ("rigid-sliding", "rope-closing"):
            flat = gym.make(env_id(task), obs_mode="flat")
            check_env(flat.unwrapped)
            assert flat.observation_space.shape == flat.reset()[0].shape


@pytest.mark.parametrize("task", ["rigid-sliding", "rope-closing", "cloth-hanging"])
def test_seeded_reset_reproduces_the_native_scenes(task):
    envs = gym.make_vec(env_id(task), num_envs=3, features="paper")
    assert isinstance(envs, HepiVectorEnv) and envs.task.num_envs == 3  # one batched task
    obs, info = envs.reset(seed=7)
    assert info == {} and obs in envs.observation_space
    assert_same(obs, to_numpy(hepi.make(task, 3, seed=7).reset(), "dict"))
    seeds = [4, 5, 6]
    assert_same(envs.reset(seed=seeds)[0], to_numpy(hepi.make(task, 3, seed=batch_seed(seeds, 3)).reset(),
                                                    "dict"))
    again = envs.reset()[0]  # the next scenes of the RNG, not the seeded ones again
    assert not np.array_equal(again["obj"]["pos"], obs["obj"]["pos"])


def test_vector_env_steps_the_batch_and_resets_at_the_horizon_in_the_same_step():
    """Lockstep with the native task: the same observations every step; at the horizon all envs
    truncated, the new episodes' first obs returned, final_obs what the task saw before the reset."""
    B, task = 3, "rigid-sliding"
    envs = HepiVectorEnv(task, B, seed=2, nthread=1)
    assert envs.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    native = hepi.make(task, B, seed=2, nthread=1)
    ahead = hepi.make(task, B, seed=2, nthread=1)
    ahead.HORIZON = 10**6  # never resets: its obs at the horizon is the one before the reset
    assert_same(envs.reset()[0], to_numpy(native.reset(), "dict"))
    ahead.reset()
    rng = np.random.default_rng(0)
    for t in range(1, native.HORIZON + 1):
        action = rng.uniform(-1, 1, envs.action_space.shape).astype(np.float32)
        obs, reward, terminated, truncated, info = envs.step(action)
        n_obs, n_reward, _, n_truncated, n_info = native.step(torch.from_numpy(action))
        a_obs = ahead.step(torch.from_numpy(action))[0]
        assert_same(obs, to_numpy(n_obs, "dict"))
        assert obs in envs.observation_space
        assert reward.shape == (B,) and terminated.dtype == truncated.dtype == np.bool_
        np.testing.assert_array_equal(reward, n_reward.numpy())
        np.testing.assert_array_equal(info["success"], n_info["success"].numpy())
        assert not terminated.any() and truncated.all() == (t == native.HORIZON)
        if t < native.HORIZON:
            assert "final_obs" not in info
    assert info["_final_obs"].all() and info["_final_info"].all()
    assert_same(info["final_obs"], to_numpy(a_obs, "dict"))
    assert not np.array_equal(info["final_obs"]["obj"]["pos"], obs["obj"]["pos"])  # obs: a new episode
    assert info["final_info"]["success"].shape == (B,) and info["final_info"]["episode_step"][0] == 100
    assert info["episode_step"][0] == native.HORIZON


def test_single_env_returns_the_last_obs_at_the_horizon_then_the_started_episode():
    env = HepiEnv("rope-closing", obs_mode="flat", seed=1)
    ahead = hepi.make("rope-closing", 1, seed=1, nthread=1)
    ahead.HORIZON = 10**6
    env.reset()
    ahead.reset()
    action = np.full(env.action_space.shape, 0.3, dtype=np.float32)
    for _ in range(env.task.HORIZON):
        obs, reward, terminated, truncated, info = env.step(action)
        a_obs = ahead.step(torch.from_numpy(action).reshape(1, *ahead.action_shape))[0]
    assert truncated and not terminated and isinstance(reward, float) and isinstance(info["success"], bool)
    np.testing.assert_array_equal(obs, to_numpy(a_obs, "flat")[0])
    first = env.reset()[0]
    assert not np.array_equal(first, obs)
    np.testing.assert_array_equal(first, to_numpy(env.task.observe(), "flat")[0])
    assert env.task.episode_step == 0


def test_bad_input_gives_one_clear_line():
    with pytest.raises(gym.error.Error) as err:
        gym.make("hepi/RigidSlidding-v0")
    assert "RigidSlidding" in one_line(err)
    envs = HepiVectorEnv("rigid-sliding", 2, nthread=1)
    envs.reset()
    good = np.zeros(envs.action_space.shape, np.float32)
    with pytest.raises(ValueError) as err:
        envs.step(good[:, 0])
    assert "action shape must be (2, 1, 2, 2)" in one_line(err)
    with pytest.raises(ValueError) as err:
        envs.step(good.astype(np.int64))
    assert "dtype" in one_line(err)
    with pytest.raises(ValueError) as err:
        envs.step(np.where(good == 0, np.nan, good))
    assert "NaN" in one_line(err)
    with pytest.raises(ValueError) as err:
        envs.reset(seed=[1, 2, 3])
    assert "one per env (2), got 3" in one_line(err)
    with pytest.raises(ValueError) as err:
        gym.make("hepi/RigidSliding-v0", obs_mode="graph")
    assert "obs_mode" in one_line(err)
    with pytest.raises(ValueError) as err:
        gym.make("hepi/RigidSliding-v0", shape="plus")
    assert "unknown option" in one_line(err)
    with pytest.raises(TypeError) as err, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Gymnasium's own warning: not in metadata["render_modes"]
        gym.make("hepi/RigidSliding-v0", render_mode="rgb_array")
    assert "do not render" in one_line(err)
    flat = gym.make("hepi/RigidSliding-v0", obs_mode="flat")
    flat.reset()
    with pytest.raises(ValueError) as err:
        flat.step(np.zeros((1, 2, 2), np.float32))
    assert "action shape must be (4,) (A * n_vec * dim)" in one_line(err)
