"""End-to-end equivariance per task: rotate a whole saved scene (task.get_state / set_state) and the
policy's action and the next physics state rotate with it.

The rotation acts on the physics state by the model's own joint layout (slide joints of one body as
a vector about the env origin, z hinges by the angle, free joints by pose; velocities, the solver's
warm start and velocity commands alike), on mocap bodies and on the task's scene arrays. 2D tasks:
HEPi is exactly SE(2)-equivariant for rotations by a multiple of its grid step; 3D tasks' grids
(Fibonacci points) admit no exact rotation, so their policy check is a bound (32 orientations; the
hemisphere grids of the insertion tasks only about z). Actions stay small (inside the per-component
clamp and the per-axis force limits, which are not rotation-equivariant); contacts are covered
where the scenes have them (none of these short rollouts presses the rope on the cylinder).
"""

import mujoco
import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

import hepi
from hepi.nn import make_policy

SHAPES = {"shapes": ("star", "t-shape")}
TASKS = {  # task -> (options, rotation, policy tolerance relative to the action's size)
    "rigid-sliding": (SHAPES, "z", 1e-4),
    "rigid-pushing": (SHAPES, "z", 1e-4),
    "rigid-insertion": (SHAPES, "z", 0.15),  # 3D: measured 0.06 at 32 orientations, 0.20 at 8
    "rigid-insertion-two-agents": (SHAPES, "z", 0.15),  # 0.10 at 32, 0.43 at 8 (hemisphere grid)
    "rope-closing": ({}, "z", 1e-4),
    "rope-shaping": ({}, "z", 1e-4),
    "cloth-hanging": ({}, "any", 0.15),  # 0.04 at 32, 0.29 at 8 (sphere grid, any rotation)
}
ORI_DIM = {2: 8, 3: 32}  # orientations: the 2D grid holds the test's rotation exactly
ANGLE = 3 * 2 * np.pi / ORI_DIM[2]  # three grid steps


def quat_of(rot: np.ndarray) -> np.ndarray:
    return Rotation.from_matrix(rot).as_quat(scalar_first=True)


def qmul(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """q * p for q [4] and p [..., 4] (w, x, y, z)."""
    out = Rotation.from_quat(q, scalar_first=True) * Rotation.from_quat(p.reshape(-1, 4), scalar_first=True)
    return out.as_quat(scalar_first=True).reshape(p.shape)


def rotate_scene(task, rot: np.ndarray) -> None:
    """Turn every env's scene about its origin by ``rot`` [3, 3], in place (then re-derive)."""
    m = task.model
    yaw = np.arctan2(rot[1, 0], rot[0, 0])
    rows = {"qpos": task.qpos, "qvel": task.qvel, "warm": task.batch.bind("qacc_warmstart")}
    slides: dict[int, list[int]] = {}
    for j in range(m.njnt):
        kind, body = m.jnt_type[j], m.jnt_bodyid[j]
        qa, da = m.jnt_qposadr[j], m.jnt_dofadr[j]
        if kind == mujoco.mjtJoint.mjJNT_SLIDE:
            slides.setdefault(body, []).append(j)
        elif kind == mujoco.mjtJoint.mjJNT_HINGE:
            assert np.allclose(m.jnt_axis[j], [0, 0, 1]) and np.allclose(rot[2], [0, 0, 1])
            rows["qpos"][:, qa] += yaw
        elif kind == mujoco.mjtJoint.mjJNT_FREE:  # world position and orientation; linear velocity in
            rows["qpos"][:, qa:qa + 3] = rows["qpos"][:, qa:qa + 3] @ rot.T  # world axes, angular local
            rows["qpos"][:, qa + 3:qa + 7] = qmul(quat_of(rot), rows["qpos"][:, qa + 3:qa + 7])
            for key in ("qvel", "warm"):
                rows[key][:, da:da + 3] = rows[key][:, da:da + 3] @ rot.T
    for body, joints in slides.items():
        axes = m.jnt_axis[joints]  # [k, 3] unit axes
        rest = np.stack([mm.body_pos[body] for mm in task.models])  # [B, 3] each env's body at qpos 0
        qa, da = m.jnt_qposadr[joints], m.jnt_dofadr[joints]
        world = rest + rows["qpos"][:, qa] @ axes
        rows["qpos"][:, qa] = (world @ rot.T - rest) @ axes.T
        for key in ("qvel", "warm"):
            rows[key][:, da] = (rows[key][:, da] @ axes) @ rot.T @ axes.T
        acts = [a for a in range(m.nu) if m.actuator_trnid[a, 0] in joints]
        if acts:
            ax = m.jnt_axis[m.actuator_trnid[acts, 0]]
            task.ctrl[:, acts] = (task.ctrl[:, acts] @ ax) @ rot.T @ ax.T
    if m.nmocap:
        mp, mq = task.batch.bind("mocap_pos"), task.batch.bind("mocap_quat")
        mp[:] = mp @ rot.T
        mq[:] = qmul(quat_of(rot), mq.copy())
    for name in task.SCENE_STATE:
        value = getattr(task, name)
        if name in ("goal_pos", "initial", "hanger_axis"):
            value[...] = value @ rot.T
        elif name == "goal_quat":
            value[...] = qmul(quat_of(rot), value.copy())
        elif name in ("cylinder_yaw", "target_yaw"):
            value += yaw
        # hanger_euler is bookkeeping of the draw (read by nothing)
    dim = task.spec.dim
    task._prev_action[:] = task._prev_action @ rot[:dim, :dim].T
    task.set_state(task.get_state())  # re-derive targets, caches and MuJoCo's positions


def small_action_scale(task) -> float:
    """An action size whose velocity commands stay inside every force limit even against the
    previous command: a quarter of min(force limit / (kv * action scale)), at most 0.1."""
    m = task.model
    limited = m.actuator_forcelimited.astype(bool) if m.actuator_forcelimited.size else np.zeros(0, bool)
    if not limited.any():
        return 0.1
    ratio = m.actuator_forcerange[limited, 1] / (m.actuator_gainprm[limited, 0] * task.ACTION_SCALE)
    return min(0.1, 0.25 * ratio.min())


def rotation(kind: str) -> np.ndarray:
    if kind == "z":
        return Rotation.from_euler("z", ANGLE).as_matrix()
    return Rotation.from_euler("zyx", [0.9, -0.4, 0.7]).as_matrix()


@pytest.mark.parametrize("task_id", sorted(TASKS))
def test_rotating_a_saved_scene_rotates_the_action_and_the_next_state(task_id):
    options, kind, tol = TASKS[task_id]
    rot = rotation(kind)
    a = hepi.make(task_id, 4, seed=2, nthread=1, **options)
    b = hepi.make(task_id, 4, seed=2, nthread=1, **options)
    a.reset()
    g = torch.Generator().manual_seed(0)
    scale = small_action_scale(a)
    for _ in range(3):  # a scene in motion
        a.step(scale * (torch.rand(4, *a.action_shape, generator=g) * 2 - 1))
    state = a.get_state()
    torch.manual_seed(0)
    policy = make_policy("hepi", a.spec, ori_dim=ORI_DIM[a.spec.dim], hidden=16)
    dim = a.spec.dim
    r = torch.tensor(rot[:dim, :dim], dtype=torch.float32)
    with torch.no_grad():
        act_a = policy.mean_std(a.set_state(state))[0]
        b.set_state(state)
        rotate_scene(b, rot)
        act_b = policy.mean_std(b.observe())[0]
    err = (act_b - act_a @ r.T).norm() / act_a.norm()
    assert err < tol, f"policy equivariance error {err:.2e}"
    # the physics: small actions (no clamp, no force limit), the second scene's action turned
    u = scale * act_a / act_a.abs().max()
    _, rew_a, *_ = a.step(u)
    _, rew_b, *_ = b.step(u @ r.T)
    rotate_scene(a, rot)
    np.testing.assert_allclose(b.qpos, a.qpos, atol=1e-6)
    np.testing.assert_allclose(b.qvel, a.qvel, atol=1e-5)
    torch.testing.assert_close(rew_b, rew_a, atol=1e-5, rtol=1e-5)
