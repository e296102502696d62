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
from numba import njit
from scipy.spatial import cKDTree

from engine.case import Case
from engine.eos import hydrostatic_density, tait_b, tait_pressure
from engine.geometry.facets import Facets, surface_distance
from engine.geometry.regions import TOL, Region
from engine.kernels import wendland_alpha, wendland_grad_coef

BAND = 4.0          # spacings from a non-fitting wall within which the fluid is packed
ITERATIONS = 400
STEP = 0.1          # largest move of a particle per iteration [dp]
HELD_SUM = 0.8      # kernel sum below which a particle is taken to be near a free surface
CONVERGED = 1e-3    # mean residual acceleration over |g| at which packing stops
PLATEAU = 60        # iterations without a 1 % fall in the residual after which it stops
MOMENTUM = 0.9
SKIN = 0.5          # dp: margin of the neighbour lists, rebuilt after a move of half of it


def unfitted(facets: Facets, origin: np.ndarray, dp: float) -> np.ndarray:
    """Facets the fluid lattice does not fit: not axis-aligned, or on a plane off the lattice's
    cell faces ``origin + i dp``."""
    out = np.ones(len(facets.a), bool)
    for m, (a, n) in enumerate(zip(facets.a, facets.normal)):
        axis = int(np.argmax(np.abs(n)))
        if abs(abs(n[axis]) - 1.0) < 1e-12:
            cells = (a[axis] - origin[axis]) / dp
            out[m] = abs(cells - round(cells)) > 1e3 * TOL
    return out


def subset(facets: Facets, sel: np.ndarray) -> Facets:
    """The rows ``sel`` and all mesh triangles (which the lattice never fits)."""
    return facets.select(sel)


def hydrostatic(case: Case, depth: np.ndarray):
    """Density and pressure of still water ``depth`` below its surface (Eq. 7)."""
    b = tait_b(case.c0, case.fluid.rho0)
    rho = hydrostatic_density(depth, case.fluid.rho0, case.gravity_magnitude, b)
    return rho, tait_pressure(rho, b, 1.0 / case.fluid.rho0)


class _Pairs:
    """Neighbour pairs of the band particles within 2h + SKIN dp (with the held particles and
    among themselves), rebuilt once a band particle has moved SKIN/2 since the last build."""

    def __init__(self, case, fixed, fixed_surf):
        self.case, self.fixed = case, fixed
        self.fixed_state = hydrostatic(case, fixed_surf - fixed[:, -1])   # they do not move
        self.tree_fixed = cKDTree(fixed)
        self.reach = 2 * case.h + SKIN * case.dp
        self.built_at = None

    def update(self, x):
        if self.built_at is not None and np.max(
                np.linalg.norm(x - self.built_at, axis=1)) < 0.5 * SKIN * self.case.dp:
            return
        tree = cKDTree(x)
        held = tree.sparse_distance_matrix(self.tree_fixed, self.reach, output_type="ndarray")
        own = tree.sparse_distance_matrix(tree, self.reach, output_type="ndarray")
        own = own[own["i"] != own["j"]]
        self.held = (held["i"], held["j"])
        self.own = (own["i"], own["j"])
        self.built_at = x.copy()


def _residual(case, x, surf, pairs: _Pairs):
    """Acceleration of the band particles ``x`` under the hydrostatic pressure field (Eq. 5, no
    viscosity: the water is at rest) and gravity, and their kernel sums."""
    dim, h = case.dimension, case.h
    mass = case.fluid.rho0 * case.dp ** dim
    alpha, grad = wendland_alpha(dim, h), wendland_grad_coef(dim, h)
    rho_i, p_i = hydrostatic(case, surf - x[:, -1])
    acc = np.tile(np.asarray(case.gravity_vector, float), (len(x), 1))
    ksum = mass / rho_i * alpha
    for (i, j), pts, (rho, p) in ((pairs.held, pairs.fixed, pairs.fixed_state),
                                  (pairs.own, x, (rho_i, p_i))):
        _add_pair_terms(i, j, x, pts, rho_i, p_i, rho, p, mass, h, alpha, grad, acc, ksum)
    return acc, ksum


@njit(cache=True)
def _add_pair_terms(i, j, x, pts, rho_i, p_i, rho_j, p_j, mass, h, alpha, grad, acc, ksum):
    """Eq. 5's pressure term (no viscosity) and the kernel sum over the pairs (i, j)."""
    dim = x.shape[1]
    for k in range(len(i)):
        a, b = i[k], j[k]
        r2 = 0.0
        for d in range(dim):
            r2 += (x[a, d] - pts[b, d]) ** 2
        q = np.sqrt(r2) / h
        if q >= 2.0:
            continue
        t = 1.0 - 0.5 * q
        s = -mass * (p_i[a] + p_j[b]) / (rho_i[a] * rho_j[b]) * grad * t ** 3
        for d in range(dim):
            acc[a, d] += s * (x[a, d] - pts[b, d])
        ksum[a] += mass / rho_j[b] * alpha * t ** 4 * (2 * q + 1)


class _Nearness:
    """Which moving points lie within some distance of fixed geometry, searching again only
    where it may be so: the last distance found (capped at ``cap``) less the distance moved
    since is a lower bound (searching a fine mesh is the costly part of packing)."""

    def __init__(self, distance, x, cap: float):
        self.distance, self.cap = distance, cap
        self.at, self.d = x.copy(), self._search(x)

    def _search(self, x):
        return np.minimum(self.distance(x, self.cap), self.cap)

    def within(self, x, level: float) -> np.ndarray:
        """Indices of the points of ``x`` nearer than ``level``. Any point and its distance
        bound every other position (triangle inequality), so each search is kept."""
        bound = self.d - np.linalg.norm(x - self.at, axis=1)
        idx = np.nonzero(bound < level)[0]
        d = self._search(x[idx])
        self.at[idx], self.d[idx] = x[idx], d
        return idx[d < level]


def _contacts(x, near: Facets, nearness: _Nearness, dp: float):
    """Particles touching a wall (dp/2 off it, within 2 % of dp) and, for each wall they touch,
    the unit vectors out of it: ``(rows, outward (k, m, dim), touching (k, m))``."""
    reach = (0.5 + 0.02) * dp
    rows = nearness.within(x, reach)
    offset = x[rows][:, None, :] - near.foot_points(x[rows])
    dist = np.linalg.norm(offset, axis=2)
    touching = dist < reach
    out = offset / np.where(dist > 0, dist, 1.0)[..., None]
    return rows, out, touching


def _hold_in_contact(vec, contacts):
    """Remove the part of ``vec`` (a residual, or a step) that pushes a particle into a wall it
    touches, for every wall it touches (a particle in a corner touches two): the walls hold it
    there, as the run's no-penetration does."""
    rows, out, touching = contacts
    if len(rows) == 0:
        return
    v = vec[rows]
    for _ in range(2):                 # two passes settle a corner of two walls
        for m in range(out.shape[1]):
            on = touching[:, m]
            push = np.minimum(np.einsum("kd,kd->k", v[on], out[on, m]), 0.0)
            v[on] -= push[:, None] * out[on, m]
    vec[rows] = v


def _solid_distance(regions):
    def distance(x, reach):
        return np.min([r.distance(x, reach) for r in regions], axis=0, initial=np.inf)
    return distance


def _stuck(trial, solids: _Nearness, dp):
    """Mask of the trial positions closer than dp/2 to a solid (they are not taken)."""
    near = np.zeros(len(trial), bool)
    near[solids.within(trial, (0.5 - TOL) * dp)] = True
    return near


def pack(case: Case, fluid: np.ndarray, surface: np.ndarray, bpos: np.ndarray,
         bsurface: np.ndarray, regions: list[Region], near: Facets) -> np.ndarray:
    """``fluid`` positions with the particles within BAND dp of the facets ``near`` packed
    (see the module docstring); ``surface`` is the free-surface height above each fluid point,
    ``bsurface`` the one the walls' particles take their hydrostatic pressure from. Stops when
    the mean residual is below CONVERGED |g| or has not fallen by 1 % in PLATEAU iterations."""
    if len(near) == 0 or len(fluid) == 0:
        return fluid
    dp, g = case.dp, case.gravity_magnitude
    band = np.nonzero(surface_distance(near, fluid, BAND * dp) < BAND * dp)[0]
    if len(band) == 0:
        return fluid
    others = np.setdiff1d(np.arange(len(fluid)), band)
    pairs = _Pairs(case, np.concatenate([bpos, fluid[others]]),
                   np.concatenate([bsurface, surface[others]]))
    x, surf = fluid[band].copy(), surface[band]
    gain = STEP * dp / g          # a residual of |g| moves a particle by STEP dp
    velocity = np.zeros_like(x)
    best, since = np.inf, 0
    walls = _Nearness(lambda p, reach: surface_distance(near, p, reach), x, 2 * dp)
    solids = _Nearness(_solid_distance(regions), x, 2 * dp)
    for _ in range(ITERATIONS):
        pairs.update(x)
        contacts = _contacts(x, near, walls, dp)
        acc, ksum = _residual(case, x, surf, pairs)
        acc[ksum < HELD_SUM] = 0.0
        _hold_in_contact(acc, contacts)
        residual = np.mean(np.linalg.norm(acc, axis=1))
        if residual < CONVERGED * g:
            break
        best, since = (residual, 0) if residual < 0.99 * best else (best, since + 1)
        if since >= PLATEAU:
            break
        # Heavy-ball iterations (momentum MOMENTUM): the residual near the wall is stiff along
        # the normal and soft along it, where plain descent would crawl.
        velocity = MOMENTUM * velocity + gain * acc
        size = np.linalg.norm(velocity, axis=1)
        big = size > STEP * dp
        velocity[big] *= (STEP * dp / size[big])[:, None]
        _hold_in_contact(velocity, contacts)
        trial = x + velocity
        stuck = _stuck(trial, solids, dp)
        velocity[stuck] = 0.0
        trial[stuck] = x[stuck]
        x = trial
    out = fluid.copy()
    out[band] = x
    return out
