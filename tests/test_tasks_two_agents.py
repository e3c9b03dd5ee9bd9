"""Rigid-Insertion-Two-Agents: scene sampling, grip constraint, actions, rewards, scripted success."""

import numpy as np
import torch
from scipy.spatial.transform import Rotation

import hepi
from hepi.tasks.scripted import success_rate


def rotations(quat):
    return Rotation.from_quat(quat, scalar_first=True)


def test_sample_space_is_the_rotated_base_scene():
    task = hepi.make("rigid-insertion-two-agents", 256, seed=0)
    task.reset()
    pos, quat = task.object_pose()
    scene = rotations(task.goal_quat)
    # the target's x axis covers the upper hemisphere
    x_axis = scene.apply([1.0, 0.0, 0.0])
    assert x_axis[:, 2].min() >= -1e-9 and x_axis[:, 2].max() > 0.95 and x_axis[:, 2].min() < 0.05
    pitch_yaw = scene.as_euler("ZYX")  # intrinsic z then y: (yaw, pitch, roll=0)
    np.testing.assert_allclose(pitch_yaw[:, 2], 0.0, atol=1e-9)
    assert pitch_yaw[:, 1].min() >= -np.pi / 2 - 1e-9 and pitch_yaw[:, 1].max() <= 1e-9
    base = scene.inv().apply(pos)  # the object's start in the base frame
    lo, hi = np.array([0.25, -0.75, 0.5]), np.array([0.75, 0.75, 1.25])
    assert np.all(base >= lo - 0.02) and np.all(base <= hi + 0.02)  # warm-up moves it a little
    relative = scene.inv() * rotations(quat)  # a turn about the base z axis only
    np.testing.assert_allclose(relative.as_rotvec()[:, :2], 0.0, atol=0.02)
    assert np.abs(relative.as_rotvec()[:, 2]).max() > 3.0


def test_actuators_hold_the_grip_points():
    task = hepi.make("rigid-insertion-two-agents", 8, seed=1)
    obs = task.reset()
    pos, quat = task.object_pose()
    grips = pos[:, None] + np.stack([rotations(quat).apply([0, s * 0.05, 0]) for s in (1, -1)], axis=1)
    np.testing.assert_allclose(task.actuator_pos(), grips, atol=2e-3)
    torch.testing.assert_close(obs.act.pos, torch.from_numpy(task.actuator_pos()).float())
    assert obs.act.pos.shape == (8, 2, 3) and task.spec.action_shape == (2, 1, 3)


def test_common_and_differential_commands():
    task = hepi.make("rigid-insertion-two-agents", 2, seed=2, shapes=("hexagon",))
    task.reset()
    p0, q0 = task.object_pose()
    a = torch.zeros(2, 2, 1, 3)
    a[:, :, 0, 0] = 0.5  # both actuators +x
    for _ in range(5):
        task.step(a)
    p1, q1 = task.object_pose()
    np.testing.assert_allclose(p1 - p0, [[0.5 * 5 * task.dt, 0, 0]] * 2, atol=0.02)
    assert np.all((rotations(q1).inv() * rotations(q0)).magnitude() < 0.05)
    # opposite velocities normal to the grip axis turn the object about the third axis
    pos, quat = task.object_pose()
    grip_axis = rotations(quat).apply([0, 1, 0])
    normal = rotations(quat).apply([1, 0, 0])
    a = torch.zeros(2, 2, 1, 3)
    a[:, 0, 0] = torch.from_numpy(0.3 * normal).float()
    a[:, 1, 0] = torch.from_numpy(-0.3 * normal).float()
    for _ in range(3):
        task.step(a)
    turn = (rotations(task.object_pose()[1]) * rotations(quat).inv()).as_rotvec()
    expected_axis = np.cross(grip_axis, normal)  # (+y) x (+x) = -z in the body frame
    angle = np.linalg.norm(turn, axis=1)
    assert np.all(angle > 0.1)  # the object's damping bounds the rate (about 2 rad/s here)
    assert np.all((turn * expected_axis).sum(1) / angle > 0.9)


def test_reward_terms_on_hand_made_states():
    task = hepi.make("rigid-insertion-two-agents", 3, seed=0)
    task.reset()
    rng = np.random.default_rng(4)
    pos, quat = rng.normal(size=(3, 3)), Rotation.random(3, random_state=5)
    task.qpos[:, :3], task.qpos[:, 3:7] = pos, quat.as_quat(scalar_first=True)
    terms = task.reward_terms(None, None)
    np.testing.assert_allclose(terms["goal"], np.linalg.norm(pos, axis=1), rtol=1e-12)
    np.testing.assert_allclose(terms["rot"], (quat * rotations(task.goal_quat).inv()).magnitude(), atol=1e-9)
    assert set(terms) == set(task.REWARD_WEIGHTS)


def test_scripted_controller_succeeds():
    assert success_rate(hepi.make("rigid-insertion-two-agents", 32, seed=5)) >= 0.85
