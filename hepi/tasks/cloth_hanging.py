"""Cloth-Hanging (3D): four corner grippers hang a square cloth with a hole onto a beam.

Cloth: 1 m x 1 m, a 15 x 15 cell grid (16 x 16 = 256 vertices) in the x-z plane (normal +y),
the hole made by removing a plus-shaped group of 5 vertices (251 particles) centred on one of 40
interior grid vertices (``HOLE_SEED``; the first 20 are the training set, the last 20 the held-out
"test" set, option ``hole_set``). Every hole gives the same flex topology, so all envs share one
MjData layout (``Batch.set_models``); each env keeps its hole, the set spread over the envs in
equal blocks (as the rigid tasks spread their shapes). The cloth is a MuJoCo
``flexcomp dim="2"`` with continuum stretching and bending elasticity (``elastic2d="both"``,
integrated implicitly by the discrete integrator), no gravity (the grippers carry it), viscous
drag on the vertices, no self-collision. Each corner vertex has a force-limited velocity actuator
per axis.
Sample (appendix F and the reference's reset): the canonical scene is the cloth flat in the x-z
plane, pitched about its normal (y) by an angle in [-pi, pi], and the hanger centre c = (x,
HANGER_Y, z) with (x, z) in [-0.5, 0.5]^2, its axis +y. The sampled rotation R = Rz(yaw) Ry(pitch)
Rx(roll) then turns the whole scene about c (cloth and grippers with the beam), so the axis is
R [0, 1, 0] and the orientation is a symmetry of the task, not a harder task. Option
``hanger_orientation``, the paper's sample spaces: "full" ((roll, pitch, yaw) in [-pi/4, pi/2] x
[-pi/2, pi/2] x [-pi, pi]), the yaw-only "half" (yaw in [-pi/2, pi/2]), "quarter" (pi/4), "eighth"
(pi/8), and "fixed" (no rotation, the axis along +y).
Reward: -0.8 R_hole_hanger - 0.2 V_points - 1.0 D_distortion - 0.002 A, last 2 steps
-4.0 R_hole_hanger (times dt); R_hole_hanger = |c_hole - c_hanger| + 0.1 (1 - |n_hole . axis|).
Success: |c_hole - c_hanger| < SUCCESS_DIST and |n_hole . axis| > SUCCESS_ALIGN.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
import torch

from hepi.graph import Graph, NodeSet
from hepi.spec import TaskSpec
from hepi.tasks.base import BatchedTask
from hepi.tasks.mjcf import add_velocity_actuator, fmt
from hepi.tasks.rotations import euler_to_matrix, matrix_to_quat

GRID = 16  # vertices per side
SIZE = 1.0  # m, side length
SPACING = SIZE / (GRID - 1)
HOLE_PATTERN = ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1))  # removed vertices around the hole centre
HOLE_RANGE = (4, 11)  # grid index range of hole centres (inclusive): offsets within +-0.23 m
HOLE_SEED = 2025
N_HOLES = 40
N_HOLE_NODES = 10  # policy object nodes: the particles nearest the hole centre
CLOTH_MASS = 0.5  # kg
YOUNG = 1e9  # Pa
POISSON = 0.2
THICKNESS = 0.001  # m (elastic thickness; collision radius below)
CLOTH_RADIUS = 0.005  # m
VERTEX_DAMPING = 0.005  # N s / m per vertex dof (air drag)
GRIPPER_KV = 5.0  # N s / m
GRIPPER_FORCE = 1.0  # N per axis
CONTACT_MARGIN = 0.02  # m
SOLREF = "0.002 1"
SOLIMP = "0.95 0.999 0.001"
HANGER_RADIUS = 0.02  # m
HANGER_HALF_LENGTH = 0.3  # m (a 0.6 m beam)
HANGER_Y = 0.5  # m, the hanger centre's distance in front of the cloth
HANGER_XZ_RANGE = 0.5
ROLL_RANGE = (-np.pi / 4, np.pi / 2)
PITCH_RANGE = (-np.pi / 2, np.pi / 2)
YAW_MAX = {"full": np.pi, "half": np.pi / 2, "quarter": np.pi / 4, "eighth": np.pi / 8, "fixed": 0.0}
HOLE_SETS = ("train", "test")
SUCCESS_DIST = 0.08  # m
SUCCESS_ALIGN = 0.8  # |cos| of the angle between the hole's normal and the beam axis


def hole_centres() -> np.ndarray:
    """[N_HOLES, 2] grid indices (i along x, j along z) of the 40 hole centres, train first."""
    lo, hi = HOLE_RANGE
    axis = np.arange(lo, hi + 1)
    cand = np.stack(np.meshgrid(axis, axis, indexing="ij"), -1).reshape(-1, 2)
    pick = np.random.default_rng(HOLE_SEED).choice(len(cand), N_HOLES, replace=False)
    return cand[pick]


def cloth_mesh(hole: np.ndarray) -> dict[str, np.ndarray]:
    """The cloth with a hole at grid vertex ``hole`` (i, j): points [P, 3] (x-z plane, m), CCW
    triangles [T, 3], corner ids [4], hole-node ids [10] (nearest the hole centre), the hole's
    boundary [8] (the vertices around the removed plus, symmetric: their centroid is the hole
    centre at rest), the four ring ids (i-2, i+2, j-2, j+2) that span the hole's plane, and the
    hole centre [3]."""
    ii, jj = np.meshgrid(np.arange(GRID), np.arange(GRID), indexing="ij")
    keep = np.ones((GRID, GRID), dtype=bool)
    for di, dj in HOLE_PATTERN:
        keep[hole[0] + di, hole[1] + dj] = False
    idx = np.full((GRID, GRID), -1)
    idx[keep] = np.arange(keep.sum())
    pts = np.stack([ii * SPACING - SIZE / 2, np.zeros(ii.shape), jj * SPACING - SIZE / 2], -1)[keep]
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    tris = np.concatenate([np.stack([a, c, b], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])
    tris = tris[(tris >= 0).all(axis=1)]  # CCW seen from +y (the cloth's normal)
    centre = np.array([hole[0] * SPACING - SIZE / 2, 0.0, hole[1] * SPACING - SIZE / 2])
    dist = np.linalg.norm(pts - centre, axis=1)
    i, j = hole
    return {
        "points": pts,
        "triangles": tris,
        "corners": idx[[0, GRID - 1, GRID - 1, 0], [0, 0, GRID - 1, GRID - 1]],
        "hole_nodes": np.argsort(dist, kind="stable")[:N_HOLE_NODES],
        "ring": idx[[i - 2, i + 2, i, i], [j, j, j - 2, j + 2]],
        "boundary": idx[
            [i - 2, i + 2, i, i, i - 1, i - 1, i + 1, i + 1], [j, j, j - 2, j + 2, j - 1, j + 1, j - 1, j + 1]
        ],
        "centre": centre,
    }


def cloth_model(mesh: dict[str, np.ndarray], timestep: float) -> mujoco.MjModel:
    """The MuJoCo model of one cloth (with its hole) and the hanger (a mocap capsule); physics step
    ``timestep`` (s, the task's PHYSICS_DT)."""
    xml = f"""
<mujoco model="cloth-hanging">
  <option timestep="{timestep:.6g}" integrator="discrete" gravity="0 0 0"
          iterations="50" ls_iterations="20"/>
  <visual><global offwidth="640" offheight="640"/><headlight ambient="0.4 0.4 0.4"/></visual>
  <asset><texture name="sky" type="skybox" builtin="gradient" rgb1="0.6 0.7 0.8" rgb2="0.95 0.95 0.95"
                  width="64" height="64"/></asset>
  <worldbody>
    <light pos="0 -2 4" dir="0 0.4 -1" directional="true"/>
    <body name="hanger" mocap="true" pos="0 {HANGER_Y} 0">
      <geom name="hanger" type="capsule" fromto="0 -{HANGER_HALF_LENGTH} 0 0 {HANGER_HALF_LENGTH} 0"
            size="{HANGER_RADIUS}" margin="{CONTACT_MARGIN}" friction="0.5" rgba="0.45 0.3 0.15 1"/>
    </body>
    <flexcomp name="cloth" type="direct" dim="2" point="{fmt(mesh['points'])}"
              element="{' '.join(map(str, mesh['triangles'].ravel()))}" mass="{CLOTH_MASS}"
              radius="{CLOTH_RADIUS}" rgba="0.2 0.6 0.75 1">
      <contact selfcollide="none" condim="3" friction="0.5" solref="{SOLREF}" solimp="{SOLIMP}"
               margin="{CONTACT_MARGIN}"/>
      <elasticity young="{YOUNG}" poisson="{POISSON}" thickness="{THICKNESS}" elastic2d="both"/>
    </flexcomp>
  </worldbody>
</mujoco>"""
    spec = mujoco.MjSpec.from_string(xml)
    for g, v in enumerate(mesh["corners"]):
        for axis, joint in zip("xyz", spec.body(f"cloth_{v}").joints, strict=True):
            joint.name = f"g{g}{axis}"
            add_velocity_actuator(spec, joint, GRIPPER_KV, GRIPPER_FORCE)
    model = spec.compile()
    model.dof_damping[:] = VERTEX_DAMPING
    return model


class ClothHanging(BatchedTask):
    """Cloth-Hanging on MuJoCo: ``hepi.make("cloth-hanging", num_envs, seed, hole_set="train")``."""

    NAME = "cloth-hanging"
    HORIZON = 100
    DECIMATION = 2
    WARMUP = 10
    ACTION_SCALE = 2.0
    RENDER_CAMERA = (3.2, -20.0, 120.0, (0.0, 0.2, 0.0))  # video: distance, elevation, azimuth, lookat
    N_LAST = 2
    REWARD_WEIGHTS = {
        "hole_hanger": (-0.8, -4.0),
        "point_velocity": (-0.2, -0.2),
        "distortion": (-1.0, -1.0),
        "action_rate": (-0.002, -0.002),
    }
    OPTIONS: dict[str, Any] = {**BatchedTask.OPTIONS, "hole_set": "train", "hanger_orientation": "full"}
    SCENE_STATE = ("initial", "hanger_axis", "hanger_euler")  # the beam's pose is a mocap body
    LENGTH_SCALE = 0.1  # m: the hole's size (its nodes lie within about 0.15 m; grid spacing 0.067 m)

    @classmethod
    def check_options(cls, options: dict[str, Any]) -> None:
        if options["hole_set"] not in HOLE_SETS:
            raise ValueError(f"hole_set must be one of {HOLE_SETS}, got {options['hole_set']!r}")
        if options["hanger_orientation"] not in YAW_MAX:
            raise ValueError(
                f"hanger_orientation must be one of {tuple(YAW_MAX)}, got {options['hanger_orientation']!r}"
            )

    @classmethod
    def make_spec(cls, **options) -> TaskSpec:
        opts = cls.resolve_options(**options)
        n_particles = GRID * GRID - len(HOLE_PATTERN)
        aid = ("hanger_axis",) if opts["features"] == "assisted" else ()
        return TaskSpec(
            name=cls.NAME,
            dim=3,
            grid="sphere",
            action_shape=(4, 1, 3),
            num_obj=N_HOLE_NODES,
            num_act=4,
            num_critic=n_particles + 4,
            obj_vec=("pos", "vel", "d_target", "d_initial", *aid),
            obj_scalar=("type_obj", "type_act"),
            act_vec=("pos", "vel"),
            act_scalar=("type_obj", "type_act"),
            critic_vec=("pos", "vel", "target", "initial", *aid),
            critic_scalar=("type_obj", "type_act"),
            obj_edges="complete",
            knn_k=N_HOLE_NODES,
            horizon=cls.HORIZON,
            dt=cls.env_dt(),
            length_scale=cls.LENGTH_SCALE,
        )

    def build_models(self) -> list[mujoco.MjModel]:
        holes = hole_centres()
        holes = holes[: N_HOLES // 2] if self.options["hole_set"] == "train" else holes[N_HOLES // 2 :]
        self.meshes = [cloth_mesh(h) for h in holes]
        self.hole_models = [cloth_model(m, self.PHYSICS_DT) for m in self.meshes]
        self.env_hole = np.arange(self.num_envs) * len(holes) // self.num_envs  # equal blocks
        return [self.hole_models[h] for h in self.env_hole]

    def setup(self) -> None:
        meshes = self.meshes
        self.rest = np.stack([m["points"] for m in meshes])  # [H, P, 3]
        self.corner_ids = np.stack([m["corners"] for m in meshes])  # [H, 4]
        self.hole_nodes = np.stack([m["hole_nodes"] for m in meshes])  # [H, 10]
        self.ring = np.stack([m["ring"] for m in meshes])  # [H, 4]
        self.boundary = np.stack([m["boundary"] for m in meshes])  # [H, 8]
        self.hole_centre_rest = np.stack([m["centre"] for m in meshes])  # [H, 3]
        model = self.model
        # every hole has the same number of edges and triangles, but its own vertex numbering
        self.edges = np.stack([m.flex_edge.copy() for m in self.hole_models])  # [H, E, 2]
        self.triangles = np.stack([m["triangles"] for m in meshes])  # [H, T, 3]
        ends = np.take_along_axis(self.rest, self.edges[..., 0:1], 1) - np.take_along_axis(
            self.rest, self.edges[..., 1:2], 1
        )
        self.edge_rest = np.linalg.norm(ends, axis=-1)  # [H, E]
        self.n_particles = self.rest.shape[1]
        self.gripper_ctrl = np.array([model.actuator(f"g{g}{a}").id for g in range(4) for a in "xyz"])
        self.mocap_pos = self.batch.bind("mocap_pos")
        self.mocap_quat = self.batch.bind("mocap_quat")
        self.hanger_axis = np.tile([0.0, 1.0, 0.0], (self.num_envs, 1))
        self.hanger_euler = np.zeros((self.num_envs, 3))  # (roll, pitch, yaw) of the beam (rad)
        self.initial = self.rest[self.env_hole].copy()  # [B, P, 3] positions at the episode start
        self._rest_env = self.rest[self.env_hole].copy()  # [B, P, 3] each env's flat cloth

    # ------------------------------------------------------------------ state
    def particle_positions(self) -> np.ndarray:
        """[B, P, 3] particle positions (m) in each env's frame."""
        return self._rest_env + self.qpos.reshape(self.num_envs, -1, 3)

    def particle_velocities(self) -> np.ndarray:
        """[B, P, 3] particle velocities (m/s)."""
        return self.qvel.reshape(self.num_envs, -1, 3)

    def hanger_centre(self) -> np.ndarray:
        """[B, 3] the beam's centre (m)."""
        return self.mocap_pos[:, 0]

    def _take(self, pos: np.ndarray, ids: np.ndarray) -> np.ndarray:
        """pos [B, P, 3], ids [H, k] per hole -> [B, k, 3] the envs' own nodes."""
        return np.take_along_axis(pos, ids[self.env_hole][..., None], axis=1)

    def hole_centre(self, pos: np.ndarray | None = None) -> np.ndarray:
        """[B, 3] centroid of the hole's boundary (m)."""
        pos = self.particle_positions() if pos is None else pos
        return self._take(pos, self.boundary).mean(axis=1)

    def hole_normal(self, pos: np.ndarray | None = None) -> np.ndarray:
        """[B, 3] unit normal of the cloth at the hole, from the four ring nodes across it."""
        pos = self.particle_positions() if pos is None else pos
        r = self._take(pos, self.ring)
        n = np.cross(r[:, 3] - r[:, 2], r[:, 1] - r[:, 0])  # (z across) x (x across) = +y at rest
        return n / (np.linalg.norm(n, axis=-1, keepdims=True) + 1e-12)

    def corner_positions(self, pos: np.ndarray | None = None) -> np.ndarray:
        """[B, 4, 3] corner (gripper) positions (m)."""
        pos = self.particle_positions() if pos is None else pos
        return self._take(pos, self.corner_ids)

    # ------------------------------------------------------------------ scenes
    def sample_scenes(self, ids: np.ndarray, rng: np.random.Generator) -> None:
        n = ids.size
        pitch = rng.uniform(-np.pi, np.pi, n)
        rest = self.rest[self.env_hole[ids]]
        xz = rng.uniform(-HANGER_XZ_RANGE, HANGER_XZ_RANGE, (n, 2))
        centre = np.stack([xz[:, 0], np.full(n, HANGER_Y), xz[:, 1]], -1)
        yaw_max = YAW_MAX[self.options["hanger_orientation"]]
        full = self.options["hanger_orientation"] == "full"
        roll = rng.uniform(*ROLL_RANGE, n) if full else np.zeros(n)
        h_pitch = rng.uniform(*PITCH_RANGE, n) if full else np.zeros(n)
        yaw = rng.uniform(-yaw_max, yaw_max, n)
        r_h = euler_to_matrix(roll, h_pitch, yaw)
        canonical = np.einsum("bij,bpj->bpi", euler_to_matrix(np.zeros(n), pitch, np.zeros(n)), rest)
        pts = centre[:, None] + np.einsum("bij,bpj->bpi", r_h, canonical - centre[:, None])
        self.initial[ids] = pts
        q = self.qpos[ids]
        q[:] = (pts - rest).reshape(n, -1)
        self.qpos[ids] = q
        self.qvel[ids] = 0.0
        mp = self.mocap_pos[ids]
        mp[:, 0] = centre
        self.mocap_pos[ids] = mp
        mq = self.mocap_quat[ids]
        mq[:, 0] = matrix_to_quat(r_h)
        self.mocap_quat[ids] = mq
        self.hanger_axis[ids] = r_h[:, :, 1]
        self.hanger_euler[ids] = np.stack([roll, h_pitch, yaw], -1)

    # ------------------------------------------------------------------ action / observation
    def apply_action(self, action: np.ndarray) -> None:
        """action [B, 4, 1, 3] (scaled, m/s) -> velocity commands of the four corners."""
        self.ctrl[:, self.gripper_ctrl] = action[:, :, 0].reshape(self.num_envs, 12)

    def observe(self) -> Graph:
        B = self.num_envs
        pos = self.particle_positions()
        vel = self.particle_velocities()
        target = np.broadcast_to(self.hanger_centre()[:, None], pos.shape)
        # assisted: the beam's axis on every node (the paper's nodes see it only through d_target)
        assisted = self.options["features"] == "assisted"
        aid = [np.broadcast_to(self.hanger_axis[:, None], pos.shape)] if assisted else []
        hole = self.hole_nodes[self.env_hole][..., None]
        take = lambda x: np.take_along_axis(x, hole, axis=1)  # noqa: E731
        obj_pos = take(pos)
        obj_vec = np.stack(
            [obj_pos, take(vel), take(target) - obj_pos, take(self.initial) - obj_pos, *map(take, aid)],
            axis=2,
        )
        corners = self.corner_ids[self.env_hole][..., None]
        act_pos = np.take_along_axis(pos, corners, axis=1)
        act_vec = np.stack([act_pos, np.take_along_axis(vel, corners, axis=1)], axis=2)
        critic_vec = np.stack([pos, vel, target, self.initial, *aid], axis=2)
        critic_act = np.concatenate(
            [act_vec, critic_vec[:, :4, 2:3], np.take_along_axis(self.initial, corners, 1)[:, :, None],
             critic_vec[:, :4, 4:]], axis=2,
        )
        f = lambda x: torch.from_numpy(np.ascontiguousarray(x)).float()  # noqa: E731
        P = self.n_particles
        obj_scalar = torch.zeros(B, N_HOLE_NODES, 2)
        obj_scalar[..., 0] = 1.0
        act_scalar = torch.zeros(B, 4, 2)
        act_scalar[..., 1] = 1.0
        critic_scalar = torch.zeros(B, P + 4, 2)
        critic_scalar[:, :P, 0] = 1.0
        critic_scalar[:, P:, 1] = 1.0
        obj = NodeSet(f(obj_pos), f(obj_vec), obj_scalar, torch.ones(B, N_HOLE_NODES, dtype=torch.bool))
        act = NodeSet(f(act_pos), f(act_vec), act_scalar, torch.ones(B, 4, dtype=torch.bool))
        critic = NodeSet(
            f(np.concatenate([pos, act_pos], 1)),
            f(np.concatenate([critic_vec, critic_act], 1)),
            critic_scalar,
            torch.ones(B, P + 4, dtype=torch.bool),
        )
        return Graph(obj, act, critic, {"obj->obj": None, "act->act": None, "obj->act": None})

    # ------------------------------------------------------------------ reward / success
    def edge_strain(self, pos: np.ndarray | None = None) -> np.ndarray:
        """[B, E] relative length change (l - l0) / l0 of every cloth edge."""
        pos = self.particle_positions() if pos is None else pos
        edges = self.edges[self.env_hole]  # [B, E, 2]
        vec = np.take_along_axis(pos, edges[..., 0:1], 1) - np.take_along_axis(pos, edges[..., 1:2], 1)
        return np.linalg.norm(vec, axis=-1) / self.edge_rest[self.env_hole] - 1.0

    def alignment(self, pos: np.ndarray | None = None) -> np.ndarray:
        """[B] |cos| of the angle between the hole's normal and the beam axis."""
        return np.abs((self.hole_normal(pos) * self.hanger_axis).sum(-1))

    def reward_terms(self, action: np.ndarray, prev_action: np.ndarray) -> dict[str, np.ndarray]:
        pos = self.particle_positions()
        dist = np.linalg.norm(self.hole_centre(pos) - self.hanger_centre(), axis=-1)
        return {
            "hole_hanger": dist + 0.1 * (1.0 - self.alignment(pos)),
            "point_velocity": np.linalg.norm(self.particle_velocities(), axis=-1).mean(axis=1),
            "distortion": np.abs(self.edge_strain(pos)).mean(axis=1),
            "action_rate": np.linalg.norm((action - prev_action).reshape(self.num_envs, -1), axis=1),
        }

    def success(self) -> np.ndarray:
        pos = self.particle_positions()
        dist = np.linalg.norm(self.hole_centre(pos) - self.hanger_centre(), axis=-1)
        return (dist < SUCCESS_DIST) & (self.alignment(pos) > SUCCESS_ALIGN)
