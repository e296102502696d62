"""GPU kernels (Numba-CUDA): one thread per particle, each gathering its own neighbour sums.

The kernel bodies are the per-particle functions of :mod:`engine.backends.interactions`, the
same source the CPU loops run, compiled here with ``numba.cuda.jit(device=True)``. Around them:
the cell sort that keeps the fluid ordered by cell on the device and the reductions the time
step needs. A step is at most eight launches (``CudaBackend`` counts them):

1. ``prefix_sum``: the cell start table from the counts the last corrector made (and the step's
   tally reset);
2. ``scatter``: each particle's slot in its cell;
3. ``permute_fluid``: every particle array into its spare buffer in cell order (the buffers are
   then swapped), pressures from the densities, the counts zeroed for the next step;
4. ``mdbc_ghost_density`` (mDBC);
5. and 7. ``forces`` (DBC: the boundary continuity in the same launch);
6. ``predictor``;
8. ``corrector``, which also gives each particle its cell key for the next sort and counts it.

The maxima of the time-step rule, the flagged particles and those inside solids are reduced in
each block (shared memory) and combined across blocks with one atomic per block into a small
tally, the only thing read back in a step; the energy sums of the probe and the guard are
reduced the same way.

Within a cell, the scatter orders particles by atomic arrival, so neighbour sums run in an
order that can differ from the CPU's (and from run to run): CPU/GPU results agree to rounding,
not bit for bit.
"""

from __future__ import annotations

import functools
import math

from numba import cuda, float64, int64

from engine.backends.features import Features
from engine.backends.interactions import (INLET, LEDGER_SIZE, OK, OUTFLOW, REMOVE, TO_BUFFER,
                                          TO_FLUID, KernelSet, compiled_physics,
                                          particle_functions, specialise)
from engine.eos import tait_internal_energy as _tait_internal_energy
from engine.neighbours import cell_key as _cell_key

THREADS = 128
SCAN_THREADS = 256

# Cached on disk (engine._numba_cache: a folder per engine source), so that a second process
# with the same features starts without compiling.
_device = cuda.jit(device=True, cache=True)
_kernel = cuda.jit(cache=True)
PHYSICS = {precision: compiled_physics(_device, precision)
           for precision in ("float64", "float32")}
cell_key = _device(_cell_key.py_func)
tait_internal_energy = _device(_tait_internal_energy)

# The per-particle bodies the kernels call: bound per feature set by ``specialise``.
pressure_at = fluid_forces_at = boundary_continuity_at = mdbc_ghost_density_at = None
predict_fluid_at = predict_boundary_at = correct_fluid_at = correct_boundary_at = None
point_sums_at = sensor_at = move_boundary_at = wall_density_needed_at = None
zone_transition_at = buffer_state_at = predict_buffer_at = correct_buffer_at = None
make_inlet_particle_at = wall_kernel_jump_at = None


def blocks(n: int) -> int:
    return max((n + THREADS - 1) // THREADS, 1)


@_device
def count_buffer(ledger, tally, z, change):
    """Zone ``z``'s buffer gained (``change`` 1) or lost (-1) a particle."""
    cuda.atomic.add(ledger, LEDGER_SIZE + z, change)
    cuda.atomic.add(tally, TALLY + z, float(change))


def pass_zone(ii, pos, vel, rho, ids, kind, status, nb, nfa, capacity, zones, ztype,
              next_id, ledger, tally, keys, counts, nx, ny, nz, ncells, prm, removed_rows):
    """The open boundaries' pass of particle ``nb + ii`` after its corrector (as the CPU's
    ``zone_transitions``): a removed one gets status OUTFLOW (``tally[TALLY_REMOVED]``
    counts it and its row goes to ``removed_rows`` in that order), and an inlet particle
    that became fluid makes a new one in the next free slot past the active ones (taken
    with an atomic in ``tally[TALLY_MADE]``; counted in its cell here; ``tally[TALLY_FULL]``
    when no slot is left). ``ledger`` adds (made,
    removed, buffer to fluid, fluid to buffer, fluid removed) and keeps each zone's buffer
    particles from ``ledger[LEDGER_SIZE]`` on; their changes this step go to the tally from
    ``tally[TALLY]`` on too, so that the host follows them without reading the ledger."""
    i = nb + ii
    action, z = zone_transition_at(i, pos, kind, zones, ztype)
    if action == REMOVE:
        status[ii] = OUTFLOW
        removed_rows[int(cuda.atomic.add(tally, TALLY_REMOVED, 1.0))] = i
        cuda.atomic.add(ledger, 1, 1)
        if kind[i] == 0:
            cuda.atomic.add(ledger, 4, 1)
        else:
            count_buffer(ledger, tally, z, -1)
    elif action == TO_BUFFER:
        kind[i] = z + 1
        cuda.atomic.add(ledger, 3, 1)
        count_buffer(ledger, tally, z, 1)
    elif action == TO_FLUID:
        kind[i] = 0
        cuda.atomic.add(ledger, 2, 1)
        if ztype[z] != INLET:
            count_buffer(ledger, tally, z, -1)
            return
        slot = int(cuda.atomic.add(tally, TALLY_MADE, 1.0))
        j = nb + nfa + slot
        if j >= capacity:
            cuda.atomic.max(tally, TALLY_FULL, 1.0)
            return
        make_inlet_particle_at(i, j, next_id + slot, z, pos, vel, rho, ids, kind, zones)
        status[nfa + slot] = OK
        cuda.atomic.add(ledger, 0, 1)
        count_cell(pos, j, False, prm.ox, prm.oy, prm.oz, prm.inv_cell, nx, ny, nz, ncells,
                   keys, counts)


@functools.lru_cache(maxsize=None)
def cuda_kernels(feat: Features) -> KernelSet:
    DIM, DBC, OPEN = feat.dim, feat.boundary == "dbc", feat.open_boundaries

    def pressures(rho, press, n, prm):
        i = cuda.grid(1)
        if i < n:
            pressure_at(i, rho, press, prm)

    def forces(pos, vel, rho, press, nb, nfa, keys, bstart, fstart, nx, ny, prm, acc, drho,
               vrate, near, shift, kind, tally):
        """Fluid forces and continuity; with DBC the first ``nb`` threads take the boundary
        continuity. The block's largest |a|^2, |v|^2 and viscous rate go to ``tally[0:3]``."""
        k = cuda.grid(1)
        ii = k - nb if DBC else k
        a2 = v2 = rate = 0.0
        if DBC and k < nb:
            boundary_continuity_at(k, pos, vel, keys, fstart, nx, ny, prm, drho)
        elif 0 <= ii < nfa:
            fluid_forces_at(ii, pos, vel, rho, press, nb, keys, bstart, fstart, nx, ny, prm,
                            acc, drho, vrate, near, shift, kind)
            for d in range(DIM):
                a2 += acc[d, ii] * acc[d, ii]
                v2 += vel[d, nb + ii] * vel[d, nb + ii]
            rate = vrate[ii]
        block_reduce(tally, 0, a2, v2, rate, False)

    def mdbc_ghost_density(pos, rho, press, rho_wall, wall_sum, nb, normal, keys, fstart, nx,
                           ny, nz, prm, wall_read, everywhere):
        b = cuda.grid(1)
        if b < nb and wall_density_needed_at(b, pos, keys, fstart, nx, ny, prm, wall_read,
                                             everywhere):
            mdbc_ghost_density_at(b, pos, rho, rho_wall, wall_sum, normal, fstart, nx, ny, nz,
                                  prm)
            pressure_at(b, rho, press, prm)

    def predictor(pos, vel, rho, press, acc, drho, nb, nfa, half, pos_n, vel_n, rho_n, prm,
                  kind):
        """Symplectic predictor, and the pressures of the predicted densities."""
        k = cuda.grid(1)
        if k < nfa:
            if OPEN and kind[nb + k] != 0:
                predict_buffer_at(k, pos, vel, rho, nb, half, pos_n, vel_n, rho_n)
            else:
                predict_fluid_at(k, pos, vel, rho, acc, drho, nb, half, pos_n, vel_n, rho_n)
            pressure_at(nb + k, rho, press, prm)
        if DBC and k < nb:
            predict_boundary_at(k, rho, drho, half, rho_n, prm)
            pressure_at(k, rho, press, prm)

    def corrector(pos, vel, rho, acc, drho, nb, nfa, dt, pos_n, vel_n, rho_n, prm, status,
                  near, normal, shift, keys, counts, nx, ny, nz, ncells, tally, kind, ids,
                  zones, ztype, next_id, capacity, ledger, removed_rows):
        """Symplectic corrector. Each fluid particle gets its cell key for the next sort
        (``ncells`` if flagged) and is counted in ``counts``; the block's flagged particles,
        those inside solids and the largest depth inside one go to ``tally[3:6]``. With open
        boundaries, then the zones' pass (:func:`pass_zone`)."""
        k = cuda.grid(1)
        flagged = inside = 0.0
        depth = -math.inf
        if k < nfa:
            if OPEN and kind[nb + k] != 0:
                correct_buffer_at(k, pos, vel, nb, dt, pos_n, status)
                code = OK
            else:
                code, depth = correct_fluid_at(k, pos, vel, rho, acc, drho, nb, dt, pos_n,
                                               vel_n, rho_n, prm, status, near, normal, shift)
            if code != OK:
                flagged = 1.0
            if depth > prm.inside_depth:
                inside = 1.0
            if OPEN and code == OK:
                pass_zone(k, pos, vel, rho, ids, kind, status, nb, nfa, capacity, zones, ztype,
                          next_id, ledger, tally, keys, counts, nx, ny, nz, ncells, prm,
                          removed_rows)
            count_cell(pos, nb + k, status[k] != 0, prm.ox, prm.oy, prm.oz, prm.inv_cell, nx,
                       ny, nz, ncells, keys, counts)
        if DBC and k < nb:
            correct_boundary_at(k, rho, drho, dt, rho_n, prm)
        block_reduce(tally, 3, flagged, inside, depth, True)

    def buffer_state(pos, vel, rho, kind, nb, nfa, zones, ztype, zspeed, fstart, nx, ny, nz,
                     prm, rho_out, vel_out):
        """Open boundaries: each buffer particle's density and velocity from the fluid, into
        ``rho_out``/``vel_out`` (``buffer_write`` puts them in place: the fits read the
        buffers too, so none is written before all are computed)."""
        k = cuda.grid(1)
        if k < nfa and kind[nb + k] != 0:
            buffer_state_at(nb + k, k, pos, vel, rho, kind, zones, ztype, zspeed, fstart, nx,
                            ny, nz, prm, rho_out, vel_out)

    def buffer_write(rho, vel, press, kind, nb, nfa, rho_out, vel_out, prm):
        k = cuda.grid(1)
        if k < nfa and kind[nb + k] != 0:
            rho[nb + k] = rho_out[k]
            for d in range(DIM):
                vel[d, nb + k] = vel_out[d, k]
            pressure_at(nb + k, rho, press, prm)

    def probe_points(points, pos, rho, press, fstart, nx, ny, nz, prm, out):
        """Probes: ``out[:, k] = (sum V W, sum p V W)`` at each point (one thread each)."""
        k = cuda.grid(1)
        if k < points.shape[1]:
            sw, spw = point_sums_at(points[0, k], points[1, k], points[2, k], pos, rho, press,
                                    fstart, nx, ny, nz, prm)
            out[0, k] = sw
            out[1, k] = spw

    def sensors_now(ids, weights, start, force_ids, force_weights, force_start, points, brow,
                    pos, vel, rho, press, wall_sum, normal, fstart, nx, ny, nz, prm, out, acc,
                    dt, wet_sum, accumulate):
        """Every wall-pressure sensor now: ``out[s] = (pressure, wetness sum)``; with
        ``accumulate`` also its time integrals over the probe interval,
        ``acc[s] += dt (p if wet else 0, wet, 1)``, wet when the sum reaches ``wet_sum``."""
        s = cuda.grid(1)
        if s < out.shape[0]:
            p, wet = sensor_at(s, ids, weights, start, force_ids, force_weights, force_start,
                               points, brow, pos, vel, rho, press, wall_sum, normal, fstart,
                               nx, ny, nz, prm)
            out[s, 0] = p
            out[s, 1] = wet
            if accumulate:
                if wet >= wet_sum:
                    acc[s, 0] += dt * p
                    acc[s, 1] += dt
                acc[s, 2] += dt

    def permute_fluid(order, nb, nfa, n, pos, vel, rho, ids, keys, kind, pos2, vel2, rho2,
                      ids2, keys2, kind2, press, status, counts, prm):
        """Rows ``0..n`` of the particle arrays into their spares: the fluid rows
        ``nb..nb + nfa`` in the cell order of ``order``, the others (boundary, excluded fluid)
        as they are; the pressures of the densities, the fluid's status cleared, and
        (grid-stride: there can be more cells than particles) the cell counts zeroed for the
        next corrector."""
        k = cuda.grid(1)
        if k < n:
            src = order[k - nb] if nb <= k < nb + nfa else k
            for d in range(DIM):
                pos2[d, k] = pos[d, src]
                vel2[d, k] = vel[d, src]
            rho2[k] = rho[src]
            ids2[k] = ids[src]
            keys2[k] = keys[src]
            if OPEN:
                kind2[k] = kind[src]
            pressure_at(k, rho2, press, prm)
            if nb <= k < nb + nfa:
                status[k - nb] = 0
        c = k
        while c < counts.shape[0]:
            counts[c] = 0
            c += cuda.gridsize(1)

    def wall_jumps(pos, rho, nb, first_new, made, removed_rows, removed, prm):
        """DBC with open boundaries: the walls' densities after the zones' pass (after the
        corrector, which writes them)."""
        b = cuda.grid(1)
        if b < nb:
            wall_kernel_jump_at(b, pos, rho, first_new, made, removed_rows, removed, prm)

    def move_boundary(ref_pos, ref_normal, bsolid, poses, nb, pos, vel, normal):
        b = cuda.grid(1)
        if b < nb:
            move_boundary_at(b, ref_pos, ref_normal, bsolid, poses, pos, vel, normal)

    bodies = particle_functions(feat, PHYSICS[feat.precision], _device)
    bodies["pass_zone"] = _device(specialise(pass_zone, bodies, feat.variant))
    kernels = {"pressures": pressures, "forces": forces, "permute_fluid": permute_fluid,
               "probe_points": probe_points, "sensors_now": sensors_now,
               "move_boundary": move_boundary, "predictor": predictor, "corrector": corrector}
    if not DBC:
        kernels["mdbc_ghost_density"] = mdbc_ghost_density
    if OPEN:
        kernels.update(buffer_state=buffer_state, buffer_write=buffer_write)
    if OPEN and DBC:
        kernels["wall_jumps"] = wall_jumps
    # float32 neighbour sums with fast maths (flush to zero, approximate division and square
    # root, fused multiply-adds): no finite-math assumption, so a NaN still reaches the
    # corrector's check, which is compiled without it.
    pairs = cuda.jit(cache=True, fastmath=True) if feat.precision == "float32" else _kernel
    return KernelSet(**{name: (pairs if name in PAIR_KERNELS else _kernel)(
        specialise(fn, bodies, feat.variant)) for name, fn in kernels.items()})


PAIR_KERNELS = ("forces", "mdbc_ghost_density")


# The cell sort on the device, and the step's tally --------------------------------------------

# The tally's slots: the time-step maxima (|a|^2, |v|^2, viscous rate), then the corrector's
# flagged particles, particles inside solids and largest depth inside one; with open
# boundaries the particles the zones made and removed, 1 when the storage ran out, and from
# TALLY on the change in each zone's buffer count.
TALLY_DEPTH, TALLY_MADE, TALLY_REMOVED, TALLY_FULL = 5, 6, 7, 8
TALLY = 9


@_device
def count_cell(pos, i, flagged, ox, oy, oz, inv_cell, nx, ny, nz, ncells, keys, counts):
    """Cell key of particle ``i`` (``ncells`` if ``flagged``), counted into ``counts[key + 1]``."""
    if flagged:
        key = ncells
    else:
        y = pos[1, i] if pos.shape[0] == 3 else 0.0
        key = cell_key(pos[0, i], y, pos[pos.shape[0] - 1, i], ox, oy, oz, inv_cell, nx, ny, nz)
    keys[i] = key
    cuda.atomic.add(counts, key + 1, 1)


@_device
def block_reduce(out, first, x0, x1, x2, sums):
    """Three per-thread values combined over the block in shared memory, then into
    ``out[first:first + 3]`` with one atomic each per block: their maxima, or with ``sums`` the
    sums of ``x0`` and ``x1`` and the maximum of ``x2``. Every thread of the block must call it
    (it synchronises)."""
    sh = cuda.shared.array((3, THREADS), float64)
    t = cuda.threadIdx.x
    sh[0, t] = x0
    sh[1, t] = x1
    sh[2, t] = x2
    cuda.syncthreads()
    step = THREADS // 2
    while step > 0:
        if t < step:
            if sums:
                sh[0, t] += sh[0, t + step]
                sh[1, t] += sh[1, t + step]
            else:
                sh[0, t] = max(sh[0, t], sh[0, t + step])
                sh[1, t] = max(sh[1, t], sh[1, t + step])
            sh[2, t] = max(sh[2, t], sh[2, t + step])
        cuda.syncthreads()
        step //= 2
    if t == 0:
        if sums:
            cuda.atomic.add(out, first, sh[0, 0])
            cuda.atomic.add(out, first + 1, sh[1, 0])
        else:
            cuda.atomic.max(out, first, sh[0, 0])
            cuda.atomic.max(out, first + 1, sh[1, 0])
        cuda.atomic.max(out, first + 2, sh[2, 0])


@_kernel
def cell_keys(pos, first, n, status, ox, oy, oz, inv_cell, nx, ny, nz, ncells, keys, counts):
    """Cell key of particles ``first..first+n`` (``ncells`` for flagged ones), counted per key
    into ``counts[key + 1]`` (where no corrector has done it: set-up, resume, moving walls)."""
    k = cuda.grid(1)
    if k < n:
        count_cell(pos, first + k, status[k] != 0, ox, oy, oz, inv_cell, nx, ny, nz, ncells,
                   keys, counts)


@_kernel
def prefix_sum(counts, first, table, fill, tally):
    """One block: ``table[c] = first + sum(counts[:c + 1])`` (the cell start table; ``counts``
    may be ``table`` itself), copied into ``fill`` (the scatter's cursors); the step's tally
    reset."""
    partial = cuda.shared.array(SCAN_THREADS, dtype=int64)
    t = cuda.threadIdx.x
    for s in range(t, tally.shape[0], SCAN_THREADS):  # at 0 but the depth's, at -inf
        tally[s] = -math.inf if s == TALLY_DEPTH else 0.0
    n = table.shape[0]
    chunk = (n + SCAN_THREADS - 1) // SCAN_THREADS
    lo = min(t * chunk, n)
    hi = min(lo + chunk, n)
    s = 0
    for c in range(lo, hi):
        s += counts[c]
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
        run += counts[c]
        table[c] = run
        fill[c] = run


@_kernel
def scatter(keys, first, n, fill, order):
    """``order[slot - first] = i`` for each particle, slots taken from its cell's ``fill``."""
    k = cuda.grid(1)
    if k < n:
        i = first + k
        slot = cuda.atomic.add(fill, keys[i], 1)
        order[slot - first] = i


@_kernel
def gather_rows(src, order, dst):
    k = cuda.grid(1)
    if k < order.shape[0]:
        for d in range(src.shape[0]):
            dst[d, k] = src[d, order[k]]


@_kernel
def put_rows(tmp, first, n, dst):
    k = cuda.grid(1)
    if k < n:
        for d in range(tmp.shape[0]):
            dst[d, first + k] = tmp[d, k]


@_kernel
def gather(src, order, dst):
    k = cuda.grid(1)
    if k < order.shape[0]:
        dst[k] = src[order[k]]


@_kernel
def put(tmp, first, n, dst):
    k = cuda.grid(1)
    if k < n:
        dst[first + k] = tmp[k]


@_kernel
def kinetic_energy(vel, nb, nfa, mass, out):
    """Probe: total kinetic energy of the active fluid, summed per block into ``out[0]``
    (``out`` of 3, zeroed)."""
    ii = cuda.grid(1)
    e = 0.0
    if ii < nfa:
        for d in range(vel.shape[0]):
            e += vel[d, nb + ii] * vel[d, nb + ii]
        e *= 0.5 * mass
    block_reduce(out, 0, e, 0.0, 0.0, True)


@_kernel
def fluid_energy(pos, vel, rho, nb, nfa, mass, gx, gy, gz, b_coef, rho0, out):
    """Energy guard: kinetic + gravitational + elastic energy of the fluid, summed per block
    into ``out[0]`` (``out`` of 3, zeroed)."""
    ii = cuda.grid(1)
    e = 0.0
    if ii < nfa:
        i = nb + ii
        dim = pos.shape[0]
        v2 = 0.0
        for d in range(dim):
            v2 += vel[d, i] * vel[d, i]
        gdotx = gx * pos[0, i] + gz * pos[dim - 1, i]
        if dim == 3:
            gdotx += gy * pos[1, i]
        e = mass * (0.5 * v2 - gdotx + tait_internal_energy(rho[i], b_coef, rho0))
    block_reduce(out, 0, e, 0.0, 0.0, True)


@_kernel
def row_of_id(ids, n, brow):
    """``brow[ids[r]] = r`` for the first ``n`` rows (where each boundary particle now is)."""
    r = cuda.grid(1)
    if r < n:
        brow[ids[r]] = r


@_kernel
def fill_zero(a):
    k = cuda.grid(1)
    if k < a.shape[0]:
        a[k] = 0
