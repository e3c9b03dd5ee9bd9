"""Rigid-Insertion (2D + z): move a gripped object in x, y, z and yaw into a matching hole.

The object moves on four joints (slide x, y, z, hinge yaw) with force-limited velocity
actuators. The hole plate (a square mocap body of half size HOLE_HALF_SIZE turned to the target
yaw, whose cut-out is the shape's outline dilated by HOLE_CLEARANCE, built from convex pieces)
occupies z in
[-t/2, t/2], so the target (origin, random yaw) is the object sitting flush in the hole.
Gravity is off (the gripper carries the object). Start: x, y uniform in [-1, 1], yaw uniform,
and the object's bottom SAMPLE_Z above the plate's top.

Action [B, 1, 2, 3]: the linear velocity (m/s) and the vector v giving the yaw rate by the
rule of :mod:`hepi.tasks.rigid_sliding` (``yaw_rule``, "along" default as there; only w_z used).
A yaw rate about z is a pseudoscalar: a policy must turn one way for a scene and the other way for
its mirror image. The 3D invariants (rel . o, |rel - (rel . o) o|, o . o') carry no handedness, so
on this grid (the upper hemisphere: rotations about z) the 3D models add the signed invariant
(o x rel) . z (``handed``, :func:`hepi.nn.geometry.pair_invariants`), as the 2D models' signed
o x rel does in the plane. Without it, HEPi cannot regress the "along" yaw command at all
(benchmarks/yaw_readout.py --task rigid-insertion).
Actuator vector features: pos (relative to the target), vel, ang_vel and lever (the paper's
position / velocity / angular velocity, plus the yaw rule's reference vector); with
``features="assisted"`` also goal_heading (the target's body x axis), as in Rigid-Sliding.
Success: horizontal error < 0.05 m, |z| < SUCCESS_DEPTH (at least half the thickness inside)
and angle < 0.2 rad.
"""

from __future__ import annotations

import numpy as np

from hepi.tasks.mjcf import piece_geoms
from hepi.tasks.rigid import SUCCESS_ANGLE, SUCCESS_POS
from hepi.tasks.rigid_mjcf import PAD_COLLIDER, SPATIAL_JOINTS, joints_xml, scene_xml, velocity_actuators
from hepi.tasks.rigid_sliding import RigidSliding, yaw_rate
from hepi.tasks.rotations import yaw_quat
from hepi.tasks.shapes import INSERTION_SHAPES

SAMPLE_XY = 1.0  # m, start x, y uniform in [-SAMPLE_XY, SAMPLE_XY]
SAMPLE_Z = (0.0, 0.5)  # m, start height of the object's bottom above the plate's top
HOLE_CLEARANCE = 0.01  # m, gap between the object's outline and the hole
HOLE_HALF_SIZE = 0.3  # m, half side of the square hole plate
FORCE_LIMIT = 20.0  # N, linear actuators (keeps contact forces within the contact's stiffness)
TORQUE_LIMIT = 2.0  # N m, yaw actuator
SUCCESS_DEPTH = 0.02  # m
PLATE_RGBA = "0.55 0.55 0.6 1"
INSERT_TOLERANCE = (0.006, 0.04)  # (m, rad): the scripted controller descends within these errors


class RigidInsertion(RigidSliding):
    """Rigid-Insertion: see the module docstring."""

    NAME = "rigid-insertion"
    SHAPE_SET = INSERTION_SHAPES
    DIM = 3
    GRID = "hemisphere"
    ACTION = (1, 2)
    ACT_VEC = ("pos", "vel", "ang_vel", "lever")
    ACT_SCALAR = ()
    REWARD_WEIGHTS = {"goal": (-0.8, -4.0), "rot": (-2.0, -4.0), "z": (-0.4, -0.4)}
    RENDER_CAMERA = (2.8, -50.0, 135.0, (0.0, 0.0, 0.1))  # video: the plate and the start box in view

    def hole_pieces(self, shape):
        return shape.hole_pieces(HOLE_CLEARANCE, HOLE_HALF_SIZE)

    def mesh_vertices(self) -> int:
        holes = [len(p) for s in self.shape_objs for p in self.hole_pieces(s)]
        return max(super().mesh_vertices(), *holes)

    def template(self, shape, slots: int, k: int) -> str:
        t = shape.thickness
        plate_slots = max(len(self.hole_pieces(s)) for s in self.shape_objs)
        attrs = f'rgba="{PLATE_RGBA}" contype="1" conaffinity="1"'
        assets, plate = piece_geoms("hole", self.hole_pieces(shape), plate_slots, k, -t / 2, t / 2, attrs,
                                    PAD_COLLIDER)
        return scene_xml(
            self.NAME, shape, slots, k, joints=joints_xml(SPATIAL_JOINTS),
            actuators=velocity_actuators(SPATIAL_JOINTS, self.PHYSICS_DT, FORCE_LIMIT, TORQUE_LIMIT),
            body_z=0.0, timestep=self.PHYSICS_DT, contact=True, extra_assets=assets, floor_z=-0.3,
            extra_world=f'<body name="plate" mocap="true">{plate}</body>',
        )

    # ----------------------------------------------------------------- state
    def pose_from_qpos(self):
        q = self.qpos
        return q[:, :3].copy(), yaw_quat(q[:, 3])

    def sample_scenes(self, ids: np.ndarray, rng: np.random.Generator) -> None:
        n = len(ids)
        xy = rng.uniform(-SAMPLE_XY, SAMPLE_XY, size=(n, 2))
        z = self.thickness + rng.uniform(*SAMPLE_Z, size=n)
        yaw = rng.uniform(-np.pi, np.pi, size=n)
        goal_yaw = rng.uniform(-np.pi, np.pi, size=n)
        self.qpos[ids, :2] = xy
        self.qpos[ids, 2] = z
        self.qpos[ids, 3] = yaw
        self.qvel[ids] = 0.0
        self.set_goal(ids, np.zeros(3), yaw_quat(goal_yaw))
        self.mocap_quat[ids, 1] = self.goal_quat[ids]  # the plate's cut-out matches the target

    def apply_action(self, action: np.ndarray) -> None:
        self.ctrl[:, :3] = action[:, 0, 0]
        self.ctrl[:, 3] = yaw_rate(action[:, 0, 1], self.lever(), self.options["yaw_rule"])

    # ----------------------------------------------------------------- obs / reward
    def node_features(self):
        B = self.num_envs
        pos, _ = self.object_pose()
        ang = np.zeros((B, 3))
        ang[:, 2] = self.qvel[:, 3]
        vectors = [pos - self.goal_pos, self.qvel[:, :3], ang, self.lever(), *self.assisted_vectors()]
        act_vec = np.stack(vectors, axis=1)[:, None]
        return np.zeros((B, 1, 0, 3)), pos[:, None], act_vec, np.zeros((B, 1, 0))

    def reward_terms(self, action, prev_action):
        dist, angle = self.pose_errors()
        z_err = np.abs(self.qpos[:, 2] - self.goal_pos[:, 2])
        return {"goal": dist, "rot": angle, "z": z_err}

    def success(self) -> np.ndarray:
        pos, _ = self.object_pose()
        _, angle = self.pose_errors()
        xy_err = np.linalg.norm(pos[:, :2] - self.goal_pos[:, :2], axis=1)
        z_err = np.abs(pos[:, 2] - self.goal_pos[:, 2])
        return (xy_err < SUCCESS_POS) & (z_err < SUCCESS_DEPTH) & (angle < SUCCESS_ANGLE)
