"""Rigid-Pushing (2D): a rod moving freely in the plane pushes a flat object to a target pose.

The rod is a vertical capsule on two slide joints with force-limited velocity actuators; the
agent sets its planar velocity (action [B, 1, 1, 2], m/s). The object lies on the floor on
three unactuated planar joints (x, y, yaw) and is moved only by contact with the rod.
Floor friction is modelled as uniform viscous friction over the object's footprint: the force
is -c v and the torque -c (I_zz / m) w, exactly the integral of -c/A (v + w x r) over the
shape (joint damping; isotropic, so friction keeps the task's SE(2) symmetry; the rod's per-axis
force limit does not, in acceleration transients).
Start: object (x, y, yaw) in [-0.5, 0.5]^2 x [-pi, pi]; rod at a random bearing, ROD_GAP
beyond the object's circumscribed circle; target at the origin with a random yaw.
Object nodes also carry the object's linear velocity.
"""

from __future__ import annotations

import numpy as np

from hepi.tasks.mjcf import polygon_inertia
from hepi.tasks.rigid import RigidTask
from hepi.tasks.rigid_mjcf import KV_LINEAR, OBJECT_MASS, PLANAR_JOINTS, joints_xml, scene_xml
from hepi.tasks.rotations import yaw_quat
from hepi.tasks.shapes import SHAPES

SAMPLE_XY = 0.5  # m, object start x, y uniform in [-SAMPLE_XY, SAMPLE_XY]
ROD_RADIUS = 0.02  # m
ROD_GAP = (0.05, 0.3)  # m, rod start distance beyond the object's circumscribed circle
ROD_MASS = 1.0  # kg (with ROD_FORCE, a saturated step changes the speed by at most 0.2 m/s)
ROD_FORCE = 20.0  # N, force limit of the rod's actuators
FRICTION = 5.0  # N s/m, viscous floor friction on the 1 kg object (time constant 0.2 s)
ROD_RGBA = "0.2 0.3 0.9 1"


class RigidPushing(RigidTask):
    """Rigid-Pushing: see the module docstring."""

    NAME = "rigid-pushing"
    SHAPE_SET = SHAPES
    DIM = 2
    GRID = "circle"
    ACTION = (1, 1)
    NUM_ACT = 1
    N_LAST = 5
    OBJ_VEC = ("pos", "d_target", "obj_vel")
    ACT_VEC = ("pos", "vel")
    REWARD_WEIGHTS = {"goal": (-0.8, -8.0), "rot": (-0.08, -0.8), "object": (-0.2, -0.2)}

    def template(self, shape, slots: int, k: int) -> str:
        t = shape.thickness
        izz = polygon_inertia(shape.outline, OBJECT_MASS, t)[2]
        damping = (FRICTION, FRICTION, FRICTION * izz / OBJECT_MASS)
        rod = (
            f'<body name="rod" pos="0 0 {t / 2}">'
            '<joint name="rx" type="slide" axis="1 0 0"/><joint name="ry" type="slide" axis="0 1 0"/>'
            f'<geom name="rod" type="capsule" size="{ROD_RADIUS} {t}" mass="{ROD_MASS}" rgba="{ROD_RGBA}" '
            'contype="1" conaffinity="1" friction="2"/></body>'
        )
        motors = "".join(
            f'<velocity joint="{j}" kv="{KV_LINEAR * ROD_MASS}" forcelimited="true" '
            f'forcerange="{-ROD_FORCE} {ROD_FORCE}"/>' for j in ("rx", "ry")
        )
        return scene_xml(
            self.NAME, shape, slots, k, joints=joints_xml(PLANAR_JOINTS, damping, armature=0.0),
            actuators=motors, body_z=t / 2, timestep=self.PHYSICS_DT, contact=True, extra_world=rod,
        )

    # ----------------------------------------------------------------- state
    def pose_from_qpos(self):
        q = self.qpos
        pos = np.stack([q[:, 0], q[:, 1], np.full(self.num_envs, self.thickness / 2)], axis=1)
        return pos, yaw_quat(q[:, 2])

    def rod_pos(self) -> np.ndarray:
        """Rod positions [B, 3] (m, env frame)."""
        z = np.full(self.num_envs, self.thickness / 2)
        return np.stack([self.qpos[:, 3], self.qpos[:, 4], z], axis=1)

    def sample_scenes(self, ids: np.ndarray, rng: np.random.Generator) -> None:
        n = len(ids)
        xy = rng.uniform(-SAMPLE_XY, SAMPLE_XY, size=(n, 2))
        yaw = rng.uniform(-np.pi, np.pi, size=n)
        goal_yaw = rng.uniform(-np.pi, np.pi, size=n)
        bearing = rng.uniform(-np.pi, np.pi, size=n)
        dist = self.shape_radius[ids] + ROD_RADIUS + rng.uniform(*ROD_GAP, size=n)
        self.qpos[ids, :2] = xy
        self.qpos[ids, 2] = yaw
        self.qpos[ids, 3:5] = xy + dist[:, None] * np.stack([np.cos(bearing), np.sin(bearing)], axis=1)
        self.qvel[ids] = 0.0
        self.set_goal(ids, np.array([0.0, 0.0, self.thickness / 2]), yaw_quat(goal_yaw))

    def apply_action(self, action: np.ndarray) -> None:
        self.ctrl[:] = action[:, 0, 0, :2]

    # ----------------------------------------------------------------- obs / reward
    def node_features(self):
        B = self.num_envs
        obj_vel = np.zeros((B, 1, 1, 3))
        obj_vel[:, 0, 0, :2] = self.qvel[:, :2]
        rod = self.rod_pos()
        rod_vel = np.zeros((B, 3))
        rod_vel[:, :2] = self.qvel[:, 3:5]
        act_vec = np.stack([rod - self.goal_pos, rod_vel], axis=1)[:, None]
        return obj_vel, rod[:, None], act_vec, np.zeros((B, 1, 0))

    def reward_terms(self, action, prev_action):
        dist, angle = self.pose_errors()
        pos, _ = self.object_pose()
        return {"goal": dist, "rot": angle, "object": np.linalg.norm(pos - self.rod_pos(), axis=1)}
