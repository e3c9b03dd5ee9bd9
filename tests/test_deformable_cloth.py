"""Cloth-hanging: hole sets, graph, rewards against independent formulas, sample space."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import torch

import hepi
from hepi.tasks import cloth_hanging as ch
from hepi.tasks.rotations import euler_to_matrix, matrix_to_quat

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def cloth():
    task = hepi.make("cloth-hanging", num_envs=3, seed=4, nthread=1)
    task.reset()
    return task


def set_cloth(task, env: int, points: np.ndarray) -> None:
    """Write particle positions [P, 3] of one env into qpos, at rest."""
    task.qpos[env] = (points - task.rest[task.env_hole[env]]).ravel()
    task.qvel[env] = 0.0


def rigid_pose(task, env: int, rot: np.ndarray, hole_to: np.ndarray) -> np.ndarray:
    """The env's flat cloth rotated by ``rot`` about its hole centre, the hole moved to ``hole_to``."""
    h = task.env_hole[env]
    return (task.rest[h] - task.hole_centre_rest[h]) @ rot.T + hole_to


def test_matrix_to_quat_matches_mujoco():
    """The batched conversion against MuJoCo's own mju_mat2Quat (up to the sign of q), on random
    rotations and on half-turns about each axis and a diagonal (where the trace pivot fails)."""
    rng = np.random.default_rng(3)
    angles = rng.uniform(-np.pi, np.pi, (3, 200))
    half_turns = [np.diag(d) for d in ([1, -1, -1], [-1, 1, -1], [-1, -1, 1])]
    axis = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    half_turns.append(2 * np.outer(axis, axis) - np.eye(3))
    r = np.concatenate([euler_to_matrix(*angles), np.stack(half_turns)])
    got = matrix_to_quat(r)
    expected = np.zeros_like(got)
    for i in range(len(r)):  # the reference, one matrix at a time
        mujoco.mju_mat2Quat(expected[i], r[i].ravel())
    sign = np.where((got * expected).sum(-1, keepdims=True) < 0, -1.0, 1.0)
    np.testing.assert_allclose(got, sign * expected, atol=1e-12)
    assert (got[:, 0] >= 0).all() and np.allclose(np.linalg.norm(got, axis=-1), 1.0)


def test_hole_sets_are_forty_distinct_interior_vertices():
    holes = ch.hole_centres()
    assert holes.shape == (40, 2) and len({tuple(h) for h in holes}) == 40
    assert holes.min() >= 2 and holes.max() <= ch.GRID - 3  # the ring (+-2) stays on the cloth
    assert np.array_equal(holes, ch.hole_centres())  # fixed, not drawn at run time
    counts = {(len(m["points"]), len(m["triangles"])) for m in map(ch.cloth_mesh, holes)}
    # the full grid's triangles (two per cell, split along the cell's a-c diagonal) touching the plus
    i, j = holes[0]
    plus = {(i + di, j + dj) for di, dj in ch.HOLE_PATTERN}
    touching = 0
    for x in range(ch.GRID - 1):
        for y in range(ch.GRID - 1):
            a, b, c, d = (x, y), (x + 1, y), (x + 1, y + 1), (x, y + 1)
            touching += bool({a, b, c} & plus) + bool({a, c, d} & plus)
    assert counts == {(251, 2 * 15 * 15 - touching)}  # the same topology for every hole
    train = hepi.make("cloth-hanging", num_envs=2, seed=0, nthread=1)
    test = hepi.make("cloth-hanging", num_envs=2, seed=0, nthread=1, hole_set="test")
    c_train = {tuple(np.round(m["centre"], 6)) for m in train.meshes}
    c_test = {tuple(np.round(m["centre"], 6)) for m in test.meshes}
    assert len(c_train) == len(c_test) == 20 and not c_train & c_test
    forty = hepi.make("cloth-hanging", num_envs=40, seed=0, nthread=1)
    assert np.array_equal(forty.env_hole, np.repeat(np.arange(20), 2))  # equal blocks, kept per env


def test_mesh_hole_nodes_are_the_nearest_particles():
    mesh = ch.cloth_mesh(np.array([6, 9]))
    d = [math.dist(p, mesh["centre"]) for p in mesh["points"]]
    nearest = sorted(range(len(d)), key=lambda i: d[i])[:10]
    assert sorted(d[i] for i in nearest) == pytest.approx(sorted(d[i] for i in mesh["hole_nodes"]))
    assert min(d) > ch.SPACING * 1.4  # the centre and its four neighbours are gone
    ring = mesh["points"][mesh["boundary"]]
    assert np.allclose(ring.mean(0), mesh["centre"])  # the 8 boundary vertices surround the hole
    assert np.allclose(sorted(np.linalg.norm(ring - mesh["centre"], axis=1)), [np.sqrt(2) * ch.SPACING] * 4
                       + [2 * ch.SPACING] * 4)
    corners = mesh["points"][mesh["corners"]]
    assert np.allclose(np.abs(corners[:, [0, 2]]), 0.5) and np.allclose(corners[:, 1], 0)


def test_cloth_graph_counts(cloth):
    obs = cloth.observe()
    B = cloth.num_envs
    assert obs.obj.pos.shape == (B, 10, 3) and obs.obj.vec.shape == (B, 10, 4, 3)  # paper features
    assert obs.act.pos.shape == (B, 4, 3) and obs.act.vec.shape == (B, 4, 2, 3)
    assert obs.critic.pos.shape == (B, 255, 3) and obs.critic.vec.shape == (B, 255, 4, 3)
    assert obs.edges == {"obj->obj": None, "act->act": None, "obj->act": None}
    assert torch.allclose(obs.act.pos, torch.from_numpy(cloth.corner_positions()).float())
    assert torch.all(obs.critic.scalar[:, :251, 0] == 1) and torch.all(obs.critic.scalar[:, 251:, 1] == 1)
    # policy: distances to the hanger and to the initial shape; critic: absolute coordinates
    hanger = torch.from_numpy(cloth.hanger_centre()).float()
    assert torch.allclose(obs.obj.vec[:, :, 2] + obs.obj.pos, hanger[:, None].expand(-1, 10, -1), atol=1e-6)
    assert torch.allclose(obs.critic.vec[:, :251, 2], hanger[:, None].expand(-1, 251, -1))
    spec = hepi.tasks.registry.spec("cloth-hanging")
    assert spec.action_shape == cloth.action_shape == (4, 1, 3) and spec.obj_edges == "complete"


def test_cloth_reward_terms_match_the_formulas(cloth):
    axis = cloth.hanger_axis.copy()
    centre = cloth.hanger_centre().copy()
    # env 0: hung exactly (normal along the beam); env 1: the same, stretched by 10 %;
    # env 2: rotated 60 degrees away from the beam and 0.3 m off its centre
    for env, scale in ((0, 1.0), (1, 1.1)):
        n0 = np.array([0.0, 1.0, 0.0])
        v = np.cross(n0, axis[env])
        c = n0 @ axis[env]
        k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
        rot = np.eye(3) + k + k @ k / (1 + c)  # rotates n0 onto the beam axis
        set_cloth(cloth, env, rigid_pose(cloth, env, scale * rot, centre[env]))
    ang = np.pi / 3
    rz = np.array([[np.cos(ang), -np.sin(ang), 0], [np.sin(ang), np.cos(ang), 0], [0, 0, 1]])
    set_cloth(cloth, 2, rigid_pose(cloth, 2, rz, centre[2] + np.array([0.3, 0, 0])))
    rng = np.random.default_rng(0)
    act, prev = rng.uniform(-2, 2, (3, 4, 1, 3)), rng.uniform(-2, 2, (3, 4, 1, 3))
    terms = cloth.reward_terms(act, prev)
    for env in range(3):  # per env, written out from the paper's definitions
        h = cloth.env_hole[env]
        pos = cloth.rest[h] + cloth.qpos[env].reshape(-1, 3)
        hole = pos[cloth.boundary[h]]
        normal = np.linalg.svd(hole - hole.mean(0))[2][-1]  # plane fit: a second formula
        dist = math.dist(hole.mean(0), centre[env])
        r_hh = dist + 0.1 * abs(abs(float(normal @ axis[env])) - 1.0)
        edges = cloth.hole_models[h].flex_edge
        l0 = np.linalg.norm(cloth.rest[h][edges[:, 0]] - cloth.rest[h][edges[:, 1]], axis=1)
        l1 = np.linalg.norm(pos[edges[:, 0]] - pos[edges[:, 1]], axis=1)
        assert terms["hole_hanger"][env] == pytest.approx(r_hh, abs=1e-9)
        assert terms["distortion"][env] == pytest.approx(np.mean(np.abs((l1 - l0) / l0)), abs=1e-12)
        assert terms["point_velocity"][env] == pytest.approx(0.0)
        assert terms["action_rate"][env] == pytest.approx(math.sqrt(((act[env] - prev[env]) ** 2).sum()))
    assert terms["hole_hanger"][0] == pytest.approx(0.0, abs=1e-9)
    assert terms["distortion"][1] == pytest.approx(0.1)
    assert terms["hole_hanger"][2] == pytest.approx(0.3 + 0.1 * (1 - abs(axis[2] @ rz[:, 1])))
    ok = cloth.success()
    assert ok[0] and ok[1] and not ok[2]


def test_cloth_sample_space_and_determinism():
    a = hepi.make("cloth-hanging", num_envs=32, seed=9, nthread=1)
    b = hepi.make("cloth-hanging", num_envs=32, seed=9, nthread=1)
    oa, ob = a.reset(), b.reset()
    assert torch.equal(oa.critic.vec, ob.critic.vec) and np.array_equal(a.env_hole, b.env_hole)
    h = a.hanger_centre()
    assert np.all(np.abs(h[:, [0, 2]]) <= ch.HANGER_XZ_RANGE) and np.allclose(h[:, 1], ch.HANGER_Y)
    axis = a.hanger_axis
    assert np.allclose(np.linalg.norm(axis, axis=1), 1.0)
    assert axis[:, 2].min() >= -np.sin(np.pi / 4) - 1e-9  # roll >= -pi/4: at most a quarter below
    assert axis[:, 2].max() > 0.5 and (axis[:, 1] < 0).any()  # yaw over [-pi, pi]
    # the whole scene is turned about the beam's centre: in the beam's frame the cloth is flat in the
    # x-z plane, pitched about its normal, centred at the origin
    r = euler_to_matrix(*a.hanger_euler.T)  # [B, 3, 3]
    local = np.einsum("bji,bpj->bpi", r, a.particle_positions() - h[:, None]) + h[:, None]
    assert np.allclose(local[..., 1], 0.0, atol=1e-3)
    assert np.allclose(local.mean(1), 0.0, atol=0.02)
    c = np.einsum("bji,bpj->bpi", r, a.corner_positions() - h[:, None])
    pitch = np.arctan2(-(c[:, 1, 2] - c[:, 0, 2]), c[:, 1, 0] - c[:, 0, 0])
    assert np.abs(pitch).max() > 2.5  # pitch over [-pi, pi]
    act = torch.from_numpy(np.random.default_rng(0).uniform(-1, 1, (32, 4, 1, 3))).float()
    for _ in range(2):
        oa, ra, *_ = a.step(act)
        ob, rb, *_ = b.step(act)
    assert torch.equal(oa.obj.vec, ob.obj.vec) and torch.equal(ra, rb)


def test_hanger_orientation_options():
    from scipy.spatial.transform import Rotation

    for option, yaw_max in ch.YAW_MAX.items():
        task = hepi.make("cloth-hanging", num_envs=24, seed=0, nthread=1, hanger_orientation=option)
        task.reset()
        roll, pitch, yaw = task.hanger_euler.T
        assert np.all(np.abs(yaw) <= yaw_max + 1e-12)
        if option == "fixed":
            assert np.allclose(task.hanger_axis, [0.0, 1.0, 0.0]) and np.all(roll == 0) and np.all(pitch == 0)
            continue
        assert np.abs(yaw).max() > 0.6 * yaw_max
        if option == "full":
            assert np.all((roll >= ch.ROLL_RANGE[0]) & (roll <= ch.ROLL_RANGE[1]))
            assert np.all((pitch >= ch.PITCH_RANGE[0]) & (pitch <= ch.PITCH_RANGE[1]))
        else:  # the paper's yaw-only spaces
            assert np.all(roll == 0) and np.all(pitch == 0)
        ref = Rotation.from_euler("ZYX", np.stack([yaw, pitch, roll], -1)).apply([0.0, 1.0, 0.0])
        assert np.allclose(task.hanger_axis, ref)
        quat = task.mocap_quat[:, 0]  # the drawn beam follows the sampled axis
        assert np.allclose(Rotation.from_quat(quat[:, [1, 2, 3, 0]]).apply([0.0, 1.0, 0.0]), ref)
    with pytest.raises(ValueError, match="hanger_orientation"):
        hepi.make("cloth-hanging", num_envs=1, hanger_orientation="sideways")
    with pytest.raises(ValueError, match="hole_set"):
        hepi.make("cloth-hanging", num_envs=1, hole_set="validation")


def test_cloth_holds_together_under_full_actions():
    task = hepi.make("cloth-hanging", num_envs=8, seed=1, nthread=1)
    task.reset()
    rng = np.random.default_rng(1)
    action = rng.choice([-1.0, 1.0], (8, 4, 1, 3))
    for _ in range(30):
        action = np.where(rng.random(action.shape) < 0.2, -action, action)
        task.step(torch.from_numpy(action).float())
        assert np.abs(task.edge_strain()).max() < 0.05
    assert task.total_instabilities == 0


def reset_invariants(option: str, n: int = 300) -> tuple[np.ndarray, np.ndarray]:
    task = hepi.make("cloth-hanging", num_envs=n, seed=5, nthread=1, hanger_orientation=option)
    task.reset()
    dist = np.linalg.norm(task.hole_centre() - task.hanger_centre(), axis=-1)
    return dist, task.alignment()


def test_orientation_is_a_symmetry_of_the_reset():
    """Whole-scene rotation: under "full" and "fixed" the scene invariants (hole-to-beam distance,
    |hole normal . beam axis|) have one distribution (two-sample Kolmogorov-Smirnov test)."""
    from scipy.stats import ks_2samp

    full, fixed = reset_invariants("full"), reset_invariants("fixed")
    for a, b in zip(full, fixed, strict=True):  # rounded: rotated floats differ in the last bits
        assert ks_2samp(np.round(a, 6), np.round(b, 6)).pvalue > 0.01
    assert full[1].min() > 0.99  # the cloth faces the beam in every scene
    # the beam does turn: its axis is not +y in the full space
    task = hepi.make("cloth-hanging", num_envs=50, seed=5, nthread=1)
    task.reset()
    assert np.abs(task.hanger_axis[:, 1]).min() < 0.5
