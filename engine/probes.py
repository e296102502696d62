"""Probes sampled during a run: point pressure, wall pressure, water height, kinetic energy.

- Pressure at a point: Shepard-normalised interpolation over fluid,
  ``sum_j p_j W V_j / sum_j W V_j``, valid where ``sum_j W V_j >= 0.5``. Below that the sample
  is missing, for a stated reason: ``wall gap`` where the point lies within 2h of a wetted wall
  and some fluid is in reach (the fluid has not closed up to the wall there), ``dry`` otherwise.
- Wall pressure (:mod:`engine.sensors`): with mDBC the fluid's normal force on the wall under
  the sensor over its area, wet where the fluid's kernel sum at the ghost nodes of its outer
  layer reaches WALL_WET_SUM (a wet flat wall gives 0.5-0.7 there, a film of one spacing about
  0.3); with DBC the point
  pressure above at the sensor moved h into the fluid. Sampled ``mean`` (the time average over
  the probe interval, dry instants at 0 Pa, missing as ``dry`` when the sensor was dry for more
  than half of it; the instantaneous value is kept as the raw series) or ``instant``.
- Water height on a vertical line: the kernel-summed fluid volume ``s(z) = sum_j V_j W`` (1 inside
  the water, about 1/2 at a flat surface) is evaluated every dp/4 up the line from the bed; the
  surface is where ``s`` first falls below ``threshold`` above the water, linearly interpolated.
  A dry line reads the bed elevation. Not the height of a single particle.
- Kinetic energy: ``sum_i m_i |v_i|^2 / 2`` over active fluid (J/m in 2D).
- Surge front: the leading edge of the fluid connected to the bulk along an axis (the rule is
  in :class:`engine.case.SurgeFrontProbe`), from the host copy of the fluid positions.
"""

from __future__ import annotations

import csv
import math

import numpy as np

from engine.case import (KineticEnergyProbe, PressureProbe, SurgeFrontProbe, WallPressureProbe,
                         WaterHeightProbe)
from engine.geometry import surface_distance
from engine.sensors import wall_sensors

SHEPARD_MIN = 0.5
WALL_WET_SUM = 0.25
HEIGHT_THRESHOLD = 0.5

# Status of a sample: measured, or why it is missing.
MEASURED, DRY, WALL_GAP = 0, 1, 2
STATUS = {MEASURED: "measured", DRY: "dry", WALL_GAP: "wall gap"}


def write_probes_csv(f, records) -> None:
    """``probes.csv`` into the text file ``f``: one row per sampling time, one column per probe
    (``<name>_<units>``, empty where it had no value or a missing one, NaN). ``records``: dicts
    with ``name``, ``units``, ``time`` and ``value``."""
    times = sorted({t for rec in records for t in rec["time"]})
    lookup = [dict(zip(rec["time"], rec["value"])) for rec in records]
    w = csv.writer(f)
    w.writerow(["time_s"] + [f"{rec['name']}_{rec['units'].replace('/', '_per_')}"
                             for rec in records])
    for t in times:
        w.writerow([repr(t)] + [repr(m[t]) if t in m and m[t] == m[t] else "" for m in lookup])


def probe_units(probe, dim: int) -> str:
    if isinstance(probe, (PressureProbe, WallPressureProbe)):
        return "Pa"
    if isinstance(probe, (WaterHeightProbe, SurgeFrontProbe)):
        return "m"
    return "J" if dim == 3 else "J/m"


def connected_front(coords: np.ndarray, max_gap: float) -> float | None:
    """Largest coordinate reached from the smallest one through steps of at most ``max_gap``."""
    if len(coords) == 0:
        return None
    c = np.sort(coords)
    gaps = np.nonzero(np.diff(c) > max_gap)[0]
    return float(c[gaps[0]] if len(gaps) else c[-1])


def surge_front(probe, dp: float, h: float, fluid_positions: np.ndarray) -> float | None:
    """The probe's front coordinate [m] from the active fluid positions (None without fluid)."""
    pos = fluid_positions
    if probe.z_max is not None:
        pos = pos[pos[:, -1] <= probe.z_max]
    sign = 1.0 if probe.direction == "increasing" else -1.0
    front = connected_front(sign * pos[:, 0 if probe.axis == "x" else 1],
                            probe.max_gap if probe.max_gap is not None else 2.0 * h)
    return None if front is None else sign * (front + 0.5 * dp)


def bed_elevation(facets, xy, default: float) -> float:
    """Highest upward-facing wetted surface crossed by the vertical line at ``xy``."""
    best = -math.inf
    xy = np.asarray(xy, float)
    for a, b, n in zip(facets.a, facets.b, facets.normal):
        if n[-1] <= 1e-9:
            continue
        if facets.dim == 2:
            lo, hi = sorted((a[0], b[0]))
            if lo <= xy[0] <= hi and hi > lo:
                z = a[1] + (xy[0] - a[0]) * (b[1] - a[1]) / (b[0] - a[0])
                best = max(best, z)
        elif np.all(xy >= a[:2]) and np.all(xy <= b[:2]):
            best = max(best, a[2])
    for _, mesh in facets.meshes:
        best = max(best, mesh_bed_elevation(mesh, xy))
    return best if math.isfinite(best) else default


def mesh_bed_elevation(mesh, xy) -> float:
    """Highest upward-facing triangle of a mesh crossed by the vertical line at ``xy``."""
    up = mesh.normals[:, 2] > 1e-9
    v = mesh.vertices[mesh.faces[up]]
    a, b, c = v[:, 0], v[:, 1], v[:, 2]
    # barycentric coordinates of xy in each triangle's horizontal projection
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    u = ((xy[0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (xy[1] - a[:, 1])) / det
    w = ((b[:, 0] - a[:, 0]) * (xy[1] - a[:, 1]) - (xy[0] - a[:, 0]) * (b[:, 1] - a[:, 1])) / det
    hit = (u >= -1e-12) & (w >= -1e-12) & (u + w <= 1 + 1e-12)
    if not hit.any():
        return -math.inf
    z = a[:, 2] + u * (b[:, 2] - a[:, 2]) + w * (c[:, 2] - a[:, 2])
    return float(z[hit].max())


def surface_from_profile(zs: np.ndarray, s: np.ndarray, threshold: float) -> float:
    """First crossing of ``s`` below ``threshold`` above the lowest point where it is reached."""
    wet = np.nonzero(s >= threshold)[0]
    if len(wet) == 0:
        return float(zs[0])
    k0 = wet[0]
    dry = np.nonzero(s[k0:] < threshold)[0]
    if len(dry) == 0:
        return float(zs[-1])
    k = k0 + dry[0]
    f = (s[k - 1] - threshold) / (s[k - 1] - s[k])
    return float(zs[k - 1] + f * (zs[k] - zs[k - 1]))


class ProbeSampler:
    """Evaluates the case's probes on a backend's current state."""

    def __init__(self, case, backend, particles):
        self.case, self.backend = case, backend
        dim, dp = case.dimension, case.dp
        lo, hi = case.domain_bounds()
        facets = particles.facets
        self.lines, self.near_wall = {}, {}
        for p in case.probes:
            if isinstance(p, WaterHeightProbe):
                z0 = p.z_min if p.z_min is not None else bed_elevation(facets, p.position, lo[-1])
                z1 = p.z_max if p.z_max is not None else hi[-1]
                self.lines[p.name] = (z0, np.arange(z0, z1 + 0.25 * dp, 0.25 * dp))
            elif isinstance(p, PressureProbe):
                self.near_wall[p.name] = bool(
                    surface_distance(facets, np.asarray([p.position], float))[0] < 2 * case.h)
        self.units = {p.name: probe_units(p, dim) for p in case.probes}
        self.sensors = wall_sensors(case, particles)
        self.sensor_index = {name: k for k, name in enumerate(self.sensors)}
        self.wet_sum = WALL_WET_SUM if case.physics.boundary == "mdbc" else SHEPARD_MIN
        self.averaged = any(isinstance(p, WallPressureProbe) and p.sampling == "mean"
                            for p in case.probes)
        if self.sensors:
            s = list(self.sensors.values())
            start = np.cumsum([0] + [len(w.ids) for w in s])
            force = (np.concatenate([w.force_ids for w in s]),
                     np.concatenate([w.force_weights for w in s]),
                     np.cumsum([0] + [len(w.force_ids) for w in s]))
            backend.set_sensors(np.concatenate([w.ids for w in s]),
                                np.concatenate([w.weights for w in s]), start,
                                [w.sample_point for w in s], [w.solid for w in s], force)

    def metadata(self, probe) -> dict:
        """What the result file records of how a probe measures (beyond its definition)."""
        if not isinstance(probe, WallPressureProbe):
            return {}
        s = self.sensors[probe.name]
        if self.case.physics.boundary == "mdbc":
            method = (f"mDBC wall force: the fluid's normal force on the wall under the "
                      f"sensor's face (diameter {probe.diameter:g} m) over its area: "
                      f"{len(s.force_ids)} wall particles in columns behind {len(s.ids)} "
                      "outer-layer particles, weighted")
        else:
            method = (f"DBC: fluid Shepard pressure at the sensor moved h = {self.case.h:.4g} m "
                      "into the fluid along the wall normal (DualSPHysics practice)")
        return {"method": method, "surface_point": s.point.tolist(),
                "sample_point": s.sample_point.tolist(), "normal": s.normal.tolist(),
                "sampling": probe.sampling}

    def accumulate(self, dt: float) -> None:
        """Add a step to the time averages of the ``mean`` wall sensors."""
        if self.averaged:
            if self.case.physics.boundary == "dbc":
                self.backend.refresh_pressures()
            self.backend.accumulate_sensors(dt, self.wet_sum)

    def sample(self) -> dict[str, tuple]:
        """``name -> (value, status, raw)`` of every probe now: value None where missing (status
        says why), raw the instantaneous value of a time-averaged probe (else None)."""
        out: dict[str, tuple] = {}
        if not self.case.probes:
            return out
        b = self.backend
        if any(isinstance(p, (PressureProbe, WallPressureProbe)) for p in self.case.probes):
            b.refresh_pressures()
        now = b.sensors_now() if self.sensors else None
        means = b.sensor_means() if self.averaged else None
        for p in self.case.probes:
            if isinstance(p, PressureProbe):
                sw, spw = b.probe_point_sums(p.position)
                if sw >= SHEPARD_MIN:
                    out[p.name] = (float(spw / sw), MEASURED, None)
                else:
                    gap = self.near_wall[p.name] and sw > 0
                    out[p.name] = (None, WALL_GAP if gap else DRY, None)
            elif isinstance(p, WallPressureProbe):
                out[p.name] = self._wall_sample(p, now, means)
            elif isinstance(p, WaterHeightProbe):
                z0, zs = self.lines[p.name]
                s = b.probe_line(p.position, zs)
                out[p.name] = (surface_from_profile(zs, s, HEIGHT_THRESHOLD), MEASURED, None)
            elif isinstance(p, KineticEnergyProbe):
                out[p.name] = (b.probe_kinetic_energy(), MEASURED, None)
            elif isinstance(p, SurgeFrontProbe):
                fluid = b.host_arrays()["position"][b.nb:b.nb + b.nfa]
                front = surge_front(p, self.case.dp, self.case.h, np.asarray(fluid))
                out[p.name] = (front, MEASURED if front is not None else DRY, None)
        return {k: _finite(v) for k, v in out.items()}

    def _wall_sample(self, probe, now, means):
        k = self.sensor_index[probe.name]
        pressure, wetness = now[k]
        instant = float(pressure) if wetness >= self.wet_sum else None
        if probe.sampling == "instant":
            return instant, MEASURED if instant is not None else DRY, None
        integral, wet_time, time = means[k]
        if time <= 0:                          # the first sample: nothing to average yet
            return instant, MEASURED if instant is not None else DRY, instant
        if wet_time < 0.5 * time:
            return None, DRY, instant
        return float(integral / time), MEASURED, instant


def _finite(sample):
    value, status, raw = sample
    if value is not None and not math.isfinite(value):
        value = None
    if raw is not None and not math.isfinite(raw):
        raw = None
    return value, status, raw
