"""Wall-pressure sensors: where on the wetted surface a sensor sits and which wall particles it
reads.

A sensor's position is projected onto the nearest wetted facet (it must lie within dp/2 of one);
its normal is that facet's. With mDBC it reads the wall under its face: the outer-layer
particles (layer 0, dp/2 behind the surface, whose interface points lie on it) whose interface
points lie within the sensor's radius of its centre (weight 1) and, across one spacing beyond the
rim, with a weight falling linearly to 0 (for a point sensor, linear interpolation between the
nearest interface points; for a sensor of diameter D, the mean over its face). Only particles
whose normal is within 45 degrees of the sensor's count, so that a sensor near an edge does not
read the face round the corner.

What it reads there is the force the fluid exerts on the wall, as a membrane sensor does: for
each of those particles, the normal force of the fluid on the column of wall particles behind
it (the pair forces of Eq. 5, the reaction to those the wall exerts on the fluid), divided by
the column's share of the surface, dp^(dim-1). By Newton's third law it is the momentum the wall
gives the fluid, so at an impact it is the momentum flux of the arriving water; the interface
pressure extrapolated from the ghost nodes is not, once a fast front keeps its distance (the
ghost nodes then lie outside the fluid and the linear fit overshoots: docs/validation.md, "Wall
pressure at an impact"). With DBC, which has no surface pressure, it reads the fluid at its point
moved h into the fluid along the normal (the practice of DualSPHysics and of the paper for DBC).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.case import Case, CaseError, WallPressureProbe
from engine.geometry.facets import nearest_facet

SURFACE_TOLERANCE = 0.5     # dp: how far off the wetted surface a sensor may be given
ALIGNED = np.cos(np.radians(45.0))
# A column's particles share its head's normal (parallel layers); an edge's diagonal ones do not.
PARALLEL = np.cos(np.radians(15.0))


@dataclass
class WallSensor:
    name: str
    point: np.ndarray          # centre on the wetted surface [m]
    normal: np.ndarray         # unit normal into the fluid
    sample_point: np.ndarray   # where the DBC reading is taken (point + h normal) [m]
    ids: np.ndarray            # mDBC: ids of the outer-layer particles under the face
    weights: np.ndarray        # their weights, summing to 1 (the sensor's wetness)
    force_ids: np.ndarray      # mDBC: ids of their wall columns
    force_weights: np.ndarray  # each column member's weight over its column's area [1/m^(dim-1)]
    solid: int                 # the solid it sits on (a DBC sample point moves with it)


def surface_point(facets, position) -> tuple[np.ndarray, np.ndarray, float, int]:
    """Nearest point of the wetted surface to ``position``, the facet's normal there, the
    distance and the facet's solid."""
    foot, dist, normal, solid = nearest_facet(facets, np.asarray(position, float)[None])
    return foot[0], normal[0], float(dist[0]), int(solid[0])


def _weights(case: Case, probe: WallPressureProbe, point, normal, particles):
    """Ids and weights of the outer-layer particles a sensor reads (module docstring)."""
    dp = case.dp
    layer0 = np.nonzero(particles.layer == 0)[0]
    n = particles.normal[layer0]
    iface = particles.position[layer0] + n
    unit = n / np.linalg.norm(n, axis=1)[:, None]
    d = np.linalg.norm(iface - point, axis=1)
    radius = 0.5 * probe.diameter
    w = np.clip(1.0 - (d - radius) / dp, 0.0, 1.0) * (unit @ normal >= ALIGNED - 1e-9)
    keep = np.nonzero(w > 0)[0]
    return layer0[keep].astype(np.int64), w[keep] / w[keep].sum()


def _columns(case: Case, particles, ids, weights):
    """The wall particles behind each outer-layer particle ``ids[k]`` (same solid, normal
    within 15 degrees, within dp/2 of its line along the normal, no more than the wall's
    layers deep), each with ``weights[k] / dp^(dim-1)``."""
    dp, bnd = case.dp, np.nonzero(particles.layer >= 0)[0]
    pos, n = particles.position[bnd], particles.normal[bnd]
    unit = n / np.linalg.norm(n, axis=1)[:, None]
    col_ids, col_w = [], []
    for c, w in zip(ids, weights):
        nc = unit[np.searchsorted(bnd, c)]
        off = particles.position[c] - pos
        depth = off @ nc
        lateral = np.linalg.norm(off - depth[:, None] * nc, axis=1)
        member = ((particles.solid[bnd] == particles.solid[c]) & (unit @ nc >= PARALLEL)
                  & (lateral < 0.5 * dp - 1e-9 * dp) & (depth > -1e-9 * dp)
                  & (depth < case.boundary_layers * dp))
        col_ids.append(bnd[member])
        col_w.append(np.full(member.sum(), w / dp ** (case.dimension - 1)))
    return np.concatenate(col_ids).astype(np.int64), np.concatenate(col_w)


def wall_sensor(case: Case, index: int, particles) -> WallSensor:
    """The sensor of ``case.probes[index]``; a CaseError naming the probe when it is not on a
    wetted surface (or, with mDBC, has no wall particle to read)."""
    probe = case.probes[index]
    field = f"probes[{index}].position"
    if len(particles.facets) == 0:
        raise CaseError([{"field": field, "message": "a wall_pressure probe needs a solid "
                                                     "surface, and the case has none wetted"}])
    point, normal, dist, solid = surface_point(particles.facets, probe.position)
    if dist > SURFACE_TOLERANCE * case.dp:
        at = ", ".join(f"{c:.4g}" for c in point)
        raise CaseError([{"field": field,
                          "message": f"is {dist:.3g} m from the nearest wetted solid surface "
                                     f"(at ({at}) m); a wall_pressure probe must lie on one, "
                                     f"within dp/2 = {0.5 * case.dp:g} m"}])
    ids, weights = np.zeros(0, np.int64), np.zeros(0)
    force_ids, force_weights = ids, weights
    if case.physics.boundary == "mdbc":
        ids, weights = _weights(case, probe, point, normal, particles)
        if len(ids) == 0:
            raise CaseError([{"field": field, "message": "has no wall particle of the outer "
                                                         "layer within dp of it to read"}])
        force_ids, force_weights = _columns(case, particles, ids, weights)
    return WallSensor(probe.name, point, normal, point + case.h * normal, ids, weights,
                      force_ids, force_weights, solid)


def wall_sensors(case: Case, particles) -> dict[str, WallSensor]:
    """Every wall_pressure probe of the case, by name."""
    return {p.name: wall_sensor(case, i, particles) for i, p in enumerate(case.probes)
            if isinstance(p, WallPressureProbe)}
