"""What the four rigid-object tasks share: shapes per env, keypoint observations, rotations.

Shapes are spread over the envs in equal contiguous blocks (env i gets shape
``shapes[i * S // B]``). Each shape gets its own MjModel compiled from one template whose geom
slots are padded to the subset's largest piece count (see :mod:`hepi.tasks.mjcf`), so one
``Batch`` runs them all through ``set_models``.

Observation (all positions in the env frame, 2D tasks with z = 0):
  obj nodes: the shape's keypoints moved by the object pose, padded to the subset's largest
    count (mask); vec features start with ``pos`` (keypoint minus target position) and
    ``d_target`` (the same keypoint on the target pose minus the keypoint); scalars start with
    the one-hot node type (obj, act). ``obj->obj`` edges: kNN (k = ``knn_k``) on the sample's own
    keypoints, computed once per shape (the object is rigid, so they never change).
  act nodes: per task (gripper, rod, point actuators); vec features start with ``pos``.
  critic nodes: obj nodes then act nodes; vec slots = obj's features then act's features
    (zeros in the other type's slots); scalars = node type, then obj's, then act's extra scalars.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from hepi.graph import Graph, NodeSet, knn
from hepi.tasks import shapes as shapes_mod
from hepi.tasks.base import BatchedTask
from hepi.tasks.mjcf import fmt, piece_geoms, polygon_inertia
from hepi.tasks.spec import TaskSpec

OBJECT_MASS = 1.0  # kg, every shape (uniform density prism)
KV_LINEAR = 1000.0  # N s/m, velocity-actuator gain of the linear joints
YAW_ARMATURE = 0.05  # kg m^2, rotor inertia on the yaw hinge (dominates the shape's own inertia)
KV_YAW = 50.0  # N m s/rad
SUCCESS_POS = 0.05  # m
SUCCESS_ANGLE = 0.2  # rad
OBJECT_RGBA = "0.85 0.45 0.15 1"
GHOST_RGBA = "0.2 0.8 0.3 0.35"
TYPE_SCALARS = ("type_obj", "type_act")
NO_CONTACT = 'contype="0" conaffinity="0"'
PAD_GEOM = f'{NO_CONTACT} rgba="0 0 0 0" mass="0"'
# Padding slots of a colliding geom set: MuJoCo's bounding-volume tree (MjData) counts every geom
# with a non-zero contype or conaffinity, so these keep contype 2 but match nothing (conaffinity 0,
# real geoms use contype = conaffinity = 1).
PAD_COLLIDER = 'contype="2" conaffinity="0" rgba="0 0 0 0" mass="0"'
PLANAR_JOINTS = (("x", "slide", "1 0 0"), ("y", "slide", "0 1 0"), ("yaw", "hinge", "0 0 1"))
SPATIAL_JOINTS = (*PLANAR_JOINTS[:2], ("z", "slide", "0 0 1"), PLANAR_JOINTS[2])


# ------------------------------------------------------------------------- MJCF scene
def joints_xml(joints, damping=None, armature: float = YAW_ARMATURE) -> str:
    """Slide/hinge joints (name, type, axis); hinges carry ``armature`` (kg m^2); ``damping`` is
    one value per joint (N s/m or N m s/rad) or None."""
    damping = damping if damping is not None else [0.0] * len(joints)
    out = []
    for (name, kind, axis), damp in zip(joints, damping, strict=True):
        arm = f' armature="{armature}"' if kind == "hinge" else ""
        out.append(f'<joint name="{name}" type="{kind}" axis="{axis}" damping="{damp:.6g}"{arm}/>')
    return "".join(out)


def velocity_actuators(joints, force: float | None = None, torque: float | None = None) -> str:
    """Velocity actuators (KV_LINEAR / KV_YAW) on the joints, optionally force-limited."""
    out = []
    for name, kind, _ in joints:
        hinge = kind == "hinge"
        limit = torque if hinge else force
        rng = f' forcelimited="true" forcerange="{-limit} {limit}"' if limit else ""
        out.append(f'<velocity joint="{name}" kv="{KV_YAW if hinge else KV_LINEAR}"{rng}/>')
    return "".join(out)


def scene_xml(name: str, shape, slots: int, k: int, joints: str, actuators: str, body_z: float,
              contact: bool = False, extra_body: str = "", extra_world: str = "",
              extra_assets: str = "", extra: str = "", floor_z: float = 0.0) -> str:
    """MJCF of one env: floor, the object (its pieces padded to ``slots`` geoms of ``k``-gon
    prisms) on ``joints`` at height ``body_z``, the target ghost (mocap body 0), plus extras.

    ``contact`` lets the object's pieces collide (contype/conaffinity 1); without it collisions
    are disabled model-wide. ``extra_body`` goes into the object body, ``extra`` into <mujoco>
    (e.g. <equality>); the floor (visual only) sits at ``floor_z``.
    """
    t = shape.thickness
    obj_attrs = f'rgba="{OBJECT_RGBA}" ' + ('contype="1" conaffinity="1"' if contact else NO_CONTACT)
    pad = PAD_COLLIDER if contact else PAD_GEOM
    assets, geoms = piece_geoms("obj", shape.pieces, slots, k, -t / 2, t / 2, obj_attrs, pad)
    g_assets, g_geoms = piece_geoms(
        "goal", shape.pieces, slots, k, -t / 2, t / 2, f'rgba="{GHOST_RGBA}" {NO_CONTACT}', PAD_GEOM
    )
    inertia = polygon_inertia(shape.outline, OBJECT_MASS, t)
    flag = "" if contact else '<flag contact="disable"/>'
    return f"""<mujoco model="{name}">
<compiler angle="radian"/>
<option timestep="0.01" integrator="implicitfast" gravity="0 0 0">{flag}</option>
<visual><global offwidth="640" offheight="480"/></visual>
<asset>{assets}{g_assets}{extra_assets}
<texture name="grid" type="2d" builtin="checker" rgb1=".9 .9 .9" rgb2=".8 .8 .8" width="64" height="64"/>
<material name="grid" texture="grid" texrepeat="8 8"/></asset>
<worldbody>
<light pos="0 0 4" dir="0 0 -1" directional="true"/>
<geom name="floor" type="plane" size="2 2 0.05" pos="0 0 {floor_z}" material="grid" {NO_CONTACT}/>
<body name="target" mocap="true" pos="0 0 {body_z}">{g_geoms}</body>
<body name="object" pos="0 0 {body_z}">
{joints}
<inertial pos="0 0 0" mass="{OBJECT_MASS}" fullinertia="{fmt(inertia)}"/>
{geoms}{extra_body}
</body>
{extra_world}
</worldbody>
<actuator>{actuators}</actuator>
{extra}
</mujoco>"""


# ------------------------------------------------------------------------- rotations
def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions [..., 4] (w, x, y, z)."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_conj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_diff(q: np.ndarray, q_goal: np.ndarray) -> np.ndarray:
    """Rotation angle (rad, in [0, pi]) of q * conj(q_goal); quaternions [..., 4]."""
    d = quat_mul(q, quat_conj(q_goal))
    return 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))


def axis_angle_quat(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions [..., 4] of rotations by ``angle`` [...] about unit ``axis`` [..., 3] or [3]."""
    half = 0.5 * np.asarray(angle)[..., None]
    return np.concatenate([np.cos(half), np.sin(half) * axis], axis=-1)


def yaw_quat(yaw: np.ndarray) -> np.ndarray:
    return axis_angle_quat(np.array([0.0, 0.0, 1.0]), yaw)


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """Rotation matrices [..., 3, 3] of unit quaternions [..., 4]."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
        ],
        axis=-1,
    ).reshape(*q.shape[:-1], 3, 3)


def quat_rotvec(q: np.ndarray) -> np.ndarray:
    """Rotation vectors [..., 3] (axis * angle, angle in [0, pi]) of unit quaternions."""
    q = np.where(q[..., :1] < 0, -q, q)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., :1])
    scale = np.where(s > 1e-12, angle / np.maximum(s, 1e-12), 2.0)
    return q[..., 1:] * scale


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


# ------------------------------------------------------------------------- the task base
class RigidTask(BatchedTask):
    """A rigid task: one shape per env, keypoint obs, target pose, R_goal / R_rot terms.

    Subclasses set SHAPE_SET, DIM, GRID, ACTION, OBJ_VEC / OBJ_SCALAR / ACT_VEC / ACT_SCALAR
    (names after the shared ones), NUM_ACT, and implement ``template(shape_name, slots, k)``
    (the MJCF string of one env), ``object_pose()``, ``node_features(kp, kp_goal)`` and the
    rest of the hooks of :class:`~hepi.tasks.base.BatchedTask`.
    """

    SHAPE_SET: tuple[str, ...] = ()
    DIM: int = 2
    GRID: str = "circle"
    ACTION: tuple[int, int] = (1, 1)  # (A, n_vec)
    NUM_ACT: int = 1
    OBJ_VEC: tuple[str, ...] = ("pos", "d_target")
    OBJ_SCALAR: tuple[str, ...] = ()
    ACT_VEC: tuple[str, ...] = ("pos",)
    ACT_SCALAR: tuple[str, ...] = ()
    OPTIONS: dict[str, Any] = {"shapes": None, "resolution": "low", "knn_k": 3}

    # ----------------------------------------------------------------- options / spec
    @classmethod
    def check_options(cls, options: dict[str, Any]) -> None:
        if options["shapes"] is None:
            options["shapes"] = tuple(cls.SHAPE_SET)
        if isinstance(options["shapes"], str):
            options["shapes"] = (options["shapes"],)
        options["shapes"] = tuple(options["shapes"])
        bad = [s for s in options["shapes"] if s not in cls.SHAPE_SET]
        if bad or not options["shapes"]:
            raise ValueError(
                f"shapes {list(bad)} not valid for {cls.NAME}; choose from {list(cls.SHAPE_SET)}"
            )
        if options["resolution"] not in shapes_mod.RESOLUTIONS:
            raise ValueError(
                f"resolution {options['resolution']!r} not valid; choose from {list(shapes_mod.RESOLUTIONS)}"
            )
        k = options["knn_k"]
        if not isinstance(k, int | np.integer) or isinstance(k, bool) or k < 1:
            raise ValueError(f"knn_k must be a positive integer, got {k!r}")

    @classmethod
    def make_spec(cls, **options) -> TaskSpec:
        opts = cls.resolve_options(**options)
        n_obj = max(len(shapes_mod.get_shape(s).keypoints(opts["resolution"])) for s in opts["shapes"])
        obj_vec, act_vec = cls.OBJ_VEC, cls.ACT_VEC
        return TaskSpec(
            name=cls.NAME,
            dim=cls.DIM,
            grid=cls.GRID,
            action_shape=(*cls.ACTION, cls.DIM),
            num_obj=n_obj,
            num_act=cls.NUM_ACT,
            num_critic=n_obj + cls.NUM_ACT,
            obj_vec=obj_vec,
            obj_scalar=TYPE_SCALARS + cls.OBJ_SCALAR,
            act_vec=act_vec,
            act_scalar=TYPE_SCALARS + cls.ACT_SCALAR,
            critic_vec=tuple(f"obj_{n}" for n in obj_vec) + tuple(f"act_{n}" for n in act_vec),
            critic_scalar=TYPE_SCALARS + tuple(f"obj_{n}" for n in cls.OBJ_SCALAR)
            + tuple(f"act_{n}" for n in cls.ACT_SCALAR),
            obj_edges="knn",
            knn_k=opts["knn_k"],
            horizon=cls.HORIZON,
            dt=cls.DECIMATION * cls.PHYSICS_DT,
        )

    # ----------------------------------------------------------------- models
    def build_models(self):
        import mujoco

        names = self.shapes
        self.shape_objs = [shapes_mod.get_shape(s) for s in names]
        self.env_shape = (np.arange(self.num_envs) * len(names)) // self.num_envs
        slots = self.geom_slots()
        k = self.mesh_vertices()
        compiled = [mujoco.MjModel.from_xml_string(self.template(s, slots, k)) for s in self.shape_objs]
        return [compiled[i] for i in self.env_shape]

    def geom_slots(self) -> int:
        """Geom slots of the object (the subset's largest piece count)."""
        return max(len(s.pieces) for s in self.shape_objs)

    def mesh_vertices(self) -> int:
        """Vertices K of every mesh polygon (the largest piece of any shape, or hole piece)."""
        return max(len(p) for s in self.shape_objs for p in s.pieces)

    def template(self, shape, slots: int, k: int) -> str:  # pragma: no cover - abstract
        raise NotImplementedError

    def setup(self) -> None:
        n = self.spec.num_obj
        kps = [s.keypoints(self.resolution) for s in self.shape_objs]
        kp = np.zeros((len(kps), n, 3))
        mask = np.zeros((len(kps), n), dtype=bool)
        for i, p in enumerate(kps):
            kp[i, : len(p)] = p
            mask[i, : len(p)] = True
        if self.DIM == 2:
            kp[..., 2] = 0.0
        edges = knn(torch.from_numpy(kp).float(), torch.from_numpy(mask), self.knn_k)
        self.kp_body = kp[self.env_shape]  # [B, N, 3]
        self.kp_mask = mask[self.env_shape]
        self._mask_t = torch.from_numpy(self.kp_mask.copy())
        self._edges = edges[torch.from_numpy(self.env_shape)].contiguous()
        self.shape_radius = np.array([s.radius for s in self.shape_objs])[self.env_shape]
        self.thickness = self.shape_objs[0].thickness
        self.goal_pos = np.zeros((self.num_envs, 3))
        self.goal_quat = np.tile([1.0, 0.0, 0.0, 0.0], (self.num_envs, 1))
        self.mocap_pos = self.batch.bind("mocap_pos")
        self.mocap_quat = self.batch.bind("mocap_quat")

    def set_goal(self, ids: np.ndarray, pos: np.ndarray, quat: np.ndarray) -> None:
        """Store the target pose of envs ``ids`` and move the ghost (mocap body 0) there."""
        self.goal_pos[ids] = pos
        self.goal_quat[ids] = quat
        self.mocap_pos[ids, 0] = pos
        self.mocap_quat[ids, 0] = quat

    # ----------------------------------------------------------------- state
    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - abstract
        """Object position [B, 3] (m) and quaternion [B, 4] from qpos."""
        raise NotImplementedError

    def keypoints(self) -> tuple[np.ndarray, np.ndarray]:
        """Keypoints [B, N, 3] of the object and of the object on its target pose (env frame)."""
        pos, quat = self.object_pose()
        kp = np.einsum("bij,bnj->bni", quat_to_mat(quat), self.kp_body) + pos[:, None]
        goal_rot = quat_to_mat(self.goal_quat)
        kp_goal = np.einsum("bij,bnj->bni", goal_rot, self.kp_body) + self.goal_pos[:, None]
        return kp, kp_goal

    def pose_errors(self) -> tuple[np.ndarray, np.ndarray]:
        """Position error [B] (m) and rotation angle [B] (rad) of the object w.r.t. its target."""
        pos, quat = self.object_pose()
        return np.linalg.norm(pos - self.goal_pos, axis=1), quat_diff(quat, self.goal_quat)

    def success(self) -> np.ndarray:
        dist, angle = self.pose_errors()
        return (dist < SUCCESS_POS) & (angle < SUCCESS_ANGLE)

    # ----------------------------------------------------------------- observation
    def node_features(self, kp: np.ndarray, kp_goal: np.ndarray):  # pragma: no cover - abstract
        """Task features: (obj_vec_extra [B,N,V',3], obj_scalar_extra [B,N,S'],
        act_pos [B,A,3], act_vec [B,A,Va,3] (starting with pos), act_scalar_extra [B,A,Sa'])."""
        raise NotImplementedError

    def observe(self) -> Graph:
        kp, kp_goal = self.keypoints()
        obj_x, obj_s, act_pos, act_vec, act_s = self.node_features(kp, kp_goal)
        B, N = kp.shape[:2]
        A = act_pos.shape[1]
        rel = kp - self.goal_pos[:, None]
        obj_vec = np.concatenate([rel[:, :, None], (kp_goal - kp)[:, :, None], obj_x], axis=2)
        obj_vec *= self.kp_mask[:, :, None, None]
        if self.DIM == 2:
            kp = kp.copy()
            kp[..., 2] = 0.0
            obj_vec[..., 2] = 0.0
            act_pos = act_pos.copy()
            act_pos[..., 2] = 0.0
            act_vec[..., 2] = 0.0
        type_obj = np.broadcast_to(np.array([1.0, 0.0]), (B, N, 2))
        type_act = np.broadcast_to(np.array([0.0, 1.0]), (B, A, 2))
        obj_scalar = np.concatenate([type_obj, obj_s], axis=2)
        act_scalar = np.concatenate([type_act, act_s], axis=2)
        vo, va, so, sa = obj_vec.shape[2], act_vec.shape[2], obj_s.shape[2], act_s.shape[2]
        c_vec = np.zeros((B, N + A, vo + va, 3))
        c_vec[:, :N, :vo] = obj_vec
        c_vec[:, N:, vo:] = act_vec
        c_scalar = np.zeros((B, N + A, 2 + so + sa))
        c_scalar[:, :N, :2] = type_obj
        c_scalar[:, :N, 2 : 2 + so] = obj_s
        c_scalar[:, N:, :2] = type_act
        c_scalar[:, N:, 2 + so :] = act_s
        act_mask = torch.ones(B, A, dtype=torch.bool)

        def t(x: np.ndarray) -> torch.Tensor:
            return torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32))

        obj = NodeSet(t(kp), t(obj_vec), t(obj_scalar), self._mask_t)
        act = NodeSet(t(act_pos), t(act_vec), t(act_scalar), act_mask)
        c_pos = np.concatenate([kp, act_pos], axis=1)
        critic = NodeSet(t(c_pos), t(c_vec), t(c_scalar), torch.cat([self._mask_t, act_mask], 1))
        return Graph(obj, act, critic, {"obj->obj": self._edges, "act->act": None, "obj->act": None})
