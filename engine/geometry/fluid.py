"""The fluid's particles: the lattice fill of each fluid region, fitted to the walls.

Lattice points come from :mod:`engine.geometry.lattice` (cells whose centres a region holds, at
least dp/2 from every solid). Against walls the lattice does not fit, the fill is rebuilt and
packed (:mod:`engine.geometry.packing`). Each point also carries the height of the free surface
above it, from which its initial (hydrostatic) density follows.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from engine.case import Case
from engine.geometry.density import free_surface_above
from engine.geometry.facets import Facets, surface_distance
from engine.geometry.lattice import fluid_mask, fluid_slabs, inside_fluid_shape, lattice_origin
from engine.geometry.layers import merge_close
from engine.geometry.packing import pack, subset, unfitted
from engine.geometry.regions import TOL, Region


class FluidFill:
    """Fluid points, per region, with the free-surface height above each."""

    def __init__(self, position: np.ndarray, region: np.ndarray, surface: np.ndarray,
                 n_regions: int):
        self.position, self.region, self.surface = position, region, surface
        self.counts = np.bincount(region, minlength=n_regions).tolist()


def _lattice(case: Case, regions: list[Region]):
    pts, owner = [], []
    for k, shape in enumerate(case.geometry.fluid):
        for slab in fluid_slabs(case, shape):
            slab = slab[fluid_mask(case, shape, slab, regions)]
            pts.append(slab)
            owner.append(np.full(len(slab), k))
    dim = case.dimension
    if not pts:
        return np.zeros((0, dim)), np.zeros(0, int)
    return np.concatenate(pts), np.concatenate(owner)


def _owner(case: Case, pts: np.ndarray) -> np.ndarray:
    """Index of the first fluid region holding each point, -1 for none."""
    out = np.full(len(pts), -1)
    for k, shape in reversed(list(enumerate(case.geometry.fluid))):
        out[inside_fluid_shape(case, shape, pts)] = k
    return out


def _rows(case, regions, facets_off, bpos, iface, layer):
    """Ghost nodes of the walls' outer layer on the facets the lattice does not fit: the
    first fluid row, dp/2 outside the surface, spaced as the wall's particles."""
    dp = case.dp
    on = (layer == 0) & (surface_distance(facets_off, iface, dp) < 1e3 * TOL * dp)
    rows = 2 * iface[on] - bpos[on]
    clear = np.ones(len(rows), bool)
    for r in regions:
        clear &= r.distance(rows, dp) >= (0.5 - TOL) * dp
    return rows[clear]


def fluid_fill(case: Case, regions: list[Region], facets: Facets, bpos, iface, layer,
               fit: bool = True) -> FluidFill:
    """The fluid of every region; ``fit=False`` leaves out the packing (same particle count:
    for counting only)."""
    dp = case.dp
    origin = lattice_origin(case)
    lat, owner = _lattice(case, regions)
    surface = free_surface_above(lat, dp, origin) if len(lat) else np.zeros(0)
    off = subset(facets, unfitted(facets, origin, dp))
    n = len(case.geometry.fluid)
    if len(off) == 0 or len(lat) == 0:
        return FluidFill(lat, owner, surface, n)
    far = surface_distance(off, lat, 2 * dp) >= (1 - TOL) * dp
    rows = _rows(case, regions, off, bpos, iface, layer)
    row_owner = _owner(case, rows)
    rows, row_owner = rows[row_owner >= 0], row_owner[row_owner >= 0]
    pts = np.concatenate([rows, lat[far]])
    keep = merge_close(pts, np.concatenate([np.zeros(len(rows)), np.ones(far.sum())]), dp)
    pts = pts[keep]
    region = np.concatenate([row_owner, owner[far]])[keep]
    # A row point takes the free surface of the nearest lattice point of its region's water.
    _, nearest = cKDTree(lat).query(pts)
    surf = surface[nearest]
    if fit:
        _, bnear = cKDTree(pts).query(bpos)
        pts = pack(case, pts, surf, bpos, surf[bnear], regions, off)
    return FluidFill(pts, region, surf, n)
