"""Fluid packed against walls that the lattice does not fit (hydrostatic particle packing).

The fluid's lattice fits a wall that lies on it (a tank aligned with it): its first layer sits
dp/2 from the surface, the mirror of the wall's outer layer. Against a slope, or a face offset
from the lattice, the lattice leaves voids and overlaps of up to a spacing along the wall; the
water then sinks into the voids once the run starts, and still water never comes to rest (on the
paper's wedge, a kinetic energy growing past 1 J/m in a second instead of staying below 0.01).
So next to such walls the fill is made to fit:

1. the lattice keeps its points from one spacing off the wall on, and a row of particles is put
   at the ghost nodes of the wall's outer layer (dp/2 outside the surface, spaced as the wall's
   particles are), so the band holds the right amount of water;
2. the particles within BAND spacings of the wall are then moved, with the walls' particles and
   the rest of the fluid held, until on each of them the SPH pressure force of the hydrostatic
   field (Eq. 5 with the densities of Eq. 7) balances gravity: overdamped iterations, moving each
   particle along its residual acceleration by at most STEP dp, never closer than dp/2 to a solid;
   one held there that the field pushes further in is in equilibrium against the wall.
   Particles near a free surface (kernel sum below HELD_SUM) are held: there the pressure vanishes
   and the truncated kernel would pull them out of the water.

The result is still water at rest against any wall, with the particle count of the volume.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from engine.case import Case
from engine.eos import hydrostatic_density, tait_b, tait_pressure
from engine.geometry.facets import Facets, surface_distance
from engine.geometry.regions import TOL, Region
from engine.kernels import wendland_alpha, wendland_grad_coef

BAND = 4.0          # spacings from a non-fitting wall within which the fluid is packed
ITERATIONS = 600
STEP = 0.1          # largest move of a particle per iteration [dp]
HELD_SUM = 0.8      # kernel sum below which a particle is taken to be near a free surface
CONVERGED = 1e-3    # mean residual acceleration over |g| at which packing stops
MOMENTUM = 0.9


def unfitted(facets: Facets, origin: np.ndarray, dp: float) -> np.ndarray:
    """Facets the fluid lattice does not fit: not axis-aligned, or on a plane off the lattice's
    cell faces ``origin + i dp``."""
    out = np.ones(len(facets), bool)
    for m, (a, n) in enumerate(zip(facets.a, facets.normal)):
        axis = int(np.argmax(np.abs(n)))
        if abs(abs(n[axis]) - 1.0) < 1e-12:
            cells = (a[axis] - origin[axis]) / dp
            out[m] = abs(cells - round(cells)) > 1e3 * TOL
    return out


def subset(facets: Facets, sel: np.ndarray) -> Facets:
    return Facets(facets.dim, facets.a[sel], facets.b[sel], facets.normal[sel], facets.solid[sel])


def hydrostatic(case: Case, depth: np.ndarray):
    """Density and pressure of still water ``depth`` below its surface (Eq. 7)."""
    b = tait_b(case.c0, case.fluid.rho0)
    rho = hydrostatic_density(depth, case.fluid.rho0, case.gravity_magnitude, b)
    return rho, tait_pressure(rho, b, 1.0 / case.fluid.rho0)


def _residual(case, pos, surf, fixed, fixed_surf, band, tree_fixed):
    """Acceleration of the band particles under the hydrostatic pressure field (Eq. 5, no
    viscosity: the water is at rest) and gravity, and their kernel sums."""
    dim, h = case.dimension, case.h
    mass = case.fluid.rho0 * case.dp ** dim
    alpha, grad = wendland_alpha(dim, h), wendland_grad_coef(dim, h)
    g = np.asarray(case.gravity_vector, float)
    x = pos[band]
    rho_i, p_i = hydrostatic(case, surf[band] - x[:, -1])
    acc = np.tile(g, (len(x), 1))
    ksum = mass / rho_i * alpha
    for pts, surfaces, own in ((fixed, fixed_surf, False), (x, surf[band], True)):
        tree = tree_fixed if not own else cKDTree(x)
        pairs = cKDTree(x).sparse_distance_matrix(tree, 2 * h, output_type="ndarray")
        i, j = pairs["i"], pairs["j"]
        if own:
            i, j = i[i != j], j[i != j]
        r = x[i] - pts[j]
        q = np.sqrt(np.einsum("kd,kd->k", r, r)) / h
        rho_j, p_j = hydrostatic(case, surfaces[j] - pts[j, -1])
        t = 1.0 - 0.5 * q
        s = -mass * (p_i[i] + p_j) / (rho_i[i] * rho_j) * grad * t ** 3
        np.add.at(acc, i, s[:, None] * r)
        np.add.at(ksum, i, mass / rho_j * alpha * t ** 4 * (2 * q + 1))
    return acc, ksum


def _hold_in_contact(vec, x, near: Facets, dp: float):
    """Remove the part of ``vec`` (a residual, or a step) that pushes a particle into a wall it
    touches (dp/2 off it, within 2 % of dp), for every wall it touches (a particle in a corner
    touches two): the walls hold it there, as the run's no-penetration does."""
    reach = (0.5 + 0.02) * dp
    touching = np.nonzero(surface_distance(near, x) < reach)[0]
    if len(touching) == 0:
        return
    p = x[touching]
    feet = near.foot_points(p)
    offset = p[:, None, :] - feet
    dist = np.linalg.norm(offset, axis=2)
    v = vec[touching]
    for _ in range(2):                 # two passes settle a corner of two walls
        for m in range(len(near)):
            on = dist[:, m] < reach
            out = offset[on, m] / dist[on, m][:, None]
            push = np.minimum(np.einsum("kd,kd->k", v[on], out), 0.0)
            v[on] -= push[:, None] * out
    vec[touching] = v


def _clear(trial, regions, dp):
    ok = np.ones(len(trial), bool)
    for r in regions:
        ok &= r.distance(trial) >= (0.5 - TOL) * dp
    return ok


def pack(case: Case, fluid: np.ndarray, surface: np.ndarray, bpos: np.ndarray,
         bsurface: np.ndarray, regions: list[Region], near: Facets) -> np.ndarray:
    """``fluid`` positions with the particles within BAND dp of the facets ``near`` packed
    (see the module docstring); ``surface`` is the free-surface height above each fluid point,
    ``bsurface`` the one the walls' particles take their hydrostatic pressure from."""
    if len(near) == 0 or len(fluid) == 0:
        return fluid
    dp = case.dp
    band = np.nonzero(surface_distance(near, fluid) < BAND * dp)[0]
    if len(band) == 0:
        return fluid
    pos = fluid.copy()
    others = np.setdiff1d(np.arange(len(fluid)), band)
    fixed = np.concatenate([bpos, fluid[others]])
    fixed_surf = np.concatenate([bsurface, surface[others]])
    tree_fixed = cKDTree(fixed)
    g = case.gravity_magnitude
    gain = STEP * dp / g          # a residual of |g| moves a particle by STEP dp
    velocity = np.zeros((len(band), case.dimension))
    for _ in range(ITERATIONS):
        acc, ksum = _residual(case, pos, surface, fixed, fixed_surf, band, tree_fixed)
        acc[ksum < HELD_SUM] = 0.0
        _hold_in_contact(acc, pos[band], near, dp)
        if np.mean(np.linalg.norm(acc, axis=1)) < CONVERGED * g:
            break
        # Heavy-ball iterations (momentum MOMENTUM): the residual near the wall is stiff along
        # the normal and soft along it, where plain descent would crawl.
        velocity = MOMENTUM * velocity + gain * acc
        size = np.linalg.norm(velocity, axis=1)
        big = size > STEP * dp
        velocity[big] *= (STEP * dp / size[big])[:, None]
        _hold_in_contact(velocity, pos[band], near, dp)
        trial = pos[band] + velocity
        stuck = ~_clear(trial, regions, dp)
        velocity[stuck] = 0.0
        trial[stuck] = pos[band[stuck]]
        pos[band] = trial
    return pos
