"""Observation aids (features="assisted": the goal-heading feature) and init_std."""

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

import hepi
from hepi.nn import make_policy
from hepi.tasks.rigid_sliding import YAW_GAINS


@pytest.mark.parametrize(("task_id", "yaw_index"), [("rigid-sliding", 2), ("rigid-insertion", 3)])
def test_goal_heading_is_the_target_x_axis_and_steers_the_yaw_error_to_zero(task_id, yaw_index):
    task = hepi.make(task_id, 6, seed=4, features="assisted", yaw_rule="heading")
    obs = task.reset()
    names = task.spec.act_vec
    goal_yaw = Rotation.from_quat(task.goal_quat, scalar_first=True).as_euler("xyz")[:, 2]
    expected = np.stack([np.cos(goal_yaw), np.sin(goal_yaw), np.zeros(6)], 1)
    heading = obs.act.vec[:, 0, names.index("goal_heading")]
    np.testing.assert_allclose(heading.numpy(), expected, atol=1e-6)
    # v2 = goal_heading commands w = gain * sin(goal yaw - yaw) (closed form of the heading rule)
    yaw = task.qpos[:, yaw_index].copy()
    dim = task.spec.dim
    a = torch.zeros(6, 1, 2, dim)
    a[:, 0, 1] = heading[:, :dim] * 0.1  # small: inside the clamp and the rate limit
    task.step(a)
    rate = YAW_GAINS["heading"] * 0.1 * np.sin(goal_yaw - yaw)
    np.testing.assert_allclose(task.ctrl[:, yaw_index], rate, rtol=1e-5, atol=1e-7)  # the command
    turned = task.qpos[:, yaw_index] - yaw
    if task_id == "rigid-sliding":
        np.testing.assert_allclose(turned, rate * task.dt, rtol=0.1, atol=1e-4)
    else:  # insertion's force-limited servo has a deadbeat gain: a lag of about one physics step
        np.testing.assert_allclose(turned / (rate * task.dt), 0.75, atol=0.05)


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
