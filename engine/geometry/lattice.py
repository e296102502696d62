"""The fluid's lattice ``origin + (i + 1/2) dp`` and which of its points a fluid region takes.

A lattice point stands for the cell of size dp around it. A box takes the points whose cells'
centres lie in it, half-open at its upper faces (``lo <= x < hi``), so stacked boxes never share a
point and a box of n dp holds exactly n layers; where its size is not a multiple of dp it holds
the whole layers below its upper faces. Fluid is carved from the solids: no fluid point lies inside
a solid or closer than dp/2 to one, the distance at which the body-fitted wall layers
(:mod:`engine.geometry.layers`) put their outer layer on the other side.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from engine.case import Case, MeshShape, PolygonShape, TankShape, shape_bounds
from engine.geometry.regions import TOL, Region, mesh_region, shape_polygon_2d


def lattice_origin(case: Case) -> np.ndarray:
    for shape in case.geometry.solids:
        if isinstance(shape, TankShape):
            return np.array(shape.min, float)
    return np.array(case.domain_bounds()[0], float)


def lattice_axis(origin, lo, hi, dp):
    """Lattice coordinates ``origin + (i + 1/2) dp`` within [lo, hi] (inclusive, tolerant)."""
    i0 = math.ceil((lo - origin) / dp - 0.5 - TOL)
    i1 = math.floor((hi - origin) / dp - 0.5 + TOL)
    return origin + (np.arange(i0, max(i1 + 1, i0)) + 0.5) * dp


def _fluid_axis(origin, lo, hi, dp):
    """Lattice coordinates in [lo, hi): the cells whose centres a box holds."""
    i0 = math.ceil((lo - origin) / dp - 0.5 - TOL)
    i1 = math.ceil((hi - origin) / dp - 0.5 - TOL) - 1
    return origin + (np.arange(i0, max(i1 + 1, i0)) + 0.5) * dp


def product_slabs(axes):
    """Points of the product of per-axis coordinates, one horizontal slab (fixed z) at a time."""
    if any(len(a) == 0 for a in axes):
        return
    dim = len(axes)
    horizontal = np.stack(np.meshgrid(*axes[:-1], indexing="ij"), axis=-1).reshape(-1, dim - 1)
    for z in axes[-1]:
        yield np.column_stack([horizontal, np.full(len(horizontal), z)])


def fluid_slabs(case: Case, shape):
    """Lattice points a fluid region may take (its bounding box, half-open), by slab."""
    origin, dp = lattice_origin(case), case.dp
    lo, hi = shape_bounds(shape)
    box = not isinstance(shape, (PolygonShape, MeshShape))
    axes = [(_fluid_axis if box else lattice_axis)(o, a, b, dp) for o, a, b in zip(origin, lo, hi)]
    return product_slabs(axes)


def inside_fluid_shape(case: Case, shape, pts) -> np.ndarray:
    """Points a fluid region holds: inside its polygon, or in its box with the box's upper faces
    open (the rule of :func:`fluid_slabs`)."""
    dp = case.dp
    if isinstance(shape, MeshShape):
        return mesh_region(shape, -1, 0.0).covers(pts, TOL * dp)
    if isinstance(shape, PolygonShape):
        return shapely.intersects_xy(shape_polygon_2d(shape).buffer(TOL * dp), pts[:, 0],
                                     pts[:, 1])
    return np.all((pts >= np.array(shape.min) - TOL * dp) &
                  (pts < np.array(shape.max) - TOL * dp), axis=1)


def fluid_mask(case: Case, shape, pts, regions: list[Region]):
    """Points of a fluid region at least dp/2 from every solid."""
    inside = inside_fluid_shape(case, shape, pts)
    for r in regions:
        idx = np.nonzero(inside)[0]
        if len(idx):
            inside[idx[r.distance(pts[idx], case.dp) < (0.5 - TOL) * case.dp]] = False
    return inside
