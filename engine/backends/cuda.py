"""GPU backend (Numba-CUDA): the particle state in device arrays, advanced by cuda_kernels.

The boundary particles are sorted by cell on the host (``Backend.initial_host_state``, shared
with the CPU) before they are uploaded, and again on the device each step where a solid moves;
the fluid is sorted on the device every step. Host copies are made only for output: frames,
checkpoints and the rare step that flags particles; probes and the energy guard run
on the device and return only their sums.

Without a GPU, ``NUMBA_ENABLE_CUDASIM=1`` runs the same kernels in Numba's CUDA simulator (slow:
for parity tests on tiny cases).
"""

from __future__ import annotations

import numpy as np

from engine.backends.base import BOUNDARY_ARRAYS, Backend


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


class CudaBackend(Backend):
    name = "cuda"

    def __init__(self, case, particles, features):
        if not cuda_available():
            raise RuntimeError("no usable CUDA GPU (numba.cuda.is_available() is False); use "
                               "the cpu backend, or NUMBA_ENABLE_CUDASIM=1 for the simulator")
        from numba import cuda

        from engine.backends import cuda_kernels as gk
        self.cuda, self.gk = cuda, gk
        super().__init__(case, particles, features)
        self.kernels = gk.cuda_kernels(features)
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
        self.fill = zeros(ncells + 2, np.int64)
        size = max(nf, self.nb if self.motions is not None else 0, 1)
        self.order = zeros(size, np.int64)
        self.tmp_pos = zeros((dim, size), np.float64)
        self.tmp_vel = zeros((dim, size), ft)
        self.tmp_rho = zeros(size, ft)
        self.tmp_int = zeros(size, np.int64)
        self.tmp_flag = zeros(size, np.int8)
        self.bstatus = cuda.to_device(np.zeros(max(self.nb, 1), np.int8))
        self.counter = cuda.to_device(np.zeros(2, np.int64))
        self.deepest = cuda.to_device(np.full(1, -np.inf))
        # Placeholders keep one signature for every feature set (see CpuBackend._allocate).
        self.near = cuda.to_device(np.full(nf if self.features.near_wall else 1, -1, np.int64))
        if self.normal is None:
            self.normal = cuda.to_device(np.zeros((dim, 1)))
        self.stats = cuda.to_device(np.zeros(3, ft))

    def _sort(self, first, n, status, table, arrays):
        """Particles ``first .. first + n`` sorted by cell on the device: ``table`` becomes
        their cell start table, every array in ``arrays`` is permuted alike."""
        gk, g, prm = self.gk, self.grid, self.params
        bl = gk.blocks(n)
        gk.fill_zero[gk.blocks(g.ncells + 2), gk.THREADS](table)
        gk.cell_keys[bl, gk.THREADS](self.pos, first, n, status, prm.ox, prm.oy, prm.oz,
                                     prm.inv_cell, g.nx, g.ny, g.nz, g.ncells, self.keys, table)
        gk.prefix_sum[1, gk.SCAN_THREADS](table, first)
        self.fill.copy_to_device(table)
        order = self.order[:n]
        gk.scatter[bl, gk.THREADS](self.keys, first, n, self.fill, order)
        for arr in arrays:
            tmp = self._tmp(arr)
            if arr.ndim == 2:
                gk.gather_rows[bl, gk.THREADS](arr, order, tmp)
                gk.put_rows[bl, gk.THREADS](tmp, first, n, arr)
            else:
                gk.gather[bl, gk.THREADS](arr, order, tmp)
                gk.put[bl, gk.THREADS](tmp, first, n, arr)

    def _tmp(self, arr):
        """The scratch array of ``arr``'s kind (rank and type)."""
        if arr.ndim == 2:
            return self.tmp_pos if arr.dtype == np.float64 else self.tmp_vel
        if arr.dtype == np.int64:
            return self.tmp_int
        return self.tmp_flag if arr.dtype == np.int8 else self.tmp_rho

    def sort_fluid(self):
        nb, nfa = self.nb, self.nfa
        if nfa == 0:
            return
        self._sort(nb, nfa, self.status, self.fstart,
                   (self.pos, self.vel, self.rho, self.ids, self.keys))
        self.gk.fill_zero[self.gk.blocks(nfa), self.gk.THREADS](self.status)
        self.nfa = int(self.fstart[self.grid.ncells]) - nb

    def sort_boundary(self):
        """Moving solids: the boundary particles sorted by cell again, and ``brow`` updated."""
        nb, gk = self.nb, self.gk
        arrays = [getattr(self, name) for name in BOUNDARY_ARRAYS if name != "keys"
                  and getattr(self, name) is not None]
        self._sort(0, nb, self.bstatus, self.bstart, arrays + [self.keys])
        gk.row_of_id[gk.blocks(nb), gk.THREADS](self.ids, nb, self.brow)

    def move_boundary(self, poses):
        gk = self.gk
        self.kernels.move_boundary[gk.blocks(self.nb), gk.THREADS](
            self.ref_pos, self.ref_normal, self.bsolid, self.cuda.to_device(poses), self.nb,
            self.pos, self.vel, self.normal)

    # The two half steps ---------------------------------------------------------------------
    def compute_forces(self):
        k, gk, g, prm = self.kernels, self.gk, self.grid, self.params
        nb, nfa = self.nb, self.nfa
        k.pressures[gk.blocks(nb + nfa), gk.THREADS](self.rho, self.press, nb + nfa, prm)
        k.fluid_forces[gk.blocks(nfa), gk.THREADS](
            self.pos, self.vel, self.rho, self.press, nb, nfa, self.keys, self.bstart,
            self.fstart, g.nx, g.ny, prm, self.acc, self.drho, self.vrate, self.near)
        if self.features.boundary == "dbc":
            k.boundary_continuity[gk.blocks(nb), gk.THREADS](
                self.pos, self.vel, nb, self.keys, self.fstart, g.nx, g.ny, prm, self.drho)
        gk.fill_zero[1, gk.THREADS](self.stats)
        k.dt_stats[gk.blocks(nfa), gk.THREADS](self.acc, self.vel, self.vrate, nb, nfa,
                                               self.stats)
        a2, v2, rate = (float(x) for x in self.stats.copy_to_host())
        return np.sqrt(a2), np.sqrt(v2), rate

    def boundary_correction(self, everywhere: bool):
        gk, g = self.gk, self.grid
        self.kernels.mdbc_ghost_density[gk.blocks(self.nb), gk.THREADS](
            self.pos, self.rho, self.rho_wall, self.wall_sum, self.nb, self.normal, self.keys,
            self.fstart, g.nx, g.ny, g.nz, self.params, self.wall_read, everywhere)

    def _both(self):
        return self.gk.blocks(max(self.nfa, self.nb)), self.gk.THREADS

    def predict(self, dt):
        self.kernels.predictor[self._both()](
            self.pos, self.vel, self.rho, self.acc, self.drho, self.nb, self.nfa, 0.5 * dt,
            self.pos_n, self.vel_n, self.rho_n, self.params)

    def correct(self, dt):
        self.gk.fill_zero[1, 2](self.counter)
        self.gk.fill_value[1, 1](self.deepest, -np.inf)
        self.kernels.corrector[self._both()](
            self.pos, self.vel, self.rho, self.acc, self.drho, self.nb, self.nfa, dt,
            self.pos_n, self.vel_n, self.rho_n, self.params, self.status, self.near,
            self.normal, self.counter, self.deepest)
        flagged, inside = self.counter.copy_to_host()
        return int(flagged), int(inside), float(self.deepest.copy_to_host()[0])

    # Host views -------------------------------------------------------------------------------
    def flagged(self):
        nb, nfa = self.nb, self.nfa
        status = self.status.copy_to_host()[:nfa]
        idx = np.nonzero(status)[0]
        i = nb + idx
        pos, vel = self.pos.copy_to_host(), self.vel.copy_to_host()
        where = pos[:, i].T.copy()
        lost = ~np.isfinite(where).all(axis=1)
        where[lost] = self.pos_n.copy_to_host()[:, idx].T[lost]   # where the step began
        return (self.ids.copy_to_host()[i], status[idx], where, vel[:, i].T.copy(),
                self.rho.copy_to_host()[i])

    def host_arrays(self):
        n = self.nb + self.nfa
        return {"position": self.pos.copy_to_host()[:, :n].T,
                "velocity": self.vel.copy_to_host()[:, :n].T,
                "density": self.rho.copy_to_host()[:n], "id": self.ids.copy_to_host()[:n]}

    def boundary_normals(self):
        n = self.normal.copy_to_host()
        return n[:, :self.nb].T.copy() if n.shape[1] == self.nb else np.zeros((self.nb, self.dim))

    def wall_pressures(self):
        from engine.eos import tait_pressure
        prm = self.params
        return tait_pressure(self.rho_wall.copy_to_host().astype(np.float64), prm.b_coef,
                             prm.inv_rho0)

    def pressures_now(self):
        self.refresh_pressures()
        return self.press.copy_to_host()

    # Probes run on the device; only their sums come back.
    def refresh_pressures(self):
        n = self.nb + self.nfa
        self.kernels.pressures[self.gk.blocks(n), self.gk.THREADS](self.rho, self.press, n,
                                                                    self.params)

    def _point_sums(self, points: np.ndarray) -> np.ndarray:
        g, gk = self.grid, self.gk
        pts = self.cuda.to_device(np.ascontiguousarray(points, np.float64))
        out = self.cuda.device_array((2, points.shape[1]), np.float64)
        self.kernels.probe_points[gk.blocks(points.shape[1]), gk.THREADS](
            pts, self.pos, self.rho, self.press, self.fstart, g.nx, g.ny, g.nz, self.params,
            out)
        return out.copy_to_host()

    def probe_point_sums(self, point):
        sw, spw = self._point_sums(np.array(self.point3(point), np.float64).reshape(3, 1))[:, 0]
        return float(sw), float(spw)

    def probe_line(self, xy, zs):
        x, y, _ = self.point3(list(xy) + [0.0])
        zs = np.asarray(zs, np.float64)
        return self._point_sums(np.vstack([np.full_like(zs, x), np.full_like(zs, y), zs]))[0]

    def ids_host(self):
        return self.ids.copy_to_host()

    def set_sensors(self, ids, weights, start, points, solids):
        """As ``CpuBackend.set_sensors``; the tables and integrals live on the device."""
        cuda = self.cuda
        self.sensors = {k: cuda.to_device(v)
                        for k, v in self.sensor_tables(ids, weights, start, points,
                                                       solids).items()}
        if self.wall_read is not None:
            self.wall_read.copy_to_device(self.wall_read_flags(ids, self.brow.copy_to_host()))
        n = len(start) - 1
        self.sensor_out = cuda.to_device(np.zeros((n, 2)))
        self.sensor_acc = cuda.to_device(np.zeros((n, 3)))

    def set_sensor_points(self, points):
        self.sensors["points"].copy_to_device(points)

    def _sensors_now(self):
        g, gk, s = self.grid, self.gk, self.sensors
        wall = self.rho_wall if self.rho_wall is not None else self.rho
        wet = self.wall_sum if self.wall_sum is not None else self.rho
        self.kernels.sensors_now[gk.blocks(self.sensor_out.shape[0]), gk.THREADS](
            s["ids"], s["weights"], s["start"], s["points"], self.brow, self.pos, self.rho,
            self.press, wall, wet, self.fstart, g.nx, g.ny, g.nz, self.params, self.sensor_out)

    def sensors_now(self):
        self._sensors_now()
        return self.sensor_out.copy_to_host()

    def accumulate_sensors(self, dt, wet_sum):
        """The step's sensor integrals, on the device (nothing comes back)."""
        self._sensors_now()
        gk = self.gk
        gk.accumulate_sensors[gk.blocks(self.sensor_out.shape[0]), gk.THREADS](
            self.sensor_out, self.sensor_acc, dt, wet_sum)

    def sensor_means(self):
        out = self.sensor_acc.copy_to_host()
        self.sensor_acc.copy_to_device(np.zeros_like(out))
        return out

    def probe_kinetic_energy(self):
        gk = self.gk
        out = self.cuda.to_device(np.zeros(1, np.float64))
        gk.kinetic_energy[gk.blocks(self.nfa), gk.THREADS](self.vel, self.nb, self.nfa,
                                                          self.params.mass, out)
        return float(out.copy_to_host()[0])

    def fluid_energy(self, guards) -> float:
        gk, prm = self.gk, self.params
        out = self.cuda.to_device(np.zeros(1, np.float64))
        gk.fluid_energy[gk.blocks(self.nfa), gk.THREADS](
            self.pos, self.vel, self.rho, self.nb, self.nfa, prm.mass, prm.gx, prm.gy, prm.gz,
            prm.b_coef, prm.rho0, out)
        return float(out.copy_to_host()[0])

    # Checkpoints ----------------------------------------------------------------------------
    def export_arrays(self):
        names = ("pos", "vel", "rho", "ids", "keys", "status", "bstart", "brow",
                 "sensor_acc") + tuple(
            n for n in BOUNDARY_ARRAYS if n not in ("pos", "vel", "rho", "ids", "keys"))
        return {name: getattr(self, name).copy_to_host() for name in names
                if getattr(self, name) is not None}

    def import_arrays(self, arrays):
        for name, value in arrays.items():
            getattr(self, name).copy_to_device(np.ascontiguousarray(value))
        self.sort_fluid()
