"""Probes sampled during a run: point pressure, water height, fluid kinetic energy.

- Pressure at a point: Shepard-normalised interpolation over fluid,
  ``sum_j p_j W V_j / sum_j W V_j``, valid where ``sum_j W V_j >= 0.5`` (else no sample).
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

from engine.case import KineticEnergyProbe, PressureProbe, SurgeFrontProbe, WaterHeightProbe

SHEPARD_MIN = 0.5
HEIGHT_THRESHOLD = 0.5


def write_probes_csv(f, records) -> None:
    """``probes.csv`` into the text file ``f``: one row per sampling time, one column per probe
    (``<name>_<units>``, empty where it had no value). ``records``: dicts with ``name``,
    ``units``, ``time`` and ``value``."""
    times = sorted({t for rec in records for t in rec["time"]})
    lookup = [dict(zip(rec["time"], rec["value"])) for rec in records]
    w = csv.writer(f)
    w.writerow(["time_s"] + [f"{rec['name']}_{rec['units'].replace('/', '_per_')}"
                             for rec in records])
    for t in times:
        w.writerow([repr(t)] + [repr(m[t]) if t in m else "" for m in lookup])


def probe_units(probe, dim: int) -> str:
    if isinstance(probe, PressureProbe):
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
    return best if math.isfinite(best) else default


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

    def __init__(self, case, backend, facets):
        self.case, self.backend = case, backend
        dim, dp = case.dimension, case.dp
        lo, hi = case.domain_bounds()
        self.lines = {}
        for p in case.probes:
            if isinstance(p, WaterHeightProbe):
                z0 = p.z_min if p.z_min is not None else bed_elevation(facets, p.position, lo[-1])
                z1 = p.z_max if p.z_max is not None else hi[-1]
                self.lines[p.name] = (z0, np.arange(z0, z1 + 0.25 * dp, 0.25 * dp))
        self.units = {p.name: probe_units(p, dim) for p in case.probes}

    def sample(self) -> dict[str, float | None]:
        """Value of every probe now; None where a pressure probe has too little fluid around."""
        out: dict[str, float | None] = {}
        if not self.case.probes:
            return out
        if any(isinstance(p, PressureProbe) for p in self.case.probes):
            self.backend.refresh_pressures()
        for p in self.case.probes:
            if isinstance(p, PressureProbe):
                sw, spw = self.backend.probe_point_sums(p.position)
                out[p.name] = float(spw / sw) if sw >= SHEPARD_MIN else None
            elif isinstance(p, WaterHeightProbe):
                z0, zs = self.lines[p.name]
                s = self.backend.probe_line(p.position, zs)
                out[p.name] = surface_from_profile(zs, s, HEIGHT_THRESHOLD)
            elif isinstance(p, KineticEnergyProbe):
                out[p.name] = self.backend.probe_kinetic_energy()
            elif isinstance(p, SurgeFrontProbe):
                b = self.backend
                fluid = b.host_arrays()["position"][b.nb:b.nb + b.nfa]
                out[p.name] = surge_front(p, self.case.dp, self.case.h, np.asarray(fluid))
        return {k: (v if v is None or math.isfinite(v) else None) for k, v in out.items()}
