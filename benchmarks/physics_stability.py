"""Physics stability of every task under random full-magnitude actions.

Every action component is +-1 (the clamp's limit), each resampled with probability 0.2 per env
step, so grippers, rods and objects travel at full speed in random directions for several steps
at a time. Per env step the script counts physics blow-ups (the engine's resets), non-finite
observations and tunnelling, and records the worst and 99th percentile of each check:

* rope tasks: rope length change, and tunnelling as a rope centreline inside the cylinder deeper
  than the rope's radius (rope-closing: the rope overlaps the solid by more than its own thickness);
* cloth-hanging: edge strain, and tunnelling as the beam's axis piercing a cloth triangle;
* rigid tasks: the deepest contact penetration (MuJoCo's contact distances, recomputed per env
  with mj_forward), tunnelling as a penetration deeper than half the object's thickness (in
  rigid-pushing also the rod's radius: its axis inside the object); rigid-insertion also counts
  the object's centre crossing the plate's mid-plane over the plate while off the hole's pose by
  more than the clearance (a pass through the plate between two checks). Rigid-sliding and
  rigid-insertion-two-agents have no contact pairs (their penetration is 0 by construction).

    python benchmarks/physics_stability.py                    # 1000 episodes per task
    python benchmarks/physics_stability.py --episodes 64 --tasks rope-closing   # quick check
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import mujoco
import numpy as np
import torch
from rich.progress import Progress

import hepi
from hepi.tasks.rope import ROPE_RADIUS

RESAMPLE_P = 0.2
RESULTS = Path(__file__).parent / "results" / "physics_stability.json"
TASKS = ("rope-closing", "rope-shaping", "cloth-hanging", "rigid-sliding", "rigid-pushing", "rigid-insertion",
         "rigid-insertion-two-agents")


def rope_checks(task) -> dict[str, np.ndarray]:
    """Per env: relative rope length change and, with a cylinder, centreline depth inside it."""
    out = {"length_change": np.abs(task.rope_length() / task.LENGTH - 1.0)}
    if hasattr(task, "cylinder_centre"):
        from hepi.tasks.rope_closing import CYLINDER_RADIUS

        pos = task.rope_positions()
        t = np.linspace(0.0, 1.0, 5)[None, None, :, None]
        pts = pos[:, :-1, None] + t * np.diff(pos, axis=1)[:, :, None]  # points along each edge
        dist = np.linalg.norm(pts - task.cylinder_centre()[:, None, None], axis=-1).min(axis=(1, 2))
        out["depth_in_obstacle"] = CYLINDER_RADIUS - dist  # > 0: the centreline is inside
    return out


def segment_hits_triangles(p0: np.ndarray, p1: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """[B] whether the segment p0 -> p1 ([B, 3]) crosses any triangle of tri [B, T, 3, 3]."""
    d = (p1 - p0)[:, None]
    e1, e2 = tri[:, :, 1] - tri[:, :, 0], tri[:, :, 2] - tri[:, :, 0]
    h = np.cross(d, e2)
    det = (e1 * h).sum(-1)
    ok = np.abs(det) > 1e-12
    inv = 1.0 / np.where(ok, det, 1.0)
    s = p0[:, None] - tri[:, :, 0]
    u = (s * h).sum(-1) * inv
    q = np.cross(s, e1)
    v = (d * q).sum(-1) * inv
    t = (e2 * q).sum(-1) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= 1)
    return hit.any(axis=1)


def cloth_checks(task) -> dict[str, np.ndarray]:
    """Per env: the largest |edge strain| and whether the beam's axis pierces the fabric."""
    from hepi.tasks.cloth_hanging import HANGER_HALF_LENGTH

    pos = task.particle_positions()
    tri_ids = task.triangles[task.env_hole]  # [B, T, 3]
    tri = np.take_along_axis(pos[:, None], tri_ids[..., None], axis=2)  # [B, T, 3, 3]
    half = HANGER_HALF_LENGTH * task.hanger_axis
    pierced = segment_hits_triangles(task.hanger_centre() - half, task.hanger_centre() + half, tri)
    return {"edge_strain": np.abs(task.edge_strain(pos)).max(axis=1), "tunnelled": pierced.astype(float)}


class RigidChecks:
    """Per env: the deepest contact penetration (m) and tunnelling (see the module docstring)."""

    def __init__(self, task) -> None:
        self.task = task
        self.data = mujoco.MjData(task.model)  # every env's model has the same MjData layout
        self.prev_z: np.ndarray | None = None  # rigid-insertion: the object's height at the last check

    def penetration(self) -> np.ndarray:
        """[B] the deepest penetration of any contact (m, 0 without contact)."""
        batch, data, out = self.task.batch, self.data, np.zeros(self.task.num_envs)
        for i in range(self.task.num_envs):
            batch.get_data(i, data)
            mujoco.mj_forward(batch.get_model(i), data)  # contacts of the current state
            if data.ncon:
                out[i] = max(0.0, -float(data.contact.dist[: data.ncon].min()))
        return out

    def crossed_the_plate(self) -> np.ndarray:
        """[B] rigid-insertion: the object's centre went below the plate's mid-plane since the last
        check, over the plate (|x|, |y| < its half size) with an outline vertex outside the hole."""
        from hepi.tasks.rigid_insertion import HOLE_CLEARANCE, HOLE_HALF_SIZE
        from hepi.tasks.rotations import rotation_2d
        from hepi.tasks.shapes import points_in_polygon

        task = self.task
        pos = task.qpos[:, :3]
        prev, self.prev_z = self.prev_z, pos[:, 2].copy()
        if prev is None:
            return np.zeros(task.num_envs, dtype=bool)
        crossed = (prev >= 0.0) & (pos[:, 2] < 0.0) & (np.abs(pos[:, :2]) < HOLE_HALF_SIZE).all(axis=1)
        goal_yaw = np.arctan2(task.goal_heading[:, 1], task.goal_heading[:, 0])
        for i in np.flatnonzero(crossed):  # the outline in the plate's frame, inside the cut-out?
            shape = task.shape_objs[task.env_shape[i]]
            world = shape.outline @ rotation_2d(task.qpos[i, 3]).T + pos[i, :2]
            local = (world - task.goal_pos[i, :2]) @ rotation_2d(goal_yaw[i])
            crossed[i] = not points_in_polygon(local, shape.hole_outline(HOLE_CLEARANCE)).all()
        return crossed

    def __call__(self, task) -> dict[str, np.ndarray]:
        depth = self.penetration()
        tunnelled = depth > task.thickness / 2
        if task.NAME == "rigid-pushing":
            from hepi.tasks.rigid_pushing import ROD_RADIUS

            tunnelled |= depth > ROD_RADIUS
        if task.NAME == "rigid-insertion":
            tunnelled |= self.crossed_the_plate()
        return {"penetration": depth, "tunnelled": tunnelled.astype(float)}


def run_task(task_id: str, episodes: int, num_envs: int, seed: int, progress: Progress) -> dict:
    task = hepi.make(task_id, num_envs=num_envs, seed=seed)
    if task_id.startswith("rigid-"):
        checks = RigidChecks(task)
    else:
        checks = cloth_checks if task_id == "cloth-hanging" else rope_checks
    rng = np.random.default_rng(seed)
    rounds = -(-episodes // num_envs)
    bar = progress.add_task(task_id, total=rounds * task.HORIZON)
    worst: dict[str, float] = {}
    tunnelled_eps = 0
    nonfinite = 0
    samples: dict[str, list[np.ndarray]] = {}
    task.reset()
    start = time.perf_counter()
    for _ in range(rounds):
        action = rng.choice([-1.0, 1.0], size=(num_envs, *task.action_shape))
        tunnelled = np.zeros(num_envs, dtype=bool)
        for _ in range(task.HORIZON):
            flip = rng.random(action.shape) < RESAMPLE_P
            action = np.where(flip, rng.choice([-1.0, 1.0], size=action.shape), action)
            values = checks(task)  # state before the step (the last step's state is checked below)
            obs, reward, *_ = task.step(torch.from_numpy(action).float())
            nonfinite += int((~torch.isfinite(obs.obj.pos)).any() or (~torch.isfinite(reward)).any())
            for key, value in values.items():
                samples.setdefault(key, []).append(value)
                worst[key] = max(worst.get(key, -np.inf), float(value.max()))
            if "depth_in_obstacle" in values:
                tunnelled |= values["depth_in_obstacle"] > ROPE_RADIUS
            if "tunnelled" in values:
                tunnelled |= values["tunnelled"] > 0
            progress.advance(bar)
        tunnelled_eps += int(tunnelled.sum())
    seconds = time.perf_counter() - start
    result = {
        "episodes": rounds * num_envs,
        "num_envs": num_envs,
        "physics_steps_per_episode": (task.HORIZON + task.WARMUP) * task.DECIMATION,
        "instabilities": int(task.total_instabilities),
        "nonfinite_steps": nonfinite,
        "tunnelled_episodes": tunnelled_eps,
        "seconds": round(seconds, 1),
    }
    for key, vals in samples.items():
        allv = np.concatenate(vals)
        result[f"{key}_max"] = round(worst[key], 5)
        result[f"{key}_p99"] = round(float(np.percentile(allv, 99)), 5)
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000, help="episodes per task (default 1000)")
    parser.add_argument("--num-envs", type=int, default=200, help="envs stepped together (default 200)")
    parser.add_argument("--tasks", nargs="+", default=[t for t in TASKS if t in hepi.list_tasks()])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=RESULTS, help="JSON file (merged per task)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)  # the graphs are tiny; more threads only contend
    results = json.loads(args.out.read_text()) if args.out.exists() else {}
    with Progress() as progress:
        for task_id in args.tasks:
            n = min(args.num_envs, args.episodes)
            results[task_id] = run_task(task_id, args.episodes, n, args.seed, progress)
            results[task_id]["machine"] = f"{platform.machine()}, {platform.processor() or 'cpu'}"
            print(task_id, json.dumps(results[task_id]))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
