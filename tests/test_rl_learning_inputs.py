"""Inputs that make Rigid-Sliding learnable: the goal-heading actuator feature and init_std."""

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

import hepi
from hepi.nn import make_policy
from hepi.tasks.rigid_sliding import YAW_GAINS


def test_goal_heading_is_the_target_x_axis_and_steers_the_yaw_error_to_zero():
    task = hepi.make("rigid-sliding", 6, seed=4)
    obs = task.reset()
    names = task.spec.act_vec
    goal_yaw = Rotation.from_quat(task.goal_quat, scalar_first=True).as_euler("xyz")[:, 2]
    expected = np.stack([np.cos(goal_yaw), np.sin(goal_yaw), np.zeros(6)], 1)
    heading = obs.act.vec[:, 0, names.index("goal_heading")]
    np.testing.assert_allclose(heading.numpy(), expected, atol=1e-6)
    # v2 = goal_heading commands w = gain * sin(goal yaw - yaw) (closed form of the heading rule)
    yaw = task.qpos[:, 2].copy()
    a = torch.zeros(6, 1, 2, 2)
    a[:, 0, 1] = heading[:, :2] * 0.1  # small: inside the clamp and the rate limit
    task.step(a)
    rate = YAW_GAINS["heading"] * 0.1 * np.sin(goal_yaw - yaw)
    np.testing.assert_allclose(task.qpos[:, 2] - yaw, rate * task.dt, rtol=0.1, atol=1e-4)


@pytest.mark.parametrize("name", ["hepi", "transformer", "gnn", "empn"])
def test_init_std_sets_the_initial_std(name):
    task = hepi.make("rigid-sliding", 3, seed=0)
    obs = task.reset()
    options = {"ori_dim": 4, "hidden": 16} if name in ("hepi", "empn") else {"hidden": 16}
    policy = make_policy(name, task, init_std=0.3, **options)
    _, std = policy.mean_std(obs)
    torch.testing.assert_close(std, torch.full_like(std, 0.3))


def test_bad_init_std_names_the_field():
    with pytest.raises(ValueError, match="init_std"):
        make_policy("gnn", hepi.make("rigid-sliding", 1, seed=0).spec, init_std=0.0)
