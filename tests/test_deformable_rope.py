"""Rope-closing and rope-shaping: graph, rewards against independent formulas, sample space, LASA."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

import hepi
from hepi.tasks import rope_closing as rc
from hepi.tasks import rope_shaping as rs
from hepi.tasks.lasa import lasa_demo, w_target
from hepi.tasks.rotations import rotation_2d

torch.set_num_threads(1)


def set_rope(task, env: int, points: np.ndarray, vel: np.ndarray | None = None) -> None:
    """Write vertex positions [N, 2] (and velocities) of one env directly into qpos/qvel."""
    q = task.qpos[env].copy()
    q[task.rope_qpos] = points - task.rest
    task.qpos[env] = q
    v = task.qvel[env].copy()
    v[task.rope_dof] = 0.0 if vel is None else vel
    task.qvel[env] = v


def arc(n: int, length: float, radius: float, centre: np.ndarray, gap: float) -> np.ndarray:
    """n points spaced length/(n-1) along a circle of ``radius`` leaving an angular ``gap``."""
    span = length / radius
    a = -np.pi / 2 + gap / 2 + np.linspace(0, span, n)
    return centre + radius * np.stack([np.cos(a), np.sin(a)], -1)


# ---------------------------------------------------------------- rope-closing
@pytest.fixture(scope="module")
def closing():
    task = hepi.make("rope-closing", num_envs=4, seed=3, nthread=1)
    task.reset()
    return task


def test_rope_closing_graph_counts(closing):
    obs = closing.reset()
    B = closing.num_envs
    assert obs.obj.pos.shape == (B, 40, 3) and obs.obj.vec.shape == (B, 40, 3, 3)
    assert obs.act.pos.shape == (B, 2, 3) and obs.act.vec.shape == (B, 2, 2, 3)
    assert obs.critic.pos.shape == (B, 42, 3) and obs.critic.vec.shape == (B, 42, 3, 3)
    assert obs.edges["obj->obj"].shape == (B, 40, 3)
    assert obs.edges["act->act"] is None and obs.edges["obj->act"] is None
    assert torch.all(obs.obj.pos[..., 2] == 0) and torch.all(obs.obj.vec[..., 2] == 0)
    assert torch.equal(obs.act.pos, obs.obj.pos[:, [0, 39]])  # grippers hold the rope's ends
    spec = hepi.tasks.registry.spec("rope-closing")
    assert spec.action_shape == closing.action_shape == (2, 1, 2)
    assert (spec.num_obj, spec.num_act, spec.num_critic) == (40, 2, 42)


def test_rope_knn_from_reset_is_the_chain():
    task = hepi.make("rope-closing", num_envs=2, seed=0, nthread=1)  # knn_from="reset" by default
    edges = task.reset().edges["obj->obj"]
    i = torch.arange(40)[None, :, None]
    assert torch.all((edges - i).abs() <= 3) and torch.all(edges != i)
    assert torch.all((edges - i)[:, 2:-2].abs() <= 2)  # interior: two neighbours on a side at most
    assert set(edges[0, 20].tolist()) <= {18, 19, 21, 22}
    # "current": the kNN of the present positions; fold the rope so that node 0 lies next to node 30
    cur = hepi.make("rope-closing", num_envs=2, seed=0, nthread=1, knn_from="current")
    cur.reset()
    pts = cur.rope_positions()[0].copy()
    pts[:3] = pts[30] + np.array([[0.0, 0.03], [0.0, 0.16], [0.0, 0.29]])
    set_rope(cur, 0, pts)
    edges = cur.observe().edges["obj->obj"]
    assert 30 in edges[0, 0].tolist() and 30 not in edges[1, 0].tolist()
    d = torch.cdist(cur.observe().obj.pos, cur.observe().obj.pos)[0, 0]
    d[0] = float("inf")
    assert set(edges[0, 0].tolist()) == set(d.topk(3, largest=False).indices.tolist())


def test_bad_options_name_the_field():
    with pytest.raises(ValueError, match="knn_from"):
        hepi.make("rope-closing", num_envs=1, knn_from="sometimes")
    with pytest.raises(ValueError, match="unknown option"):
        hepi.make("rope-closing", num_envs=1, shapes=("plus",))


def test_rope_closing_reward_terms_match_the_formulas(closing):
    rng = np.random.default_rng(0)
    centre = closing.cylinder_centre().copy()
    for env in range(closing.num_envs):
        pts = arc(40, 5.0, 0.5 + 0.3 * env, centre[env], gap=0.3 * env)
        set_rope(closing, env, pts, rng.normal(size=(40, 2)))
    act = rng.uniform(-5, 5, (4, 2, 1, 2))
    prev = rng.uniform(-5, 5, (4, 2, 1, 2))
    terms = closing.reward_terms(act, prev)
    for env in range(closing.num_envs):  # plain per-env re-computation, paper appendix B
        p = closing.rest + closing.qpos[env][closing.rope_qpos]
        v = closing.qvel[env][closing.rope_dof]
        c = closing.mocap_pos[env, 0, :2]
        assert terms["wrapping"][env] == pytest.approx(math.dist(c, p.mean(0)))
        assert terms["closing"][env] == pytest.approx(math.dist(p[0], p[-1]))
        assert terms["link_velocity"][env] == pytest.approx(np.mean([math.hypot(*x) for x in v]))
        assert terms["action_rate"][env] == pytest.approx(math.sqrt(((act[env] - prev[env]) ** 2).sum()))


def test_rope_closing_success_and_winding(closing):
    centre = closing.cylinder_centre().copy()
    n = 400
    a = np.linspace(0, 2 * np.pi, n)
    circle = centre[0] + 0.6 * np.stack([np.cos(a), np.sin(a)], -1)
    assert rc.winding_number(circle[None], centre[:1])[0] == pytest.approx(1.0, abs=1e-9)
    assert rc.winding_number(circle[None, ::-1], centre[:1])[0] == pytest.approx(-1.0, abs=1e-9)
    assert rc.winding_number(circle[None] + 5.0, centre[:1])[0] == pytest.approx(0.0, abs=1e-9)
    radius = 5.0 / (2 * np.pi - 0.2)  # loop closed up to a gap of 0.2 rad (~0.16 m)
    set_rope(closing, 0, arc(40, 5.0, radius, centre[0], gap=0.2))
    set_rope(closing, 1, arc(40, 5.0, 2.0, centre[1], gap=0.0))  # a wide arc, ends apart
    set_rope(closing, 2, arc(40, 5.0, radius, centre[2] + 3.0, gap=0.2))  # closed loop beside it
    ok = closing.success()
    assert ok[0] and not ok[1] and not ok[2]


def test_rope_closing_step_reward_weights():
    task = hepi.make("rope-closing", num_envs=2, seed=1, nthread=1)
    task.reset()
    rng = np.random.default_rng(1)
    w = task.REWARD_WEIGHTS
    for step in range(1, task.HORIZON + 1):
        action = torch.from_numpy(rng.uniform(-1.2, 1.2, (2, 2, 1, 2))).float()
        _, reward, terminated, truncated, info = task.step(action)
        if step in (1, task.HORIZON - 20, task.HORIZON - 19, task.HORIZON):
            last = step > task.HORIZON - 20
            t = info["reward_terms"]
            expect = 0.02 * sum(w[k][1 if last else 0] * t[k].double() for k in w)
            assert torch.allclose(reward.double(), expect, rtol=1e-5, atol=1e-6)
            assert not terminated.any() and bool(truncated.all()) == (step == task.HORIZON)
        assert info["instabilities"] == 0


def test_rope_closing_sample_space_and_determinism():
    a = hepi.make("rope-closing", num_envs=64, seed=7, nthread=1)
    b = hepi.make("rope-closing", num_envs=64, seed=7, nthread=1)
    oa, ob = a.reset(), b.reset()
    assert torch.equal(oa.obj.pos, ob.obj.pos) and torch.equal(oa.critic.vec, ob.critic.vec)
    other = hepi.make("rope-closing", num_envs=64, seed=8, nthread=1).reset()
    assert not torch.equal(oa.obj.pos, other.obj.pos)
    pos = a.rope_positions()
    d = pos[:, -1] - pos[:, 0]
    yaw = np.arctan2(d[:, 1], d[:, 0])
    assert np.all(np.abs(yaw) <= rc.ROPE_YAW_RANGE + 1e-3)
    assert np.abs(yaw).max() > 0.6 * rc.ROPE_YAW_RANGE  # the range is used, not a point
    rel = np.einsum("bji,bj->bi", rotation_2d(yaw), a.cylinder_centre() - pos.mean(1))  # rope frame
    rel[:, 1] -= rc.CYLINDER_OFFSET
    assert np.all(np.abs(rel) <= rc.CYLINDER_XY_RANGE + 1e-2)
    assert np.abs(rel).max() > 0.4
    assert np.allclose(a.rope_length(), 5.0, rtol=1e-3)
    act = torch.from_numpy(np.random.default_rng(0).uniform(-1, 1, (64, 2, 1, 2))).float()
    for _ in range(3):
        oa, ra, *_ = a.step(act)
        ob, rb, *_ = b.step(act)
    assert torch.equal(oa.obj.vec, ob.obj.vec) and torch.equal(ra, rb)


def test_rope_keeps_its_length_under_full_actions():
    task = hepi.make("rope-closing", num_envs=16, seed=2, nthread=1)
    task.reset()
    rng = np.random.default_rng(2)
    action = rng.choice([-1.0, 1.0], (16, 2, 1, 2))
    for _ in range(40):
        action = np.where(rng.random(action.shape) < 0.2, -action, action)
        task.step(torch.from_numpy(action).float())
        assert np.all(np.abs(task.rope_length() / 5.0 - 1) < 0.05)
        gap = np.linalg.norm(task.rope_positions() - task.cylinder_centre()[:, None], axis=-1)
        assert np.all(gap > rc.CYLINDER_RADIUS - 0.025)  # never deeper than the rope's radius
    assert task.total_instabilities == 0


# ---------------------------------------------------------------- LASA and rope-shaping
def test_lasa_w_target_loads_offline():
    demo = lasa_demo()
    assert demo.shape == (1000, 2) and np.isfinite(demo).all()
    w = w_target(80, 10.0)
    seg = np.linalg.norm(np.diff(w, axis=0), axis=1)
    assert w.shape == (80, 2)
    assert seg.sum() == pytest.approx(10.0)
    assert np.allclose(seg, seg.mean(), rtol=0.05)
    assert np.allclose(0.5 * (w[0] + w[-1]), 0.0, atol=1e-12)
    # a W: its height goes down, up, down, up (three turns), wider than tall
    turns = np.diff(np.sign(np.diff(w[:, 1]))) != 0
    assert turns.sum() == 3 and np.ptp(w[:, 0]) > np.ptp(w[:, 1]) > 1.0
    with pytest.raises(ValueError, match="demo"):
        lasa_demo("WShape", 9)


def descriptor_reference(p: np.ndarray) -> np.ndarray:
    """The paper's descriptor, written out per element (independent of the vectorized code)."""
    n = len(p)
    v = [(p[i + 1] - p[i]) / np.linalg.norm(p[i + 1] - p[i]) for i in range(n - 1)]
    g = (p[-1] - p[0]) / np.linalg.norm(p[-1] - p[0])
    theta = [math.acos(max(-1.0, min(1.0, float(v[i] @ v[i + 1])))) for i in range(n - 2)]
    theta_g = [math.acos(max(-1.0, min(1.0, float(v[i] @ g)))) for i in range(n - 1)]
    m = (p[0] + p[-1]) / 2
    offsets = [c for i in range(n) for c in (p[i] - m)]
    dist = [math.hypot(*(p[i] - m)) for i in range(n)]
    return np.array(theta + theta_g + offsets + dist)


def test_shape_descriptor_matches_reference_and_closed_forms():
    rng = np.random.default_rng(0)
    pts = np.cumsum(rng.normal(size=(3, 12, 2)), axis=1)
    d = rs.shape_descriptor(pts)
    assert d.shape == (3, 10 + 11 + 24 + 12)
    for b in range(3):
        assert np.allclose(d[b], descriptor_reference(pts[b]))
    # an L: two segments at a right angle -> theta = pi/2, chord angles pi/4 each
    ell = np.array([[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]])
    dl = rs.shape_descriptor(ell)[0]
    assert np.allclose(dl[:3], [np.pi / 2, np.pi / 4, np.pi / 4])
    assert np.allclose(dl[3:9], [-0.5, -0.5, 0.5, -0.5, 0.5, 0.5])
    assert np.allclose(dl[9:], [math.sqrt(0.5)] * 3)


@pytest.fixture(scope="module")
def shaping():
    task = hepi.make("rope-shaping", num_envs=4, seed=5, nthread=1)
    task.reset()
    return task


def test_rope_shaping_graph_and_reward(shaping):
    obs = shaping.observe()
    assert obs.obj.pos.shape == (4, 80, 3) and obs.edges["obj->obj"].shape == (4, 80, 3)
    target = shaping.target_points().copy()
    set_rope(shaping, 0, target[0])  # exactly the W
    set_rope(shaping, 1, target[1] + np.array([3.0, -2.0]))  # the W, translated
    yaw = shaping.target_yaw[2] + 0.5
    set_rope(shaping, 2, np.einsum("ij,nj->ni", rotation_2d(np.array(yaw)), shaping.W))  # rotated
    err = shaping.shape_error()
    assert err[0] == pytest.approx(0.0, abs=1e-8) and err[1] == pytest.approx(0.0, abs=1e-8)
    ref = ((descriptor_reference(shaping.rope_positions()[2]) - descriptor_reference(target[2])) ** 2).sum()
    assert err[2] == pytest.approx(ref) and err[2] > 1.0
    ok = shaping.success()
    assert ok[0] and ok[1] and not ok[2]
    act, prev = np.ones((4, 2, 1, 2)), np.zeros((4, 2, 1, 2))
    terms = shaping.reward_terms(act, prev)
    assert np.allclose(terms["action_rate"], 2.0) and np.allclose(terms["shape"], err)


def test_rope_shaping_sample_space():
    task = hepi.make("rope-shaping", num_envs=64, seed=11, nthread=1)
    task.reset()
    pos = task.rope_positions()
    d = pos[:, -1] - pos[:, 0]
    yaw = np.arctan2(d[:, 1], d[:, 0])
    yaw = np.where(yaw > np.pi / 2, yaw - np.pi, np.where(yaw < -np.pi / 2, yaw + np.pi, yaw))  # a line
    assert np.all((np.abs(yaw) >= np.pi / 4 - 1e-3) & (np.abs(yaw) <= np.pi / 2 + 1e-3))
    assert (yaw > 0).any() and (yaw < 0).any()
    t = task.target_points()
    chord, ref = t[:, -1] - t[:, 0], task.W[-1] - task.W[0]
    tyaw = np.arctan2(chord[:, 1], chord[:, 0]) - np.arctan2(ref[1], ref[0])
    tyaw = np.angle(np.exp(1j * tyaw))
    assert np.allclose(tyaw, task.target_yaw, atol=1e-9)
    assert np.all(np.abs(tyaw) <= np.pi / 2) and np.abs(tyaw).max() > 1.0
