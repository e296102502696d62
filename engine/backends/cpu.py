"""CPU backend: the particle state in NumPy arrays, advanced by the Numba loops of cpu_kernels."""

from __future__ import annotations

import os

import numba
import numpy as np

from engine.backends import cpu_kernels as ck
from engine.backends.base import BOUNDARY_ARRAYS, Backend
from engine.backends.interactions import LEDGER_SIZE, OUTFLOW
from engine.neighbours import compute_keys, counting_sort, permute, permute_rows


NO_STATS = (0.0, 0.0, 0.0)


class CpuBackend(Backend):
    name = "cpu"
    stats = NO_STATS     # the step's maxima so far (compute_forces), reset by correct

    def __init__(self, case, particles, features, threads: int | None = None):
        if threads:
            numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        super().__init__(case, particles, features)
        self.kernels = ck.cpu_kernels(features)
        self.predictor_kernels = ck.cpu_kernels(features.predictor_stage)
        self.device = f"CPU, {numba.get_num_threads()} Numba threads ({os.cpu_count()} cores)"
        self._allocate()
        if self.motions is not None:
            self.place_walls(0.0)
            self.sort_boundary()
        self.sort_fluid()
        self.wall_from_fluid()

    # Arrays -----------------------------------------------------------------------------------
    def _allocate(self):
        dim, n, nb, nf, ft = self.dim, self.n, self.nb, self.nf, self.ftype
        for name, value in self.initial_host_state().items():
            setattr(self, name, value)
        self.press = np.zeros(n, ft)
        self.drho = np.zeros(n, ft)
        self.rho_n = np.zeros(n, ft)
        self.acc = np.zeros((dim, nf), ft)
        self.pos_n = np.zeros((dim, nf), np.float64)
        self.vel_n = np.zeros((dim, nf), ft)
        self.vrate = np.zeros(nf, ft)
        self.status = np.zeros(nf, np.int8)
        self.order = np.zeros(max(nb, nf), np.int64)
        # Placeholders keep one signature for every feature set; a loop that does not use them
        # never reads them.
        self.near = np.full(nf if self.features.near_wall else 1, -1, np.int64)
        self.shift = np.zeros((dim + 1, nf if self.features.shifting else 1), ft)
        if self.normal is None:
            self.normal = np.zeros((dim, 1))
        self.fstart = np.zeros(self.grid.ncells + 2, np.int64)
        if self.zones is not None:       # the buffers' new state, before it is written
            self.buffer_rho = np.zeros(nf, ft)
            self.buffer_vel = np.zeros((dim, nf), ft)
            self.zone_action = np.zeros(nf, np.int8)      # zone_transitions' scratch
            self.zone_of = np.zeros(nf, np.int64)
            self.zone_removed = np.zeros(nf, np.int64)

    def _keys(self, first, last, status):
        g, prm = self.grid, self.params
        compute_keys(self.pos, first, last, status, prm.ox, prm.oy, prm.oz, prm.inv_cell,
                     g.nx, g.ny, g.nz, g.ncells, self.keys)

    def _apply(self, order, first):
        permute_rows(self.pos, order, first)
        permute_rows(self.vel, order, first)
        permute(self.rho, order, first)
        permute(self.ids, order, first)
        permute(self.keys, order, first)
        if self.zones is not None:
            permute(self.kind, order, first)

    def sort_boundary(self):
        """Moving solids: the boundary particles sorted by cell again, and ``brow`` updated."""
        nb = self.nb
        self._keys(0, nb, np.zeros(nb, np.int8))
        order = self.order[:nb]
        counting_sort(self.keys, 0, nb, self.grid.ncells, order, self.bstart)
        for name in BOUNDARY_ARRAYS:
            a = getattr(self, name)
            if a is not None:
                (permute_rows if a.ndim == 2 else permute)(a, order, 0)
        self.brow[self.ids[:nb]] = np.arange(nb)

    def move_boundary(self, poses):
        self.kernels.move_boundary(self.ref_pos, self.ref_normal, self.bsolid, poses, self.nb,
                                   self.pos, self.vel, self.normal)

    def set_sensor_points(self, points):
        self.sensors["points"][...] = points

    def sort_fluid(self):
        nb, nfa = self.nb, self.nfa
        self._keys(nb, nb + nfa, self.status)
        order = self.order[:nfa]
        active = counting_sort(self.keys, nb, nb + nfa, self.grid.ncells, order, self.fstart)
        self._apply(order, nb)
        self.status[:nfa] = 0
        self.nfa = int(active)

    # The two half steps ---------------------------------------------------------------------
    def compute_forces(self, shift_sums: bool = True):
        k, g, prm = self.kernels, self.grid, self.params
        nb, nfa = self.nb, self.nfa
        k.pressures(self.rho, self.press, nb + nfa, prm)
        forces = (k if shift_sums else self.predictor_kernels).fluid_forces
        forces(self.pos, self.vel, self.rho, self.press, nb, nfa, self.keys, self.bstart,
               self.fstart, g.nx, g.ny, prm, self.acc, self.drho, self.vrate, self.near,
               self.shift, self.kind)
        if self.features.boundary == "dbc":
            k.boundary_continuity(self.pos, self.vel, nb, self.keys, self.fstart, g.nx, g.ny,
                                  prm, self.drho)
        now = k.dt_stats(self.acc, self.vel, self.vrate, nb, nfa)
        self.stats = tuple(max(a, b) for a, b in zip(self.stats, now))

    def force_stats(self):
        return self.stats

    def boundary_correction(self, everywhere: bool):
        g = self.grid
        self.kernels.mdbc_ghost_density(self.pos, self.rho, self.rho_wall, self.wall_sum, self.nb,
                                        self.normal, self.keys, self.fstart, g.nx, g.ny, g.nz,
                                        self.params, self.wall_read, everywhere)

    def predict(self, dt):
        self.kernels.predictor(self.pos, self.vel, self.rho, self.acc, self.drho, self.nb,
                               self.nfa, dt, self.pos_n, self.vel_n, self.rho_n, self.params,
                               self.kind)

    def correct(self, dt):
        flagged, inside, deepest = self.kernels.corrector(
            self.pos, self.vel, self.rho, self.acc, self.drho, self.nb, self.nfa, dt,
            self.pos_n, self.vel_n, self.rho_n, self.params, self.status, self.near,
            self.normal, self.shift, self.kind)
        stats, self.stats = self.stats, NO_STATS
        return int(flagged), int(inside), float(deepest), stats

    # Open boundaries --------------------------------------------------------------------------
    def fill_buffers(self, speeds):
        g, z = self.grid, self.zones
        self.kernels.buffer_fill(self.pos, self.vel, self.rho, self.kind, self.nb, self.nfa,
                                 z.table, z.types, speeds, self.fstart, g.nx, g.ny, g.nz,
                                 self.params, self.buffer_rho, self.buffer_vel)

    def pass_zones(self) -> int:
        """Particles between fluid and buffers, in and out (see ``zone_transitions``): how many
        inlets made, or -1 when the storage is full."""
        z = self.zones
        removed = self.ob_counts[1]
        made = self.kernels.zone_transitions(self.pos, self.vel, self.rho, self.ids, self.kind,
                                             self.status, self.nb, self.nfa, self.n, z.table,
                                             z.types, self.next_id[0], self.ob_counts,
                                             self.zone_action, self.zone_of, self.zone_removed)
        self.removed_now = int(self.ob_counts[1] - removed)
        if self.walls_see_zone_changes(made):
            self.kernels.wall_jumps(self.pos, self.rho, self.nb, self.nb + self.nfa, made,
                                    self.zone_removed, self.removed_now, self.params)
        if made > 0:
            self.nfa += int(made)
            self.next_id[0] += made
        return int(made)

    # Host views -------------------------------------------------------------------------------
    def flagged(self):
        status = self.status[:self.nfa]
        idx = np.nonzero((status != 0) & (status != OUTFLOW))[0]
        i = self.nb + idx
        pos = self.pos[:, i].T.copy()
        lost = ~np.isfinite(pos).all(axis=1)
        pos[lost] = self.pos_n[:, idx].T[lost]     # where it was when the step began
        return (self.ids[i].copy(), self.status[idx].copy(), pos, self.vel[:, i].T.copy(),
                self.rho[i].copy())

    def host_arrays(self):
        n = self.nb + self.nfa
        return {"position": self.pos[:, :n].T, "velocity": self.vel[:, :n].T,
                "density": self.rho[:n], "id": self.ids[:n]}

    def ledger_counts(self):
        return self.ob_counts

    def buffer_held(self):
        return self.ob_counts[LEDGER_SIZE:]

    def zone_kinds(self):
        """Open boundaries: 0 for fluid, k + 1 for a buffer particle of zone k (host_arrays'
        rows)."""
        return np.array(self.kind[:self.nb + self.nfa])

    def boundary_normals(self):
        """The boundary particles' normals now, in their rows (as host_arrays), (nb, dim)."""
        return np.array(self.normal[:, :self.nb].T) if self.normal.shape[1] == self.nb \
            else np.zeros((self.nb, self.dim))

    def wall_pressures(self):
        """mDBC: pressure on the wall surface at each boundary particle's interface point."""
        from engine.eos import tait_pressure
        prm = self.params
        return tait_pressure(self.rho_wall.astype(np.float64), prm.b_coef, prm.inv_rho0)

    def pressures_now(self):
        self.kernels.pressures(self.rho, self.press, self.nb + self.nfa, self.params)
        return self.press

    def probe_point_sums(self, point):
        g = self.grid
        x, y, z = self.point3(point)
        return self.kernels.point_sums(x, y, z, self.pos, self.rho, self.press, self.fstart,
                                       g.nx, g.ny, g.nz, self.params)

    def probe_line(self, xy, zs):
        g = self.grid
        x, y, _ = self.point3(list(xy) + [0.0])
        out = np.zeros(len(zs))
        self.kernels.line_volume_fraction(x, y, np.asarray(zs, np.float64), self.pos, self.rho,
                                          self.press, self.fstart, g.nx, g.ny, g.nz,
                                          self.params, out)
        return out

    def ids_host(self):
        return self.ids

    def set_sensors(self, ids, weights, start, points, solids, force):
        """Wall-pressure sensors: with mDBC, sensor s is wet by the boundary particles (ids)
        and weights ``ids[start[s]:start[s + 1]]`` and reads the force on those of ``force``
        (ids, weights, start) alike; with DBC, it reads the fluid at ``points[s]`` (on solid
        ``solids[s]``, whose motion carries it)."""
        self.sensors = self.sensor_tables(ids, weights, start, points, solids, force)
        if self.wall_read is not None:
            self.wall_read[...] = self.wall_read_flags(np.concatenate([ids, force[0]]),
                                                       self.brow)
        n = len(start) - 1
        self.sensor_out = np.zeros((n, 2))
        self.sensor_acc = np.zeros((n, 3))

    def sensors_now(self):
        """(pressure, wetness sum) of every sensor now (see interactions.sensor_at)."""
        g, s = self.grid, self.sensors
        self.kernels.sensors_now(s["ids"], s["weights"], s["start"], s["force_ids"],
                                 s["force_weights"], s["force_start"], s["points"], self.brow,
                                 self.pos, self.vel, self.rho, self.press,
                                 self._wall(self.wall_sum), self.normal,
                                 self.fstart, g.nx, g.ny, g.nz, self.params, self.sensor_out)
        return self.sensor_out.copy()

    def _wall(self, a):
        return a if a is not None else self.rho[:1]

    def accumulate_sensors(self, dt, wet_sum):
        """Add this step to the sensors' time integrals (p while wet, wet time, time)."""
        now = self.sensors_now()
        wet = now[:, 1] >= wet_sum
        self.sensor_acc[:, 0] += dt * np.where(wet, now[:, 0], 0.0)
        self.sensor_acc[:, 1] += dt * wet
        self.sensor_acc[:, 2] += dt

    def sensor_means(self):
        """The sensors' integrals since the last call (then zeroed)."""
        out = self.sensor_acc.copy()
        self.sensor_acc[:] = 0.0
        return out

    def probe_kinetic_energy(self):
        return float(ck.kinetic_energy(self.vel, self.nb, self.nfa, self.params.mass))

    def export_arrays(self):
        out = {"pos": self.pos, "vel": self.vel, "rho": self.rho, "ids": self.ids,
               "keys": self.keys, "status": self.status, "bstart": self.bstart,
               "brow": self.brow}
        if self.zones is not None:
            out.update(kind=self.kind, next_id=self.next_id, ob_counts=self.ob_counts)
        if self.sensor_acc is not None:
            out["sensor_acc"] = self.sensor_acc
        for name in BOUNDARY_ARRAYS:
            if getattr(self, name) is not None and name not in out:
                out[name] = getattr(self, name)
        return out

    def import_arrays(self, arrays):
        """A checkpoint's arrays; the next step sorts them (with the active count the caller
        restores: excluded particles stay past it). With open boundaries the storage may have
        another size than the checkpoint's (its headroom follows the end time, which a resume
        may change): the slots both have are copied; the caller checks the active ones fit."""
        for name, value in arrays.items():
            a = getattr(self, name)
            m = min(a.shape[-1], value.shape[-1])
            a[..., :m] = value[..., :m]
