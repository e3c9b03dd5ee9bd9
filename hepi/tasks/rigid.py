"""What the four rigid-object tasks share: shapes per env, keypoint observations, the target pose.

Shapes are spread over the envs in equal contiguous blocks (env i gets shape
``shapes[i * S // B]``). Each shape gets its own MjModel compiled from one template whose geom
slots are padded to the subset's largest piece count (see :mod:`hepi.tasks.mjcf`; the scene's
MJCF is :mod:`hepi.tasks.rigid_mjcf`), so one ``Batch`` runs them all through ``set_models``.

Observation (all positions in the env frame, 2D tasks with z = 0):
  obj nodes: the shape's keypoints moved by the object pose, padded to the subset's largest
    count (mask); vec features start with ``pos`` (keypoint minus target position) and
    ``d_target`` (the same keypoint on the target pose minus the keypoint); scalars start with
    the one-hot node type (obj, act). ``obj->obj`` edges: kNN (k = ``knn_k``) on the sample's own
    keypoints, computed once per shape (the object is rigid, so they never change).
  act nodes: per task (gripper, rod, point actuators); vec features start with ``pos``.
  critic nodes: obj nodes then act nodes; vec slots = obj's features then act's features
    (zeros in the other type's slots); scalars = node type, then act's extra scalars (zero on
    obj nodes). Every vector feature is a difference of positions or a velocity, so
    translation invariant.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from hepi.graph import Graph, NodeSet, knn
from hepi.spec import TaskSpec
from hepi.tasks import shapes as shapes_mod
from hepi.tasks.base import BatchedTask
from hepi.tasks.rotations import quat_diff, quat_to_mat, rigid_transform

SUCCESS_POS = 0.05  # m
SUCCESS_ANGLE = 0.2  # rad
TYPE_SCALARS = ("type_obj", "type_act")


class RigidTask(BatchedTask):
    """A rigid task: one shape per env, keypoint obs, target pose, R_goal / R_rot terms.

    Subclasses set SHAPE_SET, DIM, GRID, ACTION, OBJ_VEC / ACT_VEC / ACT_SCALAR (names after
    the shared ones), ASSISTED_ACT_VEC (appended to ACT_VEC under ``features="assisted"``),
    NUM_ACT, and implement ``template(shape, slots, k)`` (the MJCF string of
    one env), ``object_pose()``, ``node_features()`` and the
    rest of the hooks of :class:`~hepi.tasks.base.BatchedTask`.
    """

    SHAPE_SET: tuple[str, ...] = ()
    DIM: int = 2
    GRID: str = "circle"
    ACTION: tuple[int, int] = (1, 1)  # (A, n_vec)
    NUM_ACT: int = 1
    OBJ_VEC: tuple[str, ...] = ("pos", "d_target")
    ACT_VEC: tuple[str, ...] = ("pos",)
    ACT_SCALAR: tuple[str, ...] = ()
    ASSISTED_ACT_VEC: tuple[str, ...] = ()  # actuator vectors added by features="assisted"
    SCENE_STATE = ("goal_pos", "goal_quat")
    LENGTH_SCALE = 0.1  # m: the shapes' size (circumradius 0.12-0.17 m, keypoints a few cm apart)
    OPTIONS: dict[str, Any] = {**BatchedTask.OPTIONS, "shapes": None, "resolution": "low", "knn_k": 3}

    # ----------------------------------------------------------------- options / spec
    @classmethod
    def check_options(cls, options: dict[str, Any]) -> None:
        if options["shapes"] is None:
            options["shapes"] = tuple(cls.SHAPE_SET)
        if isinstance(options["shapes"], str):
            options["shapes"] = (options["shapes"],)
        if not isinstance(options["shapes"], tuple | list):
            raise ValueError(f"shapes must be a tuple of names from {list(cls.SHAPE_SET)}, "
                             f"got {options['shapes']!r}")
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
        obj_vec, act_vec = cls.OBJ_VEC, cls.act_vec(opts["features"])
        return TaskSpec(
            name=cls.NAME,
            dim=cls.DIM,
            grid=cls.GRID,
            action_shape=(*cls.ACTION, cls.DIM),
            num_obj=n_obj,
            num_act=cls.NUM_ACT,
            num_critic=n_obj + cls.NUM_ACT,
            obj_vec=obj_vec,
            obj_scalar=TYPE_SCALARS,
            act_vec=act_vec,
            act_scalar=TYPE_SCALARS + cls.ACT_SCALAR,
            critic_vec=tuple(f"obj_{n}" for n in obj_vec) + tuple(f"act_{n}" for n in act_vec),
            critic_scalar=TYPE_SCALARS + tuple(f"act_{n}" for n in cls.ACT_SCALAR),
            obj_edges="knn",
            knn_k=opts["knn_k"],
            horizon=cls.HORIZON,
            dt=cls.env_dt(),
            length_scale=cls.LENGTH_SCALE,
        )

    @classmethod
    def act_vec(cls, features: str) -> tuple[str, ...]:
        """The actuator's vector feature names under ``features`` ("paper" | "assisted")."""
        return cls.ACT_VEC + (cls.ASSISTED_ACT_VEC if features == "assisted" else ())

    # ----------------------------------------------------------------- models
    @property
    def shapes(self) -> tuple[str, ...]:
        """The shape names (option ``shapes``, resolved), spread over the envs in equal blocks."""
        return self.options["shapes"]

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
        kps = [s.keypoints(self.options["resolution"]) for s in self.shape_objs]
        kp = np.zeros((len(kps), n, 3))
        mask = np.zeros((len(kps), n), dtype=bool)
        for i, p in enumerate(kps):
            kp[i, : len(p)] = p
            mask[i, : len(p)] = True
        if self.DIM == 2:
            kp[..., 2] = 0.0
        edges = knn(torch.from_numpy(kp).float(), torch.from_numpy(mask), self.options["knn_k"])
        self.kp_body = kp[self.env_shape]  # [B, N, 3]
        self.kp_mask = mask[self.env_shape]
        B, N, A = self.num_envs, n, self.NUM_ACT
        self._kp_body = self.kp_body.astype(np.float32)
        self._mask3 = self.kp_mask[:, :, None].astype(np.float32)
        self._kp_goal_m = np.zeros_like(self._kp_body)  # masked target keypoints
        self._goal_m = np.zeros_like(self._kp_body)  # masked target position per node
        self._mask_t = torch.from_numpy(self.kp_mask.copy())
        self._mask_f = self.kp_mask[:, :, None, None].astype(np.float32)
        self._act_mask = torch.ones(B, A, dtype=torch.bool)
        self._critic_mask = torch.cat([self._mask_t, self._act_mask], 1)
        self._edges = edges[torch.from_numpy(self.env_shape)].contiguous()
        self._obj_scalar = torch.tensor([1.0, 0.0]).expand(B, N, 2).contiguous()
        self._critic_scalar = np.zeros((B, N + A, 2 + len(self.ACT_SCALAR)), dtype=np.float32)
        self._critic_scalar[:, :N, 0] = 1.0
        self._critic_scalar[:, N:, 1] = 1.0
        self.shape_radius = np.array([s.radius for s in self.shape_objs])[self.env_shape]
        self.thickness = self.shape_objs[0].thickness
        self.goal_pos = np.zeros((self.num_envs, 3))
        self.goal_quat = np.tile([1.0, 0.0, 0.0, 0.0], (self.num_envs, 1))
        self.goal_heading = np.tile([1.0, 0.0, 0.0], (self.num_envs, 1))  # target body x axis [B, 3]
        self._pose_cache = self._error_cache = None
        self.mocap_pos = self.batch.bind("mocap_pos")
        self.mocap_quat = self.batch.bind("mocap_quat")

    def set_goal(self, ids: np.ndarray, pos: np.ndarray, quat: np.ndarray) -> None:
        """Store the target pose of envs ``ids`` and move the ghost (mocap body 0) there."""
        self.goal_pos[ids] = pos
        self.goal_quat[ids] = quat
        self.goal_heading[ids] = quat_to_mat(self.goal_quat[ids])[:, :, 0]
        self.mocap_pos[ids, 0] = pos
        self.mocap_quat[ids, 0] = quat
        m = self._mask3[ids]
        goal_kp = rigid_transform(self._kp_body[ids], self.goal_pos[ids], self.goal_quat[ids])
        self._kp_goal_m[ids] = m * goal_kp
        self._goal_m[ids] = m * self.goal_pos[ids, None].astype(np.float32)

    def restore_scene(self) -> None:
        self.set_goal(self.all_ids, self.goal_pos.copy(), self.goal_quat.copy())
        self._pose_cache = self._error_cache = None

    # ----------------------------------------------------------------- state
    def pose_from_qpos(self) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - abstract
        """Object position [B, 3] (m) and unit quaternion [B, 4] computed from qpos."""
        raise NotImplementedError

    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Object position [B, 3] (m) and quaternion [B, 4]; cached while qpos is unchanged
        (one step asks for it several times; the check is a cheap array comparison)."""
        cache = self._pose_cache
        if cache is None or not np.array_equal(cache[0], self.qpos):
            pos, quat = self.pose_from_qpos()
            cache = self._pose_cache = (self.qpos.copy(), pos, quat, quat_to_mat(quat))
        return cache[1].copy(), cache[2].copy()

    def object_rotation(self) -> np.ndarray:
        """Rotation matrices [B, 3, 3] of the object (cached with the pose)."""
        self.object_pose()
        return self._pose_cache[3].copy()

    def keypoints(self) -> np.ndarray:
        """Keypoints [B, N, 3] float32 of the object in the env frame (padding at the centre)."""
        pos, _ = self.object_pose()
        out = np.matmul(self._kp_body, self.object_rotation().astype(np.float32).transpose(0, 2, 1))
        out += pos[:, None].astype(np.float32)
        return out

    def pose_errors(self) -> tuple[np.ndarray, np.ndarray]:
        """Position error [B] (m) and rotation angle [B] (rad) of the object w.r.t. its target;
        cached while qpos and the target are unchanged."""
        cache = self._error_cache
        key = (self.qpos, self.goal_pos, self.goal_quat)
        if cache is None or not all(np.array_equal(a, b) for a, b in zip(cache[0], key, strict=True)):
            pos, quat = self.object_pose()
            errors = np.linalg.norm(pos - self.goal_pos, axis=1), quat_diff(quat, self.goal_quat)
            cache = self._error_cache = (tuple(k.copy() for k in key), errors)
        return cache[1][0].copy(), cache[1][1].copy()

    def success(self) -> np.ndarray:
        dist, angle = self.pose_errors()
        return (dist < SUCCESS_POS) & (angle < SUCCESS_ANGLE)

    # ----------------------------------------------------------------- observation
    def node_features(self):  # pragma: no cover - abstract
        """Task features, numpy: (obj_vec_extra [B, 1 or N, V', 3], act_pos [B, A, 3],
        act_vec [B, A, Va, 3] (starting with pos relative to the target), act_scalar [B, A, Sa'])."""
        raise NotImplementedError

    def observe(self) -> Graph:
        # numpy (single-threaded) on purpose: on small arrays torch's intra-op threads cost more
        # than the work, most of all on busy cores
        kp = self.keypoints()
        obj_x, act_pos, act_vec, act_s = (np.asarray(x, dtype=np.float32) for x in self.node_features())
        B, N = kp.shape[:2]
        A = act_pos.shape[1]
        vo, va = 2 + obj_x.shape[2], act_vec.shape[2]
        kp_m = kp * self._mask3  # padded nodes get zero features
        obj_vec = np.empty((B, N, vo, 3), dtype=np.float32)
        np.subtract(kp_m, self._goal_m, out=obj_vec[:, :, 0])  # (2D: z is 0, one common height)
        np.subtract(self._kp_goal_m, kp_m, out=obj_vec[:, :, 1])
        if vo > 2:
            obj_vec[:, :, 2:] = obj_x * self._mask_f
        if self.DIM == 2:
            for x in (kp, act_pos, act_vec):
                x[..., 2] = 0.0
        c_vec = np.zeros((B, N + A, vo + va, 3), dtype=np.float32)
        c_vec[:, :N, :vo] = obj_vec
        c_vec[:, N:, vo:] = act_vec
        act_scalar = np.empty((B, A, 2 + act_s.shape[2]), dtype=np.float32)
        act_scalar[..., :2] = (0.0, 1.0)
        act_scalar[..., 2:] = act_s
        c_scalar = self._critic_scalar.copy()
        c_scalar[:, N:, 2:] = act_s
        t = torch.from_numpy
        obj = NodeSet(t(kp), t(obj_vec), self._obj_scalar, self._mask_t)
        act = NodeSet(t(act_pos), t(act_vec), t(act_scalar), self._act_mask)
        critic = NodeSet(t(np.concatenate([kp, act_pos], 1)), t(c_vec), t(c_scalar), self._critic_mask)
        return Graph(obj, act, critic, {"obj->obj": self._edges, "act->act": None, "obj->act": None})
