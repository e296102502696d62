"""Open boundaries of a case: inlet and outlet zones with their buffers (Tafuni et al. 2018).

A zone is a planar face of the fluid, a segment in 2D (two points) or a parallelogram in 3D (a
corner and the ends of its two edges), with the normal pointing into the fluid. Behind it lies
its buffer: ``ceil(2h/dp)`` layers of particles, as thick as the kernel support, whose state is
imposed or extrapolated from the fluid (``engine.open_boundaries``) so that the fluid beside the
face sees a full kernel. The checks here need only the case; that no buffer particle lies in a
solid is checked where the particles are made (``engine.geometry.buffers``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Literal

import numpy as np
from pydantic import Field

from engine.case.base import StrictModel, Vector
from engine.case.motion import Series

if TYPE_CHECKING:
    from engine.case.model import Case

FLOW_UNITS = {"m3/s": 1.0, "l/s": 1e-3}
# A face edge holds n spacings dp when it is n dp long to within this fraction of dp.
FIT_TOL = 1e-6


class OpenZone(StrictModel):
    """One inlet or outlet."""
    name: str = Field(min_length=1, max_length=40, description="Short name (reports, frames).")
    type: Literal["inlet", "outlet"] = Field(description="inlet: fluid enters at the imposed "
                                                         "velocity; outlet: fluid leaves.")
    points: list[Vector] = Field(description="The face: 2D two points (x, z) of a segment; 3D a "
                                             "corner and the far ends of its two edges (x, y, "
                                             "z) [m].")
    normal: Vector = Field(description="Direction into the fluid, perpendicular to the face "
                                       "(any length but zero).")
    velocity: float | Series | None = Field(
        None, description="Speed through the face [m/s], constant or a time series (linear "
                          "between samples): an inlet's into the fluid (give this or "
                          "flow_rate); an outlet's out of it, imposed (optional; default "
                          "extrapolated from the fluid).")
    flow_rate: float | None = Field(
        None, gt=0, description="Instead of velocity: volume flow rate through the face, in "
                                "flow_rate_units (per metre of width in 2D); the speed is "
                                "flow_rate over the part of the face that whole particle "
                                "spacings cover.")
    flow_rate_units: Literal["m3/s", "l/s"] = Field("m3/s", description="Default m3/s.")
    level: float | None = Field(
        None, description="Outlet: water level [m] imposed through a hydrostatic density in the "
                          "buffer; default none, the density is extrapolated from the fluid.")

    def frame(self, dim: int):
        """(corner, unit normal, unit edges, edge lengths) as 3-vectors (y = 0 in 2D; the
        second edge of a 2D zone is the unit y with length 1, one metre of width)."""
        pts = [_vec3(p, dim) for p in self.points]
        n = _vec3(self.normal, dim)
        n = n / np.linalg.norm(n)
        e1 = pts[1] - pts[0]
        e2 = pts[2] - pts[0] if dim == 3 else np.array([0.0, 1.0, 0.0])
        l1, l2 = float(np.linalg.norm(e1)), float(np.linalg.norm(e2))
        return pts[0], n, e1 / l1, e2 / l2, (l1, l2)

    def area(self, dim: int) -> float:
        """Face area [m^2], or its length [m] in 2D (per metre of width)."""
        _, _, e1, e2, (l1, l2) = self.frame(dim)
        return l1 * l2 * float(np.linalg.norm(np.cross(e1, e2)))

    def rows(self, dim: int, dp: float) -> tuple[int, int]:
        """Buffer particles across the face along each edge: the whole spacings dp it holds
        (one along the second edge in 2D)."""
        _, _, _, _, (l1, l2) = self.frame(dim)
        n1 = int(np.floor(l1 / dp + FIT_TOL))
        return n1, (int(np.floor(l2 / dp + FIT_TOL)) if dim == 3 else 1)

    def lattice_area(self, dim: int, dp: float) -> float:
        """The part of the face its buffer's particles cover (whole spacings along each edge):
        the area a flow rate goes through, so that the particles made carry exactly it."""
        n1, n2 = self.rows(dim, dp)
        _, _, e1, e2, _ = self.frame(dim)
        across = n2 * dp if dim == 3 else 1.0
        return n1 * dp * across * float(np.linalg.norm(np.cross(e1, e2)))

    def imposed(self) -> bool:
        return self.velocity is not None or self.flow_rate is not None

    def speed(self, dim: int, dp: float, t: float) -> float:
        """Imposed speed through the face at time ``t`` [m/s] (0 where none is); a flow rate
        through the face's lattice area."""
        if self.flow_rate is not None:
            return self.flow_rate * FLOW_UNITS[self.flow_rate_units] \
                / self.lattice_area(dim, dp)
        if isinstance(self.velocity, Series):
            return float(np.interp(t, self.velocity.time, self.velocity.value)) \
                * self.velocity.scale
        return float(self.velocity or 0.0)

    def peak_speed(self, dim: int, dp: float) -> float:
        if isinstance(self.velocity, Series):
            return max(abs(v) for v in self.velocity.value) * abs(self.velocity.scale)
        return abs(self.speed(dim, dp, 0.0))


class OpenBoundaries(StrictModel):
    zones: list[OpenZone] = Field(min_length=1, description="Inlets and outlets.")
    headroom: int | None = Field(
        None, ge=0, description="Particle slots kept free for fluid that enters; default "
                                "enough for the inlets' peak flow over the whole run (as if "
                                "nothing left), plus 10 %. A run that needs more stops and "
                                "says so.")


def _vec3(v, dim) -> np.ndarray:
    return np.array([v[0], 0.0, v[1]] if dim == 2 else list(v), float)


def buffer_layers(case: Case) -> int:
    """Layers of a buffer: as thick as the kernel support 2h."""
    return case.boundary_layers


def buffer_bounds(case: Case, zone: OpenZone) -> tuple[list[float], list[float]]:
    """Bounding box of a zone's buffer, one dp beyond its far side (where its particles are
    removed), in the case's axes."""
    dim = case.dimension
    o, n, e1, e2, (l1, l2) = zone.frame(dim)
    depth = (buffer_layers(case) + 1) * case.dp
    corners = [o + a * l1 * e1 + b * l2 * e2 - c * depth * n
               for a in (0, 1) for b in (0, 1) for c in (0, 1)]
    if dim == 2:
        corners = [c[[0, 2]] for c in corners]
    return np.min(corners, axis=0).tolist(), np.max(corners, axis=0).tolist()


def default_headroom(case: Case) -> int:
    """Free slots for the run: the inlets' peak volume flow over the run, in particles, plus
    10 %, plus one buffer of each inlet."""
    ob = case.open_boundaries
    if ob is None:
        return 0
    if ob.headroom is not None:
        return ob.headroom
    dim, dp = case.dimension, case.dp
    inlets = [z for z in ob.zones if z.type == "inlet"]
    volume = sum(z.peak_speed(dim, dp) * z.lattice_area(dim, dp) for z in inlets) \
        * case.time.end
    buffers = sum(z.lattice_area(dim, dp) * buffer_layers(case) * dp for z in inlets)
    return int(math.ceil(1.1 * volume / dp ** dim + buffers / dp ** dim))


def zone_errors(case: Case, err) -> list:
    """Each zone on its own: sizes, a normal perpendicular to the face, what its type needs,
    a unique name. ``err(loc, message, value)`` makes an error."""
    ob = case.open_boundaries
    if ob is None:
        return []
    dim = case.dimension
    errors = []
    for k, zone in enumerate(ob.zones):
        loc = ("open_boundaries", "zones", k)
        shape = (_zone_shape_errors(zone, dim, loc, err)
                 or _zone_size_errors(zone, case, loc, err))
        errors.extend(shape or _zone_kind_errors(zone, dim, loc, err))
    names = [z.name for z in ob.zones]
    for k, name in enumerate(names):
        if names.index(name) != k:
            errors.append(err(("open_boundaries", "zones", k, "name"),
                              f"duplicate zone name '{name}'", name))
    return errors


def zone_placement_errors(case: Case, err) -> list:
    """Zones (each valid on its own) among the rest: no two buffers overlap, each face on the
    fluid with its buffer outside it, inside the domain."""
    ob = case.open_boundaries
    if ob is None:
        return []
    errors = []
    boxes = [buffer_bounds(case, z) for z in ob.zones]
    for k, zone in enumerate(ob.zones):
        loc = ("open_boundaries", "zones", k)
        for j in range(k):
            if _overlap(boxes[k], boxes[j], case.dp * 1e-6):
                errors.append(err(loc, f"its buffer overlaps that of zone {j} "
                                       f"'{ob.zones[j].name}': move one of them apart"))
        errors.extend(_placement_errors(case, zone, boxes[k], loc, err))
    return errors


def _zone_shape_errors(zone, dim, loc, err):
    need = 2 if dim == 2 else 3
    if len(zone.points) != need:
        return [err(loc + ("points",), f"needs {need} points in {dim}D (a segment's ends" +
                    (")" if dim == 2 else ", or a corner and its two edges' far ends)") +
                    f", got {len(zone.points)}", zone.points)]
    for i, p in enumerate(zone.points):
        if len(p) != dim:
            return [err(loc + ("points", i), f"needs {dim} components", p)]
    if len(zone.normal) != dim or not any(zone.normal):
        return [err(loc + ("normal",), f"must be a non-zero vector of {dim} components",
                    zone.normal)]
    pts = [_vec3(p, dim) for p in zone.points]
    edges = [pts[1] - pts[0]] + ([pts[2] - pts[0]] if dim == 3 else [])
    if any(np.linalg.norm(e) == 0 for e in edges) or (
            dim == 3 and np.linalg.norm(np.cross(*edges)) < 1e-9 * np.linalg.norm(edges[0]) *
            np.linalg.norm(edges[1])):
        return [err(loc + ("points",), "make a face of no area (repeated or collinear points): "
                    "flow through it would be undefined", zone.points)]
    n = _vec3(zone.normal, dim)
    n = n / np.linalg.norm(n)
    for e in edges:
        if abs(float(n @ e)) > 1e-6 * np.linalg.norm(e):
            return [err(loc + ("normal",), "must be perpendicular to the face (the zone's "
                                           "points)", zone.normal)]
    return []


def _zone_size_errors(zone, case, loc, err):
    if min(zone.rows(case.dimension, case.dp)) == 0:
        return [err(loc + ("points",), f"make a face shorter than one particle spacing "
                                       f"(dp = {case.dp:g} m) along an edge: its buffer would "
                                       "hold no particle; make it at least dp wide",
                    zone.points)]
    return []


def _zone_kind_errors(zone, dim, loc, err):
    errors = []
    if zone.type == "inlet" and not zone.imposed():
        errors.append(err(loc + ("velocity",), "an inlet needs either velocity or flow_rate "
                                               "(one of them)"))
    if zone.velocity is not None and zone.flow_rate is not None:
        errors.append(err(loc + ("flow_rate",), "give velocity or flow_rate, not both"))
    if zone.type == "inlet" and zone.level is not None:
        errors.append(err(loc + ("level",), "is for outlets: an inlet's water reaches the top "
                                            "of its face", zone.level))
    v = zone.velocity
    if isinstance(v, Series):
        if v.time is None or v.value is None or len(v.time) != len(v.value) or \
                len(v.time) < 2 or any(b <= a for a, b in zip(v.time, v.time[1:])):
            errors.append(err(loc + ("velocity",), "a series needs at least two samples with "
                                                   "increasing times"))
        elif any(x * v.scale < 0 for x in v.value):
            errors.append(err(loc + ("velocity",), _NEGATIVE))
    elif v is not None and v < 0:
        errors.append(err(loc + ("velocity",), _NEGATIVE, v))
    return errors


_NEGATIVE = ("must not be negative: an inlet's flow goes into the fluid, an outlet's out of "
             "it")


def _placement_errors(case, zone, box, loc, err):
    """The zone inside the domain, on the fluid's face, its buffer outside the fluid."""
    from engine.case.shapes import shape_bounds
    dim, dp = case.dimension, case.dp
    errors = []
    if case.domain is not None and not all(
            a >= lo - 1e-9 and b <= hi + 1e-9
            for a, b, lo, hi in zip(*box, case.domain.min, case.domain.max)):
        errors.append(err(loc, "its buffer (with one dp beyond it) lies outside the domain: "
                               "enlarge domain"))
    o, n, e1, e2, (l1, l2) = zone.frame(dim)
    centre = o + 0.5 * l1 * e1 + (0.5 * l2 * e2 if dim == 3 else 0.0)
    ahead = centre + 0.5 * dp * n
    behind = centre - 0.5 * dp * n
    pick = [0, 2] if dim == 2 else [0, 1, 2]
    fluid_boxes = [shape_bounds(s) for s in case.geometry.fluid]

    def in_fluid(p):
        return any(all(lo - 1e-9 <= c <= hi + 1e-9 for c, lo, hi in zip(p[pick], *b))
                   for b in fluid_boxes)
    if in_fluid(behind) and in_fluid(ahead):
        errors.append(err(loc + ("points",), "the fluid goes on behind the face, into the "
                                             "buffer: end the fluid region at the face",
                          zone.points))
    elif in_fluid(behind):
        errors.append(err(loc + ("normal",), "points out of the fluid: it must point from "
                                             "the buffer into the fluid", zone.normal))
    elif zone.type == "inlet" and not in_fluid(ahead):
        # An outlet may wait for water to arrive (a drain under a nappe); an inlet with no
        # water in front of it would start a jet into air.
        errors.append(err(loc + ("points",), "the face does not touch the fluid: put an "
                                             "inlet on a face of a fluid region", zone.points))
    return errors


def _overlap(a, b, tol):
    return all(alo < bhi - tol and blo < ahi - tol for alo, ahi, blo, bhi in zip(*a, *b))
