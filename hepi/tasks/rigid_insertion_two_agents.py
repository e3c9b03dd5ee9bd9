"""Rigid-Insertion-Two-Agents (3D): two point actuators carry an object to a target pose.

Each actuator is a small body on three slide joints with force-limited velocity actuators,
holding the object (a free body, gravity off) through a ball-joint constraint (MJCF
``connect``) at +-GRIP along the object's body y axis. The agent sets both actuators' linear
velocities (action [B, 2, 1, 3], m/s). Two points fix the object's position and the direction
of its grip axis; the spin about that axis is not controllable and is damped.

Scene (the reference rotates the whole scene about the target): in the base frame the target
is at the env origin with identity orientation, the object starts at (x, y, z) in
[0.25, 0.75] x [-0.75, 0.75] x [0.5, 1.25] turned by a random angle about its own z axis.
Then everything is rotated about the target by S = R_z(yaw) R_y(pitch), (pitch, yaw) in
[-pi/2, 0] x [-pi, pi], so the target's x axis S [1, 0, 0] lies on the upper hemisphere.
The remaining rotation error is about S's z axis, which is normal to the grip axis, so it is
reachable by moving the two actuators differently. No hole plate (the target is a ghost).
"""

from __future__ import annotations

import numpy as np

from hepi.tasks.rigid import RigidTask
from hepi.tasks.rigid_mjcf import NO_CONTACT, scene_xml
from hepi.tasks.rotations import axis_angle_quat, quat_mul, quat_to_mat
from hepi.tasks.shapes import INSERTION_SHAPES

GRIP = 0.05  # m, actuators hold the object at +-GRIP along its body y axis
SAMPLE_LO = np.array([0.25, -0.75, 0.5])  # m, object start box (base frame)
SAMPLE_HI = np.array([0.75, 0.75, 1.25])
PITCH_RANGE = (-np.pi / 2, 0.0)  # rad, scene pitch about y
ACT_MASS = 0.1  # kg
ACT_KV = 300.0  # N s/m
FORCE_LIMIT = 20.0  # N
OBJ_DAMPING = 1.0  # N m s/rad (and N s/m), on the object's free joint
ACT_RGBA = "0.2 0.3 0.9 1"
ACT_SIZE = 0.03  # m, radius of the (visual only) actuator spheres
FLOOR_Z = -0.1  # m, the visual floor; the rotated start box lies above z = 0


class RigidInsertionTwoAgents(RigidTask):
    """Rigid-Insertion-Two-Agents: see the module docstring."""

    NAME = "rigid-insertion-two-agents"
    SHAPE_SET = INSERTION_SHAPES
    DIM = 3
    GRID = "hemisphere"
    ACTION = (2, 1)
    NUM_ACT = 2
    ACT_VEC = ("pos", "vel")
    N_LAST = 2
    REWARD_WEIGHTS = {"goal": (-0.8, -4.0), "rot": (-0.08, -0.6)}

    def template(self, shape, slots: int, k: int) -> str:
        acts, eqs, motors = [], [], []
        for i, sign in enumerate((1, -1)):
            axes = ("1 0 0", "0 1 0", "0 0 1")
            joints = "".join(f'<joint name="a{i}{c}" type="slide" axis="{a}"/>' for c, a in zip("xyz", axes,
                                                                                                 strict=True))
            acts.append(
                f'<body name="act{i}" pos="0 {sign * GRIP} 0">{joints}'
                f'<geom type="sphere" size="{ACT_SIZE}" mass="{ACT_MASS}" rgba="{ACT_RGBA}" '
                f'{NO_CONTACT}/></body>'
            )
            eqs.append(f'<connect body1="object" body2="act{i}" anchor="0 {sign * GRIP} 0"/>')
            motors += [
                f'<velocity joint="a{i}{c}" kv="{ACT_KV}" forcelimited="true" '
                f'forcerange="{-FORCE_LIMIT} {FORCE_LIMIT}"/>' for c in "xyz"
            ]
        return scene_xml(
            self.NAME, shape, slots, k, joints=f'<joint name="free" type="free" damping="{OBJ_DAMPING}"/>',
            actuators="".join(motors), body_z=0.0, timestep=self.PHYSICS_DT, extra_world="".join(acts),
            extra=f"<equality>{''.join(eqs)}</equality>", floor_z=FLOOR_Z,
        )

    def setup(self) -> None:
        super().setup()
        self.grip_body = np.array([[0.0, GRIP, 0.0], [0.0, -GRIP, 0.0]])  # [2, 3] object frame
        self.act_home = self.grip_body  # actuator bodies' rest positions (qpos = 0)

    # ----------------------------------------------------------------- state
    def pose_from_qpos(self):
        q = self.qpos
        quat = q[:, 3:7] / np.linalg.norm(q[:, 3:7], axis=1, keepdims=True)
        return q[:, :3].copy(), quat

    def actuator_pos(self) -> np.ndarray:
        """Actuator positions [B, 2, 3] (m, env frame)."""
        return self.act_home + self.qpos[:, 7:13].reshape(-1, 2, 3)

    def sample_scenes(self, ids: np.ndarray, rng: np.random.Generator) -> None:
        n = len(ids)
        pitch = rng.uniform(*PITCH_RANGE, size=n)
        yaw = rng.uniform(-np.pi, np.pi, size=n)
        scene = quat_mul(axis_angle_quat(np.array([0.0, 0.0, 1.0]), yaw),
                         axis_angle_quat(np.array([0.0, 1.0, 0.0]), pitch))
        pos = np.einsum("bij,bj->bi", quat_to_mat(scene), rng.uniform(SAMPLE_LO, SAMPLE_HI, size=(n, 3)))
        roll = rng.uniform(-np.pi, np.pi, size=n)
        quat = quat_mul(scene, axis_angle_quat(np.array([0.0, 0.0, 1.0]), roll))
        grips = pos[:, None] + np.einsum("bij,gj->bgi", quat_to_mat(quat), self.grip_body)
        self.qpos[ids, :3] = pos
        self.qpos[ids, 3:7] = quat
        self.qpos[ids, 7:13] = (grips - self.act_home).reshape(n, 6)
        self.qvel[ids] = 0.0
        self.set_goal(ids, np.zeros(3), scene)

    def apply_action(self, action: np.ndarray) -> None:
        self.ctrl[:] = action[:, :, 0].reshape(self.num_envs, 6)

    # ----------------------------------------------------------------- obs / reward
    def node_features(self):
        B = self.num_envs
        act = self.actuator_pos()
        vel = self.qvel[:, 6:12].reshape(B, 2, 3)
        act_vec = np.stack([act - self.goal_pos[:, None], vel], axis=2)
        return np.zeros((B, 1, 0, 3)), act, act_vec, np.zeros((B, 2, 0))

    def reward_terms(self, action, prev_action):
        dist, angle = self.pose_errors()
        return {"goal": dist, "rot": angle}
