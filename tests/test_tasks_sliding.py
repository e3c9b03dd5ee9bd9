"""Rigid-Sliding: rewards, observation graph, sample space, action semantics, scripted success."""

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

import hepi
from hepi.graph import knn
from hepi.tasks import shapes
from hepi.tasks.scripted import success_rate

LOW = {"triangle": 6, "diamond": 8, "pentagon": 10, "hexagon": 12, "t-shape": 16, "star": 20,
       "plus": 24, "a-shape": 23, "e-shape": 24, "heart": 25}


def test_reward_terms_match_paper_formulas_on_hand_made_states():
    task = hepi.make("rigid-sliding", 3, seed=0)
    task.reset()
    rng = np.random.default_rng(0)
    xy, yaw, goal_yaw = rng.uniform(-1, 1, (3, 2)), rng.uniform(-3, 3, 3), rng.uniform(-3, 3, 3)
    vel = rng.normal(size=(3, 3))
    task.qpos[:, :2], task.qpos[:, 2], task.qvel[:] = xy, yaw, vel
    task.set_goal(np.arange(3), np.array([0, 0, task.thickness / 2]), Rotation.from_euler(
        "z", goal_yaw[:, None]).as_quat(scalar_first=True))
    act, prev = rng.uniform(-1, 1, (3, 1, 2, 2)), rng.uniform(-1, 1, (3, 1, 2, 2))
    terms = task.reward_terms(act, prev)
    r_obj, r_goal = Rotation.from_euler("z", yaw[:, None]), Rotation.from_euler("z", goal_yaw[:, None])
    angle = (r_obj * r_goal.inv()).magnitude()
    np.testing.assert_allclose(terms["goal"], np.hypot(xy[:, 0], xy[:, 1]), rtol=1e-12)
    np.testing.assert_allclose(terms["rot"], angle, atol=1e-9)
    speed = np.hypot(vel[:, 0], vel[:, 1]) + np.abs(vel[:, 2])
    np.testing.assert_allclose(terms["obj_vel"], speed, rtol=1e-12)
    np.testing.assert_allclose(terms["action_rate"], np.sqrt(((act - prev) ** 2).sum((1, 2, 3))), rtol=1e-12)
    # the success flag follows the documented thresholds
    task.qpos[:, :2] = [[0.01, 0.0], [0.06, 0.0], [0.0, 0.0]]
    task.qpos[:, 2] = goal_yaw + np.array([0.1, 0.0, 0.3])
    assert task.success().tolist() == [True, False, False]


@pytest.mark.parametrize("resolution", ["low", "high"])
def test_node_counts_match_the_table(resolution):
    task = hepi.make("rigid-sliding", 10, seed=0, resolution=resolution)
    obs = task.reset()
    counts = obs.obj.mask.sum(1).tolist()
    expected = [shapes.get_shape(s).num_keypoints(resolution) for s in shapes.SHAPES]
    assert counts == expected
    if resolution == "low":
        assert counts == [LOW[s] for s in shapes.SHAPES]
    assert obs.obj.pos.shape[1] == task.spec.num_obj == max(expected)
    assert obs.critic.pos.shape[1] == task.spec.num_critic
    assert obs.obj.vec.shape[2] == len(task.spec.obj_vec)
    assert obs.act.scalar.shape[2] == len(task.spec.act_scalar)
    assert obs.critic.vec.shape[2] == len(task.spec.critic_vec)


def test_shapes_in_equal_blocks_and_edges_from_own_shape():
    task = hepi.make("rigid-sliding", 6, seed=0, shapes=("triangle", "plus", "star"))
    obs = task.reset()
    assert obs.obj.mask.sum(1).tolist() == [6, 6, 24, 24, 20, 20]
    own = knn(obs.obj.pos, obs.obj.mask, 3)  # kNN on the observed keypoints of each sample
    d_own = torch.cdist(obs.obj.pos, obs.obj.pos).gather(2, own)
    d_edges = torch.cdist(obs.obj.pos, obs.obj.pos).gather(2, obs.edges["obj->obj"])
    torch.testing.assert_close(d_edges.sort(-1).values, d_own.sort(-1).values, atol=1e-5, rtol=0)
    assert obs.edges["act->act"] is None and obs.edges["obj->act"] is None


def test_observation_features_are_consistent():
    task = hepi.make("rigid-sliding", 4, seed=1)
    obs = task.reset()
    m = obs.obj.mask
    assert torch.all(obs.obj.pos[..., 2] == 0) and torch.all(obs.obj.vec[..., 2] == 0)
    # d_target is (target keypoint - keypoint); the target is at the origin
    pos, dt = obs.obj.vec[:, :, 0], obs.obj.vec[:, :, 1]
    torch.testing.assert_close(pos[m], obs.obj.pos[m])
    goal_kp = pos + dt
    # rigid: every target keypoint is as far from the target centre as the keypoint from the gripper
    radius = (obs.obj.pos - obs.act.pos).norm(dim=-1)
    torch.testing.assert_close(goal_kp.norm(dim=-1)[m], radius[m], atol=1e-5, rtol=0)
    assert torch.equal(obs.obj.scalar[..., :2][m], torch.tensor([1.0, 0.0]).expand(int(m.sum()), 2))
    assert torch.equal(obs.act.scalar[..., :2], torch.tensor([0.0, 1.0]).expand(4, 1, 2))
    n = obs.obj.pos.shape[1]
    torch.testing.assert_close(obs.critic.vec[:, :n, :2], obs.obj.vec)
    torch.testing.assert_close(obs.critic.vec[:, n:, 2:], obs.act.vec)


def test_sample_space_bounds_and_coverage():
    task = hepi.make("rigid-sliding", 256, seed=0, shapes=("hexagon",))
    task.reset()
    xy, yaw = task.qpos[:, :2], task.qpos[:, 2]
    goal_yaw = Rotation.from_quat(task.goal_quat, scalar_first=True).as_euler("xyz")[:, 2]
    assert np.abs(xy).max() <= 1.0 and np.abs(yaw).max() <= np.pi
    assert xy.min(0).max() < -0.9 and xy.max(0).min() > 0.9
    assert yaw.min() < -2.9 and yaw.max() > 2.9 and goal_yaw.min() < -2.9 and goal_yaw.max() > 2.9
    np.testing.assert_allclose(task.goal_pos[:, :2], 0.0)


def test_plus_x_command_moves_plus_x():
    task = hepi.make("rigid-sliding", 2, seed=0)
    task.reset()
    before = task.qpos.copy()
    a = torch.zeros(2, 1, 2, 2)
    a[:, 0, 0, 0] = 0.5
    for _ in range(5):
        task.step(a)
    moved = task.qpos - before
    np.testing.assert_allclose(moved[:, 0], 0.5 * 5 * task.dt, rtol=0.05)  # velocity tracked
    np.testing.assert_allclose(moved[:, 1:], 0.0, atol=1e-9)


@pytest.mark.parametrize("rule", ["along", "heading", "target"])
def test_yaw_rule_turns_the_right_way(rule):
    task = hepi.make("rigid-sliding", 2, seed=0, yaw_rule=rule)
    task.reset()
    before = task.qpos[:, 2].copy()
    lever = task.lever()
    # "along": v = r turns counter-clockwise; the others: v = z x r (counter-clockwise about the
    # lever's origin) must turn the object counter-clockwise
    v2 = lever[:, :2] if rule == "along" else np.stack([-lever[:, 1], lever[:, 0]], 1)
    v2 = v2 * 0.05 / np.linalg.norm(lever, axis=1, keepdims=True)
    a = torch.zeros(2, 1, 2, 2)
    a[:, 0, 1] = torch.from_numpy(v2).float()
    task.step(a)
    turned = task.qpos[:, 2] - before
    gain = {"along": 4.0, "heading": 4.0, "target": 20.0}[rule]
    expected = gain * 0.05 / np.linalg.norm(lever[:, :2], axis=1) * task.dt
    assert np.all(turned > 0)
    np.testing.assert_allclose(turned, expected, rtol=0.1)
    task.step(-a)  # and the opposite vector turns it back
    assert np.all(task.qpos[:, 2] - before < turned)


def test_scripted_controller_succeeds():
    assert success_rate(hepi.make("rigid-sliding", 40, seed=3)) >= 0.9
    for rule in ("heading", "target"):
        assert success_rate(hepi.make("rigid-sliding", 40, seed=3, yaw_rule=rule)) >= 0.9


@pytest.mark.parametrize("rule", ["along", "heading", "target"])
def test_scene_rotation_rotates_observations_and_keeps_rewards(rule):
    """SE(2) equivariance of the task: the scene turned by phi about the target (the origin)
    and actions turned alike give turned observations and the same rewards (the per-component
    action clamp is not equivariant, so the actions stay small enough not to hit it)."""
    phi = 0.7
    c, s = np.cos(phi), np.sin(phi)
    rot2 = np.array([[c, -s], [s, c]])
    base = hepi.make("rigid-sliding", 4, seed=2, yaw_rule=rule)
    turned = hepi.make("rigid-sliding", 4, seed=2, yaw_rule=rule)
    base.reset()
    turned.reset()
    goal_yaw = Rotation.from_quat(base.goal_quat, scalar_first=True).as_euler("xyz")[:, 2]
    turned.qpos[:, :2] = base.qpos[:, :2] @ rot2.T
    turned.qpos[:, 2] = base.qpos[:, 2] + phi
    turned.set_goal(np.arange(4), base.goal_pos[0], Rotation.from_euler("z", goal_yaw[:, None] + phi).as_quat(
        scalar_first=True))
    rot3 = torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=torch.float32)
    g = torch.Generator().manual_seed(0)
    for _ in range(5):
        a = (torch.rand(4, *base.action_shape, generator=g) * 2 - 1) * 0.7  # turned, still inside the clamp
        a_turned = a @ torch.from_numpy(rot2.T).float()
        o1, r1, *_ = base.step(a)
        o2, r2, *_ = turned.step(a_turned)
        tol = dict(atol=2e-5, rtol=0)
        torch.testing.assert_close(o2.obj.pos, o1.obj.pos @ rot3.T, **tol)
        torch.testing.assert_close(o2.obj.vec, o1.obj.vec @ rot3.T, **tol)
        torch.testing.assert_close(o2.act.vec, o1.act.vec @ rot3.T, **tol)
        torch.testing.assert_close(o2.act.scalar, o1.act.scalar, **tol)
        torch.testing.assert_close(r2, r1, atol=1e-6, rtol=0)
