"""Wetted facets: the parts of the solids' surfaces that face fluid (the boundary interface)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, box as shapely_box

from engine.case import TANK_FACES, Case, PolygonShape, TankShape
from engine.geometry.regions import (TOL, Region, covered, shape_polygon_2d, solid_regions,
                                     tank_slabs)


@dataclass
class Facets:
    """Wetted facets: segments in 2D (``a``..``b``), axis-aligned rectangles in 3D (``lo``..``hi``).

    ``normal`` is the unit normal pointing into the fluid, ``offset`` the plane constant
    ``normal . x`` of the facet's line or plane.
    """
    dim: int
    a: np.ndarray
    b: np.ndarray
    normal: np.ndarray
    solid: np.ndarray

    @property
    def offset(self) -> np.ndarray:
        return np.einsum("md,md->m", self.normal, self.a)

    def __len__(self) -> int:
        return len(self.a)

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
        else:
            for j in range(2 * dim):
                out.append((*box_face(shape.min, shape.max, j // 2, j % 2 == 1), k))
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


def _split_cells_3d(a, b, axis, regions):
    """Sub-rectangles of an axis-aligned face split along the extents of other regions."""
    axes = [d for d in range(3) if d != axis]
    breaks = []
    for d in axes:
        cuts = {a[d], b[d]}
        for r in regions:
            for c in (r.lo[d], r.hi[d]):
                if a[d] < c < b[d]:
                    cuts.add(c)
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
            subs = _split_cells_3d(a, b, int(np.argmax(np.abs(n))), regions)
        for sa, sb in subs:
            probe = (0.5 * (sa + sb) + eps * n)[None]
            if not covered(regions, probe, 0.0)[0]:
                pieces.append((sa, sb, n, k))
    if not pieces:
        return Facets(dim, np.zeros((0, dim)), np.zeros((0, dim)), np.zeros((0, dim)),
                      np.zeros(0, int))
    a, b, n, k = zip(*pieces)
    return Facets(dim, np.array(a), np.array(b), np.array(n), np.array(k))


def surface_distance(facets: Facets, points: np.ndarray, chunk: int = 20000) -> np.ndarray:
    """Distance of each point to the nearest wetted facet (infinite without facets)."""
    if len(facets) == 0:
        return np.full(len(points), np.inf)
    out = np.empty(len(points))
    for s in range(0, len(points), chunk):
        p = points[s:s + chunk]
        d = np.linalg.norm(facets.foot_points(p) - p[:, None, :], axis=2)
        out[s:s + chunk] = d.min(axis=1)
    return out


