"""Wetted facets: the parts of the solids' surfaces that face fluid (the boundary interface).

Analytic shapes give rows: segments in 2D, axis-aligned rectangles in 3D. A mesh gives rows too
for each of its planes whose triangles tile an axis-aligned rectangle (a box exported as STL is
then the same surface as a ``box``), and triangles for the rest, searched by an AABB tree.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import LineString, box as shapely_box

from engine.case import TANK_FACES, Case, MeshShape, PolygonShape, TankShape
from engine.geometry.meshes import shape_mesh
from engine.geometry.regions import (TOL, Region, covered, shape_polygon_2d, solid_regions,
                                     tank_slabs)


@dataclass
class Facets:
    """Wetted facets: segments in 2D (``a``..``b``), axis-aligned rectangles in 3D (``lo``..``hi``).

    ``normal`` is the unit normal pointing into the fluid, ``offset`` the plane constant
    ``normal . x`` of the facet's line or plane. ``meshes`` holds the wetted triangles of mesh
    solids that are not rows, as ``(solid, SolidMesh)``.
    """
    dim: int
    a: np.ndarray
    b: np.ndarray
    normal: np.ndarray
    solid: np.ndarray
    meshes: list = field(default_factory=list)

    @property
    def offset(self) -> np.ndarray:
        return np.einsum("md,md->m", self.normal, self.a)

    def __len__(self) -> int:
        return len(self.a) + sum(len(m.faces) for _, m in self.meshes)

    def select(self, rows: np.ndarray, solid: int | None = None) -> "Facets":
        """The rows selected by the mask ``rows``, and the meshes (those of ``solid`` only when
        given)."""
        meshes = [(k, m) for k, m in self.meshes if solid is None or k == solid]
        return Facets(self.dim, self.a[rows], self.b[rows], self.normal[rows], self.solid[rows],
                      meshes)

    def foot_points(self, points: np.ndarray) -> np.ndarray:
        """Closest point of every facet to every point, shape ``(n, m, dim)``."""
        p = points[:, None, :]
        if self.dim == 2:
            ab = self.b - self.a
            t = np.einsum("nmd,md->nm", p - self.a[None], ab) / np.einsum("md,md->m", ab, ab)
            t = np.clip(t, 0.0, 1.0)
            return self.a[None] + t[..., None] * ab[None]
        return np.clip(p, self.a[None], self.b[None])



def box_face(lo, hi, axis: int, high: bool):
    """Face ``(a, b, outward normal)`` of the box [lo, hi] on ``axis`` (its upper one if
    ``high``): a segment a..b in 2D, the rectangle lo..hi in 3D."""
    lo, hi = np.array(lo, float), np.array(hi, float)
    a, b = lo.copy(), hi.copy()
    a[axis] = b[axis] = hi[axis] if high else lo[axis]
    n = np.zeros(len(lo))
    n[axis] = 1.0 if high else -1.0
    return a, b, n


def _candidate_facets(case: Case):
    """(a, b, normal, solid) of every surface that may face fluid, before coverage is removed.

    Boxes and polygons: all their faces, normals outward. Tanks: the interior faces of their
    closed sides, normals inward, and the end faces of their walls at each open side (the top of
    an open tank's walls), so that fluid splashing onto a wall's end meets a surface there
    rather than the inside of the wall."""
    dim = case.dimension
    t = case.boundary_layers * case.dp
    faces = TANK_FACES[dim]
    out = []
    for k, shape in enumerate(case.geometry.solids):
        if isinstance(shape, PolygonShape):
            ring = list(shape_polygon_2d(shape).exterior.coords)[:-1]
            for i in range(len(ring)):
                a, b = np.array(ring[i]), np.array(ring[(i + 1) % len(ring)])
                d = b - a
                out.append((a, b, np.array([d[1], -d[0]]) / np.hypot(*d), k))
        elif isinstance(shape, TankShape):
            for j, face in enumerate(faces):
                if face not in shape.open:
                    a, b, n = box_face(shape.min, shape.max, j // 2, j % 2 == 1)
                    out.append((a, b, -n, k))
            for slab in tank_slabs(shape, k, t, dim):
                for j, face in enumerate(faces):
                    if face in shape.open:
                        out.append((*box_face(slab.lo, slab.hi, j // 2, j % 2 == 1), k))
        elif isinstance(shape, MeshShape):
            out.extend((a, b, n, k) for a, b, n in shape_mesh(shape).rectangles[0])
        else:
            for j in range(2 * dim):
                out.append((*box_face(shape.min, shape.max, j // 2, j % 2 == 1), k))
    return out


def _wetted_triangles(case: Case, regions, eps: float) -> list:
    """``(solid, SolidMesh)`` of the wetted triangles of each mesh solid that are not rows: a
    triangle is wetted unless another solid covers the point just off its centroid."""
    out = []
    for k, shape in enumerate(case.geometry.solids):
        if not isinstance(shape, MeshShape):
            continue
        mesh = shape_mesh(shape)
        probe = mesh.vertices[mesh.faces].mean(axis=1) + eps * mesh.normals
        rest = mesh.rectangles[1] & ~covered([r for r in regions if r.solid != k], probe, 0.0)
        if rest.any():
            out.append((k, mesh.subset(rest)))
    return out


def _split_points_2d(a, b, regions):
    """Parameters along a..b where it crosses the boundary of another solid region."""
    seg = LineString([a, b])
    length = seg.length
    ts = {0.0, 1.0}
    for r in regions:
        poly = r.polygon if r.polygon is not None else shapely_box(r.lo[0], r.lo[1], r.hi[0], r.hi[1])
        inter = seg.intersection(poly.boundary)
        for g in getattr(inter, "geoms", [inter]):
            if g.is_empty:
                continue
            for c in g.coords:
                ts.add(min(max(seg.project(shapely.Point(c)) / length, 0.0), 1.0))
    return sorted(ts)


def _split_cells_3d(a, b, axis, regions, dp):
    """Sub-rectangles of an axis-aligned face split along the extents of other regions, and
    every dp across the footprint of a mesh with other than rectangular faces that touches it
    (a cylinder standing on a floor covers a disc of it, not its bounding square)."""
    axes = [d for d in range(3) if d != axis]
    breaks = []
    for d in axes:
        cuts = {a[d], b[d]}
        for r in regions:
            touches = r.curved and r.lo[axis] - dp <= a[axis] <= r.hi[axis] + dp
            steps = np.arange(r.lo[d], r.hi[d] + dp, dp) if touches else (r.lo[d], r.hi[d])
            cuts.update(float(c) for c in steps if a[d] < c < b[d])
        breaks.append(sorted(cuts))
    cells = []
    for u0, u1 in zip(breaks[0][:-1], breaks[0][1:]):
        for v0, v1 in zip(breaks[1][:-1], breaks[1][1:]):
            lo, hi = a.copy(), b.copy()
            lo[axes[0]], hi[axes[0]] = u0, u1
            lo[axes[1]], hi[axes[1]] = v0, v1
            cells.append((lo, hi))
    return cells


def wetted_facets(case: Case, regions: list[Region] | None = None) -> Facets:
    """The boundary interface: solid surfaces facing fluid, not covered by another solid."""
    dim, dp = case.dimension, case.dp
    regions = solid_regions(case) if regions is None else regions
    eps = 10 * TOL * dp
    pieces = []
    for a, b, n, k in _candidate_facets(case):
        a, b = np.asarray(a, float), np.asarray(b, float)
        if dim == 2:
            ts = _split_points_2d(a, b, regions)
            subs = [(a + t0 * (b - a), a + t1 * (b - a)) for t0, t1 in zip(ts[:-1], ts[1:])
                    if (t1 - t0) * np.linalg.norm(b - a) > eps]
        else:
            subs = _split_cells_3d(a, b, int(np.argmax(np.abs(n))), regions, dp)
        for sa, sb in subs:
            probe = (0.5 * (sa + sb) + eps * n)[None]
            if not covered(regions, probe, 0.0)[0]:
                pieces.append((sa, sb, n, k))
    triangles = _wetted_triangles(case, regions, eps) if dim == 3 else []
    if not pieces:
        return Facets(dim, np.zeros((0, dim)), np.zeros((0, dim)), np.zeros((0, dim)),
                      np.zeros(0, int), triangles)
    a, b, n, k = zip(*pieces)
    return Facets(dim, np.array(a), np.array(b), np.array(n), np.array(k), triangles)


def nearest_facet(facets: Facets, points: np.ndarray, reach: float = np.inf,
                  chunk: int = 20000):
    """For each point the closest wetted-surface point, its distance, the facet's normal and
    solid: ``(foot, distance, normal, solid)``; infinite distances without facets. Mesh
    triangles farther than ``reach`` are not searched."""
    n, dim = points.shape
    foot, dist = np.full((n, dim), np.nan), np.full(n, np.inf)
    normal, solid = np.zeros((n, dim)), np.full(n, -1)
    if len(facets.a):
        for s in range(0, n, chunk):
            p = points[s:s + chunk]
            feet = facets.foot_points(p)
            d = np.linalg.norm(feet - p[:, None, :], axis=2)
            best = d.argmin(axis=1)
            rows = np.arange(len(p))
            foot[s:s + chunk], dist[s:s + chunk] = feet[rows, best], d[rows, best]
            normal[s:s + chunk], solid[s:s + chunk] = facets.normal[best], facets.solid[best]
    for k, mesh in facets.meshes:
        d, face, f = mesh.closest(points, reach)
        closer = d < dist
        foot[closer], dist[closer] = f[closer], d[closer]
        normal[closer], solid[closer] = mesh.normals[face[closer]], k
    return foot, dist, normal, solid


def surface_distance(facets: Facets, points: np.ndarray, reach: float = np.inf) -> np.ndarray:
    """Distance of each point to the nearest wetted facet (infinite without facets); exact
    within ``reach``, some larger value beyond."""
    return nearest_facet(facets, points, reach)[1]


