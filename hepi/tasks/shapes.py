"""The ten rigid shapes of the benchmark: outlines, convex pieces, keypoints, insertion holes.

Every shape is a flat prism: a simple counter-clockwise 2D outline (metres, body frame, the
origin at the outline's area centroid) extruded over z in [-thickness/2, thickness/2].

* ``pieces``: convex polygons whose union is the outline, for MuJoCo contact (MuJoCo collides
  each mesh by its convex hull). Built by a slab (trapezoid) decomposition followed by greedy
  merging of pairs whose union is convex.
* ``keypoints("low")``: the outline's corners on the top and bottom faces, plus the body centre
  (0, 0, 0) where the paper's node count is odd (A-shape, heart).
* ``keypoints("high")``: points of a fine surface mesh - a hexagonal lattice on both faces, the
  outline sampled at the lattice spacing on the faces and on layers of the side wall - trimmed
  to the paper's exact count by farthest-point sampling seeded with the corners.
* ``hole_pieces(clearance, half_size)``: convex polygons tiling the square plate minus the outline
  offset outward by ``clearance`` (mitred corners, so the gap is at least ``clearance``
  everywhere): the fixed body with the shape-matched cut-out of the insertion tasks. The plate
  is cut along rays from the centroid through the cut-out's convex corners, which needs an
  outline that is star-shaped about its centroid (all INSERTION_SHAPES; not the A and E).

All results are deterministic and cached.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

SHAPES: tuple[str, ...] = (
    "triangle", "heart", "diamond", "pentagon", "hexagon", "plus", "star", "a-shape", "t-shape", "e-shape",
)
INSERTION_SHAPES: tuple[str, ...] = tuple(s for s in SHAPES if s not in ("a-shape", "e-shape"))
RESOLUTIONS: tuple[str, ...] = ("low", "high")

THICKNESS = 0.04  # m, prism height
# Node counts of the paper's table (appendix, "Number of nodes for different geometrical shapes").
NUM_KEYPOINTS: dict[str, dict[str, int]] = {
    "triangle": {"low": 6, "high": 1128},
    "heart": {"low": 25, "high": 1170},
    "diamond": {"low": 8, "high": 736},
    "pentagon": {"low": 10, "high": 1032},
    "hexagon": {"low": 12, "high": 1120},
    "plus": {"low": 24, "high": 1224},
    "star": {"low": 20, "high": 1068},
    "a-shape": {"low": 23, "high": 1660},
    "t-shape": {"low": 16, "high": 1152},
    "e-shape": {"low": 24, "high": 1972},
}
MAX_CLEARANCE = 0.02  # m, largest insertion clearance hole_pieces accepts
_EPS = 1e-12


# --------------------------------------------------------------------------- polygon basics
def polygon_area(poly: np.ndarray) -> float:
    """Signed area (m^2) of a polygon [P, 2]; positive when counter-clockwise."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def polygon_centroid(poly: np.ndarray) -> np.ndarray:
    """Area centroid [2] of a simple polygon [P, 2]."""
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    a = cross.sum() / 2
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6 * a)


def points_in_polygon(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd test: bool [M] for points [M, 2] strictly inside polygon [P, 2] (boundary: either)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    px, py = points[:, None, 0], points[:, None, 1]
    straddle = (a[None, :, 1] > py) != (b[None, :, 1] > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = a[None, :, 0] + (py - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / (
            b[None, :, 1] - a[None, :, 1]
        )
    return (np.sum(straddle & (px < x_cross), axis=1) % 2) == 1


def distance_to_boundary(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance [M] (m) from points [M, 2] to the nearest edge of polygon [P, 2]."""
    a, b = poly[None], np.roll(poly, -1, axis=0)[None]
    ab = b - a
    t = np.clip(np.sum((points[:, None] - a) * ab, -1) / np.sum(ab * ab, -1), 0.0, 1.0)
    return np.linalg.norm(points[:, None] - (a + t[..., None] * ab), axis=-1).min(axis=1)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull [H, 2] of points [M, 2], collinear points dropped."""
    pts = sorted({(float(x), float(y)) for x, y in points})

    def turn(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def chain(seq):
        out: list[tuple[float, float]] = []
        for p in seq:
            while len(out) >= 2 and turn(out[-2], out[-1], p) <= _EPS * 1e-3:
                out.pop()
            out.append(p)
        return out

    lower, upper = chain(pts), chain(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def extrude(poly: np.ndarray, thickness: float) -> np.ndarray:
    """Prism vertices [2P, 3] of polygon [P, 2]: the bottom face (z = -t/2), then the top (z = +t/2)."""
    z = np.full((len(poly), 1), thickness / 2)
    return np.concatenate([np.hstack([poly, -z]), np.hstack([poly, z])])


# --------------------------------------------------------------------------- convex decomposition
def _trapezoids(poly: np.ndarray) -> list[np.ndarray]:
    """Slab decomposition of simple polygon `poly` [P, 2] into CCW trapezoids [4, 2]: a horizontal
    cut through every vertex; in each slab the edges crossing it bound the inside intervals."""
    a, b = poly, np.roll(poly, -1, axis=0)
    levels = np.unique(a[:, 1])
    out = []
    for y0, y1 in zip(levels[:-1], levels[1:], strict=True):
        ym = 0.5 * (y0 + y1)
        lo, hi = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
        e = (lo < ym) & (hi > ym)
        ea, eb = a[e], b[e]

        def x_at(y, ea=ea, eb=eb):
            return ea[:, 0] + (y - ea[:, 1]) * (eb[:, 0] - ea[:, 0]) / (eb[:, 1] - ea[:, 1])

        order = np.argsort(x_at(ym))
        x0, x1 = x_at(y0)[order], x_at(y1)[order]
        for k in range(0, len(order) - 1, 2):
            # a corner may repeat where the trapezoid is a triangle; convex_hull drops it later
            out.append(np.array([(x0[k], y0), (x0[k + 1], y0), (x1[k + 1], y1), (x1[k], y1)]))
    return out


def _merge_convex(pieces: list[np.ndarray]) -> list[np.ndarray]:
    """Greedily merge pairs of convex pieces whose union is convex (hull area == sum of areas),
    the pair with the largest merged area first."""
    live = {k: convex_hull(p) for k, p in enumerate(pieces)}
    area = {k: polygon_area(p) for k, p in live.items()}

    def merged(i: int, j: int) -> np.ndarray | None:
        lo = np.maximum(live[i].min(0), live[j].min(0))
        hi = np.minimum(live[i].max(0), live[j].max(0))
        if np.any(lo > hi + 1e-9):
            return None
        hull = convex_hull(np.concatenate([live[i], live[j]]))
        return hull if polygon_area(hull) <= (area[i] + area[j]) * (1 + 1e-9) else None

    cand = {(i, j): h for i in live for j in live if i < j and (h := merged(i, j)) is not None}
    nxt = len(pieces)
    while cand:
        i, j = max(cand, key=lambda ij: (area[ij[0]] + area[ij[1]], -ij[0], -ij[1]))
        live[nxt], area[nxt] = cand[(i, j)], area[i] + area[j]
        for k in (i, j):
            del live[k], area[k]
        cand = {ij: h for ij, h in cand.items() if i not in ij and j not in ij}
        cand.update({(k, nxt): h for k in live if k != nxt and (h := merged(k, nxt)) is not None})
        nxt += 1
    return list(live.values())


def convex_decomposition(poly: np.ndarray) -> tuple[np.ndarray, ...]:
    """Convex CCW pieces [Q_i, 2] tiling simple polygon `poly` [P, 2].

    Horizontal and vertical slab decompositions are both merged; the one with fewer pieces wins.
    """
    best = None
    for swap in (False, True):
        perm = [1, 0] if swap else [0, 1]
        pieces = _merge_convex(_trapezoids(poly[:, perm]))
        pieces = [p[::-1][:, perm] if swap else p for p in pieces]  # a swap mirrors: restore CCW
        if best is None or len(pieces) < len(best):
            best = pieces
    return tuple(_canonical(p) for p in best)


def _canonical(poly: np.ndarray) -> np.ndarray:
    """The same CCW polygon starting at its lowest-then-leftmost vertex (a deterministic order)."""
    poly = poly if polygon_area(poly) > 0 else poly[::-1]
    start = int(np.lexsort((poly[:, 0], poly[:, 1]))[0])
    return _frozen(np.roll(poly, -start, axis=0))


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.setflags(write=False)
    return a


# --------------------------------------------------------------------------- dilation and plate
def _turns(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per vertex of CCW `poly` [P, 2]: the turn angle [P] (rad, > 0 at convex corners) and the
    angle [P] of the incoming edge's outward normal."""
    d_in = poly - np.roll(poly, 1, axis=0)
    d_out = np.roll(poly, -1, axis=0) - poly
    turn = np.arctan2(d_in[:, 0] * d_out[:, 1] - d_in[:, 1] * d_out[:, 0], np.sum(d_in * d_out, axis=1))
    return turn, np.arctan2(-d_in[:, 0], d_in[:, 1])


def dilate(poly: np.ndarray, clearance: float) -> np.ndarray:
    """Mitred offset [P, 2] of CCW `poly` [P, 2]: every edge moved out by `clearance` (m).

    It contains the Minkowski sum of the polygon and a disk of radius `clearance`; the gap is
    exactly `clearance` along the edges and at concave corners, clearance / cos(turn / 2) at a
    convex corner that turns by `turn`.
    """
    turn, normal = _turns(poly)
    ang = normal + turn / 2
    return poly + (clearance / np.cos(turn / 2))[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)


def is_star_shaped(poly: np.ndarray) -> bool:
    """True if every edge of CCW `poly` [P, 2] turns strictly counter-clockwise about the origin
    (the whole polygon is visible from the origin, each boundary ray crossing it once)."""
    nxt = np.roll(poly, -1, axis=0)
    return bool(np.all(poly[:, 0] * nxt[:, 1] - poly[:, 1] * nxt[:, 0] > _EPS))


def plate_sectors(hole: np.ndarray, half_size: float) -> tuple[np.ndarray, ...]:
    """Convex CCW pieces tiling the square [-half_size, half_size]^2 minus `hole` [P, 2].

    `hole` must be CCW, star-shaped about the origin (see `is_star_shaped`) and inside the square.
    The square is cut along the rays from the origin through the hole's convex corners: each
    piece spans two consecutive such rays, its inner side the (concave-from-outside) hole chain.
    """
    convex = np.flatnonzero(_turns(hole)[0] > 0)
    hits = hole * (half_size / np.abs(hole).max(axis=1))[:, None]
    corners = half_size * np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    corner_ang = np.arctan2(corners[:, 1], corners[:, 0])
    hole_ang = np.arctan2(hole[:, 1], hole[:, 0])
    pieces = []
    for i, j in zip(convex, np.roll(convex, -1), strict=True):
        span = (hole_ang[j] - hole_ang[i]) % (2 * np.pi)
        rel = (corner_ang - hole_ang[i]) % (2 * np.pi)
        inside = np.flatnonzero((rel > 0) & (rel < span))
        chain = hole[(np.arange(j, j - (j - i) % len(hole) - 1, -1)) % len(hole)]  # v_j back to v_i
        outer = corners[inside[np.argsort(rel[inside])]]
        ring = np.concatenate([hits[i : i + 1], outer, hits[j : j + 1], chain])
        hull = convex_hull(ring)
        if not math.isclose(polygon_area(hull), polygon_area(ring), rel_tol=1e-9):
            raise ValueError("plate_sectors: a sector is not convex; is the hole star-shaped about (0, 0)?")
        pieces.append(_canonical(hull))
    return tuple(pieces)


# --------------------------------------------------------------------------- outlines
def _regular(n: int, radius: float, start_deg: float) -> np.ndarray:
    ang = np.deg2rad(start_deg) + 2 * np.pi * np.arange(n) / n
    return radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)


def _star(points: int, r_out: float, r_in: float) -> np.ndarray:
    ang = np.pi / 2 + np.pi * np.arange(2 * points) / points
    r = np.where(np.arange(2 * points) % 2 == 0, r_out, r_in)
    return np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)


def _heart(lobe_r: float, lobe_dx: float, tip_y: float, arc_points: int) -> np.ndarray:
    """Two circular lobes (centres (+-lobe_dx, 0)) joined at a cusp, tangent lines to a tip at (0, tip_y)."""
    # angle (from the right lobe's centre) of the point where the line from the tip is tangent
    c = np.array([lobe_dx, 0.0])
    to_tip = np.array([0.0, tip_y]) - c
    dist = np.linalg.norm(to_tip)
    tangent = math.atan2(to_tip[1], to_tip[0]) + math.acos(lobe_r / dist)
    cusp = math.pi - math.acos(lobe_dx / lobe_r)  # angle of the cusp (0, sqrt(r^2 - dx^2))
    ang = tangent + (cusp - tangent) * np.arange(arc_points) / arc_points
    right = c + lobe_r * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    cusp_pt = np.array([[0.0, math.sqrt(lobe_r**2 - lobe_dx**2)]])
    left = right[::-1] * np.array([-1.0, 1.0])
    return np.concatenate([[[0.0, tip_y]], right, cusp_pt, left])


def _rects_union_outline(name: str) -> np.ndarray:
    """Block-letter outlines (CCW, before centring)."""
    if name == "plus":
        a, b = 0.04, 0.12  # arm half-width, arm reach
        return np.array([[a, -b], [a, -a], [b, -a], [b, a], [a, a], [a, b], [-a, b], [-a, a],
                         [-b, a], [-b, -a], [-a, -a], [-a, -b]])
    if name == "t-shape":
        w, bar, stem, h = 0.24, 0.09, 0.07, 0.24  # bar width, bar height, stem width, total height
        return np.array([[stem / 2, 0], [stem / 2, h - bar], [w / 2, h - bar], [w / 2, h], [-w / 2, h],
                         [-w / 2, h - bar], [-stem / 2, h - bar], [-stem / 2, 0]])
    if name == "e-shape":
        h, spine, arm, mid, t = 0.24, 0.10, 0.10, 0.085, 0.05  # height, spine width, arm/mid reach, bar
        return np.array([[0, 0], [spine + arm, 0], [spine + arm, t], [spine, t], [spine, (h - t) / 2],
                         [spine + mid, (h - t) / 2], [spine + mid, (h + t) / 2], [spine, (h + t) / 2],
                         [spine, h - t], [spine + arm, h - t], [spine + arm, h], [0, h]])
    if name == "a-shape":
        # solid block A (no counter hole): flat-footed legs, a notch under the crossbar, a blunt apex
        return np.array([[-0.12, -0.12], [-0.05, -0.12], [-0.02, -0.04], [0.02, -0.04], [0.05, -0.12],
                         [0.12, -0.12], [0.12, -0.10], [0.025, 0.115], [0.0, 0.125], [-0.025, 0.115],
                         [-0.12, -0.10]])
    raise AssertionError(name)


def _raw_outline(name: str) -> np.ndarray:
    if name == "triangle":
        return _regular(3, 0.145, 90.0)
    if name == "diamond":
        return np.array([[0.0, -0.13], [0.1, 0.0], [0.0, 0.13], [-0.1, 0.0]])
    if name == "pentagon":
        return _regular(5, 0.125, 90.0)
    if name == "hexagon":
        return _regular(6, 0.12, 0.0)
    if name == "star":
        return _star(5, 0.135, 0.072)
    if name == "heart":
        return _heart(lobe_r=0.068, lobe_dx=0.048, tip_y=-0.17, arc_points=5)
    return _rects_union_outline(name)


# --------------------------------------------------------------------------- keypoints
def _ring(poly: np.ndarray, spacing: float) -> np.ndarray:
    """Points [R, 2] along the closed outline, every corner included, gaps at most `spacing`."""
    b = np.roll(poly, -1, axis=0)
    n = np.maximum(1, np.ceil(np.linalg.norm(b - poly, axis=1) / spacing - 1e-9)).astype(int)
    seg = np.repeat(np.arange(len(poly)), n)
    t = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    return poly[seg] + t[:, None] * (b - poly)[seg]


def _lattice(poly: np.ndarray, spacing: float) -> np.ndarray:
    """Hexagonal lattice points [L, 2] inside `poly`, at least spacing/2 from its boundary."""
    lo, hi = poly.min(0), poly.max(0)
    dy = spacing * math.sqrt(3) / 2
    rows = np.arange(math.floor(lo[1] / dy), math.ceil(hi[1] / dy) + 1)
    cols = np.arange(math.floor(lo[0] / spacing) - 1, math.ceil(hi[0] / spacing) + 2)
    r, c = np.meshgrid(rows, cols, indexing="ij")
    pts = np.stack([(c + 0.5 * (r % 2)) * spacing, r * dy], axis=-1).reshape(-1, 2)
    keep = points_in_polygon(pts, poly) & (distance_to_boundary(pts, poly) >= 0.5 * spacing)
    return pts[keep]


def _surface_points(poly: np.ndarray, thickness: float, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """A fine surface point set [M, 3] (rings on every side-wall layer, then both faces' lattices)
    and the indices [2P] of the outline's corners on the bottom and top faces."""
    ring = _ring(poly, spacing)
    layers = max(1, round(thickness / spacing))
    z = np.linspace(-thickness / 2, thickness / 2, layers + 1)
    face = _lattice(poly, spacing)
    walls = np.concatenate([np.hstack([ring, np.full((len(ring), 1), zi)]) for zi in z])
    faces = [np.hstack([face, np.full((len(face), 1), zi)]) for zi in (-thickness / 2, thickness / 2)]
    corners = np.flatnonzero(np.all(ring[:, None] == poly[None], axis=-1).any(axis=1))
    return np.concatenate([walls, *faces]), np.concatenate([corners, corners + layers * len(ring)])


def _farthest_point_subset(points: np.ndarray, seeds: np.ndarray, n: int) -> np.ndarray:
    """Sorted indices [n] of a farthest-point sample of `points` [M, 3] that contains index set `seeds`."""
    chosen = np.zeros(len(points), dtype=bool)
    chosen[seeds] = True
    d = np.min(np.linalg.norm(points[:, None] - points[seeds][None], axis=-1), axis=1)
    for _ in range(n - len(seeds)):
        i = int(np.argmax(np.where(chosen, -1.0, d)))
        chosen[i] = True
        d = np.minimum(d, np.linalg.norm(points - points[i], axis=1))
    return np.flatnonzero(chosen)


def _high_res(poly: np.ndarray, thickness: float, n: int) -> np.ndarray:
    """Exactly `n` well-spread surface points [n, 3] of the prism: the finest lattice spacing that
    gives at least `n` points, trimmed by farthest-point sampling seeded with the corners."""
    perimeter = float(np.sum(np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1)))
    surface = 2 * polygon_area(poly) + perimeter * thickness
    spacing = math.sqrt(surface / n) * 1.2  # start coarse, refine until there are enough points
    while len((found := _surface_points(poly, thickness, spacing))[0]) < n:
        spacing *= 0.995
    pts, seeds = found
    return pts[_farthest_point_subset(pts, seeds, n)]


# --------------------------------------------------------------------------- the Shape type
@dataclass(frozen=True, eq=False)
class Shape:
    """A rigid flat shape (metres, body frame; origin = the outline's area centroid).

    name: one of SHAPES.
    outline: [P, 2] simple counter-clockwise polygon.
    pieces: convex CCW polygons [Q_i, 2] whose union is exactly the outline (for contact).
    thickness: prism height; the prism spans z in [-thickness/2, thickness/2].
    """

    name: str
    outline: np.ndarray
    pieces: tuple[np.ndarray, ...]
    thickness: float

    @property
    def area(self) -> float:
        """Outline area (m^2)."""
        return polygon_area(self.outline)

    @property
    def radius(self) -> float:
        """Largest distance (m) of the outline from the origin (the footprint's circumradius)."""
        return float(np.linalg.norm(self.outline, axis=1).max())

    @property
    def volume(self) -> float:
        """Prism volume (m^3)."""
        return self.area * self.thickness

    def num_keypoints(self, resolution: str = "low") -> int:
        """The paper's node count for this shape at `resolution` ("low" or "high")."""
        return NUM_KEYPOINTS[self.name][_check_resolution(resolution)]

    def keypoints(self, resolution: str = "low") -> np.ndarray:
        """Body-frame keypoints [N, 3] (m); N is the paper's node count for `resolution`.

        low: the outline's corners on the bottom face, then on the top face (and the body centre
        last where N is odd). high: a well-spread fine surface point set (see the module doc).
        Returns a fresh writable copy of a cached array.
        """
        return _keypoints(self.name, _check_resolution(resolution)).copy()

    def hole_outline(self, clearance: float) -> np.ndarray:
        """The cut-out [P, 2]: the outline offset outward by `clearance` (m), mitred (see `dilate`)."""
        return _hole_outline(self.name, _check_clearance(clearance)).copy()

    def hole_pieces(self, clearance: float, half_size: float) -> tuple[np.ndarray, ...]:
        """Convex CCW polygons tiling the plate [-half_size, half_size]^2 minus `hole_outline(clearance)`."""
        clearance, half_size = _check_clearance(clearance), float(half_size)
        need = float(np.abs(_hole_outline(self.name, clearance)).max())
        if not half_size > need:
            raise ValueError(f"half_size must exceed {need:.4f} m for {self.name!r} (got {half_size})")
        return _hole_pieces(self.name, clearance, half_size)


def _check_resolution(resolution: str) -> str:
    if resolution not in RESOLUTIONS:
        raise ValueError(f"resolution must be one of {RESOLUTIONS}, got {resolution!r}")
    return resolution


def _check_clearance(clearance: float) -> float:
    clearance = float(clearance)
    if not 0.0 < clearance <= MAX_CLEARANCE:
        raise ValueError(f"clearance must be in (0, {MAX_CLEARANCE}] m, got {clearance}")
    return clearance


def get_shape(name: str) -> Shape:
    """The shape called `name` (one of SHAPES); cached."""
    if name not in SHAPES:
        raise ValueError(f"unknown shape {name!r}; shapes: {', '.join(SHAPES)}")
    return _shape(name)


@functools.cache
def _shape(name: str) -> Shape:
    raw = _raw_outline(name).astype(np.float64)
    if polygon_area(raw) < 0:
        raw = raw[::-1]
    outline = _frozen(raw - polygon_centroid(raw))
    return Shape(name, outline, convex_decomposition(outline), THICKNESS)


@functools.cache
def _keypoints(name: str, resolution: str) -> np.ndarray:
    shape = _shape(name)
    n = NUM_KEYPOINTS[name][resolution]
    if resolution == "high":
        return _frozen(_high_res(shape.outline, shape.thickness, n))
    corners = extrude(shape.outline, shape.thickness)
    extra = n - len(corners)
    if extra not in (0, 1):
        raise AssertionError(f"{name}: {len(shape.outline)} corners cannot give {n} low-res keypoints")
    return _frozen(np.concatenate([corners, np.zeros((extra, 3))]))


@functools.cache
def _hole_outline(name: str, clearance: float) -> np.ndarray:
    return _frozen(dilate(_shape(name).outline, clearance))


@functools.cache
def _hole_pieces(name: str, clearance: float, half_size: float) -> tuple[np.ndarray, ...]:
    hole = _hole_outline(name, clearance)
    if not is_star_shaped(hole):
        raise ValueError(
            f"hole_pieces needs an outline star-shaped about its centroid; {name!r} is not "
            f"(shapes with holes: {', '.join(INSERTION_SHAPES)})"
        )
    return plate_sectors(hole, half_size)
