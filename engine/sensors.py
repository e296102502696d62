"""Wall-pressure sensors: where on the wetted surface a sensor sits and which wall particles it
reads.

A sensor's position is projected onto the nearest wetted facet (it must lie within dp/2 of one);
its normal is that facet's. With mDBC it reads the interface pressure of the wall's outer layer
(layer 0: the particles dp/2 behind the surface, whose interface points lie on it), over the
particles whose interface points lie within the sensor's radius of its centre (weight 1) and,
across one spacing beyond the rim, with a weight falling linearly to 0: for a point sensor that is
linear interpolation between the nearest interface points, for a sensor of diameter D the mean
over its face. Only particles whose normal is within 45 degrees of the sensor's count, so that a
sensor near an edge does not read the face round the corner. With DBC, which has no surface
pressure, it reads the fluid at its point moved h into the fluid along the normal (the practice
of DualSPHysics and of the paper for DBC).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.case import Case, CaseError, WallPressureProbe
from engine.geometry.facets import nearest_facet

SURFACE_TOLERANCE = 0.5     # dp: how far off the wetted surface a sensor may be given
ALIGNED = np.cos(np.radians(45.0))


@dataclass
class WallSensor:
    name: str
    point: np.ndarray          # centre on the wetted surface [m]
    normal: np.ndarray         # unit normal into the fluid
    sample_point: np.ndarray   # where the DBC reading is taken (point + h normal) [m]
    ids: np.ndarray            # mDBC: ids of the boundary particles read
    weights: np.ndarray        # their weights, summing to 1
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
    if case.physics.boundary == "mdbc":
        ids, weights = _weights(case, probe, point, normal, particles)
        if len(ids) == 0:
            raise CaseError([{"field": field, "message": "has no wall particle of the outer "
                                                         "layer within dp of it to read"}])
    return WallSensor(probe.name, point, normal, point + case.h * normal, ids, weights, solid)


def wall_sensors(case: Case, particles) -> dict[str, WallSensor]:
    """Every wall_pressure probe of the case, by name."""
    return {p.name: wall_sensor(case, i, particles) for i, p in enumerate(case.probes)
            if isinstance(p, WallPressureProbe)}
