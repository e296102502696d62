"""What one particle does in a step: the per-particle bodies shared by the CPU and GPU loops.

:func:`particle_functions` builds, for one feature set, a function per particle-level task
(gather its neighbour sums, extrapolate its ghost density, advance it by a half step) on top of
the shared physics of :mod:`engine.kernels`, :mod:`engine.eos`, :mod:`engine.forces` and
:mod:`engine.mdbc`, and compiles them with the caller's compiler: ``numba.njit`` for the CPU
loops (:mod:`engine.backends.cpu_kernels`, a ``prange`` over particles) or
``numba.cuda.jit(device=True)`` for the GPU kernels (:mod:`engine.backends.cuda_kernels`, one
thread per particle). The features are closure constants, so a DBC run has no mDBC code, a run
without diffusion no diffusion term and a 2D run no y arithmetic, on either backend.

The bodies call the physics and the cell-walk helpers of :mod:`engine.neighbours` by global
name; :func:`specialise` gives each compiled copy a globals mapping with the backend's compiled
versions of them and a name carrying the feature variant.
Closure cells then hold only the feature constants, which keeps Numba's on-disk cache valid
across processes (a compiled function in a closure cell would change the cache key each run),
and each variant gets its own cache entry.

Array layout (structure of arrays): ``pos[d, i]`` (float64), ``vel[d, i]``, ``rho[i]``,
``press[i]``; boundary particles occupy ``0..nb``, active fluid ``nb..nb+nfa``. Arrays holding
fluid-only values (``acc``, ``pos_n``, ``vel_n``, ``vrate``, ``status``) are indexed from 0 for
particle nb. Neighbours are found through the cell tables ``bstart``/``fstart`` (cells of 2h, a
row of up to three x-adjacent cells is one contiguous range, see ``neighbours.row_cells``).
"""

from __future__ import annotations

import math
import types

import numpy as np

from engine import eos, forces, kernels, mdbc
from engine.backends.features import DIFFUSION_CODES, Features
from engine.eos import tait_density, tait_pressure
from engine.forces import (artificial_viscosity, concentration_sums, continuity_term,
                           density_diffusion_term, hydrostatic_density_difference,
                           hydrostatic_scale, momentum_factor, viscous_dt_rate)
from engine.kernels import wendland_grad_factor, wendland_w
from engine.literals import single_precision, typed_literals
from engine.mdbc import boundary_density, solve_ghost_system_2d, solve_ghost_system_3d
from engine.neighbours import (cell_key, face_gap2, key_cell, point_cell, row_cells,
                               row_span)

# Status codes written by the corrector for each fluid particle; OUTFLOW marks a particle an
# open boundary removes (it left through an outlet, or drifted into an inlet's buffer).
OK, RHO_OUT, LEFT_DOMAIN, NOT_FINITE, OUTFLOW = 0, 1, 2, 3, 4
# Open boundaries: zone types, the columns of the zone table, what a step does to a particle.
INLET, OUTLET = 1, 2
Z_CORNER, Z_NORMAL, Z_EDGE1, Z_EDGE2, Z_LEN1, Z_LEN2, Z_DEPTH, Z_LEVEL = 0, 3, 6, 9, 12, 13, 14, 15
Z_IMPOSED, Z_COLUMNS = 16, 17      # 1 where an outlet's speed is imposed
STAY, REMOVE, TO_BUFFER, TO_FLUID = 0, 1, 2, 3
# The open boundaries' counts: the ledger's five (engine.open_boundaries.LEDGER), then each
# zone's buffer particles now.
LEDGER_SIZE = 5

PHYSICS = {
    "wendland_w": kernels.wendland_w, "wendland_grad_factor": kernels.wendland_grad_factor,
    "tait_pressure": eos.tait_pressure, "tait_density": eos.tait_density,
    "continuity_term": forces.continuity_term,
    "density_diffusion_term": forces.density_diffusion_term,
    "hydrostatic_density_difference": forces.hydrostatic_density_difference,
    "hydrostatic_scale": forces.hydrostatic_scale,
    "artificial_viscosity": forces.artificial_viscosity,
    "momentum_factor": forces.momentum_factor, "viscous_dt_rate": forces.viscous_dt_rate,
    "solve_ghost_system_2d": mdbc.solve_ghost_system_2d,
    "solve_ghost_system_3d": mdbc.solve_ghost_system_3d,
    "boundary_density": mdbc.boundary_density,
    "concentration_sums": forces.concentration_sums,
}


class KernelSet:
    """The compiled loops of one feature set, as attributes (CPU dispatchers or GPU kernels)."""

    def __init__(self, **loops):
        self.__dict__.update(loops)
        self.names = sorted(loops)


def specialise(fn, namespace: dict, variant: str):
    """``fn`` with the names in ``namespace`` bound in its globals, named for ``variant``."""
    env = dict(fn.__globals__)
    env.update(namespace)
    clone = types.FunctionType(fn.__code__, env, fn.__name__, fn.__defaults__, fn.__closure__)
    clone.__qualname__ = f"{fn.__qualname__}__{variant.replace('-', '_')}"
    clone.__doc__ = fn.__doc__
    return clone


def compiled_physics(device, precision: str = "float64") -> dict:
    """The physics functions compiled with ``device``, by name; for float32 each with its
    module's float constants and literals as float32 (``engine.literals``), so that float32
    arguments give float32 arithmetic throughout."""
    if precision == "float64":
        return {name: device(fn) for name, fn in PHYSICS.items()}
    return {name: device(specialise(fn, single_precision(fn.__globals__), precision))
            for name, fn in PHYSICS.items()}


# Bound in the bodies' globals by particle_functions, per feature set (see separation_in):
# the helpers, and the pair arithmetic's type with its literals (float32 or float64).
separation = wall_contact_at = point_sums_at = shift_at = wall_normal_force_at = None
linear_fit_at = zone_coordinates_at = no_forces_at = None
REAL = ZERO = ONE = HALF = None


def separation_in(dim: int):
    """``separation(x, y, z, pos, j)``: the offset ``(x, y, z) - r_j`` of a point from particle
    ``j`` and its squared length, with no y arithmetic in 2D (``dim`` is a compile-time
    constant of the closure). The difference is taken in float64 (the positions' type) and
    then rounded to the pair arithmetic's type ``REAL``: a neighbour's offset is small, so in
    float32 it keeps its relative precision however far from the origin the pair is (the role
    of DualSPHysics' cell-relative positions)."""
    def separation(x, y, z, pos, j):
        rx, rz = REAL(x - pos[0, j]), REAL(z - pos[dim - 1, j])
        ry = REAL(y - pos[1, j]) if dim == 3 else ZERO
        return rx, ry, rz, rx * rx + ry * ry + rz * rz
    return separation


def wall_contact_in(dim: int, no_penetration: bool):
    """``wall_contact_at(i, b, pos, vel, normal, prm)`` for ``dim`` dimensions, with or without
    the no-penetration correction (compile-time constants of the closure, as
    :func:`separation_in`)."""
    DIM, NOPEN = dim, no_penetration

    def wall_contact_at(i, b, pos, vel, normal, prm):
        """Depth of fluid particle ``i`` behind the interface of its nearest boundary particle
        ``b`` (the plane through ``r_b + n_b`` normal to ``n_b``; negative in front of it). With
        no-penetration, a particle closer than dp/2 to that plane (where fluid rests against a
        wall) loses its velocity towards it (relative to the wall), and one behind it is put back
        on it; the depth after that is returned. Waiting until a particle is behind the plane
        lets impacts through softer but pumps energy into still water at acute corners (the
        wedge's kinetic energy grows 100-fold in 2 s: docs/validation.md)."""
        nx, nz = normal[0, b], normal[DIM - 1, b]
        ny = normal[1, b] if DIM == 3 else 0.0
        inv = 1.0 / math.sqrt(nx * nx + ny * ny + nz * nz)
        nx, ny, nz = nx * inv, ny * inv, nz * inv
        d = (pos[0, i] - pos[0, b] - normal[0, b]) * nx + \
            (pos[DIM - 1, i] - pos[DIM - 1, b] - normal[DIM - 1, b]) * nz
        if DIM == 3:
            d += (pos[1, i] - pos[1, b] - normal[1, b]) * ny
        if NOPEN and d < prm.contact:
            u = (vel[0, i] - vel[0, b]) * nx + (vel[DIM - 1, i] - vel[DIM - 1, b]) * nz
            if DIM == 3:
                u += (vel[1, i] - vel[1, b]) * ny
            u = min(u, 0.0)
            push = max(-d, 0.0)
            vel[0, i] -= u * nx
            vel[DIM - 1, i] -= u * nz
            pos[0, i] += push * nx
            pos[DIM - 1, i] += push * nz
            if DIM == 3:
                vel[1, i] -= u * ny
                pos[1, i] += push * ny
            d = max(d, 0.0)
        return -d
    return wall_contact_at


def shift_in(dim: int):
    """``shift_at(i, ii, pos, vel, dt, shift, prm)`` for ``dim`` dimensions (a compile-time
    constant of the closure, as :func:`separation_in`)."""
    DIM = dim

    def shift_at(i, ii, pos, vel, dt, shift, prm):
        """Fick shifting (Eqs. 13-14) of fluid particle ``i``: ``-A h |u| dt grad C``, none at
        the free surface (div r below TFS), scaled by ``(div r - TFS)/(dim - TFS)`` near it
        (DualSPHysics' rule), at most ``prm.shift_cap`` long."""
        divr = shift[DIM, ii]
        if divr < prm.shift_tfs:
            return
        u2 = vel[0, i] * vel[0, i] + vel[DIM - 1, i] * vel[DIM - 1, i]
        if DIM == 3:
            u2 += vel[1, i] * vel[1, i]
        k = -prm.shift_ah * math.sqrt(u2) * dt * (divr - prm.shift_tfs) * prm.shift_inv_span
        sx, sz = k * shift[0, ii], k * shift[DIM - 1, ii]
        sy = k * shift[1, ii] if DIM == 3 else 0.0
        size = math.sqrt(sx * sx + sy * sy + sz * sz)
        scale = prm.shift_cap / size if size > prm.shift_cap else 1.0
        pos[0, i] += scale * sx
        pos[DIM - 1, i] += scale * sz
        if DIM == 3:
            pos[1, i] += scale * sy
    return shift_at


def point_sums_in(dim: int):
    """``point_sums_at(px, py, pz, pos, rho, press, fstart, nx, ny, nz, prm)`` for ``dim``
    dimensions (a compile-time constant of the closure, as :func:`separation_in`)."""
    DY0, DY1 = (-1, 2) if dim == 3 else (0, 1)

    def point_sums_at(px, py, pz, pos, rho, press, fstart, nx, ny, nz, prm):
        """Probes: ``(sum_j V_j W, sum_j p_j V_j W)`` over the fluid around a point."""
        cx, cy, cz, fx, fy, fz = point_cell(px, py, pz, nx, ny, nz, prm)
        sw = 0.0
        spw = 0.0
        for dz in range(-1, 2):
            for dy in range(DY0, DY1):
                lo, hi = row_cells(dy, dz, cx, cy, cz, fx, fy, fz, nx, ny, prm.cell,
                                   prm.support2)
                for j in range(fstart[lo], fstart[hi]):
                    r2 = separation(px, py, pz, pos, j)[3]
                    if r2 < prm.support2:
                        vw = prm.mass / rho[j] * wendland_w(math.sqrt(r2) * prm.inv_h,
                                                            prm.alpha_d)
                        sw += vw
                        spw += vw * press[j]
        return sw, spw
    return point_sums_at


def wall_force_in(dim: int, moving: bool):
    """``wall_normal_force_at(b, pos, vel, rho, normal, fstart, nx, ny, nz, prm)`` for ``dim``
    dimensions, with or without moving walls (compile-time constants of the closure, as
    :func:`separation_in`)."""
    DIM, MOVING = dim, moving
    DY0, DY1 = (-1, 2) if dim == 3 else (0, 1)

    def wall_normal_force_at(b, pos, vel, rho, normal, fstart, nx, ny, nz, prm):
        """mDBC: the force of the fluid on boundary particle ``b`` into its wall, ``-F . n_b``
        with ``n_b`` its unit normal: the reaction to the pair forces of Eq. 5 (pressure and
        artificial viscosity) that ``b`` exerts on its fluid neighbours, from the densities
        now [N in 3D, N/m in 2D]."""
        h, eta2, mass, support2 = REAL(prm.h), REAL(prm.eta2), REAL(prm.mass), REAL(prm.support2)
        inv_h, grad_coef = REAL(prm.inv_h), REAL(prm.grad_coef)
        b_coef, inv_rho0 = REAL(prm.b_coef), REAL(prm.inv_rho0)
        xb, zb = pos[0, b], pos[DIM - 1, b]
        yb = pos[1, b] if DIM == 3 else 0.0
        vxb = vel[0, b] if MOVING else ZERO
        vzb = vel[DIM - 1, b] if MOVING else ZERO
        vyb = vel[1, b] if MOVING and DIM == 3 else ZERO
        rhob = rho[b]
        inv_rhob = ONE / rhob
        pb = tait_pressure(rhob, b_coef, inv_rho0)
        fx = fy = fz = ZERO
        cx, cy, cz, ox, oy, oz = point_cell(xb, yb, zb, nx, ny, nz, prm)
        for dz in range(-1, 2):
            for dy in range(DY0, DY1):
                lo, hi = row_cells(dy, dz, cx, cy, cz, ox, oy, oz, nx, ny, prm.cell,
                                   prm.support2)
                for j in range(fstart[lo], fstart[hi]):
                    rx, ry, rz, r2 = separation(xb, yb, zb, pos, j)
                    if r2 >= support2:
                        continue
                    fac = wendland_grad_factor(math.sqrt(r2) * inv_h, grad_coef)
                    vdotr = (vxb - vel[0, j]) * rx + (vzb - vel[DIM - 1, j]) * rz
                    if DIM == 3:
                        vdotr += (vyb - vel[1, j]) * ry
                    rhoj = rho[j]
                    visc = artificial_viscosity(vdotr, r2, h, REAL(prm.alpha_c0_bound),
                                                HALF * (rhob + rhoj), eta2)
                    sf = mass * momentum_factor(pb, tait_pressure(rhoj, b_coef, inv_rho0),
                                                inv_rhob, ONE / rhoj, visc, mass, fac)
                    fx += sf * rx
                    fy += sf * ry
                    fz += sf * rz
        nxb, nzb = normal[0, b], normal[DIM - 1, b]
        nyb = normal[1, b] if DIM == 3 else ZERO
        return -(fx * nxb + fy * nyb + fz * nzb) / math.sqrt(nxb * nxb + nyb * nyb + nzb * nzb)
    return wall_normal_force_at


def linear_fit_in(dim: int):
    """``linear_fit_at(gx, gy, gz, px, py, pz, pos, rho, field, fstart, nx, ny, nz, prm)`` for
    ``dim`` dimensions (a compile-time constant of the closure, as :func:`separation_in`)."""
    DIM = dim
    DY0, DY1 = (-1, 2) if dim == 3 else (0, 1)

    def linear_fit_at(gx, gy, gz, px, py, pz, pos, rho, field, fstart, nx, ny, nz, prm):
        """The first-order consistent fit of ``field`` over the fluid around the point ``g``
        (Eqs. 9-10, the mDBC ghost system; ``field`` is ``rho`` for mDBC): ``(kernel sum,
        Shepard sum, value at g, (p - g) . gradient, condition number)``, the arguments of
        :func:`engine.mdbc.boundary_density` for the value at ``p``. mDBC's ghost nodes and the
        open boundaries' mirror points both read the fluid through it."""
        h, inv_h, support2 = REAL(prm.h), REAL(prm.inv_h), REAL(prm.support2)
        mass, alpha_d, grad_coef = REAL(prm.mass), REAL(prm.alpha_d), REAL(prm.grad_coef)
        cx, cy, cz, fx, fy, fz = point_cell(gx, gy, gz, nx, ny, nz, prm)
        # Rows/columns 1.. of the scaled matrix are sum V (-h F) u_r u_c / h: symmetric, so
        # only the upper triangle is summed.
        a00 = a01 = a02 = a03 = a10 = a11 = a12 = a13 = ZERO
        a20 = a22 = a23 = a30 = a33 = ZERO
        b0 = b1 = b2 = b3 = ZERO
        for dz in range(-1, 2):
            for dy in range(DY0, DY1):
                lo, hi = row_cells(dy, dz, cx, cy, cz, fx, fy, fz, nx, ny, prm.cell,
                                   prm.support2)
                for j in range(fstart[lo], fstart[hi]):
                    ux, uz = REAL(pos[0, j] - gx), REAL(pos[DIM - 1, j] - gz)
                    uy = REAL(pos[1, j] - gy) if DIM == 3 else ZERO
                    r2 = ux * ux + uy * uy + uz * uz
                    if r2 >= support2:
                        continue
                    q = math.sqrt(r2) * inv_h
                    fj = field[j]
                    vol = mass / rho[j]
                    vw = vol * wendland_w(q, alpha_d)
                    # h grad_g W_gj = h F (r_g - r_j) = -h F u, times the volume.
                    vf = -vol * h * wendland_grad_factor(q, grad_coef)
                    wx, wz = vf * ux, vf * uz
                    ux, uz = ux * inv_h, uz * inv_h
                    a00 += vw
                    a01 += vw * ux
                    a02 += vw * uz
                    a10 += wx
                    a11 += wx * ux
                    a12 += wx * uz
                    a20 += wz
                    a22 += wz * uz
                    b0 += vw * fj
                    b1 += wx * fj
                    b2 += wz * fj
                    if DIM == 3:
                        wy = vf * uy
                        uy = uy * inv_h
                        a03 += vw * uy
                        a13 += wx * uy
                        a23 += wz * uy
                        a30 += wy
                        a33 += wy * uy
                        b3 += wy * fj
        dxp, dzp = REAL(px - gx), REAL(pz - gz)
        if DIM == 2:
            f_g, sx, sz, cond = solve_ghost_system_2d(a00, a01, a02, a10, a11, a12,
                                                      a20, a12, a22, b0, b1, b2)
            slope = (dxp * sx + dzp * sz) * inv_h
        else:
            # Unknowns ordered (value, x, z, y) to share the 2D accumulation above.
            f_g, sx, sz, sy, cond = solve_ghost_system_3d(
                a00, a01, a02, a03, a10, a11, a12, a13, a20, a12, a22, a23,
                a30, a13, a23, a33, b0, b1, b2, b3)
            slope = (dxp * sx + REAL(py - gy) * sy + dzp * sz) * inv_h
        return a00, b0, f_g, slope, cond
    return linear_fit_at


def no_forces_in(dim: int, near_wall: bool):
    """``no_forces_at(ii, i, acc, drho, vrate, near)``: particle ``i`` (fluid row ``ii``)
    without forces, density rate, viscous rate or nearest wall particle."""
    DIM, NEAR = dim, near_wall

    def no_forces_at(ii, i, acc, drho, vrate, near):
        for d in range(DIM):
            acc[d, ii] = ZERO
        drho[i] = ZERO
        vrate[ii] = ZERO
        if NEAR:
            near[ii] = -1
    return no_forces_at


def zone_frame_in():
    """``zone_coordinates_at(x, y, z, zones, k)`` (open boundaries)."""
    def zone_coordinates_at(x, y, z, zones, k):
        """A point in zone ``k``'s frame: its distance in front of the face along the normal
        (negative in the buffer) and its offsets along the face's two edges from the corner."""
        dx, dy, dz = x - zones[k, Z_CORNER], y - zones[k, Z_CORNER + 1], \
            z - zones[k, Z_CORNER + 2]
        s = dx * zones[k, Z_NORMAL] + dy * zones[k, Z_NORMAL + 1] + dz * zones[k, Z_NORMAL + 2]
        a = dx * zones[k, Z_EDGE1] + dy * zones[k, Z_EDGE1 + 1] + dz * zones[k, Z_EDGE1 + 2]
        b = dx * zones[k, Z_EDGE2] + dy * zones[k, Z_EDGE2 + 1] + dz * zones[k, Z_EDGE2 + 2]
        return s, a, b
    return zone_coordinates_at


def particle_functions(feat: Features, physics: dict, device, pair_device=None) -> dict:
    """The per-particle functions of ``feat`` over ``physics`` (from :func:`compiled_physics`),
    by name, compiled with ``device`` (``pair_device`` for the neighbour sums, e.g. with
    fast-math licences; default ``device``)."""
    pair_device = pair_device or device
    DIM = feat.dim
    DIFF = DIFFUSION_CODES[feat.diffusion]
    NEAR, NOPEN = feat.near_wall, feat.no_penetration
    DBC = feat.boundary == "dbc"
    MOVING = feat.moving
    WALL_DIFF = feat.wall_diffusion
    SHIFT = feat.shifting
    OPEN = feat.open_boundaries
    DY0, DY1 = (-1, 2) if DIM == 3 else (0, 1)

    def pressure_at(i, rho, press, prm):
        press[i] = tait_pressure(rho[i], REAL(prm.b_coef), REAL(prm.inv_rho0))

    def fluid_forces_at(ii, pos, vel, rho, press, nb, keys, bstart, fstart, nx, ny, prm,
                        acc, drho, vrate, near, shift, kind):
        """Eqs. 1 and 5 for fluid particle ``nb + ii``: its density rate, acceleration and
        viscous time-step rate, summed over its boundary and fluid neighbours; with the
        no-penetration or inside-solid features, also its nearest boundary particle (or -1);
        with shifting, its concentration gradient and position divergence (Eq. 14, over
        boundary and fluid neighbours alike, so that a wall does not read as a surface).
        An open boundary's buffer particle gets none: its density and velocity are the zone's
        (``buffer_state_at``), and forces on it would only limit the time step."""
        if OPEN and kind[nb + ii] != 0:
            no_forces_at(ii, nb + ii, acc, drho, vrate, near)
            return
        h, eta2, mass, support2 = REAL(prm.h), REAL(prm.eta2), REAL(prm.mass), REAL(prm.support2)
        inv_h, grad_coef, diff_coef = REAL(prm.inv_h), REAL(prm.grad_coef), REAL(prm.diff_coef)
        gx, gy, gz = REAL(prm.gx), REAL(prm.gy), REAL(prm.gz)
        i = nb + ii
        xi, zi = pos[0, i], pos[DIM - 1, i]
        yi = pos[1, i] if DIM == 3 else 0.0
        vxi, vzi = vel[0, i], vel[DIM - 1, i]
        vyi = vel[1, i] if DIM == 3 else ZERO
        rhoi, pi = rho[i], press[i]
        inv_rhoi = ONE / rhoi
        hyd_i = REAL(prm.hydro_coef) * hydrostatic_scale(rhoi, REAL(prm.rho0)) if DIFF == 2 \
            else ZERO
        ax = ay = az = ZERO
        dr = ZERO
        vr = ZERO
        cgx = cgy = cgz = divr = ZERO
        nearest = -1
        r2_nearest = support2
        cx, cy, cz, fx, fy, fz = key_cell(keys[i], xi, yi, zi, nx, ny, prm)
        for dz in range(-1, 2):
            for dy in range(DY0, DY1):
                lo, hi = row_cells(dy, dz, cx, cy, cz, fx, fy, fz, nx, ny, prm.cell,
                                   prm.support2)
                # Boundary neighbours: the wall's velocity (zero unless it moves), no density
                # diffusion.
                for j in range(bstart[lo], bstart[hi]):
                    rx, ry, rz, r2 = separation(xi, yi, zi, pos, j)
                    if r2 >= support2:
                        continue
                    if NEAR and r2 < r2_nearest:
                        r2_nearest = r2
                        nearest = j
                    fac = wendland_grad_factor(math.sqrt(r2) * inv_h, grad_coef)
                    # One expression for fixed and moving walls (a fixed wall's velocity is
                    # the constant 0), so that a motion at rest computes the same bits.
                    vxb = vel[0, j] if MOVING else ZERO
                    vzb = vel[DIM - 1, j] if MOVING else ZERO
                    vdotr = (vxi - vxb) * rx + (vzi - vzb) * rz
                    if DIM == 3:
                        vdotr += (vyi - (vel[1, j] if MOVING else ZERO)) * ry
                    rhoj = rho[j]
                    inv_rhoj = ONE / rhoj
                    dr += continuity_term(mass, vdotr, fac)
                    if WALL_DIFF:
                        ddr = rhoj - rhoi
                        if DIFF == 2:
                            x_h = -hyd_i * (gx * rx + gy * ry + gz * rz)
                            ddr -= hydrostatic_density_difference(x_h, rhoi)
                        dr += density_diffusion_term(ddr, r2, fac, mass * inv_rhoj,
                                                     diff_coef, eta2)
                    visc = artificial_viscosity(vdotr, r2, h, REAL(prm.alpha_c0_bound),
                                                HALF * (rhoi + rhoj), eta2)
                    s = momentum_factor(pi, press[j], inv_rhoi, inv_rhoj, visc, mass, fac)
                    ax += s * rx
                    ay += s * ry
                    az += s * rz
                    vr = max(vr, viscous_dt_rate(vdotr, r2, h, eta2))
                    if SHIFT:
                        cgx, cgy, cgz, divr = concentration_sums(cgx, cgy, cgz, divr,
                                                                 mass * inv_rhoj * fac, rx, ry,
                                                                 rz, r2)
                for j in range(fstart[lo], fstart[hi]):
                    rx, ry, rz, r2 = separation(xi, yi, zi, pos, j)
                    if r2 >= support2:  # j == i passes: its every term is exactly 0
                        continue
                    fac = wendland_grad_factor(math.sqrt(r2) * inv_h, grad_coef)
                    vdotr = (vxi - vel[0, j]) * rx + (vzi - vel[DIM - 1, j]) * rz
                    if DIM == 3:
                        vdotr += (vyi - vel[1, j]) * ry
                    rhoj = rho[j]
                    inv_rhoj = ONE / rhoj
                    dr += continuity_term(mass, vdotr, fac)
                    if DIFF != 0:
                        ddr = rhoj - rhoi
                        if DIFF == 2:
                            x_h = -hyd_i * (gx * rx + gy * ry + gz * rz)
                            ddr -= hydrostatic_density_difference(x_h, rhoi)
                        dr += density_diffusion_term(ddr, r2, fac, mass * inv_rhoj,
                                                     diff_coef, eta2)
                    visc = artificial_viscosity(vdotr, r2, h, REAL(prm.alpha_c0),
                                                HALF * (rhoi + rhoj), eta2)
                    s = momentum_factor(pi, press[j], inv_rhoi, inv_rhoj, visc, mass, fac)
                    ax += s * rx
                    ay += s * ry
                    az += s * rz
                    vr = max(vr, viscous_dt_rate(vdotr, r2, h, eta2))
                    if SHIFT:
                        cgx, cgy, cgz, divr = concentration_sums(cgx, cgy, cgz, divr,
                                                                 mass * inv_rhoj * fac, rx, ry,
                                                                 rz, r2)
        acc[0, ii] = ax + gx
        acc[DIM - 1, ii] = az + gz
        if DIM == 3:
            acc[1, ii] = ay + gy
        drho[i] = dr
        vrate[ii] = vr
        if NEAR:
            near[ii] = nearest
        if SHIFT:
            shift[0, ii] = cgx
            shift[DIM - 1, ii] = cgz
            if DIM == 3:
                shift[1, ii] = cgy
            shift[DIM, ii] = divr

    def boundary_continuity_at(b, pos, vel, keys, fstart, nx, ny, prm, drho):
        """DBC: boundary particle ``b`` evolves its density by continuity with the fluid."""
        xb, zb = pos[0, b], pos[DIM - 1, b]
        yb = pos[1, b] if DIM == 3 else 0.0
        vxb = vel[0, b] if MOVING else ZERO
        vzb = vel[DIM - 1, b] if MOVING else ZERO
        vyb = vel[1, b] if MOVING and DIM == 3 else ZERO
        support2, inv_h, grad_coef = REAL(prm.support2), REAL(prm.inv_h), REAL(prm.grad_coef)
        mass = REAL(prm.mass)
        dr = ZERO
        cx, cy, cz, fx, fy, fz = key_cell(keys[b], xb, yb, zb, nx, ny, prm)
        for dz in range(-1, 2):
            for dy in range(DY0, DY1):
                lo, hi = row_cells(dy, dz, cx, cy, cz, fx, fy, fz, nx, ny, prm.cell,
                                   prm.support2)
                for j in range(fstart[lo], fstart[hi]):
                    rx, ry, rz, r2 = separation(xb, yb, zb, pos, j)
                    if r2 >= support2:
                        continue
                    fac = wendland_grad_factor(math.sqrt(r2) * inv_h, grad_coef)
                    vdotr = (vxb - vel[0, j]) * rx + (vzb - vel[DIM - 1, j]) * rz
                    if DIM == 3:
                        vdotr += (vyb - vel[1, j]) * ry
                    dr += continuity_term(mass, vdotr, fac)
        drho[b] = dr

    def wall_density_needed_at(b, pos, keys, fstart, nx, ny, prm, wall_read, everywhere):
        """mDBC: whether boundary particle ``b`` gets its ghost density now: always when
        ``everywhere`` (set-up, frames) or when a sensor reads it (``wall_read[b]``), else when
        some fluid particle is within ``prm.wall_reach2`` of it, i.e. when either force
        evaluation of this step can read its density. That relation is symmetric in the cell
        table: a fluid particle reads ``b`` only from its own neighbour cells, which are the
        cells searched here."""
        if everywhere or wall_read[b] != 0:
            return True
        xb, zb = pos[0, b], pos[DIM - 1, b]
        yb = pos[1, b] if DIM == 3 else 0.0
        cx, cy, cz, fx, fy, fz = key_cell(keys[b], xb, yb, zb, nx, ny, prm)
        for dz in range(-1, 2):
            for dy in range(DY0, DY1):
                lo, hi = row_cells(dy, dz, cx, cy, cz, fx, fy, fz, nx, ny, prm.cell,
                                   prm.wall_reach2)
                for j in range(fstart[lo], fstart[hi]):
                    if separation(xb, yb, zb, pos, j)[3] < prm.wall_reach2:
                        return True
        return False

    def mdbc_ghost_density_at(b, pos, rho, rho_wall, wall_sum, normal, fstart, nx, ny, nz,
                              prm):
        """mDBC: density of boundary particle ``b`` from the fluid around its ghost node
        ``r_b + 2 n_b`` (Eqs. 9-12), and the same linear field read at its interface point,
        midway between particle and ghost (``rho_wall``: the density on the wall surface
        itself); ``wall_sum`` keeps the fluid's kernel sum at the ghost (how wet it is)."""
        xb, zb = pos[0, b], pos[DIM - 1, b]
        yb = pos[1, b] if DIM == 3 else 0.0
        gx = xb + 2.0 * normal[0, b]
        gz = zb + 2.0 * normal[DIM - 1, b]
        gy = yb + 2.0 * normal[1, b] if DIM == 3 else 0.0
        a00, b0, rho_g, slope, cond = linear_fit_at(gx, gy, gz, xb, yb, zb, pos, rho, rho,
                                                    fstart, nx, ny, nz, prm)
        cond_max, rho0, floor = REAL(prm.cond_max), REAL(prm.rho0), REAL(prm.wall_floor)
        # Pressure cloning (physics.mdbc_wall_density): gravity's hydrostatic density change
        # over r_b - r_g = -2 n_b, rho0 g . (r_b - r_g) / c0^2, in place of the fitted slope.
        g_n = prm.gx * normal[0, b] + prm.gz * normal[DIM - 1, b]
        if DIM == 3:
            g_n += prm.gy * normal[1, b]
        lift = REAL(-2.0 * prm.wall_lift * g_n)
        slope = REAL(prm.wall_slope) * slope
        rho[b] = boundary_density(a00, b0, rho_g, slope, lift, cond, cond_max, rho0, floor)
        rho_wall[b] = boundary_density(a00, b0, rho_g, HALF * slope, HALF * lift, cond,
                                       cond_max, rho0, floor)
        wall_sum[b] = a00

    def predict_fluid_at(ii, pos, vel, rho, acc, drho, nb, half, pos_n, vel_n, rho_n):
        """Symplectic predictor (half step) of fluid particle ``nb + ii``."""
        i = nb + ii
        for d in range(DIM):
            pos_n[d, ii] = pos[d, i]
            vel_n[d, ii] = vel[d, i]
            pos[d, i] += half * vel[d, i]
            vel[d, i] += half * acc[d, ii]
        rho_n[i] = rho[i]
        rho[i] += half * drho[i]

    def predict_boundary_at(b, rho, drho, half, rho_n, prm):
        """DBC: half-step density of boundary particle ``b``, kept at or above rho0."""
        rho_n[b] = rho[b]
        rho[b] = max(rho[b] + half * drho[b], prm.rho0)

    def correct_fluid_at(ii, pos, vel, rho, acc, drho, nb, dt, pos_n, vel_n, rho_n, prm,
                         status, near, normal, shift):
        """Symplectic corrector of fluid particle ``nb + ii``, then its shift (with the
        shifting feature); stores its status (excluded for density or domain, or non-finite)
        and returns it with the particle's depth inside a solid (:func:`wall_contact_at`,
        after the shift; -inf where no wall is near or the features do not ask)."""
        i = nb + ii
        finite = True
        for d in range(DIM):
            v = vel_n[d, ii] + dt * acc[d, ii]
            q = pos_n[d, ii] + dt * 0.5 * (v + vel_n[d, ii])
            vel[d, i] = v
            pos[d, i] = q
            finite = finite and math.isfinite(q) and math.isfinite(v)
        if SHIFT and finite:
            shift_at(i, ii, pos, vel, dt, shift, prm)
        depth = -math.inf
        if NEAR and finite and near[ii] >= 0:
            depth = wall_contact_at(i, near[ii], pos, vel, normal, prm)
        eps = -(drho[i] / rho[i]) * dt
        r = rho_n[i] * (2.0 - eps) / (2.0 + eps)
        rho[i] = r
        x, z = pos[0, i], pos[DIM - 1, i]
        inside = prm.lo_x <= x <= prm.hi_x and prm.lo_z <= z <= prm.hi_z
        if DIM == 3:
            inside = inside and prm.lo_y <= pos[1, i] <= prm.hi_y
        code = OK
        if not (finite and math.isfinite(r)):
            code = NOT_FINITE
        elif r < prm.rho_min or r > prm.rho_max:
            code = RHO_OUT
        elif not inside:
            code = LEFT_DOMAIN
        status[ii] = code
        return code, depth

    def correct_boundary_at(b, rho, drho, dt, rho_n, prm):
        """DBC: corrected density of boundary particle ``b``, kept at or above rho0."""
        eps = -(drho[b] / rho[b]) * dt
        rho[b] = max(rho_n[b] * (2.0 - eps) / (2.0 + eps), prm.rho0)

    def zone_transition_at(i, pos, kind, zones, ztype):
        """What the open boundaries do to particle ``i`` after a step, with its zone: fluid
        that crossed an outlet's face joins its buffer (``TO_BUFFER``) and fluid that crossed
        an inlet's is removed (the inlet's buffer already fills that space); a buffer particle
        that crossed its face becomes fluid (``TO_FLUID``; at an inlet a new one takes its place
        at the far side); one beyond the far side, or out past the buffer's sides (an outlet's
        velocity may carry it there), is removed (``REMOVE``)."""
        x, z = pos[0, i], pos[DIM - 1, i]
        y = pos[1, i] if DIM == 3 else 0.0
        k = kind[i] - 1
        if k < 0:
            for q in range(zones.shape[0]):
                s, a, b = zone_coordinates_at(x, y, z, zones, q)
                if s < 0.0 and 0.0 <= a < zones[q, Z_LEN1] and 0.0 <= b < zones[q, Z_LEN2]:
                    return (TO_BUFFER if ztype[q] == OUTLET else REMOVE), q
            return STAY, -1
        s, a, b = zone_coordinates_at(x, y, z, zones, k)
        if s >= 0.0:
            return TO_FLUID, k
        if s < -zones[k, Z_DEPTH] or not (0.0 <= a < zones[k, Z_LEN1]
                                           and 0.0 <= b < zones[k, Z_LEN2]):
            return REMOVE, k
        return STAY, k

    def buffer_state_at(i, ii, pos, vel, rho, kind, zones, ztype, zspeed, fstart, nx, ny, nz,
                        prm, rho_out, vel_out):
        """Density and velocity of buffer particle ``i`` (into ``rho_out[ii]``, ``vel_out[:,
        ii]``): the density extrapolated from the fluid at its mirror point across the face,
        with the first-order fit of mDBC (:func:`linear_fit_at`), or hydrostatic below an
        outlet's imposed level; the velocity imposed along the normal at an inlet (and at an
        outlet whose speed is imposed), else the Shepard mean of the fluid's at the mirror
        point."""
        k = kind[i] - 1
        x, z = pos[0, i], pos[DIM - 1, i]
        y = pos[1, i] if DIM == 3 else 0.0
        s = zone_coordinates_at(x, y, z, zones, k)[0]
        mx = x - 2.0 * s * zones[k, Z_NORMAL]
        my = y - 2.0 * s * zones[k, Z_NORMAL + 1] if DIM == 3 else 0.0
        mz = z - 2.0 * s * zones[k, Z_NORMAL + 2]
        cond_max = REAL(prm.cond_max)
        level = zones[k, Z_LEVEL]
        if ztype[k] == OUTLET and level == level:      # not NaN: an imposed level
            g = math.sqrt(prm.gx * prm.gx + prm.gy * prm.gy + prm.gz * prm.gz)
            p = prm.rho0 * g * max(level - z, 0.0)
            rho_out[ii] = tait_density(p, prm.b_coef, prm.rho0)
        else:
            a00, b0, f_g, slope, cond = linear_fit_at(mx, my, mz, x, y, z, pos, rho, rho,
                                                      fstart, nx, ny, nz, prm)
            rho_out[ii] = boundary_density(a00, b0, f_g, slope, ZERO, cond, cond_max,
                                           REAL(prm.rho0), REAL(prm.wall_floor))
        for d in range(DIM):
            col = d if d < DIM - 1 or DIM == 3 else 2      # the zone table is in (x, y, z)
            if ztype[k] == INLET:
                vel_out[d, ii] = zspeed[k] * zones[k, Z_NORMAL + col]
            elif zones[k, Z_IMPOSED] != 0.0:
                vel_out[d, ii] = -zspeed[k] * zones[k, Z_NORMAL + col]
            else:
                # Zeroth order (the fit's Shepard mean, cond_max -1): a velocity gradient
                # extrapolated from the few neighbours of a splash throws buffer particles.
                a00, b0, f_g, slope, cond = linear_fit_at(mx, my, mz, x, y, z, pos, rho,
                                                          vel[d], fstart, nx, ny, nz, prm)
                vel_out[d, ii] = boundary_density(a00, b0, f_g, slope, ZERO, cond, -ONE, ZERO,
                                                  -math.inf)

    def make_inlet_particle_at(i, j, new_id, k, pos, vel, rho, ids, kind, zones):
        """A new buffer particle of inlet ``k`` in slot ``j``, one buffer depth behind
        particle ``i`` (which has just crossed the face), with its velocity and density."""
        for d in range(DIM):
            col = d if d < DIM - 1 or DIM == 3 else 2      # the zone table is in (x, y, z)
            pos[d, j] = pos[d, i] - zones[k, Z_DEPTH] * zones[k, Z_NORMAL + col]
            vel[d, j] = vel[d, i]
        rho[j] = rho[i]
        ids[j] = new_id
        kind[j] = k + 1

    def wall_kernel_jump_at(b, pos, rho, first_new, made, removed_rows, removed, prm):
        """DBC with open boundaries: wall particle ``b``'s density after the zones made
        particles (rows ``first_new .. first_new + made``) and removed some (rows
        ``removed_rows[:removed]``) this step: ``+ m W`` for each one made within its support,
        ``- m W`` for each one removed, kept at or above rho0 as the corrector keeps it.
        Continuity follows a neighbour that moves, not one that appears or vanishes: a buffer
        is as deep as the kernel's support so that the fluid never sees either, but the walls
        beside it do, and without this a wall by an inlet's far side lost the W of every
        particle made there (docs/validation.md, "Open boundaries")."""
        xb, zb = pos[0, b], pos[DIM - 1, b]
        yb = pos[1, b] if DIM == 3 else 0.0
        w = 0.0
        for j in range(first_new, first_new + made):
            r2 = separation(xb, yb, zb, pos, j)[3]
            if r2 < prm.support2:
                w += wendland_w(math.sqrt(r2) * prm.inv_h, prm.alpha_d)
        for k in range(removed):
            r2 = separation(xb, yb, zb, pos, removed_rows[k])[3]
            if r2 < prm.support2:
                w -= wendland_w(math.sqrt(r2) * prm.inv_h, prm.alpha_d)
        if w != 0.0:
            rho[b] = max(rho[b] + prm.mass * w, prm.rho0)

    def predict_buffer_at(ii, pos, vel, rho, nb, half, pos_n, vel_n, rho_n):
        """Buffer particle ``nb + ii`` over the predictor's half step: carried by its velocity,
        which the open boundary sets, as it sets its density."""
        i = nb + ii
        for d in range(DIM):
            pos_n[d, ii] = pos[d, i]
            vel_n[d, ii] = vel[d, i]
            pos[d, i] += half * vel[d, i]
        rho_n[i] = rho[i]

    def correct_buffer_at(ii, pos, vel, nb, dt, pos_n, status):
        """Buffer particle ``nb + ii`` over the whole step (as :func:`predict_buffer_at`)."""
        i = nb + ii
        for d in range(DIM):
            pos[d, i] = pos_n[d, ii] + dt * vel[d, i]
        status[ii] = OK

    def sensor_at(s, ids, weights, start, force_ids, force_weights, force_start, points, brow,
                  pos, vel, rho, press, wall_sum, normal, fstart, nx, ny, nz, prm):
        """Wall-pressure sensor ``s`` now: ``(pressure, wetness sum)`` (engine.sensors). mDBC:
        the weighted normal force on the wall columns under its face (``force_ids`` from
        ``force_start[s]``, in rows ``brow[id]``, weights over the columns' areas) and the
        weighted fluid kernel sum at the ghosts of its outer-layer particles (``ids`` from
        ``start[s]``); DBC: the Shepard pressure and kernel sum of the fluid at its sample point
        ``points[:, s]``."""
        if DBC:
            sw, spw = point_sums_at(points[0, s], points[1, s], points[2, s], pos, rho, press,
                                    fstart, nx, ny, nz, prm)
            return (spw / sw if sw > 0.0 else 0.0), sw
        p = 0.0
        for k in range(force_start[s], force_start[s + 1]):
            p += force_weights[k] * wall_normal_force_at(brow[force_ids[k]], pos, vel, rho,
                                                         normal, fstart, nx, ny, nz, prm)
        wet = 0.0
        for k in range(start[s], start[s + 1]):
            wet += weights[k] * wall_sum[brow[ids[k]]]
        return p, wet

    def move_boundary_at(b, ref_pos, ref_normal, bsolid, poses, pos, vel, normal):
        """Boundary particle ``b`` at the pose of its solid (engine.motion): position
        ``r0 + (R - I)(r0 - c) + d``, velocity ``w x (r - c - d) + v``, normal ``R n0``."""
        s = bsolid[b]
        # 3D components of the reference offset from the axis point (y = 0 in 2D).
        ox = ref_pos[0, b] - poses[s, 9]
        oz = ref_pos[DIM - 1, b] - poses[s, 11]
        oy = ref_pos[1, b] - poses[s, 10] if DIM == 3 else 0.0
        nx0, nz0 = ref_normal[0, b], ref_normal[DIM - 1, b]
        ny0 = ref_normal[1, b] if DIM == 3 else 0.0
        rx = (poses[s, 0] - 1.0) * ox + poses[s, 1] * oy + poses[s, 2] * oz
        ry = poses[s, 3] * ox + (poses[s, 4] - 1.0) * oy + poses[s, 5] * oz
        rz = poses[s, 6] * ox + poses[s, 7] * oy + (poses[s, 8] - 1.0) * oz
        # The particle's offset from the moved axis: (R - I) o + o = R o.
        ax, ay, az = rx + ox, ry + oy, rz + oz
        wx, wy, wz = poses[s, 15], poses[s, 16], poses[s, 17]
        pos[0, b] = ref_pos[0, b] + rx + poses[s, 12]
        pos[DIM - 1, b] = ref_pos[DIM - 1, b] + rz + poses[s, 14]
        vel[0, b] = wy * az - wz * ay + poses[s, 18]
        vel[DIM - 1, b] = wx * ay - wy * ax + poses[s, 20]
        normal[0, b] = poses[s, 0] * nx0 + poses[s, 1] * ny0 + poses[s, 2] * nz0
        normal[DIM - 1, b] = poses[s, 6] * nx0 + poses[s, 7] * ny0 + poses[s, 8] * nz0
        if DIM == 3:
            pos[1, b] = ref_pos[1, b] + ry + poses[s, 13]
            vel[1, b] = wz * ax - wx * az + poses[s, 19]
            normal[1, b] = poses[s, 3] * nx0 + poses[s, 4] * ny0 + poses[s, 5] * nz0

    namespace = dict(physics)
    namespace.update(typed_literals(feat.precision),
                     REAL=np.float32 if feat.precision == "float32" else np.float64)

    def build(fn, compiler=device):
        """``fn`` compiled over the physics and the helpers built before it."""
        namespace[fn.__name__] = compiled = compiler(specialise(fn, namespace, feat.variant))
        return compiled

    for helper in (face_gap2, row_span, row_cells, key_cell, cell_key, point_cell):
        build(helper.py_func)
    build(separation_in(DIM))
    build(wall_contact_in(DIM, NOPEN))
    build(point_sums_in(DIM))
    build(shift_in(DIM))
    build(wall_force_in(DIM, MOVING), pair_device)
    build(linear_fit_in(DIM), pair_device)
    build(zone_frame_in())
    build(no_forces_in(DIM, NEAR))
    # Numba compiles on first call: a function a feature set never calls costs nothing.
    return {
        "pressure_at": build(pressure_at),
        "fluid_forces_at": build(fluid_forces_at, pair_device),
        "boundary_continuity_at": build(boundary_continuity_at, pair_device),
        "wall_density_needed_at": build(wall_density_needed_at),
        "mdbc_ghost_density_at": build(mdbc_ghost_density_at, pair_device),
        "predict_fluid_at": build(predict_fluid_at),
        "predict_boundary_at": build(predict_boundary_at),
        "correct_fluid_at": build(correct_fluid_at),
        "correct_boundary_at": build(correct_boundary_at),
        "point_sums_at": namespace["point_sums_at"],
        "move_boundary_at": build(move_boundary_at),
        "zone_transition_at": build(zone_transition_at),
        "buffer_state_at": build(buffer_state_at),
        "make_inlet_particle_at": build(make_inlet_particle_at),
        "wall_kernel_jump_at": build(wall_kernel_jump_at),
        "predict_buffer_at": build(predict_buffer_at),
        "correct_buffer_at": build(correct_buffer_at),
        "sensor_at": build(sensor_at)}
