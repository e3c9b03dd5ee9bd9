"""MJCF building helpers: prism meshes with a fixed layout, inertia of extruded polygons.

``mujoco.batch.Batch.set_models`` needs every env's model to give MjData the same layout. A
mesh's bounding-volume hierarchy lives in MjData (``bvh_active``) and its size follows the
mesh's face count, so every mesh a task builds is a prism over a polygon padded to the same
number of vertices ``K`` (collinear points added on the longest edges): 4K - 4 faces each.
Geom slots a shape does not need are filled with tiny non-colliding prisms of the same size.
"""

from __future__ import annotations

import mujoco
import numpy as np

TINY = 1e-4  # m, half-extent of a padding geom's prism


def fmt(values) -> str:
    """Numbers as an MJCF attribute string."""
    return " ".join(f"{v:.6g}" for v in np.asarray(values, dtype=np.float64).ravel())


def pad_polygon(poly: np.ndarray, k: int) -> np.ndarray:
    """Insert midpoints on the longest edges until the polygon [P, 2] has k vertices."""
    pts = [np.asarray(p, dtype=np.float64) for p in poly]
    if len(pts) > k:
        raise ValueError(f"polygon has {len(pts)} vertices, more than the layout's k={k}")
    while len(pts) < k:
        lengths = [np.linalg.norm(pts[(i + 1) % len(pts)] - pts[i]) for i in range(len(pts))]
        i = int(np.argmax(lengths))
        pts.insert(i + 1, 0.5 * (pts[i] + pts[(i + 1) % len(pts)]))
    return np.stack(pts)


def prism_faces(k: int) -> np.ndarray:
    """Triangles [4k - 4, 3] of a prism over a convex CCW k-gon (bottom ring 0..k-1, top k..2k-1)."""
    i = np.arange(1, k - 1)
    bottom = np.stack([np.zeros_like(i), i + 1, i], axis=1)
    top = np.stack([np.full_like(i, k), k + i, k + i + 1], axis=1)
    j = np.arange(k)
    nxt = (j + 1) % k
    side_a = np.stack([j, nxt, k + nxt], axis=1)
    side_b = np.stack([j, k + nxt, k + j], axis=1)
    return np.concatenate([bottom, top, side_a, side_b])


def prism_mesh(name: str, poly: np.ndarray, k: int, z0: float, z1: float) -> str:
    """A ``<mesh>`` asset: the prism of a convex CCW polygon [P, 2] (m) between z0 and z1."""
    p = pad_polygon(poly, k)
    verts = np.concatenate([np.c_[p, np.full(k, z0)], np.c_[p, np.full(k, z1)]])
    return f'<mesh name="{name}" vertex="{fmt(verts)}" face="{fmt(prism_faces(k))}"/>'


def tiny_polygon(k: int) -> np.ndarray:
    """A regular k-gon of radius TINY, for padding geom slots."""
    a = np.linspace(0.0, 2.0 * np.pi, k, endpoint=False)
    return TINY * np.stack([np.cos(a), np.sin(a)], axis=1)


def piece_geoms(
    prefix: str, pieces, slots: int, k: int, z0: float, z1: float, geom_attrs: str, pad_attrs: str
) -> tuple[str, str]:
    """Assets and geoms for convex pieces padded to ``slots`` geoms.

    Returns (assets, geoms) XML strings; real pieces get ``geom_attrs``, padding ``pad_attrs``
    (which must never collide with anything; see ``hepi.tasks.rigid_mjcf.PAD_COLLIDER``).
    """
    if len(pieces) > slots:
        raise ValueError(f"{len(pieces)} pieces do not fit {slots} geom slots")
    assets, geoms = [], []
    for s in range(slots):
        real = s < len(pieces)
        poly = pieces[s] if real else tiny_polygon(k)
        lo, hi = (z0, z1) if real else (-TINY, TINY)
        assets.append(prism_mesh(f"{prefix}{s}", poly, k, lo, hi))
        attrs = geom_attrs if real else pad_attrs
        geoms.append(f'<geom name="{prefix}{s}" type="mesh" mesh="{prefix}{s}" {attrs}/>')
    return "\n".join(assets), "\n".join(geoms)


def polygon_inertia(outline: np.ndarray, mass: float, thickness: float) -> np.ndarray:
    """Full inertia [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (kg m^2) about the centroid of a uniform prism.

    outline: [P, 2] CCW polygon (m) with its centroid at the origin; the prism spans z in
    [-thickness/2, thickness/2]. Uses the closed-form second moments of a polygon.
    """
    x, y = outline[:, 0], outline[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * cross.sum()
    sxx = (cross * (x * x + x * xn + xn * xn)).sum() / 12.0  # integral of x^2 dA
    syy = (cross * (y * y + y * yn + yn * yn)).sum() / 12.0
    sxy = (cross * (x * yn + 2 * x * y + 2 * xn * yn + xn * y)).sum() / 24.0
    rho = mass / area
    zz = mass * thickness**2 / 12.0
    return np.array([rho * syy + zz, rho * sxx + zz, rho * (sxx + syy), -rho * sxy, 0.0, 0.0])


def add_velocity_actuator(spec, joint, kv: float, force: float) -> None:
    """A force-limited velocity servo on ``joint`` (an MjSpec joint): ctrl is the target joint
    velocity, force = kv * (ctrl - qvel) clipped to +-force. The actuator takes the joint's name."""
    spec.add_actuator(
        name=joint.name,
        target=joint.name,
        trntype=mujoco.mjtTrn.mjTRN_JOINT,
        gaintype=mujoco.mjtGain.mjGAIN_FIXED,
        biastype=mujoco.mjtBias.mjBIAS_AFFINE,
        gainprm=[kv] + [0.0] * 9,
        biasprm=[0.0, 0.0, -kv] + [0.0] * 7,
        forcelimited=True,
        forcerange=[-force, force],
    )
