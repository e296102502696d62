"""Solid regions: which points a solid covers (boxes, 2D polygons, the wall slabs of tanks,
meshes: a closed body's inside, a shell's walls behind its surface)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon, box as shapely_box
from shapely.ops import orient

from engine.case import Case, MeshShape, PolygonShape, TankShape, tank_outer_bounds

TOL = 1e-6  # geometric tolerance, in units of dp


@dataclass
class Region:
    """A closed solid region: an axis-aligned box, (2D) a polygon, or (3D) a mesh."""
    solid: int
    lo: np.ndarray | None = None
    hi: np.ndarray | None = None
    polygon: Polygon | None = None
    mesh: object = None                 # engine.geometry.meshes.SolidMesh
    thickness: float = 0.0              # of a shell mesh's walls
    curved: bool = False                # a mesh with faces other than axis-aligned rectangles

    def covers(self, pts: np.ndarray, tol: float) -> np.ndarray:
        if self.mesh is not None:
            return self._mesh_depth(pts, tol) <= self.thickness + tol if not self.mesh.closed \
                else self._mesh_inside(pts, tol)
        if self.polygon is not None:
            poly = self.polygon.buffer(tol) if tol > 0 else self.polygon
            return shapely.intersects_xy(poly, pts[:, 0], pts[:, 1])
        return np.all((pts >= self.lo - tol) & (pts <= self.hi + tol), axis=1)

    def _near_box(self, pts, reach):
        return np.nonzero(np.all((pts >= self.lo - reach) & (pts <= self.hi + reach), axis=1))[0]

    def _mesh_inside(self, pts, tol):
        out = np.zeros(len(pts), bool)
        idx = self._near_box(pts, tol)
        inside = self.mesh.winding(pts[idx]) >= 0.5
        if tol > 0:
            inside |= self.mesh.closest(pts[idx], tol)[0] <= tol
        out[idx] = inside
        return out

    def _mesh_depth(self, pts, tol):
        """A shell: how far behind its surface each point lies (inf in front of it or farther
        than its thickness)."""
        dist, face, foot = self.mesh.closest(pts, self.thickness + tol)
        side = np.einsum("nd,nd->n", pts - foot, self.mesh.normals[face])
        return np.where(side <= tol, dist, np.inf)

    def _mesh_distance(self, pts, reach):
        out = np.full(len(pts), np.inf)
        idx = self._near_box(pts, reach)
        p = pts[idx]
        d = self.mesh.closest(p, reach + self.thickness)[0]
        if self.mesh.closed:
            d[self.mesh.winding(p) >= 0.5] = 0.0
        else:
            depth = self._mesh_depth(p, 0.0)
            behind = np.isfinite(depth)
            d[behind] = np.maximum(depth[behind] - self.thickness, 0.0)
        out[idx] = d
        return out

    def distance(self, pts: np.ndarray, reach: float = np.inf) -> np.ndarray:
        """Distance of each point to the region (0 inside); exact within ``reach`` of it, some
        larger value beyond (a mesh's search is cut there)."""
        if self.mesh is not None:
            return self._mesh_distance(pts, reach)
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
        elif isinstance(shape, MeshShape):
            regions.append(mesh_region(shape, k, t))
        else:
            regions.append(Region(k, lo=np.array(shape.min, float), hi=np.array(shape.max, float)))
    return regions


def mesh_region(shape: MeshShape, index: int, wall: float) -> Region:
    """The region of a mesh solid: a shell's walls are ``thickness`` (default ``wall``) deep."""
    from engine.geometry.meshes import shape_mesh
    mesh = shape_mesh(shape)
    lo, hi = mesh.bounds
    t = 0.0 if shape.body == "closed" else (shape.thickness or wall)
    return Region(index, lo=lo - t, hi=hi + t, mesh=mesh, thickness=t,
                  curved=bool(mesh.rectangles[1].any()))


def covered(regions, pts, tol) -> np.ndarray:
    out = np.zeros(len(pts), bool)
    for r in regions:
        out |= r.covers(pts, tol)
    return out
