"""Rigid-Pushing: contact pushing, viscous floor friction, rewards, sample space, scripted success."""

import numpy as np
import torch
from scipy.spatial.transform import Rotation

import hepi
from hepi.tasks.rigid_pushing import FRICTION, ROD_GAP, ROD_RADIUS
from hepi.tasks.scripted import success_rate


def place(task, obj_xy, rod_xy):
    task.qpos[:, :2], task.qpos[:, 2], task.qpos[:, 3:5] = obj_xy, 0.0, rod_xy
    task.qvel[:] = 0.0


def test_rod_pushes_by_contact_only():
    task = hepi.make("rigid-pushing", 2, seed=0, shapes=("hexagon",))
    task.reset()
    place(task, [[0.0, 0.0], [0.0, 0.0]], [[-0.3, 0.0], [-0.3, 0.0]])
    a = torch.zeros(2, 1, 1, 2)
    a[0, 0, 0, 0] = 0.5  # env 0: towards the object
    a[1, 0, 0, 0] = -0.5  # env 1: away from it
    for _ in range(15):
        task.step(a)
    assert task.qpos[0, 0] > 0.05 and abs(task.qpos[0, 1]) < 0.01  # pushed along +x
    np.testing.assert_allclose(task.qpos[1, :3], 0.0, atol=1e-9)  # untouched
    rod_to_obj = task.qpos[0, 0] - task.qpos[0, 3]
    assert rod_to_obj > 0.1 - 0.005  # no deep penetration (hexagon inradius ~0.104 + rod)


def test_viscous_floor_friction_matches_its_closed_form():
    task = hepi.make("rigid-pushing", 1, seed=0, shapes=("star",))
    task.reset()
    place(task, [[0.0, 0.0]], [[1.0, 1.0]])
    task.qvel[0, :3] = [0.4, -0.2, 1.5]
    task.step(torch.zeros(1, 1, 1, 2))
    # free decay: v(t) = v0 exp(-c t / m) for x, y and w(t) = w0 exp(-c (Izz/m) t / Izz), the same
    # rate (m = 1 kg): the yaw damping is c Izz / m and the hinge has no extra rotor inertia
    decay = np.exp(-FRICTION * task.dt)
    np.testing.assert_allclose(task.qvel[0, :3], np.array([0.4, -0.2, 1.5]) * decay, rtol=0.02)


def test_reward_terms_and_observation():
    task = hepi.make("rigid-pushing", 3, seed=0)
    obs = task.reset()
    rng = np.random.default_rng(2)
    xy, yaw, rod = rng.uniform(-0.5, 0.5, (3, 2)), rng.uniform(-3, 3, 3), rng.uniform(-1, 1, (3, 2))
    task.qpos[:, :2], task.qpos[:, 2], task.qpos[:, 3:5] = xy, yaw, rod
    terms = task.reward_terms(None, None)
    goal = Rotation.from_quat(task.goal_quat, scalar_first=True)
    np.testing.assert_allclose(terms["goal"], np.linalg.norm(xy, axis=1), rtol=1e-12)
    np.testing.assert_allclose(terms["object"], np.linalg.norm(xy - rod, axis=1), rtol=1e-12)
    angle = (Rotation.from_euler("z", yaw[:, None]) * goal.inv()).magnitude()
    np.testing.assert_allclose(terms["rot"], angle, atol=1e-9)
    assert task.N_LAST == 5 and task.REWARD_WEIGHTS["goal"] == (-0.8, -8.0)
    assert task.spec.obj_vec == ("pos", "d_target", "obj_vel") and task.spec.action_shape == (1, 1, 2)
    task.qvel[:, :2] = [[0.1, 0.2], [0.0, -0.3], [0.5, 0.0]]
    obs = task.observe()
    m = obs.obj.mask
    expected = torch.tensor([[0.1, 0.2, 0.0], [0.0, -0.3, 0.0], [0.5, 0.0, 0.0]])
    for b in range(3):
        torch.testing.assert_close(obs.obj.vec[b, m[b], 2], expected[b].expand(int(m[b].sum()), 3))


def test_sample_space():
    task = hepi.make("rigid-pushing", 256, seed=0)
    task.reset()
    xy, rod = task.qpos[:, :2], task.qpos[:, 3:5]
    assert np.abs(xy).max() <= 0.5 and xy.min() < -0.45 and xy.max() > 0.45
    gap = np.linalg.norm(rod - xy, axis=1) - task.shape_radius - ROD_RADIUS
    assert gap.min() >= ROD_GAP[0] - 1e-9 and gap.max() <= ROD_GAP[1] + 1e-9


def test_scripted_controller_succeeds():
    assert success_rate(hepi.make("rigid-pushing", 60, seed=3)) >= 0.6
