"""GPU kernels (Numba-CUDA): one thread per particle, each gathering its own neighbour sums.

The kernel bodies are the per-particle functions of :mod:`engine.backends.interactions`, the
same source the CPU loops run, compiled here with ``numba.cuda.jit(device=True)``. Around them:
the cell sort that keeps the fluid ordered by cell on the device (keys, counts with atomics, a
one-block prefix sum, a scatter, gathers) and the reductions the time step needs. Nothing
returns to the host inside a step but the three maxima of the time-step rule, the number of
flagged particles and the number of active ones.

Within a cell, the scatter orders particles by atomic arrival, so neighbour sums run in an
order that can differ from the CPU's (and from run to run): CPU/GPU results agree to rounding,
not bit for bit.
"""

from __future__ import annotations

import functools
import math

from numba import cuda, int64

from engine.backends.features import Features
from engine.backends.interactions import (OK, KernelSet, compiled_physics,
                                          particle_functions, specialise)
from engine.eos import tait_internal_energy as _tait_internal_energy
from engine.neighbours import cell_key as _cell_key

THREADS = 128
SCAN_THREADS = 256

_device = cuda.jit(device=True)
PHYSICS = compiled_physics(_device)
cell_key = _device(_cell_key.py_func)
tait_internal_energy = _device(_tait_internal_energy)

# The per-particle bodies the kernels call: bound per feature set by ``specialise``.
pressure_at = fluid_forces_at = boundary_continuity_at = mdbc_ghost_density_at = None
predict_fluid_at = predict_boundary_at = correct_fluid_at = correct_boundary_at = None
point_sums_at = sensor_at = move_boundary_at = wall_density_needed_at = None


def blocks(n: int) -> int:
    return max((n + THREADS - 1) // THREADS, 1)


@functools.lru_cache(maxsize=None)
def cuda_kernels(feat: Features) -> KernelSet:
    DIM, DBC = feat.dim, feat.boundary == "dbc"

    def pressures(rho, press, n, prm):
        i = cuda.grid(1)
        if i < n:
            pressure_at(i, rho, press, prm)

    def fluid_forces(pos, vel, rho, press, nb, nfa, keys, bstart, fstart, nx, ny, prm,
                     acc, drho, vrate, near):
        ii = cuda.grid(1)
        if ii < nfa:
            fluid_forces_at(ii, pos, vel, rho, press, nb, keys, bstart, fstart, nx, ny, prm,
                            acc, drho, vrate, near)

    def boundary_continuity(pos, vel, nb, keys, fstart, nx, ny, prm, drho):
        b = cuda.grid(1)
        if b < nb:
            boundary_continuity_at(b, pos, vel, keys, fstart, nx, ny, prm, drho)

    def mdbc_ghost_density(pos, rho, rho_wall, wall_sum, nb, normal, keys, fstart, nx, ny, nz,
                           prm, wall_read, everywhere):
        b = cuda.grid(1)
        if b < nb and wall_density_needed_at(b, pos, keys, fstart, nx, ny, prm, wall_read,
                                             everywhere):
            mdbc_ghost_density_at(b, pos, rho, rho_wall, wall_sum, normal, fstart, nx, ny, nz,
                                  prm)

    def predictor(pos, vel, rho, acc, drho, nb, nfa, half, pos_n, vel_n, rho_n, prm):
        k = cuda.grid(1)
        if k < nfa:
            predict_fluid_at(k, pos, vel, rho, acc, drho, nb, half, pos_n, vel_n, rho_n)
        if DBC and k < nb:
            predict_boundary_at(k, rho, drho, half, rho_n, prm)

    def corrector(pos, vel, rho, acc, drho, nb, nfa, dt, pos_n, vel_n, rho_n, prm, status,
                  near, normal, counter, deepest):
        """Symplectic corrector; ``counter`` gets the flagged particles and those inside solids,
        ``deepest`` the largest depth inside one (both zeroed / -inf before)."""
        k = cuda.grid(1)
        if k < nfa:
            code, depth = correct_fluid_at(k, pos, vel, rho, acc, drho, nb, dt, pos_n, vel_n,
                                           rho_n, prm, status, near, normal)
            if code != OK:
                cuda.atomic.add(counter, 0, 1)
            if depth > prm.inside_depth:
                cuda.atomic.add(counter, 1, 1)
            if depth > -math.inf:
                cuda.atomic.max(deepest, 0, depth)
        if DBC and k < nb:
            correct_boundary_at(k, rho, drho, dt, rho_n, prm)

    def dt_stats(acc, vel, vrate, nb, nfa, stats):
        """Largest |acceleration|^2, |velocity|^2 and viscous rate into ``stats`` (zeroed)."""
        ii = cuda.grid(1)
        if ii < nfa:
            a2 = acc[0, ii] * acc[0, ii]
            v2 = vel[0, nb + ii] * vel[0, nb + ii]
            for d in range(1, DIM):
                a2 += acc[d, ii] * acc[d, ii]
                v2 += vel[d, nb + ii] * vel[d, nb + ii]
            cuda.atomic.max(stats, 0, a2)
            cuda.atomic.max(stats, 1, v2)
            cuda.atomic.max(stats, 2, vrate[ii])

    def probe_points(points, pos, rho, press, fstart, nx, ny, nz, prm, out):
        """Probes: ``out[:, k] = (sum V W, sum p V W)`` at each point (one thread each)."""
        k = cuda.grid(1)
        if k < points.shape[1]:
            sw, spw = point_sums_at(points[0, k], points[1, k], points[2, k], pos, rho, press,
                                    fstart, nx, ny, nz, prm)
            out[0, k] = sw
            out[1, k] = spw

    def sensors_now(ids, weights, start, points, brow, pos, rho, press, rho_wall, wall_sum,
                    fstart, nx, ny, nz, prm, out):
        """Every wall-pressure sensor now: ``out[s] = (pressure, wetness sum)``."""
        s = cuda.grid(1)
        if s < out.shape[0]:
            p, wet = sensor_at(s, ids, weights, start, points, brow, pos, rho, press, rho_wall,
                               wall_sum, fstart, nx, ny, nz, prm)
            out[s, 0] = p
            out[s, 1] = wet

    def move_boundary(ref_pos, ref_normal, bsolid, poses, nb, pos, vel, normal):
        b = cuda.grid(1)
        if b < nb:
            move_boundary_at(b, ref_pos, ref_normal, bsolid, poses, pos, vel, normal)

    bodies = particle_functions(feat, PHYSICS, _device)
    kernels = {"pressures": pressures, "fluid_forces": fluid_forces, "dt_stats": dt_stats,
               "probe_points": probe_points, "sensors_now": sensors_now,
               "move_boundary": move_boundary,
               "predictor": predictor, "corrector": corrector}
    if DBC:
        kernels["boundary_continuity"] = boundary_continuity
    else:
        kernels["mdbc_ghost_density"] = mdbc_ghost_density
    return KernelSet(**{name: cuda.jit(specialise(fn, bodies, feat.variant))
                          for name, fn in kernels.items()})


# The fluid's cell sort on the device ----------------------------------------------------------

@cuda.jit
def cell_keys(pos, first, n, status, ox, oy, oz, inv_cell, nx, ny, nz, ncells, keys, counts):
    """Cell key of particles ``first..first+n`` (``ncells`` for flagged ones), counted per key
    into ``counts[key + 1]``."""
    k = cuda.grid(1)
    if k < n:
        i = first + k
        if status[k] != 0:
            key = ncells
        else:
            y = pos[1, i] if pos.shape[0] == 3 else 0.0
            key = cell_key(pos[0, i], y, pos[pos.shape[0] - 1, i], ox, oy, oz, inv_cell,
                           nx, ny, nz)
        keys[i] = key
        cuda.atomic.add(counts, key + 1, 1)


@cuda.jit
def prefix_sum(table, first):
    """In place, one block: ``table[c] = first + sum(table[:c + 1])`` (the cell start table)."""
    partial = cuda.shared.array(SCAN_THREADS, dtype=int64)
    t = cuda.threadIdx.x
    n = table.shape[0]
    chunk = (n + SCAN_THREADS - 1) // SCAN_THREADS
    lo = min(t * chunk, n)
    hi = min(lo + chunk, n)
    s = 0
    for c in range(lo, hi):
        s += table[c]
    partial[t] = s
    cuda.syncthreads()
    if t == 0:
        run = first
        for k in range(SCAN_THREADS):
            v = partial[k]
            partial[k] = run
            run += v
    cuda.syncthreads()
    run = partial[t]
    for c in range(lo, hi):
        run += table[c]
        table[c] = run


@cuda.jit
def scatter(keys, first, n, fill, order):
    """``order[slot - first] = i`` for each particle, slots taken from its cell's ``fill``."""
    k = cuda.grid(1)
    if k < n:
        i = first + k
        slot = cuda.atomic.add(fill, keys[i], 1)
        order[slot - first] = i


@cuda.jit
def gather_rows(src, order, dst):
    k = cuda.grid(1)
    if k < order.shape[0]:
        for d in range(src.shape[0]):
            dst[d, k] = src[d, order[k]]


@cuda.jit
def put_rows(tmp, first, n, dst):
    k = cuda.grid(1)
    if k < n:
        for d in range(tmp.shape[0]):
            dst[d, first + k] = tmp[d, k]


@cuda.jit
def gather(src, order, dst):
    k = cuda.grid(1)
    if k < order.shape[0]:
        dst[k] = src[order[k]]


@cuda.jit
def put(tmp, first, n, dst):
    k = cuda.grid(1)
    if k < n:
        dst[first + k] = tmp[k]


@cuda.jit
def kinetic_energy(vel, nb, nfa, mass, out):
    """Probe: total kinetic energy of the active fluid, summed into ``out[0]`` (zeroed)."""
    ii = cuda.grid(1)
    if ii < nfa:
        v2 = 0.0
        for d in range(vel.shape[0]):
            v2 += vel[d, nb + ii] * vel[d, nb + ii]
        cuda.atomic.add(out, 0, 0.5 * mass * v2)


@cuda.jit
def fluid_energy(pos, vel, rho, nb, nfa, mass, gx, gy, gz, b_coef, rho0, out):
    """Energy guard: kinetic + gravitational + elastic energy of the fluid into ``out[0]``."""
    ii = cuda.grid(1)
    if ii < nfa:
        i = nb + ii
        dim = pos.shape[0]
        v2 = 0.0
        for d in range(dim):
            v2 += vel[d, i] * vel[d, i]
        gdotx = gx * pos[0, i] + gz * pos[dim - 1, i]
        if dim == 3:
            gdotx += gy * pos[1, i]
        e = 0.5 * v2 - gdotx + tait_internal_energy(rho[i], b_coef, rho0)
        cuda.atomic.add(out, 0, mass * e)


@cuda.jit
def accumulate_sensors(now, acc, dt, wet_sum):
    """Sensor time integrals over a probe interval: ``acc[s] += dt (p if wet else 0, wet, 1)``,
    wet when the wetness sum reaches ``wet_sum``."""
    s = cuda.grid(1)
    if s < now.shape[0]:
        wet = now[s, 1] >= wet_sum
        if wet:
            acc[s, 0] += dt * now[s, 0]
            acc[s, 1] += dt
        acc[s, 2] += dt


@cuda.jit
def row_of_id(ids, n, brow):
    """``brow[ids[r]] = r`` for the first ``n`` rows (where each boundary particle now is)."""
    r = cuda.grid(1)
    if r < n:
        brow[ids[r]] = r


@cuda.jit
def fill_zero(a):
    k = cuda.grid(1)
    if k < a.shape[0]:
        a[k] = 0


@cuda.jit
def fill_value(a, value):
    k = cuda.grid(1)
    if k < a.shape[0]:
        a[k] = value
