"""Rigid-Insertion: rewards, hole contact, sample space, actions, scripted success."""

import numpy as np
import torch
from scipy.spatial.transform import Rotation

import hepi
from hepi.tasks import shapes
from hepi.tasks.scripted import success_rate


def test_reward_terms_and_success_on_hand_made_states():
    task = hepi.make("rigid-insertion", 3, seed=0)
    task.reset()
    rng = np.random.default_rng(1)
    p, yaw = rng.uniform(-1, 1, (3, 3)), rng.uniform(-3, 3, 3)
    task.qpos[:, :3], task.qpos[:, 3] = p, yaw
    goal = Rotation.from_quat(task.goal_quat, scalar_first=True)
    terms = task.reward_terms(None, None)
    np.testing.assert_allclose(terms["goal"], np.linalg.norm(p, axis=1), rtol=1e-12)
    np.testing.assert_allclose(terms["z"], np.abs(p[:, 2]), rtol=1e-12)
    angle = (Rotation.from_euler("z", yaw[:, None]) * goal.inv()).magnitude()
    np.testing.assert_allclose(terms["rot"], angle, atol=1e-9)
    goal_yaw = goal.as_euler("xyz")[:, 2]
    task.qpos[:, :3] = [[0.01, 0.0, -0.01], [0.01, 0.0, 0.03], [0.0, 0.06, 0.0]]
    task.qpos[:, 3] = goal_yaw + 0.1
    assert task.success().tolist() == [True, False, False]
    assert task.spec.action_shape == (1, 2, 3) and task.spec.grid == "hemisphere"


def test_sample_space_and_insertion_shapes():
    task = hepi.make("rigid-insertion", 256, seed=0)
    task.reset()
    q = task.qpos
    t = shapes.get_shape("plus").thickness
    bottom = q[:, 2] - t / 2 - t / 2  # height of the object's bottom above the plate's top
    assert np.abs(q[:, :2]).max() <= 1.0 and q[:, :2].min() < -0.9 and q[:, :2].max() > 0.9
    assert bottom.min() >= -1e-6 and bottom.max() <= 0.5 + 1e-6
    assert bottom.min() < 0.05 and bottom.max() > 0.45
    assert set(task.shapes) == set(shapes.INSERTION_SHAPES) and "a-shape" not in task.shapes


def test_z_command_and_plate_blocks_a_misaligned_object():
    task = hepi.make("rigid-insertion", 2, seed=0, shapes=("hexagon",))
    task.reset()
    goal_yaw = Rotation.from_quat(task.goal_quat, scalar_first=True).as_euler("xyz")[:, 2]
    task.qpos[:, :2] = 0.0  # above the hole
    task.qpos[:, 2] = 0.2
    task.qpos[:, 3] = goal_yaw + np.array([0.0, 0.5])  # env 1 turned 0.5 rad off the hole
    a = torch.zeros(2, 1, 2, 3)
    a[:, 0, 0, 2] = -0.5  # straight down
    task.step(a)
    np.testing.assert_allclose(task.qpos[:, 2], 0.2 - 0.5 * task.dt, rtol=0.05)
    for _ in range(30):
        task.step(a)
    t = task.thickness
    assert task.qpos[0, 2] < -t  # aligned: passes through the hole
    assert task.qpos[1, 2] > t - 0.01  # misaligned: rests on the plate's top
    assert np.all(np.abs(task.qpos[:, :2]) < 0.01)


def test_scripted_controller_succeeds():
    assert success_rate(hepi.make("rigid-insertion", 32, seed=5)) >= 0.9


def test_force_limited_servos_settle_on_the_command_without_a_limit_cycle():
    """Deadbeat gains: with kv above m / dt a clamped step overshoots and the velocity cycles."""
    task = hepi.make("rigid-insertion", 6, seed=4)
    task.reset()
    a = torch.zeros(6, 1, 2, 3)
    a[:, 0, 0] = torch.tensor([0.3, -0.2, 0.1])  # up and sideways: no contact with the plate
    a[:, 0, 1] = torch.from_numpy(task.goal_heading).float() * 0.1  # a yaw command
    for _ in range(3):
        task.step(a)
    assert np.all(np.abs(task.ctrl[:, 3]) > 0.01)
    np.testing.assert_allclose(task.qvel[:, :4], task.ctrl[:, :4], rtol=0.02, atol=1e-3)
