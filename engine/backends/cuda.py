"""GPU backend (Numba-CUDA): the particle state in device arrays, advanced by cuda_kernels.

The boundary particles are sorted by cell on the host (``Backend.initial_host_state``, shared
with the CPU) before they are uploaded, and again on the device each step where a solid moves;
the fluid is sorted on the device every step. A step reads one small tally back (the time-step
maxima and the corrector's counts, ``cuda_kernels``); ``launches`` and ``reads`` count the kernel
launches and blocking device-to-host reads. Host copies are made only for output: frames,
checkpoints and the rare step that flags particles; probes and the energy guard run
on the device and return only their sums.

Without a GPU, ``NUMBA_ENABLE_CUDASIM=1`` runs the same kernels in Numba's CUDA simulator (slow:
for parity tests on tiny cases).
"""

from __future__ import annotations

import numpy as np

from engine.backends.base import BOUNDARY_ARRAYS, Backend
from engine.backends.interactions import LEDGER_SIZE, OUTFLOW, Z_COLUMNS


def cuda_available() -> bool:
    try:
        from numba import cuda
        return bool(cuda.is_available())
    except Exception:
        return False


def device_name() -> str:
    from numba import config, cuda
    if config.ENABLE_CUDASIM:
        return "CUDA simulator (NUMBA_ENABLE_CUDASIM=1)"
    dev = cuda.get_current_device()
    name = dev.name.decode() if isinstance(dev.name, bytes) else str(dev.name)
    return f"{name} (compute capability {dev.compute_capability[0]}.{dev.compute_capability[1]})"


# The particle arrays the fluid sort permutes into spare buffers (then swapped with them).
SORTED = ("pos", "vel", "rho", "ids", "keys", "kind")


class CudaBackend(Backend):
    name = "cuda"
    launches = reads = 0      # kernel launches and blocking device-to-host reads so far

    def __init__(self, case, particles, features):
        if not cuda_available():
            raise RuntimeError("no usable CUDA GPU (numba.cuda.is_available() is False); use "
                               "the cpu backend, or NUMBA_ENABLE_CUDASIM=1 for the simulator")
        from numba import cuda

        from engine.backends import cuda_kernels as gk
        self.cuda, self.gk = cuda, gk
        super().__init__(case, particles, features)
        self.kernels = gk.cuda_kernels(features)
        self.predictor_kernels = gk.cuda_kernels(features.predictor_stage)
        self.device = device_name()
        self._upload()
        if self.motions is not None:
            self.place_walls(0.0)
            self.sort_boundary()
        self.sort_fluid()
        self.wall_from_fluid()

    # Arrays -----------------------------------------------------------------------------------
    def _upload(self):
        cuda, dim, n, nf, ft = self.cuda, self.dim, self.n, self.nf, self.ftype
        for name, a in self.initial_host_state().items():
            setattr(self, name, None if a is None else cuda.to_device(a))
        zeros = cuda.device_array
        self.press, self.drho, self.rho_n = (cuda.to_device(np.zeros(n, ft)) for _ in range(3))
        self.acc = cuda.to_device(np.zeros((dim, nf), ft))
        self.pos_n = cuda.to_device(np.zeros((dim, nf), np.float64))
        self.vel_n = cuda.to_device(np.zeros((dim, nf), ft))
        self.vrate = cuda.to_device(np.zeros(nf, ft))
        self.status = cuda.to_device(np.zeros(nf, np.int8))
        ncells = self.grid.ncells
        self.fstart = cuda.to_device(np.zeros(ncells + 2, np.int64))
        self.counts = cuda.to_device(np.zeros(ncells + 2, np.int64))
        self.counts_stale = True      # no corrector has counted the fluid's cells yet
        self.fill = zeros(ncells + 2, np.int64)
        self.order = zeros(max(nf, self.nb, 1), np.int64)
        self.spare = {name: cuda.device_array_like(getattr(self, name)) for name in SORTED}
        if self.motions is not None:     # the boundary sort permutes through these
            nb = max(self.nb, 1)
            self.tmp_pos = zeros((dim, nb), np.float64)
            self.tmp_vel = zeros((dim, nb), ft)
            self.tmp_rho = zeros(nb, ft)
            self.tmp_int = zeros(nb, np.int64)
            self.tmp_flag = zeros(nb, np.int8)
        self.bstatus = cuda.to_device(np.zeros(max(self.nb, 1), np.int8))
        slots = self.gk.TALLY + (len(self.zones.types) if self.zones is not None else 0)
        self.tally = cuda.to_device(np.zeros(slots))    # each step's prefix sum resets it
        self.tally_host = cuda.pinned_array(slots, np.float64)
        self.pending_flagged = 0
        # Placeholders keep one signature for every feature set (see CpuBackend._allocate).
        self.near = cuda.to_device(np.full(nf if self.features.near_wall else 1, -1, np.int64))
        self.shift = zeros((dim + 1, nf if self.features.shifting else 1), ft)
        if self.normal is None:
            self.normal = cuda.to_device(np.zeros((dim, 1)))
        if self.zones is not None:       # the buffers' new state, before it is written
            self.buffer_rho = zeros(nf, ft)
            self.buffer_vel = zeros((dim, nf), ft)
            self.zone_table = cuda.to_device(self.zones.table)
            self.zone_types = cuda.to_device(self.zones.types)
            self.zone_speed = cuda.to_device(self.zones.speed)
            self.next_id_host = int(self.next_id.copy_to_host()[0])
            self.held_host = self.ob_counts.copy_to_host()[LEDGER_SIZE:]
            self.zone_removed = zeros(nf, np.int64)      # the rows the zones' pass removed
        else:
            self.zone_table = cuda.to_device(np.zeros((1, Z_COLUMNS)))
            self.zone_types = cuda.to_device(np.zeros(1, np.int64))
            self.ob_counts = cuda.to_device(np.zeros(LEDGER_SIZE, np.int64))
            self.zone_removed = zeros(1, np.int64)
            self.next_id_host = 0
        self.made = 0

    def _go(self, kernel, n, *args, threads=None):
        """Launch ``kernel`` over ``n`` threads (or one block of ``threads``), counted."""
        gk = self.gk
        self.launches += 1
        if threads:
            kernel[1, threads](*args)
        else:
            kernel[gk.blocks(n), gk.THREADS](*args)

    def _read(self, array, host=None):
        """``array`` copied to the host (into ``host`` if given): a blocking read, counted."""
        self.reads += 1
        return array.copy_to_host(host)

    def _sort(self, first, n, status, table, arrays):
        """Moving solids: particles ``first .. first + n`` sorted by cell on the device
        through the scratch arrays: ``table`` becomes their cell start table, every array in
        ``arrays`` is permuted alike."""
        gk = self.gk
        self._count_cells(first, n, status, table)
        self._go(gk.prefix_sum, 1, table, first, table, self.fill, self.tally,
                 threads=gk.SCAN_THREADS)
        order = self.order[:n]
        self._go(gk.scatter, n, self.keys, first, n, self.fill, order)
        for arr in arrays:
            tmp = self._tmp(arr)
            if arr.ndim == 2:
                self._go(gk.gather_rows, n, arr, order, tmp)
                self._go(gk.put_rows, n, tmp, first, n, arr)
            else:
                self._go(gk.gather, n, arr, order, tmp)
                self._go(gk.put, n, tmp, first, n, arr)

    def _tmp(self, arr):
        """The scratch array of ``arr``'s kind (rank and type)."""
        if arr.ndim == 2:
            return self.tmp_pos if arr.dtype == np.float64 else self.tmp_vel
        if arr.dtype == np.int64:
            return self.tmp_int
        return self.tmp_flag if arr.dtype == np.int8 else self.tmp_rho

    def _count_cells(self, first, n, status, counts):
        """Cell keys of particles ``first .. first + n`` and their counts per cell into
        ``counts`` (zeroed first), where no corrector made them."""
        gk, g, prm = self.gk, self.grid, self.params
        self._go(gk.fill_zero, g.ncells + 2, counts)
        self._go(gk.cell_keys, n, self.pos, first, n, status, prm.ox, prm.oy, prm.oz,
                 prm.inv_cell, g.nx, g.ny, g.nz, g.ncells, self.keys, counts)

    def sort_fluid(self):
        """The fluid in cell order, from the keys and counts the last corrector made: the start
        table, each particle's slot, then one permute into the spare buffers (swapped in);
        the particles the corrector flagged end up past the active ones."""
        gk, nb, nfa = self.gk, self.nb, self.nfa
        if self.counts_stale:      # set-up, resume: no corrector has counted them
            self._count_cells(nb, nfa, self.status, self.counts)
        self._go(gk.prefix_sum, 1, self.counts, nb, self.fstart, self.fill, self.tally,
                 threads=gk.SCAN_THREADS)
        if nfa:
            self._go(gk.scatter, nfa, self.keys, nb, nfa, self.fill, self.order)
        sp = self.spare
        self._go(self.kernels.permute_fluid, self.n, self.order, nb, nfa, self.n,
                 *(getattr(self, name) for name in SORTED), *(sp[name] for name in SORTED),
                 self.press, self.status, self.counts, self.params)
        for name in SORTED:
            current = getattr(self, name)
            setattr(self, name, sp[name])
            sp[name] = current
        self.nfa -= self.pending_flagged
        self.pending_flagged = 0
        self.counts_stale = True      # until a corrector counts the cells again

    def sort_boundary(self):
        """Moving solids: the boundary particles sorted by cell again, and ``brow`` updated."""
        nb, gk = self.nb, self.gk
        arrays = [getattr(self, name) for name in BOUNDARY_ARRAYS if name != "keys"
                  and getattr(self, name) is not None]
        self._sort(0, nb, self.bstatus, self.bstart, arrays + [self.keys])
        self._go(gk.row_of_id, nb, self.ids, nb, self.brow)

    def move_boundary(self, poses):
        self._go(self.kernels.move_boundary, self.nb, self.ref_pos, self.ref_normal,
                 self.bsolid, self.cuda.to_device(poses), self.nb, self.pos, self.vel,
                 self.normal)

    # The two half steps ---------------------------------------------------------------------
    def compute_forces(self, shift_sums: bool = True):
        """Forces, continuity and (DBC) the boundary continuity in one launch; the pressures
        they read were made where the densities were (permute, mDBC, predictor)."""
        g, nb, nfa = self.grid, self.nb, self.nfa
        threads = nb + nfa if self.features.boundary == "dbc" else nfa
        kernels = self.kernels if shift_sums else self.predictor_kernels
        self._go(kernels.forces, threads, self.pos, self.vel, self.rho, self.press, nb,
                 nfa, self.keys, self.bstart, self.fstart, g.nx, g.ny, self.params, self.acc,
                 self.drho, self.vrate, self.near, self.shift, self.kind, self.tally)

    def force_stats(self):
        return self._maxima(self._read(self.tally, self.tally_host))

    @staticmethod
    def _maxima(tally):
        """The time-step maxima (|a|, |v|, viscous rate) of a tally read to the host."""
        return float(np.sqrt(tally[0])), float(np.sqrt(tally[1])), float(tally[2])

    def boundary_correction(self, everywhere: bool):
        g = self.grid
        self._go(self.kernels.mdbc_ghost_density, self.nb, self.pos, self.rho, self.press,
                 self.rho_wall, self.wall_sum, self.nb, self.normal, self.keys, self.fstart,
                 g.nx, g.ny, g.nz, self.params, self.wall_read, everywhere)

    def predict(self, dt):
        self._go(self.kernels.predictor, max(self.nfa, self.nb), self.pos, self.vel,
                 self.rho, self.press, self.acc, self.drho, self.nb, self.nfa, 0.5 * dt,
                 self.pos_n, self.vel_n, self.rho_n, self.params, self.kind)

    def correct(self, dt):
        g, gk = self.grid, self.gk
        zones = (self.zone_table, self.zone_types, self.next_id_host, self.n, self.ob_counts,
                 self.zone_removed)
        self._go(self.kernels.corrector, max(self.nfa, self.nb), self.pos, self.vel,
                 self.rho, self.acc, self.drho, self.nb, self.nfa, dt, self.pos_n, self.vel_n,
                 self.rho_n, self.params, self.status, self.near, self.normal, self.shift,
                 self.keys, self.counts, g.nx, g.ny, g.nz, g.ncells, self.tally, self.kind,
                 self.ids, *zones)
        self.counts_stale = False
        t = self._read(self.tally, self.tally_host)
        flagged = int(t[3])
        # The zones' removals leave with the flagged at the next sort; new particles are
        # active (and counted in their cells) now.
        self.removed_now = int(t[gk.TALLY_REMOVED])
        self.pending_flagged = flagged + self.removed_now
        self.made = -1 if t[gk.TALLY_FULL] > 0 else int(t[gk.TALLY_MADE])
        if self.zones is not None:
            self.held_host += t[gk.TALLY:].astype(np.int64)
            if self.walls_see_zone_changes(self.made):
                self._go(self.kernels.wall_jumps, self.nb, self.pos, self.rho, self.nb,
                         self.nb + self.nfa, self.made, self.zone_removed, self.removed_now,
                         self.params)
        if self.made > 0:
            self.nfa += self.made
            self.next_id_host += self.made
        return flagged, int(t[4]), float(t[5]), self._maxima(t)

    # Open boundaries --------------------------------------------------------------------------
    def fill_buffers(self, speeds):
        g, nb, nfa = self.grid, self.nb, self.nfa
        self.zone_speed.copy_to_device(speeds)
        self._go(self.kernels.buffer_state, nfa, self.pos, self.vel, self.rho, self.kind, nb,
                 nfa, self.zone_table, self.zone_types, self.zone_speed, self.fstart, g.nx, g.ny,
                 g.nz, self.params, self.buffer_rho, self.buffer_vel)
        self._go(self.kernels.buffer_write, nfa, self.rho, self.vel, self.press, self.kind, nb,
                 nfa, self.buffer_rho, self.buffer_vel, self.params)

    def pass_zones(self) -> int:
        """The zones' pass ran in the corrector: how many it made, or -1 (storage full)."""
        return self.made

    def zone_kinds(self):
        return self._read(self.kind)[:self.nb + self.nfa]

    def ledger_counts(self):
        return self._read(self.ob_counts)

    def buffer_held(self):
        return self.held_host

    # Host views -------------------------------------------------------------------------------
    def flagged(self):
        nb, nfa = self.nb, self.nfa
        status = self._read(self.status)[:nfa]
        idx = np.nonzero((status != 0) & (status != OUTFLOW))[0]
        i = nb + idx
        pos, vel = self._read(self.pos), self._read(self.vel)
        where = pos[:, i].T.copy()
        lost = ~np.isfinite(where).all(axis=1)
        where[lost] = self._read(self.pos_n)[:, idx].T[lost]   # where the step began
        return (self._read(self.ids)[i], status[idx], where, vel[:, i].T.copy(),
                self._read(self.rho)[i])

    def host_arrays(self):
        n = self.nb + self.nfa
        return {"position": self._read(self.pos)[:, :n].T,
                "velocity": self._read(self.vel)[:, :n].T,
                "density": self._read(self.rho)[:n], "id": self._read(self.ids)[:n]}

    def boundary_normals(self):
        n = self._read(self.normal)
        return n[:, :self.nb].T.copy() if n.shape[1] == self.nb else np.zeros((self.nb, self.dim))

    def wall_pressures(self):
        from engine.eos import tait_pressure
        prm = self.params
        return tait_pressure(self._read(self.rho_wall).astype(np.float64), prm.b_coef,
                             prm.inv_rho0)

    def pressures_now(self):
        self.refresh_pressures()
        return self._read(self.press)

    # Probes run on the device; only their sums come back.
    def refresh_pressures(self):
        n = self.nb + self.nfa
        self._go(self.kernels.pressures, n, self.rho, self.press, n, self.params)

    def _point_sums(self, points: np.ndarray) -> np.ndarray:
        g = self.grid
        pts = self.cuda.to_device(np.ascontiguousarray(points, np.float64))
        out = self.cuda.device_array((2, points.shape[1]), np.float64)
        self._go(self.kernels.probe_points, points.shape[1], pts, self.pos, self.rho,
                 self.press, self.fstart, g.nx, g.ny, g.nz, self.params, out)
        return self._read(out)

    def probe_point_sums(self, point):
        sw, spw = self._point_sums(np.array(self.point3(point), np.float64).reshape(3, 1))[:, 0]
        return float(sw), float(spw)

    def probe_line(self, xy, zs):
        x, y, _ = self.point3(list(xy) + [0.0])
        zs = np.asarray(zs, np.float64)
        return self._point_sums(np.vstack([np.full_like(zs, x), np.full_like(zs, y), zs]))[0]

    def ids_host(self):
        return self._read(self.ids)

    def set_sensors(self, ids, weights, start, points, solids, force):
        """As ``CpuBackend.set_sensors``; the tables and integrals live on the device."""
        cuda = self.cuda
        self.sensors = {k: cuda.to_device(v)
                        for k, v in self.sensor_tables(ids, weights, start, points, solids,
                                                       force).items()}
        if self.wall_read is not None:
            self.wall_read.copy_to_device(self.wall_read_flags(np.concatenate([ids, force[0]]),
                                                               self._read(self.brow)))
        n = len(start) - 1
        self.sensor_out = cuda.to_device(np.zeros((n, 2)))
        self.sensor_acc = cuda.to_device(np.zeros((n, 3)))

    def set_sensor_points(self, points):
        self.sensors["points"].copy_to_device(points)

    def _sensors_now(self, dt=0.0, wet_sum=0.0, accumulate=False):
        g, s = self.grid, self.sensors
        wet = self.wall_sum if self.wall_sum is not None else self.rho
        self._go(self.kernels.sensors_now, self.sensor_out.shape[0], s["ids"], s["weights"],
                 s["start"], s["force_ids"], s["force_weights"], s["force_start"], s["points"],
                 self.brow, self.pos, self.vel, self.rho, self.press, wet, self.normal,
                 self.fstart, g.nx, g.ny, g.nz, self.params, self.sensor_out, self.sensor_acc,
                 dt, wet_sum, accumulate)

    def sensors_now(self):
        self._sensors_now()
        return self._read(self.sensor_out)

    def accumulate_sensors(self, dt, wet_sum):
        """The step's sensor integrals, on the device, in one launch (nothing comes back)."""
        self._sensors_now(dt, wet_sum, True)

    def sensor_means(self):
        out = self._read(self.sensor_acc)
        self.sensor_acc.copy_to_device(np.zeros_like(out))
        return out

    def probe_kinetic_energy(self):
        out = self.cuda.to_device(np.zeros(3))
        self._go(self.gk.kinetic_energy, self.nfa, self.vel, self.nb, self.nfa,
                 self.params.mass, out)
        return float(self._read(out)[0])

    def fluid_energy(self, guards) -> float:
        prm = self.params
        out = self.cuda.to_device(np.zeros(3))
        self._go(self.gk.fluid_energy, self.nfa, self.pos, self.vel, self.rho, self.nb,
                 self.nfa, prm.mass, prm.gx, prm.gy, prm.gz, prm.b_coef, prm.rho0, out)
        return float(self._read(out)[0])

    # Checkpoints ----------------------------------------------------------------------------
    def export_arrays(self):
        names = ("pos", "vel", "rho", "ids", "keys", "status", "bstart", "brow",
                 "sensor_acc") + tuple(
            n for n in BOUNDARY_ARRAYS if n not in ("pos", "vel", "rho", "ids", "keys"))
        if self.zones is not None:
            names += ("kind", "ob_counts")
        out = {name: self._read(getattr(self, name)) for name in names
               if getattr(self, name) is not None}
        if self.zones is not None:
            out["next_id"] = np.array([self.next_id_host], np.int64)
        return out

    def import_arrays(self, arrays):
        """A checkpoint's arrays; the next step sorts them (with the active count the caller
        restores: excluded particles stay past it). Storage of another size than the
        checkpoint's (open boundaries: see ``CpuBackend.import_arrays``) takes the slots both
        have."""
        for name, value in arrays.items():
            if name == "next_id":
                self.next_id_host = int(value[0])
                continue
            if name == "ob_counts":
                self.held_host = value[LEDGER_SIZE:].copy()
            a = getattr(self, name)
            if a.shape != value.shape:
                full = a.copy_to_host()
                m = min(a.shape[-1], value.shape[-1])
                full[..., :m] = value[..., :m]
                value = full
            a.copy_to_device(np.ascontiguousarray(value))
        self.counts_stale = True
