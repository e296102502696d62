"""All particles of a case: counted before anything is allocated, then built."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from engine.case import (Case, CaseError, MeshShape, PolygonShape, TankShape, shape_bounds,
                         tank_outer_bounds)
from engine.case.open_boundaries import default_headroom
from engine.geometry.buffers import buffer_points, outside_buffers
from engine.geometry.density import BOUNDARY, FLUID, initial_density
from engine.geometry.facets import Facets, wetted_facets
from engine.geometry.fluid import FluidFill, fluid_fill
from engine.geometry.layers import boundary_points
from engine.geometry.meshes import mesh_warnings, shape_mesh
from engine.geometry.normals import interface_points, mdbc_normals
from engine.geometry.regions import TOL, shape_polygon_2d, solid_regions
from engine.geometry.thickness import wall_thickness_errors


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
    normal: np.ndarray | None = None        # r_interface - r_b per boundary particle
    layer: np.ndarray | None = None         # boundary layer index, 0 nearest the fluid
    zone: np.ndarray | None = None          # open boundaries: 1-based zone of a buffer particle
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
        if isinstance(shape, MeshShape):
            vol += shape_mesh(shape).volume
        else:
            vol += (shape_polygon_2d(shape).area if isinstance(shape, PolygonShape)
                    else float(np.prod(np.subtract(hi, lo))))
    for shape in case.geometry.solids:
        if isinstance(shape, MeshShape):        # only the wall layers behind its surface
            mesh = shape_mesh(shape)
            shell = float(mesh.area.sum()) * (shape.thickness or t)
            vol += min(shell, mesh.volume) if shape.body == "closed" else shell
        elif isinstance(shape, TankShape):
            olo, ohi = tank_outer_bounds(shape, t, dim)
            vol += float(np.prod(np.subtract(ohi, olo)) - np.prod(np.subtract(shape.max, shape.min)))
        elif isinstance(shape, PolygonShape):
            vol += shape_polygon_2d(shape).area
        else:
            vol += float(np.prod(np.subtract(shape.max, shape.min)))
    return int(vol / dp ** dim)


def _check_estimate(case, max_particles):
    if max_particles is None:
        return
    est = _estimate(case)
    if est > 1.5 * max_particles:
        # a mesh in the wrong units is the usual cause of an absurd count: say so here
        hints = "".join(f"; {w}" for w in mesh_warnings(case) if "units" in w)
        raise CaseError([{"field": "resolution.dp",
                          "message": f"would make about {est:,} particles, more than the maximum "
                                     f"of {max_particles:,}; increase dp{hints}"}])


def _solids(case: Case):
    """Regions, wetted facets, boundary points, their interface points and layers; refuses
    walls too thin."""
    regions = solid_regions(case)
    facets = wetted_facets(case, regions)
    errors = wall_thickness_errors(case, regions, facets)
    if errors:
        raise CaseError(errors)
    bpos, owner = boundary_points(case, regions, facets)
    iface, dist = interface_points(facets, bpos, case.dp)
    layer = np.minimum(np.floor(dist / case.dp + TOL), 255).astype(np.uint8)
    return regions, facets, bpos, owner, iface, layer


def _check_counts(case, total, fluid_counts, max_particles):
    errors = []
    for i, n in enumerate(fluid_counts):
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


def count_particles(case: Case, max_particles: int | None = None) -> dict:
    """Counts without packing; raises CaseError above ``max_particles``."""
    _check_estimate(case, max_particles)
    regions, facets, bpos, owner, iface, layer = _solids(case)
    fluid = without_buffers(case, fluid_fill(case, regions, facets, bpos, iface, layer,
                                             fit=False))
    buffer = buffer_points(case, regions)[0]
    total = len(bpos) + len(fluid.position) + len(buffer)
    _check_counts(case, total, fluid.counts, max_particles)
    return {"total": total, "boundary": len(bpos), "fluid": len(fluid.position),
            "buffer": len(buffer), "headroom": default_headroom(case),
            "fluid_regions": fluid.counts,
            "solids": np.bincount(owner, minlength=len(case.geometry.solids)).tolist()}


def build_particles(case: Case, max_particles: int | None = None,
                    with_normals: bool | None = None) -> ParticleSet:
    """All particles of a case; raises CaseError (before keeping anything large) when refused.
    Normals (vectors to the interface points) are kept for mDBC, for the count of fluid inside
    solids (``guards.max_inside_fraction``) and for moving solids, or as ``with_normals``
    says."""
    _check_estimate(case, max_particles)
    dim, dp = case.dimension, case.dp
    regions, facets, bpos, solid_of, iface, layer = _solids(case)
    fluid = without_buffers(case, fluid_fill(case, regions, facets, bpos, iface, layer))
    buffer, zone = buffer_points(case, regions)
    surface = np.concatenate([fluid.surface, _buffer_surface(case, fluid, buffer, zone)])
    fpos = np.concatenate([fluid.position, buffer])
    _check_counts(case, len(bpos) + len(fpos), fluid.counts, max_particles)
    pos = np.concatenate([bpos, fpos])
    kind = np.concatenate([np.full(len(bpos), BOUNDARY, np.uint8),
                           np.full(len(fpos), FLUID, np.uint8)])
    solid = np.concatenate([solid_of, np.full(len(fpos), -1)]).astype(np.int16)
    density = initial_density(case, kind, pos[:, -1], surface)
    pset = ParticleSet(dim, dp, pos, kind, density, solid, facets, layer=layer)
    if case.open_boundaries is not None:
        pset.zone = np.concatenate([np.zeros(len(bpos) + len(fluid.position), np.int16), zone])
    if with_normals is None:
        with_normals = (case.physics.boundary == "mdbc"
                        or case.guards.max_inside_fraction is not None
                        or any(s.motion is not None for s in case.geometry.solids))
    if with_normals:
        pset.normal = mdbc_normals(bpos, iface)
    pset.counts = {"total": len(pos), "boundary": len(bpos), "fluid": len(fluid.position),
                   "solids": np.bincount(solid_of, minlength=len(case.geometry.solids)).tolist(),
                   "fluid_regions": fluid.counts, "buffer": len(buffer),
                   "headroom": default_headroom(case)}
    return pset


def without_buffers(case, fluid: FluidFill) -> FluidFill:
    """The fluid fill without the points in a buffer (``outside_buffers``)."""
    keep = outside_buffers(case, fluid.position)
    if keep.all():
        return fluid
    return FluidFill(fluid.position[keep], fluid.region[keep], fluid.surface[keep],
                     len(fluid.counts))


def _buffer_surface(case, fluid, buffer, zone) -> np.ndarray:
    """Free surface above each buffer particle, for its hydrostatic start: an outlet's imposed
    level, else that of the nearest fluid particle."""
    if len(buffer) == 0:
        return np.zeros(0)
    _, nearest = cKDTree(fluid.position).query(buffer)
    out = fluid.surface[nearest]
    for k, z in enumerate(case.open_boundaries.zones):
        if z.level is not None:
            out[zone == k + 1] = z.level
    return out
