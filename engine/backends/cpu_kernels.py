"""CPU loops (Numba, ``parallel=True``): each particle gathers its own neighbour sums.

The loop bodies are the per-particle functions of :mod:`engine.backends.interactions` (the same
source the GPU kernels run), compiled here with ``numba.njit``; :func:`cpu_kernels` wraps them
in ``prange`` loops for one feature set.
"""

from __future__ import annotations

import functools
import math

from numba import njit, prange

from engine.backends.features import Features
from engine.backends.interactions import (INLET, LEDGER_SIZE, OK, OUTFLOW, REMOVE, STAY,
                                          TO_BUFFER, TO_FLUID, KernelSet, compiled_physics,
                                          particle_functions, specialise)

PHYSICS = {precision: compiled_physics(njit(cache=True), precision)
           for precision in ("float64", "float32")}

# Floating-point licences for the pair loops (7 % faster in 3D): contraction to FMA,
# reassociation and fast reciprocals, but no assumption that values are finite, so a NaN still
# reaches the corrector's check.
FAST = {"contract", "arcp", "nsz", "afn"}

# The wall loops' work sits in the wet walls, which are sorted by cell and so bunched together;
# prange hands each thread one contiguous range, so two threads split it unevenly. Walking the
# walls as SPREAD interleaved runs gives every thread its share of each part of the wall.
SPREAD = 64


@njit(cache=True, inline="always")
def spread_rows(nb):
    """Walls per run of the interleaved walk over ``nb`` walls (the last run may be short)."""
    return -(-nb // SPREAD)


@njit(cache=True, inline="always")
def spread_wall(k, rows):
    """The ``k``-th wall of the interleaved walk over ``SPREAD`` runs of ``rows`` walls each
    (it may be past the last wall: the caller skips those)."""
    return (k % SPREAD) * rows + k // SPREAD


# The per-particle bodies the loops call: bound per feature set by ``specialise``.
pressure_at = fluid_forces_at = boundary_continuity_at = mdbc_ghost_density_at = None
predict_fluid_at = predict_boundary_at = correct_fluid_at = correct_boundary_at = None
point_sums_at = sensor_at = move_boundary_at = wall_density_needed_at = None
zone_transition_at = buffer_state_at = predict_buffer_at = correct_buffer_at = None
make_inlet_particle_at = wall_kernel_jump_at = None


@functools.lru_cache(maxsize=None)
def cpu_kernels(feat: Features) -> KernelSet:
    DIM, DBC, OPEN = feat.dim, feat.boundary == "dbc", feat.open_boundaries

    def pressures(rho, press, n, prm):
        for i in prange(n):
            pressure_at(i, rho, press, prm)

    def fluid_forces(pos, vel, rho, press, nb, nfa, keys, bstart, fstart, nx, ny, prm,
                     acc, drho, vrate, near, shift, kind):
        for ii in prange(nfa):
            fluid_forces_at(ii, pos, vel, rho, press, nb, keys, bstart, fstart, nx, ny, prm,
                            acc, drho, vrate, near, shift, kind)

    def dt_stats(acc, vel, vrate, nb, nfa):
        """Largest |acceleration|, |velocity| and viscous rate over active fluid."""
        amax = 0.0
        vmax = 0.0
        rmax = 0.0
        for ii in prange(nfa):
            a2 = 0.0
            v2 = 0.0
            for d in range(DIM):
                a2 += acc[d, ii] * acc[d, ii]
                v2 += vel[d, nb + ii] * vel[d, nb + ii]
            amax = max(amax, a2)
            vmax = max(vmax, v2)
            rmax = max(rmax, vrate[ii])
        return math.sqrt(amax), math.sqrt(vmax), rmax

    def boundary_continuity(pos, vel, nb, keys, fstart, nx, ny, prm, drho):
        rows = spread_rows(nb)
        for k in prange(SPREAD * rows):
            b = spread_wall(k, rows)
            if b < nb:
                boundary_continuity_at(b, pos, vel, keys, fstart, nx, ny, prm, drho)

    def mdbc_ghost_density(pos, rho, rho_wall, wall_sum, nb, normal, keys, fstart, nx, ny, nz,
                           prm, wall_read, everywhere):
        """mDBC densities of the boundary particles: of every one if ``everywhere``, else of
        those the step's forces can read and those a sensor reads (``wall_read``)."""
        rows = spread_rows(nb)
        for k in prange(SPREAD * rows):
            b = spread_wall(k, rows)
            if b < nb and wall_density_needed_at(b, pos, keys, fstart, nx, ny, prm, wall_read,
                                                 everywhere):
                mdbc_ghost_density_at(b, pos, rho, rho_wall, wall_sum, normal, fstart, nx, ny,
                                      nz, prm)

    def predictor(pos, vel, rho, acc, drho, nb, nfa, dt, pos_n, vel_n, rho_n, prm, kind):
        half = 0.5 * dt
        for ii in prange(nfa):
            if OPEN and kind[nb + ii] != 0:
                predict_buffer_at(ii, pos, vel, rho, nb, half, pos_n, vel_n, rho_n)
            else:
                predict_fluid_at(ii, pos, vel, rho, acc, drho, nb, half, pos_n, vel_n, rho_n)
        if DBC:
            for b in prange(nb):
                predict_boundary_at(b, rho, drho, half, rho_n, prm)

    def corrector(pos, vel, rho, acc, drho, nb, nfa, dt, pos_n, vel_n, rho_n, prm, status,
                  near, normal, shift, kind):
        """Symplectic corrector; returns how many fluid particles it marked, how many are
        inside solids (deeper than ``prm.inside_depth``) and the largest depth."""
        flagged = 0
        inside = 0
        deepest = -math.inf
        for ii in prange(nfa):
            if OPEN and kind[nb + ii] != 0:
                correct_buffer_at(ii, pos, vel, nb, dt, pos_n, status)
                continue
            code, depth = correct_fluid_at(ii, pos, vel, rho, acc, drho, nb, dt, pos_n, vel_n,
                                           rho_n, prm, status, near, normal, shift)
            if code != OK:
                flagged += 1
            if depth > prm.inside_depth:
                inside += 1
            deepest = max(deepest, depth)
        if DBC:
            for b in prange(nb):
                correct_boundary_at(b, rho, drho, dt, rho_n, prm)
        return flagged, inside, deepest

    def line_volume_fraction(px, py, zs, pos, rho, press, fstart, nx, ny, nz, prm, out):
        """Kernel-summed fluid volume ``sum_j V_j W`` at the points (px, py, zs[k])."""
        for k in range(zs.size):
            out[k] = point_sums_at(px, py, zs[k], pos, rho, press, fstart, nx, ny, nz, prm)[0]

    def sensors_now(ids, weights, start, force_ids, force_weights, force_start, points, brow,
                    pos, vel, rho, press, wall_sum, normal, fstart, nx, ny, nz, prm, out):
        """Every wall-pressure sensor now: ``out[s] = (pressure, wetness sum)``."""
        for s in range(out.shape[0]):
            p, wet = sensor_at(s, ids, weights, start, force_ids, force_weights, force_start,
                               points, brow, pos, vel, rho, press, wall_sum, normal, fstart,
                               nx, ny, nz, prm)
            out[s, 0] = p
            out[s, 1] = wet

    def buffer_fill(pos, vel, rho, kind, nb, nfa, zones, ztype, zspeed, fstart, nx, ny, nz,
                    prm, rho_out, vel_out):
        """Every buffer particle's density and velocity from the fluid now (all are computed
        before any is written: the fits read the buffer too)."""
        for ii in prange(nfa):
            if kind[nb + ii] != 0:
                buffer_state_at(nb + ii, ii, pos, vel, rho, kind, zones, ztype, zspeed, fstart,
                                nx, ny, nz, prm, rho_out, vel_out)
        for ii in prange(nfa):
            if kind[nb + ii] != 0:
                rho[nb + ii] = rho_out[ii]
                for d in range(DIM):
                    vel[d, nb + ii] = vel_out[d, ii]

    def zone_transitions(pos, vel, rho, ids, kind, status, nb, nfa, capacity, zones, ztype,
                         next_id, counts, action, zone, removed_rows):
        """The open boundaries after a step (``zone_transition_at``): kinds change, removed
        particles get status OUTFLOW and inlets make new buffer particles in the free slots
        after the active ones, with ids from ``next_id``. Returns how many it made, or -1 when
        the slots ran out (the step is then half done: the run must stop). ``counts`` adds
        (made, removed, buffer to fluid, fluid to buffer, fluid removed) and keeps each zone's
        buffer particles from ``counts[LEDGER_SIZE]`` on; the rows removed go to
        ``removed_rows`` in row order. Every particle's test against the zones runs in parallel
        (into ``action`` and ``zone``); the bookkeeping of the few that move runs in row order,
        so that the new particles' slots and ids do not depend on the threads."""
        for ii in prange(nfa):
            action[ii] = STAY
            if status[ii] == OK:
                action[ii], zone[ii] = zone_transition_at(nb + ii, pos, kind, zones, ztype)
        made = 0
        removed_before = counts[1]
        for ii in range(nfa):
            if action[ii] == STAY:
                continue
            i = nb + ii
            k = zone[ii]
            if action[ii] == REMOVE:
                status[ii] = OUTFLOW
                removed_rows[counts[1] - removed_before] = i
                counts[1] += 1
                if kind[i] == 0:
                    counts[4] += 1
                else:
                    counts[LEDGER_SIZE + k] -= 1
            elif action[ii] == TO_BUFFER:
                kind[i] = k + 1
                counts[3] += 1
                counts[LEDGER_SIZE + k] += 1
            elif action[ii] == TO_FLUID:
                kind[i] = 0
                counts[2] += 1
                if ztype[k] == INLET:
                    j = nb + nfa + made
                    if j >= capacity:
                        return -1
                    make_inlet_particle_at(i, j, next_id + made, k, pos, vel, rho, ids, kind,
                                           zones)
                    status[nfa + made] = OK
                    made += 1
                else:
                    counts[LEDGER_SIZE + k] -= 1
        counts[0] += made
        return made

    def wall_jumps(pos, rho, nb, first_new, made, removed_rows, removed, prm):
        for b in prange(nb):
            wall_kernel_jump_at(b, pos, rho, first_new, made, removed_rows, removed, prm)

    def move_boundary(ref_pos, ref_normal, bsolid, poses, nb, pos, vel, normal):
        for b in prange(nb):
            move_boundary_at(b, ref_pos, ref_normal, bsolid, poses, pos, vel, normal)

    bodies = particle_functions(feat, PHYSICS[feat.precision], njit(cache=True, inline="always"),
                                njit(cache=True, fastmath=FAST, inline="always"))
    plain = njit(parallel=True, cache=True)
    pairs = njit(parallel=True, cache=True, fastmath=FAST)
    loops = {"pressures": (pressures, plain), "fluid_forces": (fluid_forces, pairs),
             "line_volume_fraction": (line_volume_fraction, njit(cache=True)),
             "sensors_now": (sensors_now, njit(cache=True)),
             "move_boundary": (move_boundary, plain),
             "dt_stats": (dt_stats, plain), "predictor": (predictor, plain),
             "corrector": (corrector, plain)}
    if OPEN:
        loops["buffer_fill"] = (buffer_fill, pairs)
        loops["zone_transitions"] = (zone_transitions, plain)
    if OPEN and DBC:
        loops["wall_jumps"] = (wall_jumps, plain)
    if DBC:
        loops["boundary_continuity"] = (boundary_continuity, pairs)
    else:
        loops["mdbc_ghost_density"] = (mdbc_ghost_density, pairs)
    compiled = {name: compiler(specialise(fn, bodies, feat.variant))
                for name, (fn, compiler) in loops.items()}
    return KernelSet(point_sums=bodies["point_sums_at"], **compiled)


# The kinetic-energy probe (the point and line probes are per feature set, above). Like every
# loop here it compiles on first use, so a run compiles only the probe kinds it has.

@njit(parallel=True, cache=True)
def kinetic_energy(vel, nb, nfa, mass):
    """Total kinetic energy of the active fluid [J, or J/m in 2D]."""
    dim = vel.shape[0]
    e = 0.0
    for ii in prange(nfa):
        v2 = 0.0
        for d in range(dim):
            v2 += vel[d, nb + ii] * vel[d, nb + ii]
        e += 0.5 * mass * v2
    return e
