"""Boundary particles fitted to each solid's own surfaces (body-fitted wall layers).

Each solid gets its own particles, placed from its wetted surfaces rather than snapped to the
fluid's lattice: layer k (k = 0 .. L-1, L = ceil(2h/dp)) lies (k + 1/2) dp inside the surface, so
the boundary interface of mDBC (dp/2 beyond the outer layer) is the surface of the solid as the
case gives it, whatever dp is.

- Boxes and tanks: a lattice per solid whose coordinates along each axis are anchored at the
  solid's wetted face planes on that axis, ``c -+ (i + 1/2) dp`` from each plane ``c`` (into the
  solid for its own layers, along it for the walls that meet it). Where the sequences of two
  planes meet (a box or tank whose size is not a multiple of dp) the coordinate nearer its own
  plane wins, so every face keeps its outer layer at dp/2. An axis with no wetted plane takes the
  fluid's lattice.
- 2D polygons: for each edge, rows parallel to it at depths (k + 1/2) dp, spaced dp along it
  from the edge's first vertex.

Of these, the points inside the solid within L dp of its wetted surface are kept. Where rows of
two faces overlap (near a convex corner, or across a box thinner than two wall thicknesses), a
point closer than dp/2 to another nearer the surface is dropped.
"""

from __future__ import annotations

import bisect
import math

import numpy as np
from scipy.spatial import cKDTree

from engine.case import Case, MeshShape, PolygonShape, TankShape, tank_outer_bounds
from engine.geometry.facets import Facets, surface_distance
from engine.geometry.lattice import lattice_axis, lattice_origin, product_slabs
from engine.geometry.regions import TOL, Region, covered, shape_polygon_2d

_MERGE = 0.5 * (1 + 1e-3)   # points closer than this many dp are one point


def _own(facets: Facets, k: int) -> Facets:
    return facets.select(facets.solid == k, solid=k)


def _merge_1d(candidates: list[tuple[float, float]], dp: float) -> np.ndarray:
    """Coordinates from ``(value, distance to its plane)`` pairs, nearer-plane ones first, none
    closer than dp/2 to one kept before it."""
    kept: list[float] = []           # sorted
    for value, _ in sorted(candidates, key=lambda c: c[1]):
        i = bisect.bisect_left(kept, value)
        if all(abs(value - kept[j]) >= _MERGE * dp for j in (i - 1, i) if 0 <= j < len(kept)):
            kept.insert(i, value)
    return np.array(kept)


def anchored_axis(planes, lo: float, hi: float, dp: float, origin: float) -> np.ndarray:
    """Coordinates in [lo, hi] along one axis, anchored at the face planes ``planes``: from
    each plane ``c`` the sequence ``c -+ (i + 1/2) dp`` up to dp/2 past the midpoints with its
    neighbouring planes, merged with the nearer-plane coordinate winning."""
    if not planes:
        return lattice_axis(origin, lo, hi, dp)
    planes = sorted(planes)
    tol = TOL * dp
    candidates = []
    for j, c in enumerate(planes):
        down = 0.5 * (c + planes[j - 1]) - 0.5 * dp if j > 0 else lo
        up = 0.5 * (c + planes[j + 1]) + 0.5 * dp if j + 1 < len(planes) else hi
        down, up = max(down, lo), min(up, hi)
        n_down = math.floor((c - down) / dp - 0.5 + TOL)
        n_up = math.floor((up - c) / dp - 0.5 + TOL)
        candidates += [(c - (i + 0.5) * dp, (i + 0.5) * dp) for i in range(n_down + 1)]
        candidates += [(c + (i + 0.5) * dp, (i + 0.5) * dp) for i in range(n_up + 1)]
    return _merge_1d([(v, d) for v, d in candidates if lo - tol <= v <= hi + tol], dp)


def _face_planes(facets: Facets, dim: int) -> list[list[float]]:
    """Per axis, the distinct planes of the axis-aligned facets (rows and mesh triangles)."""
    a = np.concatenate([facets.a] + [m.vertices[m.faces[:, 0]] for _, m in facets.meshes])
    n = np.concatenate([facets.normal] + [m.normals for _, m in facets.meshes])
    planes: list[list[float]] = []
    for axis in range(dim):
        on = np.abs(np.abs(n[:, axis]) - 1.0) < 1e-12
        values = np.unique(a[on, axis])
        # one plane per cluster closer than 1e-12 (the same face, rounded differently)
        planes.append([float(v) for i, v in enumerate(values)
                       if i == 0 or v - values[i - 1] >= 1e-12])
    return planes


def _box_points(case: Case, shape, own: list[Region], facets: Facets):
    dim, dp = case.dimension, case.dp
    thickness = case.boundary_layers * dp
    if isinstance(shape, TankShape):
        lo, hi = tank_outer_bounds(shape, thickness, dim)
    elif isinstance(shape, MeshShape):
        lo, hi = own[0].lo, own[0].hi
    else:
        lo, hi = list(shape.min), list(shape.max)
    origin = lattice_origin(case)
    planes = _face_planes(facets, dim)
    axes = [anchored_axis(planes[d], lo[d], hi[d], dp, origin[d]) for d in range(dim)]
    for pts in product_slabs(axes):
        yield pts[_in_wall(case, pts, own, facets)]


def _polygon_points(case: Case, shape: PolygonShape, own: list[Region], facets: Facets):
    dp, layers = case.dp, case.boundary_layers
    ring = np.array(shape_polygon_2d(shape).exterior.coords)[:-1]
    for i in range(len(ring)):
        # Every edge, wetted or not: where a wetted edge meets one covered by another solid at
        # an acute angle, the covered edge's rows fill the corner that the wetted edge's rows,
        # parallel to it, cannot reach.
        a, b = ring[i], ring[(i + 1) % len(ring)]
        length = float(np.hypot(*(b - a)))
        u = (b - a) / length
        n = np.array([u[1], -u[0]])           # outward (the ring is counter-clockwise)
        m = np.arange(-layers, math.ceil(length / dp) + layers)
        k = np.arange(layers)
        t, d = np.meshgrid((m + 0.5) * dp, (k + 0.5) * dp, indexing="ij")
        pts = a + t.reshape(-1, 1) * u - d.reshape(-1, 1) * n
        yield pts[_in_wall(case, pts, own, facets)]


def _in_wall(case: Case, pts, own: list[Region], facets: Facets) -> np.ndarray:
    """Points inside the solid within its wall thickness of its wetted surface."""
    dp = case.dp
    inside = covered(own, pts, TOL * dp)
    idx = np.nonzero(inside)[0]
    if len(idx):
        wall = case.boundary_layers * dp + TOL * dp
        near = surface_distance(facets, pts[idx], wall) <= wall
        inside[idx[~near]] = False
    return inside


def solid_points(case: Case, k: int, regions: list[Region], facets: Facets):
    """Candidate boundary points of solid ``k``, in chunks."""
    shape = case.geometry.solids[k]
    own_regions = [r for r in regions if r.solid == k]
    own_facets = _own(facets, k)
    if len(own_facets) == 0:
        return iter(())
    if isinstance(shape, PolygonShape):
        return _polygon_points(case, shape, own_regions, own_facets)
    return _box_points(case, shape, own_regions, own_facets)


def merge_close(points: np.ndarray, priority: np.ndarray, dp: float) -> np.ndarray:
    """Indices of the points kept when those closer than dp/2 to a point of lower ``priority``
    (kept before it) are dropped; in ascending index order."""
    n = len(points)
    if n == 0:
        return np.zeros(0, int)
    pairs = cKDTree(points).query_pairs(_MERGE * dp, output_type="ndarray")
    if len(pairs) == 0:
        return np.arange(n)
    order = np.lexsort((np.arange(n), priority))
    rank = np.empty(n, int)
    rank[order] = np.arange(n)
    first = np.where(rank[pairs[:, 0]] < rank[pairs[:, 1]], pairs[:, 0], pairs[:, 1])
    second = pairs[:, 0] + pairs[:, 1] - first
    by_first = np.argsort(rank[first], kind="stable")
    dropped = np.zeros(n, bool)
    for f, s in zip(first[by_first], second[by_first]):
        if not dropped[f]:
            dropped[s] = True
    return np.nonzero(~dropped)[0]


def boundary_points(case: Case, regions: list[Region], facets: Facets):
    """All boundary points ``(n, dim)`` and the index of the solid of each."""
    dim = case.dimension
    pts, owner = [], []
    for k in range(len(case.geometry.solids)):
        for chunk in solid_points(case, k, regions, facets):
            pts.append(chunk)
            owner.append(np.full(len(chunk), k, np.int64))
    if not pts:
        return np.zeros((0, dim)), np.zeros(0, np.int64)
    pts, owner = np.concatenate(pts), np.concatenate(owner)
    keep = merge_close(pts, surface_distance(facets, pts, (case.boundary_layers + 1) * case.dp),
                       case.dp)
    return pts[keep], owner[keep]
