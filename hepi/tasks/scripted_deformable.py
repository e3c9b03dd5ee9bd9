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


# cloth-hanging: carry the cloth rigidly so the hole's normal lines up with the beam, first to a
# point on the beam's axis beyond its end, then along the axis onto the beam's centre
CH_GAIN = 3.0  # 1/s, corner position error -> corner velocity
CH_PRE = 0.6  # m, approach point on the axis, beyond the beam's half-length (0.3)
CH_LATERAL_TOL = 0.05  # m, the hole is on the axis line when closer than this
CH_SPEED = 2.0  # m/s, corner speed limit


def cloth_hanging_action(task) -> torch.Tensor:
    """Corner velocities that move the cloth, as a rigid sheet, onto the beam through its hole."""
    pos = task.particle_positions()
    centre = task.hole_centre(pos)
    normal = task.hole_normal(pos)
    axis = task.hanger_axis
    hanger = task.hanger_centre()
    n_star = np.where(((normal * axis).sum(-1) >= 0)[:, None], axis, -axis)
    corners = task.corner_positions(pos)
    e1 = corners[:, 1] - corners[:, 0]
    e1 -= (e1 * n_star).sum(-1, keepdims=True) * n_star
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True) + 1e-9
    e2 = np.cross(e1, n_star)
    rel = centre - hanger
    along = (rel * axis).sum(-1)
    lateral = np.linalg.norm(rel - along[:, None] * axis, axis=-1)
    side = np.where(along >= 0, 1.0, -1.0)
    target = np.where((lateral > CH_LATERAL_TOL)[:, None], hanger + (side * CH_PRE)[:, None] * axis, hanger)
    rest_corners = np.take_along_axis(task.rest[task.env_hole], task.corner_ids[task.env_hole][..., None], 1)
    d = rest_corners - task.hole_centre_rest[task.env_hole][:, None]  # [B, 4, 3], in the x-z plane
    desired = target[:, None] + d[..., :1] * e1[:, None] + d[..., 2:3] * e2[:, None]
    vel = CH_GAIN * (desired - corners)
    speed = np.linalg.norm(vel, axis=-1, keepdims=True)
    vel *= np.minimum(1.0, CH_SPEED / (speed + 1e-9))
    return torch.from_numpy(vel[:, :, None] / task.ACTION_SCALE).float()


CONTROLLERS = {"rope-closing": rope_closing_action, "cloth-hanging": cloth_hanging_action}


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
            _, reward, _, _, info = task.step(controller(task))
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


def main(argv: list[str] | None = None) -> int:
    """``python -m hepi.tasks.scripted_deformable [--episodes 128] [--out results.json]``."""
    import argparse
    import json
    from pathlib import Path

    import hepi

    parser = argparse.ArgumentParser(description="success rates of the scripted deformable controllers")
    parser.add_argument("--tasks", nargs="+", default=sorted(CONTROLLERS))
    parser.add_argument("--episodes", type=int, default=128)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=Path, default=None, help="JSON file (merged per task)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    results = json.loads(args.out.read_text()) if args.out and args.out.exists() else {}
    for task_id in args.tasks:
        task = hepi.make(task_id, num_envs=args.episodes, seed=args.seed)
        results[task_id] = {**run_scripted(task), "seed": args.seed}
        print(json.dumps(results[task_id]), flush=True)
    if args.out:
        args.out.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
