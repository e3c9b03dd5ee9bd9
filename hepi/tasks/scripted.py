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
from hepi.tasks.rigid import quat_conj, quat_mul, quat_rotvec, quat_to_mat, wrap_angle

K_POS = 4.0  # 1/s, proportional gain on position error
K_YAW = 4.0  # 1/s, proportional gain on yaw error


def _yaw_of(quat: np.ndarray) -> np.ndarray:
    m = quat_to_mat(quat)
    return np.arctan2(m[:, 1, 0], m[:, 0, 0])


def _yaw_vector(task, omega: np.ndarray) -> np.ndarray:
    """The second action vector [B, 3] whose yaw rule gives the yaw rate ``omega`` [B]."""
    from hepi.tasks.rigid_sliding import YAW_GAINS

    lever = task.lever()
    perp = np.stack([-lever[:, 1], lever[:, 0], np.zeros(len(lever))], axis=1)  # z x r
    return (omega / YAW_GAINS[task.yaw_rule])[:, None] * perp  # r x (z x r) = |r|^2 z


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


POLICIES: dict[str, Callable] = {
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
            obs, _, done, info = task.step(policy(obs))
        wins += int(info["success"].sum())
    return wins / (rounds * task.num_envs)
