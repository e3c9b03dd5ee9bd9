"""Rigid-Sliding (2D): a suction gripper fixed to a flat object slides it to a target pose.

The object (one of ten shapes) lies on the floor and moves on three joints (slide x, slide y,
hinge yaw), each driven by a velocity actuator, so the commanded planar velocity and yaw rate
are tracked within a few physics steps (the yaw hinge carries a rotor inertia so every shape
responds alike). No contacts. Target: the env origin with a random yaw.

Action [B, 1, 2, 2]: the first vector is the linear velocity (m/s); from the second, v, the
yaw rate is w = YAW_GAIN * (r x v_perp) / |r|^2 (z part), with the lever r chosen by
``yaw_rule``:
  "heading" (default): r = the object's heading (its body x axis, a unit vector, also an act
      vector feature "lever"): well conditioned everywhere and SE(2)-equivariant.
  "target": r = gripper position relative to the target (the reference rule, gain 20), which is
      ill-conditioned near the goal; the rate is clipped to +-YAW_RATE_LIMIT.
"""

from __future__ import annotations

import numpy as np

from hepi.tasks.mjcf import fmt, piece_geoms, polygon_inertia
from hepi.tasks.rigid import (
    GHOST_RGBA,
    KV_LINEAR,
    KV_YAW,
    OBJECT_MASS,
    OBJECT_RGBA,
    YAW_ARMATURE,
    RigidTask,
    quat_to_mat,
    yaw_quat,
)
from hepi.tasks.shapes import SHAPES

SAMPLE_XY = 1.0  # object start x, y uniform in [-SAMPLE_XY, SAMPLE_XY] (m)
YAW_GAINS = {"heading": 4.0, "target": 20.0}  # yaw-rule gain per rule
YAW_RATE_LIMIT = 10.0  # rad/s, clip of the commanded yaw rate
SUCTION_RGBA = "0.2 0.3 0.9 1"

NO_CONTACT = 'contype="0" conaffinity="0"'
PAD_GEOM = f'{NO_CONTACT} rgba="0 0 0 0" mass="0"'


def yaw_rate(v2: np.ndarray, lever: np.ndarray, gain: float) -> np.ndarray:
    """w_z = gain * (r x v_perp)_z / |r|^2, clipped; v2, lever [B, 3] -> [B] (rad/s)."""
    r2 = np.maximum((lever * lever).sum(-1), 1e-9)
    v_perp = v2 - ((v2 * lever).sum(-1) / r2)[:, None] * lever
    cross_z = lever[:, 0] * v_perp[:, 1] - lever[:, 1] * v_perp[:, 0]
    return np.clip(gain * cross_z / r2, -YAW_RATE_LIMIT, YAW_RATE_LIMIT)


def planar_template(name: str, shape, slots: int, k: int, extra_body: str = "", extra_world: str = "",
                    actuators: str = "", contact: bool = False, obj_damping: float = 0.0,
                    kv: bool = True) -> str:
    """MJCF of a planar object (slide x, slide y, hinge yaw) resting on the floor, plus its ghost.

    With ``kv`` the three joints get velocity actuators (sliding); ``contact`` lets the object's
    pieces collide (pushing). ``extra_body`` goes inside the object body, ``extra_world`` into
    the worldbody, ``actuators`` into <actuator>.
    """
    t = shape.thickness
    obj_attrs = f'rgba="{OBJECT_RGBA}" ' + ('contype="1" conaffinity="1"' if contact else NO_CONTACT)
    assets, geoms = piece_geoms("obj", shape.pieces, slots, k, -t / 2, t / 2, obj_attrs, PAD_GEOM)
    g_assets, g_geoms = piece_geoms(
        "goal", shape.pieces, slots, k, -t / 2, t / 2, f'rgba="{GHOST_RGBA}" {NO_CONTACT}', PAD_GEOM
    )
    inertia = polygon_inertia(shape.outline, OBJECT_MASS, t)
    if kv:
        actuators = (
            f'<velocity joint="x" kv="{KV_LINEAR}"/><velocity joint="y" kv="{KV_LINEAR}"/>'
            f'<velocity joint="yaw" kv="{KV_YAW}"/>' + actuators
        )
    flag = "" if contact else '<flag contact="disable"/>'
    return f"""<mujoco model="{name}">
<compiler angle="radian"/>
<option timestep="0.01" integrator="implicitfast" gravity="0 0 0">{flag}</option>
<visual><global offwidth="640" offheight="480"/></visual>
<asset>{assets}{g_assets}
<texture name="grid" type="2d" builtin="checker" rgb1=".9 .9 .9" rgb2=".8 .8 .8" width="64" height="64"/>
<material name="grid" texture="grid" texrepeat="8 8"/></asset>
<worldbody>
<light pos="0 0 4" dir="0 0 -1" directional="true"/>
<geom name="floor" type="plane" size="2 2 0.05" material="grid" {NO_CONTACT}/>
<body name="object" pos="0 0 {t / 2}">
<joint name="x" type="slide" axis="1 0 0" damping="{obj_damping}"/>
<joint name="y" type="slide" axis="0 1 0" damping="{obj_damping}"/>
<joint name="yaw" type="hinge" axis="0 0 1" armature="{YAW_ARMATURE}" damping="{obj_damping * YAW_ARMATURE}"/>
<inertial pos="0 0 0" mass="{OBJECT_MASS}" fullinertia="{fmt(inertia)}"/>
{geoms}{extra_body}
</body>
<body name="target" mocap="true" pos="0 0 {t / 2}">{g_geoms}</body>
{extra_world}
</worldbody>
<actuator>{actuators}</actuator>
</mujoco>"""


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
    ACT_SCALAR = ("yaw_rate",)
    REWARD_WEIGHTS = {
        "goal": (-0.8, -4.0),
        "rot": (-0.4, -2.0),
        "obj_vel": (-0.1, -0.1),
        "action_rate": (-0.002, -0.002),
    }
    OPTIONS = {**RigidTask.OPTIONS, "yaw_rule": "heading"}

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
        return planar_template(self.NAME, shape, slots, k, extra_body=cup)

    # ----------------------------------------------------------------- state
    def object_pose(self):
        q = self.qpos
        pos = np.stack([q[:, 0], q[:, 1], np.full(self.num_envs, self.thickness / 2)], axis=1)
        return pos, yaw_quat(q[:, 2])

    def lever(self) -> np.ndarray:
        """The yaw rule's lever r [B, 3] (heading unit vector or position relative to the target)."""
        pos, quat = self.object_pose()
        if self.yaw_rule == "heading":
            return quat_to_mat(quat)[:, :, 0]
        r = pos - self.goal_pos
        r[:, 2] = 0.0
        return r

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
        self.ctrl[:, 2] = yaw_rate(v2, self.lever(), YAW_GAINS[self.yaw_rule])

    # ----------------------------------------------------------------- obs / reward
    def node_features(self, kp, kp_goal):
        B, N = kp.shape[:2]
        pos, _ = self.object_pose()
        vel = np.zeros((B, 3))
        vel[:, :2] = self.qvel[:, :2]
        act_vec = np.stack([pos - self.goal_pos, vel, self.lever()], axis=1)[:, None]
        act_scalar = self.qvel[:, None, 2:3].copy()
        return np.zeros((B, N, 0, 3)), np.zeros((B, N, 0)), pos[:, None], act_vec, act_scalar

    def reward_terms(self, action, prev_action):
        dist, angle = self.pose_errors()
        speed = np.linalg.norm(self.qvel[:, :2], axis=1) + np.abs(self.qvel[:, 2])
        rate = np.linalg.norm((action - prev_action).reshape(self.num_envs, -1), axis=1)
        return {"goal": dist, "rot": angle, "obj_vel": speed, "action_rate": rate}
