"""The particle lattice ``origin + (i + 1/2) dp`` and which of its points a shape takes."""

from __future__ import annotations

import math

import numpy as np

from engine.case import Case, TankShape
from engine.geometry.facets import surface_distance
from engine.geometry.regions import TOL, covered, inside_shape


def lattice_origin(case: Case) -> np.ndarray:
    for shape in case.geometry.solids:
        if isinstance(shape, TankShape):
            return np.array(shape.min, float)
    return np.array(case.domain_bounds()[0], float)


def _axis_points(origin, lo, hi, dp):
    """Lattice coordinates ``origin + (i + 1/2) dp`` within [lo, hi] (inclusive, tolerant)."""
    i0 = math.ceil((lo - origin) / dp - 0.5 - TOL)
    i1 = math.floor((hi - origin) / dp - 0.5 + TOL)
    return origin + (np.arange(i0, max(i1 + 1, i0)) + 0.5) * dp


def lattice_slabs(origin, lo, hi, dp):
    """Lattice points in the box [lo, hi], one horizontal slab (fixed z) at a time."""
    axes = [_axis_points(o, a, b, dp) for o, a, b in zip(origin, lo, hi)]
    if any(len(a) == 0 for a in axes):
        return
    horizontal = np.stack(np.meshgrid(*axes[:-1], indexing="ij"), axis=-1).reshape(-1, len(lo) - 1)
    for z in axes[-1]:
        yield np.column_stack([horizontal, np.full(len(horizontal), z)])


def fluid_mask(case, shape, pts, regions):
    """Points of a fluid region that no solid covers."""
    inside = inside_shape(shape, pts, case.dp)
    if inside.any() and regions:
        inside &= ~covered(regions, pts, TOL * case.dp)
    return inside


def solid_mask(case, shape, regions, pts, facets):
    """Points of a solid (closed) within the wall thickness of the wetted surface."""
    dp = case.dp
    if isinstance(shape, TankShape):
        inside = covered(regions, pts, TOL * dp)
    else:
        inside = inside_shape(shape, pts, dp)
    idx = np.nonzero(inside)[0]
    if len(idx):
        near = surface_distance(facets, pts[idx]) <= case.boundary_layers * dp + TOL * dp
        inside[idx[~near]] = False
    return inside


