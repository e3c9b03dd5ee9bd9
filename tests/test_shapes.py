"""The ten rigid shapes: node counts, geometry, convex pieces, insertion plates, determinism.

Independent checks: point-in-polygon by matplotlib's Path, areas and centroids by a triangle fan,
convexity, simplicity and point-to-edge distances by loops written here.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from matplotlib.path import Path

from hepi.tasks import shapes
from hepi.tasks.shapes import INSERTION_SHAPES, RESOLUTIONS, SHAPES, get_shape

# The paper's appendix table "Number of nodes for different geometrical shapes".
PAPER_NODES = {
    "triangle": (6, 1128), "diamond": (8, 736), "pentagon": (10, 1032), "hexagon": (12, 1120),
    "t-shape": (16, 1152), "star": (20, 1068), "plus": (24, 1224), "a-shape": (23, 1660),
    "e-shape": (24, 1972), "heart": (25, 1170),
}
RNG = np.random.default_rng(0)


def fan_area_centroid(poly: np.ndarray) -> tuple[float, np.ndarray]:
    """Signed area and centroid by a fan of triangles from vertex 0 (valid for any simple polygon)."""
    a, b, c = poly[0], poly[1:-1], poly[2:]
    tri = 0.5 * ((b[:, 0] - a[0]) * (c[:, 1] - a[1]) - (b[:, 1] - a[1]) * (c[:, 0] - a[0]))
    centroids = (a + b + c) / 3
    return float(tri.sum()), (tri[:, None] * centroids).sum(0) / tri.sum()


def dist_to(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance from points [M, 2] to the outline: the nearest point of each edge, by projection."""
    out = np.full(len(points), np.inf)
    for p, q in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        t = np.clip((points - p) @ (q - p) / ((q - p) @ (q - p)), 0, 1)
        out = np.minimum(out, np.linalg.norm(points - (p + t[:, None] * (q - p)), axis=1))
    return out


def inside(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    return Path(poly).contains_points(points)


def segments_intersect(p1, p2, q1, q2) -> bool:
    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    d1, d2, d3, d4 = orient(q1, q2, p1), orient(q1, q2, p2), orient(p1, p2, q1), orient(p1, p2, q2)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return True
    for d, a, b, c in ((d1, q1, q2, p1), (d2, q1, q2, p2), (d3, p1, p2, q1), (d4, p1, p2, q2)):
        in_box = all(min(a[k], b[k]) <= c[k] <= max(a[k], b[k]) for k in range(2))
        if abs(d) < 1e-15 and in_box:
            return True
    return False


def strictly_convex_ccw(poly: np.ndarray) -> bool:
    n = len(poly)
    for k in range(n):
        a, b, c = poly[k], poly[(k + 1) % n], poly[(k + 2) % n]
        if (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]) <= 1e-12:
            return False
    return True


def min_width(poly: np.ndarray) -> float:
    """Smallest extent of a convex polygon across any of its edge normals."""
    widths = []
    for p, q in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        n = np.array([q[1] - p[1], p[0] - q[0]]) / np.linalg.norm(q - p)
        widths.append(np.ptp(poly @ n))
    return float(min(widths))


# --------------------------------------------------------------------------- names and errors
def test_names():
    assert SHAPES == ("triangle", "heart", "diamond", "pentagon", "hexagon", "plus", "star", "a-shape",
                      "t-shape", "e-shape")
    assert INSERTION_SHAPES == tuple(s for s in SHAPES if s not in ("a-shape", "e-shape"))
    assert RESOLUTIONS == ("low", "high")
    assert [get_shape(n).name for n in SHAPES] == list(SHAPES)


def test_bad_input_errors():
    with pytest.raises(ValueError, match="unknown shape 'circle'.*triangle.*e-shape"):
        get_shape("circle")
    with pytest.raises(ValueError, match="resolution must be one of.*'low'.*'high'"):
        get_shape("plus").keypoints("medium")
    for c in (0.0, -0.01, 0.5):
        with pytest.raises(ValueError, match="clearance must be in"):
            get_shape("plus").hole_pieces(c, 0.3)
    with pytest.raises(ValueError, match="half_size must exceed"):
        get_shape("plus").hole_pieces(0.005, 0.1)
    for name in ("a-shape", "e-shape"):
        with pytest.raises(ValueError, match="star-shaped.*triangle"):
            get_shape(name).hole_pieces(0.005, 0.3)


# --------------------------------------------------------------------------- keypoints
@pytest.mark.parametrize("name", SHAPES)
def test_node_counts_match_paper(name):
    shape = get_shape(name)
    for resolution, n in zip(RESOLUTIONS, PAPER_NODES[name], strict=True):
        kp = shape.keypoints(resolution)
        assert kp.shape == (n, 3) and kp.dtype == np.float64
        assert shape.num_keypoints(resolution) == n
        assert len(np.unique(kp.round(9), axis=0)) == n, "duplicate keypoints"


@pytest.mark.parametrize("name", SHAPES)
def test_keypoints_lie_on_the_prism(name):
    shape = get_shape(name)
    t = shape.thickness
    for resolution in RESOLUTIONS:
        kp = shape.keypoints(resolution)
        assert np.all(np.abs(kp[:, 2]) <= t / 2 + 1e-12)
        d = dist_to(kp[:, :2], shape.outline)
        assert np.all(inside(kp[:, :2], shape.outline) | (d < 1e-12))
        if resolution == "high":
            on_face, on_wall = np.isclose(np.abs(kp[:, 2]), t / 2), d < 1e-12
            assert np.all(on_face | on_wall), "a high-res keypoint inside the solid, not on its surface"
    low = shape.keypoints("low")
    p = len(shape.outline)
    np.testing.assert_array_equal(low[:p, :2], shape.outline)
    np.testing.assert_array_equal(low[p : 2 * p, :2], shape.outline)
    assert np.all(low[:p, 2] == -t / 2) and np.all(low[p : 2 * p, 2] == t / 2)
    np.testing.assert_array_equal(low[2 * p :], np.zeros((PAPER_NODES[name][0] - 2 * p, 3)))


@pytest.mark.parametrize("name", SHAPES)
def test_high_res_is_a_well_spread_surface_mesh(name):
    shape = get_shape(name)
    t = shape.thickness
    kp = shape.keypoints("high")
    top, bottom = np.isclose(kp[:, 2], t / 2), np.isclose(kp[:, 2], -t / 2)
    wall = ~(top | bottom)
    assert top.sum() > 0.3 * len(kp) and bottom.sum() > 0.3 * len(kp) and wall.sum() > 0.05 * len(kp)
    # every corner of both faces is a keypoint
    corners = shapes.extrude(shape.outline, t)
    assert np.sqrt(((corners[:, None] - kp[None]) ** 2).sum(-1)).min(1).max() < 1e-12
    # well spread: nearest-neighbour distances within a factor of 2.5 of each other
    d = np.sqrt(((kp[:, None] - kp[None]) ** 2).sum(-1))
    np.fill_diagonal(d, np.inf)
    nn = d.min(1)
    assert nn.max() < 2.5 * nn.min()
    # covers the faces: every point of the top face within 1.5 lattice spacings of a keypoint
    lo, hi = shape.outline.min(0), shape.outline.max(0)
    probe = RNG.uniform(lo, hi, size=(2000, 2))
    probe = probe[inside(probe, shape.outline)]
    probe3 = np.hstack([probe, np.full((len(probe), 1), t / 2)])
    assert np.sqrt(((probe3[:, None] - kp[None]) ** 2).sum(-1)).min(1).max() < 1.5 * np.median(nn)


def test_keypoints_are_deterministic_and_copies():
    first = {(n, r): get_shape(n).keypoints(r) for n in SHAPES for r in RESOLUTIONS}
    shapes._keypoints.cache_clear()
    shapes._shape.cache_clear()
    for (n, r), kp in first.items():
        np.testing.assert_array_equal(get_shape(n).keypoints(r), kp)
    kp = get_shape("plus").keypoints("high")
    kp[:] = 1.0
    assert not np.any(get_shape("plus").keypoints("high") == 1.0)


# --------------------------------------------------------------------------- outlines
@pytest.mark.parametrize("name", SHAPES)
def test_outline_is_simple_ccw_centred_and_sized(name):
    shape = get_shape(name)
    o = shape.outline
    area, centroid = fan_area_centroid(o)
    assert area > 0, "outline must be counter-clockwise"
    assert np.isclose(shape.area, area, rtol=1e-12)
    assert np.abs(centroid).max() < 1e-12, "body origin must be the area centroid"
    n = len(o)
    for i, j in itertools.combinations(range(n), 2):
        if j == i + 1 or (i == 0 and j == n - 1):
            continue
        assert not segments_intersect(o[i], o[(i + 1) % n], o[j], o[(j + 1) % n]), f"edges {i}, {j} cross"
    assert shape.thickness == 0.04
    assert 0.20 <= np.ptp(o, axis=0).max() <= 0.26
    assert 0.11 <= shape.radius <= 0.17
    # reach along the body axes: the segments from the centre to 0.07 m lie inside the outline
    # (the A's notch under the crossbar is nearer; the A is not used by the insertion tasks)
    s = np.linspace(0, 1, 200)[:, None]
    for axis in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        reach = 0.02 if (name, axis) == ("a-shape", (0, -1)) else 0.07
        assert np.all(inside(reach * s * np.array(axis), o)), (name, axis)


# --------------------------------------------------------------------------- convex pieces
@pytest.mark.parametrize("name", SHAPES)
def test_pieces_are_convex_and_tile_the_outline(name):
    shape = get_shape(name)
    assert 1 <= len(shape.pieces) <= 6
    for p in shape.pieces:
        assert strictly_convex_ccw(p)
        assert min_width(p) > 0.02, "sliver piece"
    assert np.isclose(sum(fan_area_centroid(p)[0] for p in shape.pieces), shape.area, rtol=1e-12)
    lo, hi = shape.outline.min(0), shape.outline.max(0)
    pts = RNG.uniform(lo - 0.01, hi + 0.01, size=(20000, 2))
    count = sum(inside(pts, p).astype(int) for p in shape.pieces)
    np.testing.assert_array_equal(count, inside(pts, shape.outline).astype(int))


# --------------------------------------------------------------------------- insertion plates
@pytest.mark.parametrize("name", INSERTION_SHAPES)
@pytest.mark.parametrize("clearance", [0.002, shapes.MAX_CLEARANCE])
def test_hole_pieces_tile_the_plate_minus_the_dilated_outline(name, clearance):
    shape = get_shape(name)
    half = 0.25
    pieces = shape.hole_pieces(clearance, half)
    hole = shape.hole_outline(clearance)
    for p in pieces:
        assert strictly_convex_ccw(p)
        assert min_width(p) > 0.02, "sliver piece"
        assert np.all(np.abs(p) <= half + 1e-12)
    hole_area, _ = fan_area_centroid(hole)
    assert np.isclose(sum(fan_area_centroid(p)[0] for p in pieces), (2 * half) ** 2 - hole_area, rtol=1e-12)
    pts = RNG.uniform(-half, half, size=(20000, 2))
    count = sum(inside(pts, p).astype(int) for p in pieces)
    assert count.max() == 1, "pieces overlap"
    np.testing.assert_array_equal(count, (~inside(pts, hole)).astype(int))
    # no plate material within `clearance` of the object: covered points and piece corners
    d_covered = dist_to(np.concatenate([pts[count == 1], *pieces]), shape.outline)
    assert d_covered.min() >= clearance - 1e-12
    # the cut-out is the mitred offset: each corner lies `clearance` from the object at a concave
    # corner and clearance / cos(turn / 2) beyond a convex corner that turns by `turn`
    o = shape.outline
    d_in, d_out = o - np.roll(o, 1, axis=0), np.roll(o, -1, axis=0) - o
    cos_turn = (d_in * d_out).sum(1) / np.linalg.norm(d_in, axis=1) / np.linalg.norm(d_out, axis=1)
    convex = d_in[:, 0] * d_out[:, 1] - d_in[:, 1] * d_out[:, 0] > 0
    expected = np.where(convex, clearance / np.cos(np.arccos(np.clip(cos_turn, -1, 1)) / 2), clearance)
    np.testing.assert_allclose(dist_to(hole, o), expected, rtol=1e-9)
    # and the true dilation (points within `clearance` of the outline) is inside the cut-out
    near = pts[dist_to(pts, shape.outline) < clearance]
    assert np.all(inside(near, hole))


# --------------------------------------------------------------------------- in MuJoCo
def _drop_scene(name: str, yaw: float, clearance: float) -> str:
    """A free object above its plate (top at z = 0.04) on a floor (z = 0), yawed by `yaw` (rad)."""
    shape = get_shape(name)
    t = shape.thickness

    def verts(poly, z0, z1):
        return " ".join(f"{v:.9g}" for v in (shapes.extrude(poly, z1 - z0) + [0, 0, (z0 + z1) / 2]).ravel())

    assets = [f'<mesh name="o{k}" vertex="{verts(p, -t / 2, t / 2)}"/>' for k, p in enumerate(shape.pieces)]
    plate = shape.hole_pieces(clearance, 0.25)
    assets += [f'<mesh name="h{k}" vertex="{verts(p, 0.0, t)}"/>' for k, p in enumerate(plate)]
    obj = "".join(f'<geom type="mesh" mesh="o{k}" density="500"/>' for k in range(len(shape.pieces)))
    holes = "".join(f'<geom type="mesh" mesh="h{k}"/>' for k in range(len(plate)))
    return f"""<mujoco><compiler angle="radian"/><option timestep="0.002"/>
      <asset>{''.join(assets)}</asset><worldbody><geom type="plane" size="1 1 0.1"/>{holes}
      <body pos="0 0 {2 * t:.6g}" euler="0 0 {yaw:.6g}"><freejoint/>{obj}</body>
    </worldbody></mujoco>"""


@pytest.mark.parametrize("name", INSERTION_SHAPES)
def test_object_drops_through_its_hole_only_when_aligned(name):
    mujoco = pytest.importorskip("mujoco")
    shape = get_shape(name)
    rest = {}
    for yaw in (0.0, 0.5):
        model = mujoco.MjModel.from_xml_string(_drop_scene(name, yaw, clearance=0.004))
        data = mujoco.MjData(model)
        # MuJoCo's mass of the object's convex meshes: density x area x thickness if the pieces tile
        assert np.isclose(model.body_mass[1], 500 * shape.area * shape.thickness, rtol=1e-6)
        for _ in range(400):
            mujoco.mj_step(model, data)
        rest[yaw] = data.qpos[2]
    t = shape.thickness
    assert abs(rest[0.0] - t / 2) < 2e-3, "aligned object must fall through the cut-out onto the floor"
    assert abs(rest[0.5] - 3 * t / 2) < 2e-3, "misaligned object must rest on the plate"
