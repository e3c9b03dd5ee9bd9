"""MJCF of the rigid tasks' scenes: the object on its joints, velocity servos, the target ghost.

:func:`scene_xml` writes one env's model (floor, the object's convex pieces padded to a fixed
number of geom slots, the target as a mocap ghost, a task's extras); :func:`joints_xml` and
:func:`velocity_actuators` the joints and servos it moves on. Every model is built with its
task's physics step (``BatchedTask.PHYSICS_DT``); the prism meshes come from :mod:`hepi.tasks.mjcf`.
"""

from __future__ import annotations

from hepi.tasks.mjcf import fmt, piece_geoms, polygon_inertia

OBJECT_MASS = 1.0  # kg, every shape (uniform density prism)
KV_LINEAR = 1000.0  # N s/m, velocity-actuator gain of the linear joints
YAW_ARMATURE = 0.05  # kg m^2, rotor inertia on the yaw hinge (dominates the shape's own inertia)
KV_YAW = 50.0  # N m s/rad
OBJECT_RGBA = "0.85 0.45 0.15 1"
GHOST_RGBA = "0.2 0.8 0.3 0.35"
NO_CONTACT = 'contype="0" conaffinity="0"'
PAD_GEOM = f'{NO_CONTACT} rgba="0 0 0 0" mass="0"'
# Padding slots of a colliding geom set: MuJoCo's bounding-volume tree (MjData) counts every geom
# with a non-zero contype or conaffinity, so these keep contype 2 but match nothing (conaffinity 0,
# real geoms use contype = conaffinity = 1).
PAD_COLLIDER = 'contype="2" conaffinity="0" rgba="0 0 0 0" mass="0"'
PLANAR_JOINTS = (("x", "slide", "1 0 0"), ("y", "slide", "0 1 0"), ("yaw", "hinge", "0 0 1"))
SPATIAL_JOINTS = (*PLANAR_JOINTS[:2], ("z", "slide", "0 0 1"), PLANAR_JOINTS[2])


def joints_xml(joints, damping=None, armature: float = YAW_ARMATURE) -> str:
    """Slide/hinge joints (name, type, axis); hinges carry ``armature`` (kg m^2); ``damping`` is
    one value per joint (N s/m or N m s/rad) or None."""
    damping = damping if damping is not None else [0.0] * len(joints)
    out = []
    for (name, kind, axis), damp in zip(joints, damping, strict=True):
        arm = f' armature="{armature}"' if kind == "hinge" else ""
        out.append(f'<joint name="{name}" type="{kind}" axis="{axis}" damping="{damp:.6g}"{arm}/>')
    return "".join(out)


def velocity_actuators(joints, timestep: float, force: float | None = None,
                       torque: float | None = None) -> str:
    """Velocity actuators (KV_LINEAR / KV_YAW) on the joints, optionally force-limited.

    A limited servo's gain is capped at the deadbeat gain m / dt (OBJECT_MASS, or YAW_ARMATURE, over
    the physics step ``timestep``, s). MuJoCo's implicit actuator damping does not act on a clamped
    force, so with a larger gain one saturated step changes the velocity by more than the unclamped
    band limit / kv, and the velocity cycles around the command (insertion's yaw at kv 50: 0 / -0.36
    rad/s for a -0.27 command, x at kv 1000: 0.2 / 0.4 m/s for 0.3).
    """
    out = []
    for name, kind, _ in joints:
        hinge = kind == "hinge"
        limit = torque if hinge else force
        kv, rng = KV_YAW if hinge else KV_LINEAR, ""
        if limit:
            kv = min(kv, (YAW_ARMATURE if hinge else OBJECT_MASS) / timestep)
            rng = f' forcelimited="true" forcerange="{-limit} {limit}"'
        out.append(f'<velocity joint="{name}" kv="{kv:.6g}"{rng}/>')
    return "".join(out)


def scene_xml(name: str, shape, slots: int, k: int, joints: str, actuators: str, body_z: float,
              timestep: float, contact: bool = False, extra_body: str = "", extra_world: str = "",
              extra_assets: str = "", extra: str = "", floor_z: float = 0.0) -> str:
    """MJCF of one env: floor, the object (its pieces padded to ``slots`` geoms of ``k``-gon
    prisms) on ``joints`` at height ``body_z``, the target ghost (mocap body 0), plus extras;
    physics step ``timestep`` (s, the task's PHYSICS_DT).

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
<option timestep="{timestep:.6g}" integrator="implicitfast" gravity="0 0 0">{flag}</option>
<visual><global offwidth="640" offheight="480"/>
<headlight ambient="0.35 0.35 0.35" diffuse="0.35 0.35 0.35" specular="0.05 0.05 0.05"/></visual>
<asset>{assets}{g_assets}{extra_assets}
<texture name="grid" type="2d" builtin="checker" rgb1=".9 .9 .9" rgb2=".8 .8 .8" width="64" height="64"/>
<material name="grid" texture="grid" texrepeat="8 8"/></asset>
<worldbody>
<light pos="1 -1 4" dir="-0.25 0.25 -1" directional="true" diffuse="0.45 0.45 0.45" castshadow="false"/>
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
