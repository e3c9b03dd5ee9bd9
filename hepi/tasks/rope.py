"""What the two rope tasks share: a planar MuJoCo flex rope held at both ends by velocity grippers.

The rope is a ``flexcomp dim="1" dof="2d"``: ``n`` point-mass vertices with two slide joints each
(x, y), joined by inextensible capsule edges (``<edge equality="true"/>``), no bending stiffness,
no self-collision (the scene is planar, so crossing segments would need a third dimension).
The two end vertices are the grippers: a velocity actuator (gain ``GRIPPER_KV``, force limited
to ``GRIPPER_FORCE``) on each of their slide joints tracks the commanded planar velocity. The
table the rope lies on is modelled by viscous damping on every vertex dof. Positions and
velocities are read from ``qpos``/``qvel`` (always current; ``Batch.step`` leaves derived fields
one substep behind). Parameters were chosen by the physics-stability benchmark
(``benchmarks/physics_stability.py``): random full-magnitude actions keep the rope within 5% of
its length and off the cylinder.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
import torch

from hepi.graph import Graph, NodeSet, knn
from hepi.spec import TaskSpec
from hepi.tasks.base import BatchedTask
from hepi.tasks.mjcf import add_velocity_actuator
from hepi.tasks.rotations import rotation_2d

ROPE_RADIUS = 0.025  # m, capsule radius of the rope's edges
ROPE_MASS = 1.0  # kg, total (spread evenly over the vertices)
VERTEX_DAMPING = 0.5  # N s / m per vertex dof: the table's drag
GRIPPER_KV = 10.0  # N s / m, velocity-actuator gain of the end grippers
GRIPPER_FORCE = 8.0  # N, force limit of each gripper axis
FRICTION = 0.5  # rope-obstacle sliding friction
EDGE_SOLREF = "0.001 1"  # edge-length equality: stiff (discrete integrator keeps it stable)
CONTACT_SOLREF = "0.002 1"
SOLIMP = "0.95 0.999 0.001"
CONTACT_MARGIN = 0.05  # m, contacts are generated this far ahead (no tunnelling at 5 m/s)
SOLVER_ITERATIONS = 50
LS_ITERATIONS = 20
KNN_SOURCES = ("current", "reset")


def rope_xml(n_vertices: int, length: float, timestep: float, obstacles: str = "") -> str:
    """MJCF of a straight rope of ``n_vertices`` along x, centred at the origin, plus ``obstacles``;
    physics step ``timestep`` (s, the task's PHYSICS_DT)."""
    spacing = length / (n_vertices - 1)
    return f"""
<mujoco model="rope">
  <option timestep="{timestep:.6g}" integrator="discrete" gravity="0 0 0"
          iterations="{SOLVER_ITERATIONS}" ls_iterations="{LS_ITERATIONS}"/>
  <visual><global offwidth="640" offheight="640"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1=".92 .92 .92" rgb2=".85 .85 .85"
             width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light pos="0 0 8" dir="0 0 -1" directional="true"/>
    <geom name="table" type="plane" size="8 8 0.1" pos="0 0 -0.2" material="grid"
          contype="0" conaffinity="0"/>
    {obstacles}
    <flexcomp name="rope" type="grid" dim="1" dof="2d" count="{n_vertices} 1 1"
              spacing="{spacing:.9g} 0.1 0.1" mass="{ROPE_MASS}" radius="{ROPE_RADIUS}"
              rgba="0.85 0.35 0.1 1">
      <edge equality="true" solref="{EDGE_SOLREF}" solimp="{SOLIMP}"/>
      <contact selfcollide="none" friction="{FRICTION}" condim="3" solref="{CONTACT_SOLREF}"
               solimp="{SOLIMP}" margin="{CONTACT_MARGIN}"/>
    </flexcomp>
  </worldbody>
</mujoco>"""


def build_rope_model(n_vertices: int, length: float, timestep: float, obstacles: str = "") -> mujoco.MjModel:
    """The rope model (see rope_xml) with velocity actuators ``g{0,1}{x,y}`` on the two end vertices."""
    spec = mujoco.MjSpec.from_string(rope_xml(n_vertices, length, timestep, obstacles))
    for g, body in enumerate((spec.body("rope_0"), spec.body(f"rope_{n_vertices - 1}"))):
        for axis, joint in zip("xy", body.joints, strict=True):
            joint.name = f"g{g}{axis}"
            add_velocity_actuator(spec, joint, GRIPPER_KV, GRIPPER_FORCE)
    model = spec.compile()
    model.dof_damping[:] = VERTEX_DAMPING
    return model


def to_3d(xy: np.ndarray) -> np.ndarray:
    """[..., 2] -> [..., 3] with z = 0."""
    return np.concatenate([xy, np.zeros((*xy.shape[:-1], 1))], axis=-1)


class RopeTask(BatchedTask):
    """Base of the rope tasks: the rope, its grippers, the observation graph and the action.

    Subclasses set N_VERTICES, LENGTH and OBSTACLES and implement ``target_points`` (the per-node
    target, [B, N, 2]), ``sample_scenes``, ``reward_terms`` and ``success``.
    Options: ``knn_from`` - build the object kNN graph (k = 3) from the straight "reset"
    configuration (default: the rope's chain, i +- 1 and one of i +- 2, fixed) or from the
    "current" positions every step (adds contact neighbours where the rope folds; the kNN then
    costs about a fifth of the env's step time at B = 256).
    """

    HORIZON = 200
    DECIMATION = 2
    WARMUP = 10
    ACTION_SCALE = 5.0
    N_VERTICES: int = 40
    LENGTH: float = 5.0
    OBSTACLES: str = ""
    OPTIONS: dict[str, Any] = {**BatchedTask.OPTIONS, "knn_from": "reset"}  # no assisted features
    # m: between the link spacing (0.125 m) and the gripper-to-link offsets (up to the rope's length)
    LENGTH_SCALE = 0.5

    @classmethod
    def check_options(cls, options: dict[str, Any]) -> None:
        if options["knn_from"] not in KNN_SOURCES:
            raise ValueError(f"knn_from must be one of {KNN_SOURCES}, got {options['knn_from']!r}")

    @classmethod
    def make_spec(cls, **options) -> TaskSpec:
        opts = cls.resolve_options(**options)
        return TaskSpec(
            name=cls.NAME,
            dim=2,
            grid="circle",
            action_shape=(2, 1, 2),
            num_obj=cls.N_VERTICES,
            num_act=2,
            num_critic=cls.N_VERTICES + 2,
            obj_vec=("pos", "vel", "d_target"),
            obj_scalar=("type_obj", "type_act"),
            act_vec=("pos", "vel"),
            act_scalar=("type_obj", "type_act"),
            critic_vec=("pos", "vel", "d_target"),
            critic_scalar=("type_obj", "type_act"),
            obj_edges="knn" if opts["knn_from"] == "current" else "fixed",  # fixed: the reset's kNN
            knn_k=3,
            horizon=cls.HORIZON,
            dt=cls.env_dt(),
            length_scale=cls.LENGTH_SCALE,
        )

    def obstacles(self) -> str:
        """MJCF of the scene's other bodies (override; default ``OBSTACLES``)."""
        return self.OBSTACLES

    def build_models(self) -> list[mujoco.MjModel]:
        model = build_rope_model(self.N_VERTICES, self.LENGTH, self.PHYSICS_DT, self.obstacles())
        return [model] * self.num_envs

    def setup(self) -> None:
        m = self.model
        bodies = [m.body(f"rope_{i}").id for i in range(self.N_VERTICES)]
        joints = np.array([[m.body_jntadr[b], m.body_jntadr[b] + 1] for b in bodies])
        self.rope_qpos = m.jnt_qposadr[joints]  # [N, 2]
        self.rope_dof = m.jnt_dofadr[joints]  # [N, 2]
        first = np.arange(2 * self.N_VERTICES)  # rope_positions reads qpos/qvel as slices
        if not all(np.array_equal(a.ravel(), first) for a in (self.rope_qpos, self.rope_dof)):
            raise RuntimeError("the rope's slide joints must come first in qpos/qvel")
        self.rest = m.body_pos[bodies, :2].copy()  # [N, 2] straight rope along x
        self.gripper_ctrl = np.array([m.actuator(f"g{g}{a}").id for g in range(2) for a in "xy"])
        self.mocap_pos = self.batch.bind("mocap_pos") if m.nmocap else None
        self.mocap_quat = self.batch.bind("mocap_quat") if m.nmocap else None
        rest = torch.from_numpy(to_3d(self.rest)).float()[None]
        self._rest_knn = knn(rest, torch.ones(1, self.N_VERTICES, dtype=torch.bool), 3)
        self._rest_knn = self._rest_knn.expand(self.num_envs, -1, -1)
        B, N = self.num_envs, self.N_VERTICES
        obj_scalar = torch.zeros(B, N, 2)
        obj_scalar[..., 0] = 1.0
        act_scalar = torch.zeros(B, 2, 2)
        act_scalar[..., 1] = 1.0
        self._constant_features = (  # one-hot node types and masks: the same every step
            obj_scalar, act_scalar, torch.cat([obj_scalar, act_scalar], 1),
            torch.ones(B, N, dtype=torch.bool), torch.ones(B, 2, dtype=torch.bool),
            torch.ones(B, N + 2, dtype=torch.bool),
        )

    # ------------------------------------------------------------------ state
    def rope_positions(self) -> np.ndarray:
        """[B, N, 2] vertex positions (m) in each env's frame."""
        return self.rest + self.qpos[:, : 2 * self.N_VERTICES].reshape(self.num_envs, -1, 2)

    def rope_velocities(self) -> np.ndarray:
        """[B, N, 2] vertex velocities (m/s)."""
        return self.qvel[:, : 2 * self.N_VERTICES].reshape(self.num_envs, -1, 2)

    def place_rope(self, ids: np.ndarray, yaw: np.ndarray, centre: np.ndarray | None = None) -> None:
        """Straight rope of envs ``ids`` rotated by ``yaw`` [n] about its mid-point, moved to ``centre``."""
        pts = np.einsum("bij,nj->bni", rotation_2d(yaw), self.rest)
        if centre is not None:
            pts = pts + centre[:, None]
        q = self.qpos[ids]
        q[:, self.rope_qpos] = pts - self.rest
        self.qpos[ids] = q
        self.qvel[ids] = 0.0

    def target_points(self) -> np.ndarray:  # pragma: no cover - abstract
        """[B, N, 2] the target of each rope node (m)."""
        raise NotImplementedError

    # ------------------------------------------------------------------ action / observation
    def apply_action(self, action: np.ndarray) -> None:
        """action [B, 2, 1, 3] (scaled, m/s) -> planar velocity commands of the two grippers."""
        self.ctrl[:, self.gripper_ctrl] = action[:, :, 0, :2].reshape(self.num_envs, 4)

    def observe(self) -> Graph:
        pos = self.rope_positions()
        vel = self.rope_velocities()
        d_target = self.target_points() - pos
        obj_pos = torch.from_numpy(to_3d(pos)).float()
        obj_vec = torch.from_numpy(to_3d(np.stack([pos, vel, d_target], axis=2))).float()
        ends = [0, self.N_VERTICES - 1]
        act_pos = obj_pos[:, ends]
        act_vec = obj_vec[:, ends, :2]
        B = self.num_envs
        obj_scalar, act_scalar, critic_scalar, obj_mask, act_mask, critic_mask = self._constant_features
        obj = NodeSet(obj_pos, obj_vec, obj_scalar.clone(), obj_mask.clone())
        act = NodeSet(act_pos, act_vec, act_scalar.clone(), act_mask.clone())
        act_vec3 = torch.cat([act_vec, torch.zeros(B, 2, 1, 3)], dim=2)  # no target for grippers
        critic = NodeSet(
            torch.cat([obj_pos, act_pos], 1),
            torch.cat([obj_vec, act_vec3], 1),
            critic_scalar.clone(),
            critic_mask.clone(),
        )
        current = self.options["knn_from"] == "current"
        edges_obj = knn(obj_pos, obj_mask, 3) if current else self._rest_knn.clone()
        return Graph(obj, act, critic, {"obj->obj": edges_obj, "act->act": None, "obj->act": None})

    # ------------------------------------------------------------------ shared reward terms
    def link_velocity(self) -> np.ndarray:
        """[B] mean speed of the rope's nodes (m/s)."""
        return np.linalg.norm(self.rope_velocities(), axis=-1).mean(axis=1)

    @staticmethod
    def action_rate(action: np.ndarray, prev_action: np.ndarray) -> np.ndarray:
        """[B] norm of the change of the whole (scaled) action vector."""
        return np.linalg.norm((action - prev_action).reshape(action.shape[0], -1), axis=1)

    def rope_length(self) -> np.ndarray:
        """[B] polyline length of the rope (m)."""
        return np.linalg.norm(np.diff(self.rope_positions(), axis=1), axis=-1).sum(axis=1)
