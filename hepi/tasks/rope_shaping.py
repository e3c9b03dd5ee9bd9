"""Rope-Shaping (2D): two grippers shape an 80-vertex rope (length 10) into the LASA "W".

Scene (paper, appendix B; SPEC section 3): a straight rope with its mid-point at the env origin,
yawed by ``yaw_rope`` in [-pi/2, -pi/4] U [pi/4, pi/2]; the target is the W (``hepi.tasks.lasa``,
80 points, polyline length 10, chord mid-point at the origin) rotated by ``yaw_target`` in
[-pi/2, pi/2]. The W is drawn in the scene (a visual-only mocap body) and never collides.
Nodes: one per rope vertex (80), ``d_target`` = the matching W point minus the vertex.
Reward: -1.0 ||D - D*||^2 - 0.0001 A, last 10 steps -5.0 ||D - D*||^2 (times dt), with D the
paper's shape descriptor (``shape_descriptor``).
Success: the descriptor's offsets from the chord mid-point match the target's to an RMS error
below ``SUCCESS_RMS`` (shape and orientation, translation free).
"""

from __future__ import annotations

import numpy as np

from hepi.tasks.lasa import w_target
from hepi.tasks.rope import RopeTask
from hepi.tasks.rotations import rotation_2d

N_VERTICES = 80
LENGTH = 10.0  # m
ROPE_YAW_RANGE = (np.pi / 4, np.pi / 2)  # rad, |yaw| range, either sign
TARGET_YAW_RANGE = np.pi / 2  # rad
# m: ours (the paper reports return only), 10% of the rope's length; an open-loop search on the
# simulator reaches it on 5 of 8 scenes, none reaches 0.3 m (docs/TASKS.md, Rope-Shaping)
SUCCESS_RMS = 1.0
TARGET_RADIUS = 0.02  # m, the drawn W's capsule radius


def shape_descriptor(points: np.ndarray) -> np.ndarray:
    """The paper's shape descriptor of polylines [B, N, 2] -> [B, (N-2) + (N-1) + 2N + N].

    Concatenates theta_i = arccos(v_i . v_{i+1}) of the unit segments v_i, the angles
    arccos(v_i . g) to the unit chord g = (p_N - p_1)/|.|, the offsets p_i - m from the chord's
    mid-point m = (p_1 + p_N)/2 (flattened x, y per point) and their norms d_i.
    """
    seg = np.diff(points, axis=1)
    unit = seg / np.linalg.norm(seg, axis=-1, keepdims=True)
    theta = np.arccos(np.clip((unit[:, :-1] * unit[:, 1:]).sum(-1), -1.0, 1.0))
    chord = points[:, -1] - points[:, 0]
    chord = chord / np.linalg.norm(chord, axis=-1, keepdims=True)
    theta_g = np.arccos(np.clip((unit * chord[:, None]).sum(-1), -1.0, 1.0))
    offsets = points - 0.5 * (points[:, :1] + points[:, -1:])
    dist = np.linalg.norm(offsets, axis=-1)
    return np.concatenate([theta, theta_g, offsets.reshape(len(points), -1), dist], axis=1)


def offset_rms(points: np.ndarray, target: np.ndarray) -> np.ndarray:
    """[B] RMS (m) over the nodes of the polylines' [B, N, 2] offsets from their chords' mid-points
    against the target's [B, N, 2]: what success thresholds (shape and orientation, translation free)."""
    off = points - 0.5 * (points[:, :1] + points[:, -1:])
    tgt = target - 0.5 * (target[:, :1] + target[:, -1:])
    return np.sqrt(((off - tgt) ** 2).sum(-1).mean(axis=1))


def target_xml(w: np.ndarray) -> str:
    """A visual-only mocap body drawing the W polyline [N, 2] with capsules."""
    caps = "".join(
        f'<geom type="capsule" fromto="{a[0]:.5f} {a[1]:.5f} -0.05 {b[0]:.5f} {b[1]:.5f} -0.05" '
        f'size="{TARGET_RADIUS}" contype="0" conaffinity="0" rgba="0.2 0.7 0.3 0.6"/>'
        for a, b in zip(w[:-1], w[1:], strict=True)
    )
    return f'<body name="target" mocap="true">{caps}</body>'


class RopeShaping(RopeTask):
    """Rope-Shaping on MuJoCo: ``hepi.make("rope-shaping", num_envs, seed, knn_from="reset")``."""

    NAME = "rope-shaping"
    N_VERTICES = N_VERTICES
    LENGTH = LENGTH
    RENDER_CAMERA = (13.0, -89.0, 90.0, (0.0, 0.0, 0.0))  # video: distance, elevation, azimuth, lookat
    N_LAST = 10
    REWARD_WEIGHTS = {"shape": (-1.0, -5.0), "action_rate": (-0.0001, -0.0001)}

    def obstacles(self) -> str:
        self.W = w_target(N_VERTICES, LENGTH)  # [N, 2] (m), the target before its yaw
        return target_xml(self.W)

    SCENE_STATE = ("target_yaw",)

    def restore_scene(self) -> None:
        self._target[:] = np.einsum("bij,nj->bni", rotation_2d(self.target_yaw), self.W)
        self._target_descriptor[:] = shape_descriptor(self._target)

    def setup(self) -> None:
        super().setup()
        self.target_yaw = np.zeros(self.num_envs)
        self._target = np.broadcast_to(self.W, (self.num_envs, N_VERTICES, 2)).copy()
        self._target_descriptor = shape_descriptor(self._target)

    def sample_scenes(self, ids: np.ndarray, rng: np.random.Generator) -> None:
        n = ids.size
        yaw = rng.uniform(*ROPE_YAW_RANGE, n) * rng.choice([-1.0, 1.0], n)
        target_yaw = rng.uniform(-TARGET_YAW_RANGE, TARGET_YAW_RANGE, n)
        self.place_rope(ids, yaw)
        self.target_yaw[ids] = target_yaw
        self._target[ids] = np.einsum("bij,nj->bni", rotation_2d(target_yaw), self.W)
        self._target_descriptor[ids] = shape_descriptor(self._target[ids])
        mq = self.mocap_quat[ids]
        zero = np.zeros(n)
        mq[:, 0] = np.stack([np.cos(target_yaw / 2), zero, zero, np.sin(target_yaw / 2)], -1)
        self.mocap_quat[ids] = mq

    def target_points(self) -> np.ndarray:
        return self._target

    def shape_error(self) -> np.ndarray:
        """[B] ||D - D*||^2 of the current rope against the target W."""
        return ((shape_descriptor(self.rope_positions()) - self._target_descriptor) ** 2).sum(axis=1)

    def reward_terms(self, action: np.ndarray, prev_action: np.ndarray) -> dict[str, np.ndarray]:
        return {"shape": self.shape_error(), "action_rate": self.action_rate(action, prev_action)}

    def success(self) -> np.ndarray:
        return offset_rms(self.rope_positions(), self._target) < SUCCESS_RMS
