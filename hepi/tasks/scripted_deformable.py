"""Scripted controllers for the deformable tasks: they read the true simulator state and act
only through the task's action interface, to show each task is solvable.

    task = hepi.make("rope-closing", num_envs=128, seed=1)
    result = run_scripted(task)     # {"success_rate": ..., "mean_return": ..., "episodes": 128}

Controllers return normalized actions (before the task's clamp and scaling) [B, A, 1, dim].
"""

from __future__ import annotations

import numpy as np
import torch

# rope-closing: each gripper circles the cylinder to the far side, where the two meet
RC_RADIUS = 0.75  # m, radius of the grippers' circular path around the cylinder axis
RC_SPEED = 2.0  # m/s, tangential speed along the path
RC_GAIN_RADIAL = 4.0  # 1/s, radial error -> radial speed
RC_SLOW_ANGLE = 0.4  # rad, tangential speed ramps down within this angle of the meeting point


def rope_closing_action(task) -> torch.Tensor:
    """Velocity commands that carry both rope ends around the cylinder to its far side.

    Angles are measured about the cylinder axis from the direction (rope mid-point -> cylinder),
    so the meeting point (angle 0) lies behind the cylinder; each gripper closes its own angle.
    """
    pos = task.rope_positions()  # [B, N, 2]
    centre = task.cylinder_centre()  # [B, 2]
    mid = pos[:, task.N_VERTICES // 2]
    u = centre - mid
    u /= np.linalg.norm(u, axis=-1, keepdims=True) + 1e-9
    base = np.arctan2(u[:, 1], u[:, 0])
    grippers = pos[:, [0, -1]]  # [B, 2, 2]
    rel = grippers - centre[:, None]
    r = np.linalg.norm(rel, axis=-1) + 1e-9
    e_r = rel / r[..., None]
    e_t = np.stack([-e_r[..., 1], e_r[..., 0]], axis=-1)  # counter-clockwise tangent
    phi = np.angle(np.exp(1j * (np.arctan2(rel[..., 1], rel[..., 0]) - base[:, None])))  # [B, 2]
    tangential = -np.sign(phi) * RC_SPEED * np.minimum(1.0, np.abs(phi) / RC_SLOW_ANGLE)
    radial = RC_GAIN_RADIAL * (RC_RADIUS - r)
    vel = radial[..., None] * e_r + tangential[..., None] * e_t  # [B, 2, 2] m/s
    return torch.from_numpy(vel[:, :, None] / task.ACTION_SCALE).float()


CONTROLLERS = {"rope-closing": rope_closing_action}


def run_scripted(task, episodes: int | None = None) -> dict[str, float]:
    """Run the task's scripted controller for ``episodes`` (a multiple of num_envs; default num_envs).

    Returns the success rate at the episodes' last step, the mean undiscounted return and counts.
    """
    if task.NAME not in CONTROLLERS:
        raise ValueError(f"no scripted controller for {task.NAME!r}; available: {sorted(CONTROLLERS)}")
    episodes = episodes or task.num_envs
    if episodes % task.num_envs:
        raise ValueError(f"episodes ({episodes}) must be a multiple of num_envs ({task.num_envs})")
    controller = CONTROLLERS[task.NAME]
    successes, returns = [], []
    task.reset()
    for _ in range(episodes // task.num_envs):
        ret = torch.zeros(task.num_envs)
        for _ in range(task.HORIZON):
            _, reward, done, info = task.step(controller(task))
            ret += reward
        successes.append(info["success"])
        returns.append(ret)
    success = torch.cat(successes).float()
    return {
        "task": task.NAME,
        "episodes": int(success.numel()),
        "success_rate": float(success.mean()),
        "mean_return": float(torch.cat(returns).mean()),
        "instabilities": int(task.total_instabilities),
    }
