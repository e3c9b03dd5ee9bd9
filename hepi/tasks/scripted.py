"""True-state scripted controllers, one per rigid task, batched over envs.

``scripted_policy(task)`` returns ``policy(obs) -> action`` (a float32 tensor of
``[num_envs, *task.action_shape]``) that reads the task's true simulator state (not the obs)
and acts only through the task's own action interface. They prove the tasks are solvable.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from hepi.graph import Graph
from hepi.tasks.rotations import quat_conj, quat_mul, quat_rotvec, quat_to_mat, wrap_angle

K_POS = 4.0  # 1/s, proportional gain on position error
K_YAW = 4.0  # 1/s, proportional gain on yaw error


def _yaw_of(quat: np.ndarray) -> np.ndarray:
    m = quat_to_mat(quat)
    return np.arctan2(m[:, 1, 0], m[:, 0, 0])


def _yaw_vector(task, omega: np.ndarray) -> np.ndarray:
    """The second action vector [B, 3] whose yaw rule gives the yaw rate ``omega`` [B]."""
    from hepi.tasks.rigid_sliding import YAW_GAINS

    rule = task.options["yaw_rule"]
    lever = task.lever()
    if rule == "along":  # rate = gain v . r / |r|^2 with v = (w / gain) r
        direction = lever
    else:  # rate = gain (r x v)_z / |r|^2 with v = (w / gain) z x r: r x (z x r) = |r|^2 z
        direction = np.stack([-lever[:, 1], lever[:, 0], np.zeros(len(lever))], axis=1)
    return (omega / YAW_GAINS[rule])[:, None] * direction


def sliding_policy(task) -> Callable[[Graph], torch.Tensor]:
    """Rigid-Sliding: P-control of position and yaw."""

    def policy(obs: Graph) -> torch.Tensor:
        pos, quat = task.object_pose()
        v = K_POS * (task.goal_pos - pos)
        yaw_err = wrap_angle(_yaw_of(task.goal_quat) - _yaw_of(quat))
        v2 = _yaw_vector(task, K_YAW * yaw_err)
        act = np.stack([v[:, :2], v2[:, :2]], axis=1)[:, None]
        return torch.from_numpy(np.clip(act, -1, 1).astype(np.float32))

    return policy


def insertion_policy(task) -> Callable[[Graph], torch.Tensor]:
    """Rigid-Insertion: align x, y and yaw at a safe height above the plate, then descend."""
    from hepi.tasks.rigid_insertion import INSERT_TOLERANCE

    def policy(obs: Graph) -> torch.Tensor:
        pos, quat = task.object_pose()
        xy_err = task.goal_pos[:, :2] - pos[:, :2]
        yaw_err = wrap_angle(_yaw_of(task.goal_quat) - _yaw_of(quat))
        tol_xy, tol_yaw = INSERT_TOLERANCE
        aligned = (np.linalg.norm(xy_err, axis=1) < tol_xy) & (np.abs(yaw_err) < tol_yaw)
        z_target = np.where(aligned, task.goal_pos[:, 2], task.thickness + 0.02)
        v = np.concatenate([K_POS * xy_err, K_POS * (z_target - pos[:, 2])[:, None]], axis=1)
        v2 = _yaw_vector(task, K_YAW * yaw_err)
        act = np.stack([v, v2], axis=1)[:, None]
        return torch.from_numpy(np.clip(act, -1, 1).astype(np.float32))

    return policy


def two_agents_policy(task) -> Callable[[Graph], torch.Tensor]:
    """Rigid-Insertion-Two-Agents: each actuator follows the velocity field of one rigid motion
    (P-control of position and of the rotation vector) at its grip point, plus a pull towards
    that point; scaled down as a whole to fit [-1, 1]."""

    def policy(obs: Graph) -> torch.Tensor:
        pos, quat = task.object_pose()
        v = K_POS * (task.goal_pos - pos)
        omega = K_YAW * quat_rotvec(quat_mul(task.goal_quat, quat_conj(quat)))
        lever = np.einsum("bij,gj->bgi", quat_to_mat(quat), task.grip_body)  # grip points - centre
        vel = v[:, None] + np.cross(omega[:, None], lever)  # [B, 2, 3]
        vel += K_POS * (pos[:, None] + lever - task.actuator_pos())  # close the constraint's give
        scale = np.maximum(1.0, np.abs(vel).max(axis=(1, 2), keepdims=True))
        return torch.from_numpy((vel / scale)[:, :, None].astype(np.float32))

    return policy


PUSH_SPEED = 0.6  # m/s, largest commanded object speed when pushing
PUSH_YAW_RATE = 2.0  # rad/s, largest commanded object yaw rate when pushing
PUSH_OFFSET = 0.8  # largest lateral offset of the push line, as a fraction of the object's radius
PUSH_CLEARANCE = 0.03  # m, how far outside the object's circle the rod lines up
ROD_SPEED = 1.0  # m/s, rod speed when repositioning
PUSH_SETTLE = (0.035, 0.15)  # (m, rad): within these errors the rod backs off


def _arc_motion(p, yaw_err, to_goal, gyration, e_max):
    """Push direction f [B, 2], line offset e [B] (along z x f), speed [B] (m/s) and yaw rate
    [B] (rad/s) that move the object along the single circular arc to its target pose.

    A planar displacement by angle d about a centre C: p_goal - C = R(d) (p - C). Pushing with a
    body-fixed line (offset e) keeps the instantaneous centre body-fixed at distance
    (I_zz/m) / |e| from the centre (viscous friction), so the object rolls along that arc.
    """
    c, s = np.cos(yaw_err), np.sin(yaw_err)
    a, b = 1.0 - c, s  # I - R(d) = [[a, b], [-b, a]], inverse = [[a, -b], [b, a]] / (a^2 + b^2)
    det = np.maximum(a * a + b * b, 1e-12)
    goal = p + to_goal
    rhs = goal - np.stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]], axis=1)
    centre = np.stack([a * rhs[:, 0] - b * rhs[:, 1], b * rhs[:, 0] + a * rhs[:, 1]], axis=1) / det[:, None]
    r = p - centre
    rho = np.linalg.norm(r, axis=1)
    turning = np.abs(yaw_err) > 1e-3
    rho_min = gyration / e_max
    omega = np.sign(yaw_err) * np.minimum(K_YAW * np.abs(yaw_err), PUSH_YAW_RATE)
    omega = np.sign(omega) * np.minimum(np.abs(omega), PUSH_SPEED / np.maximum(rho, rho_min))
    tangent = np.stack([-r[:, 1], r[:, 0]], axis=1) / np.maximum(rho, 1e-12)[:, None]  # z x r / |r|
    v_arc = (omega * np.maximum(rho, rho_min))[:, None] * tangent
    v_lin = K_POS * to_goal
    lin_speed = np.linalg.norm(v_lin, axis=1)
    v_lin *= (np.minimum(lin_speed, PUSH_SPEED) / np.maximum(lin_speed, 1e-12))[:, None]
    v = np.where(turning[:, None], v_arc, v_lin)
    speed = np.linalg.norm(v, axis=1)
    f = v / np.maximum(speed, 1e-12)[:, None]
    e = np.where(turning, -np.sign(omega) * gyration / np.maximum(rho, rho_min), 0.0)
    return f, e, speed, np.where(turning, omega, 0.0)


def pushing_policy(task) -> Callable[[Graph], torch.Tensor]:
    """Rigid-Pushing: quasi-static arc pusher.

    Every step it plans the one circular arc that takes the object to its target pose
    (:func:`_arc_motion`): with viscous floor friction, a sticking contact on the push line
    offset by e = -sign(w) (I_zz / m) / rho from the centre makes the object turn about the arc's
    centre. The rod lines up behind the object on that line (going round the object's circle
    when needed), then moves with the object's material point under it along the planned motion,
    and backs off once the errors are within PUSH_SETTLE."""
    from hepi.tasks.mjcf import polygon_inertia
    from hepi.tasks.rigid_mjcf import OBJECT_MASS
    from hepi.tasks.rigid_pushing import ROD_RADIUS

    gyration = np.array([polygon_inertia(s.outline, OBJECT_MASS, s.thickness)[2] / OBJECT_MASS
                         for s in task.shape_objs])[task.env_shape]  # I_zz / m  [B] (m^2)
    radius = task.shape_radius + ROD_RADIUS
    state = {"pushing": np.zeros(task.num_envs, dtype=bool)}

    def policy(obs: Graph) -> torch.Tensor:
        if task.episode_step == 0:
            state["pushing"][:] = False
        pos, quat = task.object_pose()
        p, rod = pos[:, :2], task.rod_pos()[:, :2]
        yaw_err = wrap_angle(_yaw_of(task.goal_quat) - _yaw_of(quat))
        e_max = PUSH_OFFSET * task.shape_radius
        f, e, speed, omega = _arc_motion(p, yaw_err, task.goal_pos[:, :2] - p, gyration, e_max)
        e = np.clip(e, -e_max, e_max)
        n = np.stack([-f[:, 1], f[:, 0]], axis=1)
        rel = rod - p
        along, lateral = (rel * f).sum(1), (rel * n).sum(1)
        # repositioning: to the line-up point, round the object's circle if it is in the way
        start = p + e[:, None] * n - (radius + PUSH_CLEARANCE)[:, None] * f
        to_start = start - rod
        # pushing (entered at the line-up point, kept while the rod stays behind, near the line)
        lined_up = np.linalg.norm(to_start, axis=1) < PUSH_CLEARANCE
        keep = state["pushing"] & (along < 0) & (np.abs(lateral - e) < 0.5 * task.shape_radius)
        behind = state["pushing"] = lined_up | keep
        # the rod moves with the object's material point under it (desired motion), plus a pull
        # onto the push line
        spin = omega[:, None] * np.stack([-rel[:, 1], rel[:, 0]], axis=1)
        push = f * speed[:, None] + spin + K_POS * (e - lateral)[:, None] * n
        dist = np.linalg.norm(rel, axis=1)
        bearing = np.arctan2(rel[:, 1], rel[:, 0])
        target_bearing = np.arctan2((start - p)[:, 1], (start - p)[:, 0])
        turn = np.sign(wrap_angle(target_bearing - bearing))
        tangent = turn[:, None] * np.stack([-rel[:, 1], rel[:, 0]], axis=1) / np.maximum(dist, 1e-9)[:, None]
        radial = rel / np.maximum(dist, 1e-9)[:, None]
        around = ROD_SPEED * tangent + K_POS * (radius + PUSH_CLEARANCE - dist)[:, None] * radial
        blocked = np.abs(wrap_angle(target_bearing - bearing)) > np.pi / 3
        gap = np.linalg.norm(to_start, axis=1, keepdims=True)
        straight = to_start * np.minimum(ROD_SPEED / np.maximum(gap, 1e-9), 2 * K_POS)
        go = np.where(blocked[:, None], around, straight)
        cmd = np.where(behind[:, None], push, go)
        # close enough: back off so as not to disturb the object
        dist_goal = np.linalg.norm(task.goal_pos[:, :2] - p, axis=1)
        settled = (dist_goal < PUSH_SETTLE[0]) & (np.abs(yaw_err) < PUSH_SETTLE[1])
        retreat = radial * ROD_SPEED * 0.2 * (dist < radius + 2 * PUSH_CLEARANCE)[:, None]
        cmd = np.where(settled[:, None], retreat, cmd)
        state["pushing"] &= ~settled
        return torch.from_numpy(np.clip(cmd, -1, 1)[:, None, None].astype(np.float32))

    return policy


POLICIES: dict[str, Callable] = {
    "rigid-pushing": pushing_policy,
    "rigid-sliding": sliding_policy,
    "rigid-insertion": insertion_policy,
    "rigid-insertion-two-agents": two_agents_policy,
}


def scripted_policy(task) -> Callable[[Graph], torch.Tensor]:
    """The scripted controller of ``task`` (by its NAME)."""
    if task.NAME not in POLICIES:
        raise ValueError(f"no scripted controller for {task.NAME!r}; available: {sorted(POLICIES)}")
    return POLICIES[task.NAME](task)


def success_rate(task, episodes: int | None = None) -> float:
    """Fraction of episodes the scripted controller ends in success (one lockstep episode
    of all envs per ``num_envs`` episodes; ``episodes`` defaults to ``num_envs``)."""
    policy = scripted_policy(task)
    rounds = max(1, (episodes or task.num_envs) // task.num_envs)
    wins = 0
    obs = task.reset()
    for _ in range(rounds):
        for _ in range(task.HORIZON):
            obs, _, _, _, info = task.step(policy(obs))
        wins += int(info["success"].sum())
    return wins / (rounds * task.num_envs)
