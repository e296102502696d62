"""Still-water validation (English et al. 2022, Sect. 4.1): how far a run is from hydrostatics.

From the last frame of a ``result.h5`` of water at rest (depth ``H`` from the case) it measures:

- ``wall_flat`` / ``wall_corner``: RMS of the wall pressure of the boundary layer nearest the
  fluid against ``rho0 g (H - z)`` at each particle's interface point, over the flat bed and side
  walls and over the wedge and the corners (within 2h of a corner point), as fractions of
  ``rho0 g H``. The wall pressure is the mDBC field ``wall_pressure`` (the ghost-node fit read at
  the interface); DBC has no such field, so its particles' own pressure is used.
- ``particle_flat`` / ``particle_corner``: the same for the particles' own pressure against the
  hydrostatic pressure at their own depth (what Eq. 12 extrapolates to).
- ``fluid``: RMS of fluid pressure against ``rho0 g (H - z)``, every fluid particle (Fig. 4).

``H`` is the water's depth as filled: the first frame's highest fluid particle plus dp/2.
- ``gap``: mean height of the lowest fluid particle of each dp-wide column over the flat bed,
  minus dp/2, in units of dp (0 when the fluid rests on the wall as on the lattice).
- ``kinetic_energy``: total fluid kinetic energy in the frame (Fig. 5).
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from engine.case import TankShape, case_from_dict
from engine.geometry import BOUNDARY, FLUID, interface_points, wetted_facets


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else float("nan")


def _corner_points(facets) -> np.ndarray:
    """Facet end points where two wetted facets meet at an angle (tank corners, wedge)."""
    pts = np.concatenate([facets.a, facets.b])
    normals = np.concatenate([facets.normal, facets.normal])
    corners = []
    for p, n in zip(pts, normals):
        same = np.all(np.isclose(pts, p, atol=1e-9), axis=1)
        if np.any(np.abs(np.einsum("md,d->m", normals[same], n)) < 1 - 1e-6):
            corners.append(p)
    return np.unique(np.round(np.array(corners), 12), axis=0) if corners else np.zeros((0, 2))


def still_water_metrics(path: str | Path) -> dict:
    with h5py.File(path, "r") as f:
        case = case_from_dict(json.loads(f.attrs["case"]))
        names = sorted(f["frames"])
        frame = f["frames"][names[-1]]
        data = {k: frame[k][...] for k in frame}
        t = float(frame.attrs["time"])
        first = f["frames"][names[0]]
        top = first["position"][...][first["kind"][...] == FLUID, -1].max()
    dp, h, rho0 = case.dp, case.h, case.fluid.rho0
    g = case.gravity_magnitude
    # The water's surface as filled (the lattice holds whole layers: a 0.5 m box at dp = 0.04
    # holds 12, up to 0.48 m), not the box's top.
    surface = top + 0.5 * dp
    bottom = min(s.min[-1] for s in case.geometry.fluid)
    depth = surface - bottom
    scale = rho0 * g * depth
    kind, pos, press = data["kind"], data["position"], data["pressure"]
    bnd = kind == BOUNDARY
    bpos = pos[bnd]
    facets = wetted_facets(case)
    iface, dist = interface_points(facets, bpos, dp)
    layer0 = dist < dp * (1 - 1e-6)
    wet = iface[:, -1] <= surface
    corners = _corner_points(facets)
    near_corner = np.zeros(len(bpos), bool)
    for c in corners:
        near_corner |= np.linalg.norm(iface - c, axis=1) < 2 * h
    solid_of_tank = [k for k, s in enumerate(case.geometry.solids) if isinstance(s, TankShape)]
    from scipy.spatial import cKDTree
    _, nearest = cKDTree(facets.a * 0.5 + facets.b * 0.5).query(iface)
    on_tank = np.isin(facets.solid[nearest], solid_of_tank)
    corner = near_corner | ~on_tank
    wall = data.get("wall_pressure", press[bnd])
    wall = wall[: len(bpos)]
    err_wall = (wall - rho0 * g * (surface - iface[:, -1])) / scale
    err_part = (press[bnd] - rho0 * g * (surface - bpos[:, -1])) / scale
    sel_flat, sel_corner = layer0 & wet & ~corner, layer0 & wet & corner
    fl = kind == FLUID
    fpos = pos[fl]
    err_fluid = (press[fl] - rho0 * g * (surface - fpos[:, -1])) / scale
    out = {"time": t, "dp": dp, "depth": depth, "n_fluid": int(fl.sum()),
           "n_wall_flat": int(sel_flat.sum()), "n_wall_corner": int(sel_corner.sum()),
           "wall_flat": _rms(err_wall[sel_flat]), "wall_corner": _rms(err_wall[sel_corner]),
           "particle_flat": _rms(err_part[sel_flat]),
           "particle_corner": _rms(err_part[sel_corner]),
           "fluid": _rms(err_fluid), "gap": _bed_gap(case, facets, fpos),
           "kinetic_energy": float(0.5 * rho0 * dp ** case.dimension *
                                   np.sum(data["velocity"][fl] ** 2))}
    return out


def _bed_gap(case, facets, fpos) -> float:
    """Mean lowest-fluid height above the flat bed, minus dp/2, in dp: columns of width dp on
    every upward horizontal facet, 2h clear of its ends (the corners)."""
    dp, h = case.dp, case.h
    gaps = []
    for a, b, n in zip(facets.a, facets.b, facets.normal):
        if n[-1] < 1 - 1e-9:
            continue
        x0, x1 = sorted((a[0], b[0]))
        for lo in np.arange(x0 + 2 * h, x1 - 2 * h, dp):
            sel = (fpos[:, 0] >= lo) & (fpos[:, 0] < lo + dp)
            if case.dimension == 3:
                y0, y1 = sorted((a[1], b[1]))
                sel &= (fpos[:, 1] > y0 + 2 * h) & (fpos[:, 1] < y1 - 2 * h)
            if sel.any():
                gaps.append(fpos[sel, -1].min() - a[-1] - 0.5 * dp)
    return float(np.mean(gaps) / dp) if gaps else float("nan")
