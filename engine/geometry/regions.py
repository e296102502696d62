"""Solid regions: which points a solid covers (boxes, 2D polygons, the wall slabs of tanks)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon, box as shapely_box
from shapely.ops import orient

from engine.case import Case, PolygonShape, TankShape, tank_outer_bounds

TOL = 1e-6  # geometric tolerance, in units of dp


@dataclass
class Region:
    """A closed solid region: an axis-aligned box or (2D) a polygon."""
    solid: int
    lo: np.ndarray | None = None
    hi: np.ndarray | None = None
    polygon: Polygon | None = None

    def covers(self, pts: np.ndarray, tol: float) -> np.ndarray:
        if self.polygon is not None:
            poly = self.polygon.buffer(tol) if tol > 0 else self.polygon
            return shapely.intersects_xy(poly, pts[:, 0], pts[:, 1])
        return np.all((pts >= self.lo - tol) & (pts <= self.hi + tol), axis=1)

    def distance(self, pts: np.ndarray) -> np.ndarray:
        """Distance of each point to the region (0 inside)."""
        if self.polygon is not None:
            return shapely.distance(self.polygon, shapely.points(pts))
        return np.linalg.norm(np.maximum(np.maximum(self.lo - pts, pts - self.hi), 0.0), axis=1)


def shape_polygon_2d(shape) -> Polygon:
    """A 2D fluid or solid shape as a shapely polygon (a tank: its interior)."""
    if isinstance(shape, PolygonShape):
        return orient(Polygon(shape.vertices), 1.0)
    return shapely_box(shape.min[0], shape.min[1], shape.max[0], shape.max[1])


def tank_slabs(tank: TankShape, index: int, t: float, dim: int) -> list[Region]:
    """The walls of a tank as boxes, one per closed face, covering the corner blocks."""
    olo, ohi = tank_outer_bounds(tank, t, dim)
    faces = {2: ("left", "right", "bottom", "top"),
             3: ("left", "right", "front", "back", "bottom", "top")}[dim]
    slabs = []
    for k, face in enumerate(faces):
        if face in tank.open:
            continue
        axis, high = k // 2, k % 2 == 1
        lo, hi = np.array(olo, float), np.array(ohi, float)
        if high:
            lo[axis] = tank.max[axis]
        else:
            hi[axis] = tank.min[axis]
        slabs.append(Region(index, lo=lo, hi=hi))
    return slabs


def solid_regions(case: Case) -> list[Region]:
    dim = case.dimension
    t = case.boundary_layers * case.dp
    regions = []
    for k, shape in enumerate(case.geometry.solids):
        if isinstance(shape, TankShape):
            regions.extend(tank_slabs(shape, k, t, dim))
        elif isinstance(shape, PolygonShape):
            regions.append(Region(k, polygon=shape_polygon_2d(shape)))
        else:
            regions.append(Region(k, lo=np.array(shape.min, float), hi=np.array(shape.max, float)))
    return regions


def covered(regions, pts, tol) -> np.ndarray:
    out = np.zeros(len(pts), bool)
    for r in regions:
        out |= r.covers(pts, tol)
    return out


def inside_shape(shape, pts, dp):
    if isinstance(shape, PolygonShape):
        return shapely.intersects_xy(shape_polygon_2d(shape).buffer(TOL * dp), pts[:, 0], pts[:, 1])
    return np.all((pts >= np.array(shape.min) - TOL * dp) &
                  (pts <= np.array(shape.max) + TOL * dp), axis=1)


