"""All particles of a case: counted before anything is allocated, then built."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from engine.case import Case, CaseError, PolygonShape, TankShape, shape_bounds, tank_outer_bounds
from engine.geometry.density import BOUNDARY, FLUID, initial_density
from engine.geometry.facets import Facets, wetted_facets
from engine.geometry.lattice import fluid_mask, lattice_origin, lattice_slabs, solid_mask
from engine.geometry.normals import interface_points, mdbc_normals
from engine.geometry.regions import TOL, shape_polygon_2d, solid_regions


@dataclass
class ParticleSet:
    """Particles of a case, boundary first then fluid, positions ``(n, dim)`` in float64."""
    dim: int
    dp: float
    position: np.ndarray
    kind: np.ndarray
    density: np.ndarray
    solid: np.ndarray                       # index of the solid of each boundary particle, -1 fluid
    facets: Facets
    normal: np.ndarray | None = None        # mDBC only: r_interface - r_b per boundary particle
    layer: np.ndarray | None = None         # boundary layer index, 0 nearest the fluid
    counts: dict = field(default_factory=dict)

    @property
    def n_boundary(self) -> int:
        return int(np.count_nonzero(self.kind == BOUNDARY))

    @property
    def n_fluid(self) -> int:
        return int(np.count_nonzero(self.kind == FLUID))



def _estimate(case: Case) -> int:
    """Particle count from volumes (no allocation): used to refuse absurd cases at once."""
    dim, dp = case.dimension, case.dp
    t = case.boundary_layers * dp
    vol = 0.0
    for shape in case.geometry.fluid:
        lo, hi = shape_bounds(shape)
        vol += (shape_polygon_2d(shape).area if isinstance(shape, PolygonShape)
                else float(np.prod(np.subtract(hi, lo))))
    for shape in case.geometry.solids:
        if isinstance(shape, TankShape):
            olo, ohi = tank_outer_bounds(shape, t, dim)
            vol += float(np.prod(np.subtract(ohi, olo)) - np.prod(np.subtract(shape.max, shape.min)))
        elif isinstance(shape, PolygonShape):
            vol += shape_polygon_2d(shape).area
        else:
            vol += float(np.prod(np.subtract(shape.max, shape.min)))
    return int(vol / dp ** dim)


def _scan(case: Case, regions, facets, max_particles: int | None, store: bool):
    """Walk every candidate lattice point once; count (and keep) the particles of the case."""
    dim, dp = case.dimension, case.dp
    origin = lattice_origin(case)
    counts = {"fluid_regions": [], "solids": []}
    kept_b, kept_f = [], []
    total = 0

    def take(pts, out):
        nonlocal total, store
        total += len(pts)
        if store and max_particles is not None and total > max_particles:
            store = False
            out.clear()
        if store:
            out.append(pts)

    thickness = case.boundary_layers * dp
    for k, shape in enumerate(case.geometry.solids):
        n = 0
        if isinstance(shape, TankShape):
            lo, hi = tank_outer_bounds(shape, thickness, dim)
            own = [r for r in regions if r.solid == k]
        else:
            (lo, hi), own = shape_bounds(shape), []
        for pts in lattice_slabs(origin, lo, hi, dp):
            pts = pts[solid_mask(case, shape, own, pts, facets)]
            n += len(pts)
            take(pts, kept_b)
        counts["solids"].append(n)
    for shape in case.geometry.fluid:
        lo, hi = shape_bounds(shape)
        n = 0
        for pts in lattice_slabs(origin, lo, hi, dp):
            pts = pts[fluid_mask(case, shape, pts, regions)]
            n += len(pts)
            take(pts, kept_f)
        counts["fluid_regions"].append(n)
    return total, counts, kept_b, kept_f


def _dedupe(points: np.ndarray, dp: float) -> np.ndarray:
    """Indices of boundary points kept so that none is closer than dp/2 to an earlier one."""
    from scipy.spatial import cKDTree
    if len(points) == 0:
        return np.zeros(0, int)
    tree = cKDTree(points)
    pairs = tree.query_pairs(0.5 * dp * (1 - 1e-3), output_type="ndarray")
    drop = np.zeros(len(points), bool)
    if len(pairs):
        drop[np.maximum(pairs[:, 0], pairs[:, 1])] = True
    return np.nonzero(~drop)[0]


def count_particles(case: Case, max_particles: int | None = None) -> dict:
    """Counts without keeping particles; raises CaseError above ``max_particles``."""
    _check_estimate(case, max_particles)
    regions = solid_regions(case)
    facets = wetted_facets(case, regions)
    total, counts, _, _ = _scan(case, regions, facets, None, store=False)
    _check_counts(case, total, counts, max_particles)
    return {"total": total, "boundary": sum(counts["solids"]),
            "fluid": sum(counts["fluid_regions"]), **counts}


def _check_estimate(case, max_particles):
    if max_particles is None:
        return
    est = _estimate(case)
    if est > 1.5 * max_particles:
        raise CaseError([{"field": "resolution.dp",
                          "message": f"would make about {est:,} particles, more than the maximum "
                                     f"of {max_particles:,}; increase dp"}])


def _check_counts(case, total, counts, max_particles):
    errors = []
    for i, n in enumerate(counts["fluid_regions"]):
        if n == 0:
            errors.append({"field": f"geometry.fluid[{i}]",
                           "message": "produces no fluid particles at this dp (too small, or "
                                      "covered by solids)"})
    if max_particles is not None and total > max_particles:
        errors.append({"field": "resolution.dp",
                       "message": f"would make {total:,} particles, more than the maximum of "
                                  f"{max_particles:,}; increase dp"})
    if errors:
        raise CaseError(errors)


def build_particles(case: Case, max_particles: int | None = None,
                    with_normals: bool | None = None) -> ParticleSet:
    """All particles of a case; raises CaseError (before keeping anything large) when refused."""
    _check_estimate(case, max_particles)
    dim, dp = case.dimension, case.dp
    regions = solid_regions(case)
    facets = wetted_facets(case, regions)
    total, counts, kept_b, kept_f = _scan(case, regions, facets, max_particles, store=True)
    _check_counts(case, total, counts, max_particles)
    bpos = np.concatenate(kept_b) if kept_b else np.zeros((0, dim))
    solid_of = np.concatenate([np.full(n, k) for k, n in enumerate(counts["solids"])]) \
        if counts["solids"] else np.zeros(0, int)
    keep = _dedupe(bpos, dp)
    bpos, solid_of = bpos[keep], solid_of[keep]
    fpos = np.concatenate(kept_f)
    pos = np.concatenate([bpos, fpos])
    kind = np.concatenate([np.full(len(bpos), BOUNDARY, np.uint8),
                           np.full(len(fpos), FLUID, np.uint8)])
    solid = np.concatenate([solid_of, np.full(len(fpos), -1)]).astype(np.int16)
    pset = ParticleSet(dim, dp, pos, kind, initial_density(case, pos, kind), solid, facets)
    if len(bpos):
        iface, dist = interface_points(facets, bpos, dp)
        pset.layer = np.minimum(np.floor(dist / dp + TOL), 255).astype(np.uint8)
        if with_normals if with_normals is not None else case.physics.boundary == "mdbc":
            pset.normal = mdbc_normals(bpos, iface)
    pset.counts = {"total": len(pos), "boundary": len(bpos), "fluid": len(fpos),
                   "solids": [int(np.count_nonzero(solid_of == k))
                              for k in range(len(case.geometry.solids))],
                   "fluid_regions": counts["fluid_regions"]}
    return pset


