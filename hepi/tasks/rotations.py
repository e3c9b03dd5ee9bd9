"""Rotation maths of the tasks (numpy): quaternions (w, x, y, z), rotation matrices, angles."""

from __future__ import annotations

import numpy as np


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions [..., 4] (w, x, y, z)."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugates (inverse rotations of unit quaternions) [..., 4]."""
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_diff(q: np.ndarray, q_goal: np.ndarray) -> np.ndarray:
    """Rotation angle (rad, in [0, pi]) of q * conj(q_goal); quaternions [..., 4]."""
    d = quat_mul(q, quat_conj(q_goal))
    return 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))


def axis_angle_quat(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions [..., 4] of rotations by ``angle`` [...] about unit ``axis`` [..., 3] or [3]."""
    half = 0.5 * np.asarray(angle)[..., None]
    return np.concatenate([np.cos(half), np.sin(half) * axis], axis=-1)


def yaw_quat(yaw: np.ndarray) -> np.ndarray:
    """Quaternions [..., 4] of rotations by ``yaw`` [...] (rad) about z."""
    return axis_angle_quat(np.array([0.0, 0.0, 1.0]), yaw)


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """Rotation matrices [..., 3, 3] of unit quaternions [..., 4]."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
        ],
        axis=-1,
    ).reshape(*q.shape[:-1], 3, 3)


def quat_rotvec(q: np.ndarray) -> np.ndarray:
    """Rotation vectors [..., 3] (axis * angle, angle in [0, pi]) of unit quaternions."""
    q = np.where(q[..., :1] < 0, -q, q)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., :1])
    scale = np.where(s > 1e-12, angle / np.maximum(s, 1e-12), 2.0)
    return q[..., 1:] * scale


def rigid_transform(points: np.ndarray, pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """Body-frame points [B, N, 3] (float32) moved by poses pos [B, 3], quat [B, 4] -> float32."""
    rot_t = quat_to_mat(quat).astype(np.float32).transpose(0, 2, 1)
    out = np.matmul(points, rot_t)
    out += pos[:, None].astype(np.float32)
    return out


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def euler_to_matrix(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """[n] angles (rad) -> [n, 3, 3] rotation matrices Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    one, zero = np.ones_like(roll), np.zeros_like(roll)
    rx = np.stack([one, zero, zero, zero, cr, -sr, zero, sr, cr], -1).reshape(-1, 3, 3)
    ry = np.stack([cp, zero, sp, zero, one, zero, -sp, zero, cp], -1).reshape(-1, 3, 3)
    rz = np.stack([cy, -sy, zero, sy, cy, zero, zero, zero, one], -1).reshape(-1, 3, 3)
    return rz @ ry @ rx


def matrix_to_quat(r: np.ndarray) -> np.ndarray:
    """[n, 3, 3] rotation matrices -> [n, 4] unit quaternions (w, x, y, z), w >= 0.

    Shepperd's method, batched: each row is read from the largest of 1 + trace and the three
    1 + 2 r_kk - trace (= 4 w^2, 4 x^2, 4 y^2, 4 z^2), so no division by a small number."""
    r = np.asarray(r, dtype=np.float64)
    r00, r11, r22 = r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]
    trace = r00 + r11 + r22
    four_sq = np.stack([1 + trace, 1 + 2 * r00 - trace, 1 + 2 * r11 - trace, 1 + 2 * r22 - trace], -1)
    # 4 q_k q_j for each pivot k: row k of [w, x, y, z] times 4 q_k
    d21, d02, d10 = r[:, 2, 1] - r[:, 1, 2], r[:, 0, 2] - r[:, 2, 0], r[:, 1, 0] - r[:, 0, 1]
    s10, s02, s21 = r[:, 1, 0] + r[:, 0, 1], r[:, 0, 2] + r[:, 2, 0], r[:, 2, 1] + r[:, 1, 2]
    rows = np.stack([np.stack([four_sq[:, 0], d21, d02, d10], -1),
                     np.stack([d21, four_sq[:, 1], s10, s02], -1),
                     np.stack([d02, s10, four_sq[:, 2], s21], -1),
                     np.stack([d10, s02, s21, four_sq[:, 3]], -1)], 1)  # [n, pivot, 4]
    pivot = four_sq.argmax(-1)
    n = np.arange(r.shape[0])
    quat = rows[n, pivot] / (2 * np.sqrt(four_sq[n, pivot]))[:, None]
    quat *= np.where(quat[:, :1] < 0, -1.0, 1.0)
    return quat / np.linalg.norm(quat, axis=-1, keepdims=True)


def rotation_2d(yaw: np.ndarray) -> np.ndarray:
    """[...] angles (rad) -> [..., 2, 2] rotation matrices."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
