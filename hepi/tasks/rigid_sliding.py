"""Rigid-Sliding (2D): a suction gripper fixed to a flat object slides it to a target pose.

The object (one of ten shapes) lies on the floor and moves on three joints (slide x, slide y,
hinge yaw), each driven by a velocity actuator, so the commanded planar velocity and yaw rate
are tracked within a few physics steps (the yaw hinge carries a rotor inertia so every shape
responds alike). No contacts. Target: the env origin with a random yaw.

Action [B, 1, 2, 2]: the first vector is the linear velocity (m/s); the second, v, gives the yaw
rate by the rule ``yaw_rule`` (clipped to +-YAW_RATE_LIMIT), each with a reference vector r, the
act vector feature "lever":
  "along" (default): w = gain (v . r) / |r|^2 with r the object's heading (its body x axis, a
      unit vector): the component of v along the heading. Well conditioned and SE(2)-equivariant
      (v and r rotate together), and an equivariant network reads it out without a handedness:
      w is an invariant (e.g. sum_i (p_i - c) x d_target_i) times a vector parallel to an input.
  "heading": w = gain (r x v_perp)_z / |r|^2 with the same r: the component across the heading.
      Equally well conditioned, but the policy must turn an input by 90 degrees, which only the
      signed spatial invariant can do; it learned much more slowly (docs/RESULTS.md, Learning).
  "target": the reference rule, the "heading" formula with r = gripper position relative to the
      target (gain 20), ill-conditioned near the goal.

Actuator features (``features="paper"``, the paper's type / position / velocity / angular
velocity): vectors pos (relative to the target), vel and lever (the heading rule's reference
vector, as r is the reference rule's), scalar yaw_rate. The target reaches the policy only through
the object nodes' d_target vectors. ``features="assisted"`` adds goal_heading (the target pose's
body x axis): v2 = goal_heading then gives w = gain * sin(yaw error), so a controller reading the
actuator alone solves the task; it is an aid, not the paper's benchmark.
"""

from __future__ import annotations

import numpy as np

from hepi.tasks.rigid import RigidTask
from hepi.tasks.rigid_mjcf import NO_CONTACT, PLANAR_JOINTS, joints_xml, scene_xml, velocity_actuators
from hepi.tasks.rotations import yaw_quat
from hepi.tasks.shapes import SHAPES

SAMPLE_XY = 1.0  # object start x, y uniform in [-SAMPLE_XY, SAMPLE_XY] (m)
YAW_GAINS = {"along": 4.0, "heading": 4.0, "target": 20.0}  # yaw-rule gain per rule (1/s)
YAW_RATE_LIMIT = 10.0  # rad/s, clip of the commanded yaw rate
SUCTION_RGBA = "0.2 0.3 0.9 1"


def yaw_rate(v2: np.ndarray, lever: np.ndarray, rule: str) -> np.ndarray:
    """The yaw rate [B] (rad/s, clipped) of ``rule`` from v2 and the lever r, both [B, 3]:
    "along": gain (v2 . r) / |r|^2; "heading" and "target": gain (r x v_perp)_z / |r|^2."""
    r2 = np.maximum((lever * lever).sum(-1), 1e-9)
    if rule == "along":
        rate = (v2 * lever).sum(-1) / r2
    else:  # r x v_perp = r x v (the parallel part has no cross product)
        rate = (lever[:, 0] * v2[:, 1] - lever[:, 1] * v2[:, 0]) / r2
    return np.clip(YAW_GAINS[rule] * rate, -YAW_RATE_LIMIT, YAW_RATE_LIMIT)


class RigidSliding(RigidTask):
    """Rigid-Sliding: see the module docstring."""

    NAME = "rigid-sliding"
    SHAPE_SET = SHAPES
    DIM = 2
    GRID = "circle"
    ACTION = (1, 2)
    NUM_ACT = 1
    N_LAST = 2
    ACT_VEC = ("pos", "vel", "lever")
    ASSISTED_ACT_VEC = ("goal_heading",)
    ACT_SCALAR = ("yaw_rate",)
    REWARD_WEIGHTS = {
        "goal": (-0.8, -4.0),
        "rot": (-0.4, -2.0),
        "obj_vel": (-0.1, -0.1),
        "action_rate": (-0.002, -0.002),
    }
    OPTIONS = {**RigidTask.OPTIONS, "yaw_rule": "along"}

    @classmethod
    def check_options(cls, options) -> None:
        super().check_options(options)
        if options["yaw_rule"] not in YAW_GAINS:
            raise ValueError(f"yaw_rule {options['yaw_rule']!r} not valid; choose from {list(YAW_GAINS)}")

    def template(self, shape, slots: int, k: int) -> str:
        t = shape.thickness
        cup = (
            f'<geom name="suction" type="cylinder" size="0.03 0.01" pos="0 0 {t / 2 + 0.01}" '
            f'rgba="{SUCTION_RGBA}" {NO_CONTACT} mass="0"/>'
        )
        return scene_xml(
            self.NAME, shape, slots, k, joints=joints_xml(PLANAR_JOINTS), extra_body=cup,
            actuators=velocity_actuators(PLANAR_JOINTS, self.PHYSICS_DT), body_z=t / 2,
            timestep=self.PHYSICS_DT,
        )

    # ----------------------------------------------------------------- state
    def pose_from_qpos(self):
        q = self.qpos
        pos = np.stack([q[:, 0], q[:, 1], np.full(self.num_envs, self.thickness / 2)], axis=1)
        return pos, yaw_quat(q[:, 2])

    def lever(self) -> np.ndarray:
        """The yaw rule's lever r [B, 3] (heading unit vector or position relative to the target)."""
        if self.options["yaw_rule"] in ("along", "heading"):
            return self.object_rotation()[:, :, 0]
        return self.object_pose()[0] - self.goal_pos

    def assisted_vectors(self) -> list[np.ndarray]:
        """The actuator's assisted vectors ([B, 3] each): [goal_heading] or none (paper features)."""
        return [self.goal_heading] if self.options["features"] == "assisted" else []

    def sample_scenes(self, ids: np.ndarray, rng: np.random.Generator) -> None:
        n = len(ids)
        xy = rng.uniform(-SAMPLE_XY, SAMPLE_XY, size=(n, 2))
        yaw = rng.uniform(-np.pi, np.pi, size=n)
        goal_yaw = rng.uniform(-np.pi, np.pi, size=n)
        self.qpos[ids, :2] = xy
        self.qpos[ids, 2] = yaw
        self.qvel[ids] = 0.0
        self.set_goal(ids, np.array([0.0, 0.0, self.thickness / 2]), yaw_quat(goal_yaw))

    def apply_action(self, action: np.ndarray) -> None:
        v_lin, v2 = action[:, 0, 0], action[:, 0, 1]
        self.ctrl[:, 0] = v_lin[:, 0]
        self.ctrl[:, 1] = v_lin[:, 1]
        self.ctrl[:, 2] = yaw_rate(v2, self.lever(), self.options["yaw_rule"])

    # ----------------------------------------------------------------- obs / reward
    def node_features(self):
        B = self.num_envs
        pos, _ = self.object_pose()
        vel = np.zeros((B, 3))
        vel[:, :2] = self.qvel[:, :2]
        vectors = [pos - self.goal_pos, vel, self.lever(), *self.assisted_vectors()]
        act_vec = np.stack(vectors, axis=1)[:, None]
        return np.zeros((B, 1, 0, 3)), pos[:, None], act_vec, self.qvel[:, None, 2:3]

    def reward_terms(self, action, prev_action):
        dist, angle = self.pose_errors()
        speed = np.linalg.norm(self.qvel[:, :2], axis=1) + np.abs(self.qvel[:, 2])
        rate = np.linalg.norm((action - prev_action).reshape(self.num_envs, -1), axis=1)
        return {"goal": dist, "rot": angle, "obj_vel": speed, "action_rate": rate}
