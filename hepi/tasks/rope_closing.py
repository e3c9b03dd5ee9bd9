"""Rope-Closing (2D): two grippers wrap a 40-vertex rope around a vertical cylinder and close the loop.

Scene (paper, appendix B; SPEC section 3): a straight rope of length 5 with its mid-point at the
env origin, yawed by ``yaw_rope`` in [-pi/4, pi/4]; the cylinder (radius 0.4) at
``R(yaw_rope) (offset + (x, y))`` with (x, y) in [-0.5, 0.5]^2, i.e. sampled relative to the
rope, ``CYLINDER_OFFSET`` m to one side of it so that the two never start overlapping. The
cylinder's yaw (in [-pi, pi]) is sampled too and sets its visual orientation only.
Nodes: one per rope vertex (40); the grippers are the two end vertices.
Reward: -0.8 R_wrapping - 0.01 V_links - 0.001 A, last 20 steps also -2.0 R_closing (times dt).
Success: the gripper distance is below ``SUCCESS_CLOSING`` and the rope, closed by the
segment between its ends, winds around the cylinder's axis at least once.
"""

from __future__ import annotations

import numpy as np

from hepi.tasks.rope import RopeTask
from hepi.tasks.rotations import rotation_2d

CYLINDER_RADIUS = 0.4  # m
CYLINDER_HALF_HEIGHT = 0.2  # m
CYLINDER_OFFSET = 1.0  # m, the cylinder's nominal distance from the rope (rope frame +y)
CYLINDER_XY_RANGE = 0.5  # m, (x, y) offset in [-r, r]^2
ROPE_YAW_RANGE = np.pi / 4  # rad
SUCCESS_CLOSING = 0.3  # m, gripper distance for success
OBSTACLE_XML = (
    f'<body name="cylinder" mocap="true" pos="0 {CYLINDER_OFFSET} 0">'
    f'<geom name="cylinder" type="cylinder" size="{CYLINDER_RADIUS} {CYLINDER_HALF_HEIGHT}" '
    f'friction="0.5" rgba="0.3 0.45 0.8 1"/>'
    f'<geom name="cylinder_mark" type="box" size="{CYLINDER_RADIUS * 0.9} 0.03 0.01" '
    f'pos="0 0 {CYLINDER_HALF_HEIGHT}" contype="0" conaffinity="0" rgba="1 1 1 1"/></body>'
)


def winding_number(points: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """How often the closed polygon ``points`` [B, N, 2] winds around ``centre`` [B, 2] (signed, [B])."""
    rel = points - centre[:, None]
    nxt = np.roll(rel, -1, axis=1)  # the last edge closes the loop
    cross = rel[..., 0] * nxt[..., 1] - rel[..., 1] * nxt[..., 0]
    dot = (rel * nxt).sum(-1)
    return np.arctan2(cross, dot).sum(axis=1) / (2.0 * np.pi)


class RopeClosing(RopeTask):
    """Rope-Closing on MuJoCo: ``hepi.make("rope-closing", num_envs, seed, knn_from="reset")``."""

    NAME = "rope-closing"
    N_VERTICES = 40
    LENGTH = 5.0
    OBSTACLES = OBSTACLE_XML
    RENDER_CAMERA = (9.0, -89.0, 90.0, (0.0, 0.5, 0.0))  # video: distance, elevation, azimuth, lookat
    N_LAST = 20
    REWARD_WEIGHTS = {
        "wrapping": (-0.8, -0.8),
        "closing": (0.0, -2.0),
        "link_velocity": (-0.01, -0.01),
        "action_rate": (-0.001, -0.001),
    }

    SCENE_STATE = ("cylinder_yaw",)  # the cylinder's pose is a mocap body (physics state)

    def setup(self) -> None:
        super().setup()
        self.cylinder_yaw = np.zeros(self.num_envs)

    def cylinder_centre(self) -> np.ndarray:
        """[B, 2] the cylinder's axis position (m)."""
        return self.mocap_pos[:, 0, :2]

    def sample_scenes(self, ids: np.ndarray, rng: np.random.Generator) -> None:
        n = ids.size
        yaw = rng.uniform(-ROPE_YAW_RANGE, ROPE_YAW_RANGE, n)
        xy = rng.uniform(-CYLINDER_XY_RANGE, CYLINDER_XY_RANGE, (n, 2)) + np.array([0.0, CYLINDER_OFFSET])
        cyl_yaw = rng.uniform(-np.pi, np.pi, n)
        self.place_rope(ids, yaw)
        mp = self.mocap_pos[ids]
        mp[:, 0, :2] = np.einsum("bij,bj->bi", rotation_2d(yaw), xy)
        mp[:, 0, 2] = 0.0
        self.mocap_pos[ids] = mp
        mq = self.mocap_quat[ids]
        mq[:, 0] = np.stack([np.cos(cyl_yaw / 2), 0 * cyl_yaw, 0 * cyl_yaw, np.sin(cyl_yaw / 2)], -1)
        self.mocap_quat[ids] = mq
        self.cylinder_yaw[ids] = cyl_yaw

    def target_points(self) -> np.ndarray:
        return np.broadcast_to(self.cylinder_centre()[:, None], (self.num_envs, self.N_VERTICES, 2))

    def reward_terms(self, action: np.ndarray, prev_action: np.ndarray) -> dict[str, np.ndarray]:
        pos = self.rope_positions()
        return {
            "wrapping": np.linalg.norm(self.cylinder_centre() - pos.mean(axis=1), axis=-1),
            "closing": np.linalg.norm(pos[:, 0] - pos[:, -1], axis=-1),
            "link_velocity": self.link_velocity(),
            "action_rate": self.action_rate(action, prev_action),
        }

    def success(self) -> np.ndarray:
        pos = self.rope_positions()
        closed = np.linalg.norm(pos[:, 0] - pos[:, -1], axis=-1) < SUCCESS_CLOSING
        wound = np.abs(winding_number(pos, self.cylinder_centre())) > 0.5
        return closed & wound

