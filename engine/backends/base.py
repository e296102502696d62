"""What every backend shares: sizes, grid, constants and the symplectic step sequence.

A backend owns the particle arrays (host or device) and implements the primitive operations:
``sort_fluid``, ``boundary_correction`` (mDBC), ``compute_forces`` (keeps the step's largest
acceleration, velocity and viscous rate for the time step; ``force_stats`` reads them; with
shifting, also its sums unless ``shift_sums`` is false),
``predict``, ``correct`` (returns how many particles it flagged, how many are inside solids and
the step's maxima) and the host views used for probes, frames and checkpoints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from engine.backends.features import Features, make_params
from engine.motion import SolidMotions, carried
from engine.neighbours import compute_keys, counting_sort, make_grid, permute, permute_rows
from engine.open_boundaries import OpenBoundaryZones, ledger_start
from engine.timestep import variable_dt


# Arrays with a value per boundary particle in its row: permuted by every boundary sort.
BOUNDARY_ARRAYS = ("pos", "vel", "rho", "ids", "keys", "normal", "rho_wall", "wall_sum",
                   "wall_read", "ref_pos", "ref_normal", "bsolid")


@dataclass
class StepOutcome:
    dt: float              # step taken (or refused) [s]
    dt_next: float         # the corrector's limit for the next step [s]
    flagged: int           # particles flagged by the corrector
    refused: bool          # dt below the floor or not finite: nothing was advanced
    acc_max: float
    vel_max: float
    inside: int = 0        # fluid particles inside solids after the step
    depth_max: float = -math.inf   # the deepest of them, behind its wall's interface [m]
    storage_full: bool = False     # open boundaries: no free slot for a new inlet particle


class Backend:
    name = "base"
    # The time-averaged wall sensors' integrals since their last sample (set_sensors makes it):
    # part of a checkpoint, so that a resumed run's first averaged sample is the same.
    sensor_acc = None
    # DBC sensors on moving solids: their sample points at the reference pose, and their solids.
    sensor_ref = sensor_solid = None
    # Open boundaries: particles the last zones' pass removed, still among the active ones.
    removed_now = 0

    def __init__(self, case, particles, features: Features):
        self.case, self.particles, self.features = case, particles, features
        self.dim = case.dimension
        self.zones = OpenBoundaryZones(case, particles.zone) if features.open_boundaries \
            else None
        headroom = self.zones.headroom if self.zones is not None else 0
        # Slots: boundary, then fluid (buffers included) and the headroom inlets fill.
        self.n = len(particles.position) + headroom
        self.nb = particles.n_boundary
        self.nf = particles.n_fluid + headroom
        self.nfa = particles.n_fluid
        self.ftype = np.float32 if features.precision == "float32" else np.float64
        lo, hi = case.domain_bounds()
        self.grid = make_grid(lo, hi, case.h, self.dim)
        self.params = make_params(case, self.grid)
        self.cfl = case.physics.cfl
        self.motions = SolidMotions(case, particles.position[:self.nb],
                                    particles.solid[:self.nb]) if features.moving else None
        self.wall_speed = 0.0

    def _dt(self, stats) -> float:
        acc_max, vel_max, visc_max = stats
        prm = self.params
        return variable_dt(self.cfl, prm.h, prm.c0, acc_max, max(vel_max, self.wall_speed),
                           visc_max)

    def step(self, dt_limit: float, dt_floor: float, t: float = 0.0) -> StepOutcome:
        """One symplectic step of length ``dt_limit`` from time ``t`` (predictor at n, corrector
        at n+1/2, ``equations.md``); moving walls are at their poses for t, t + dt/2 and t + dt.

        ``dt_limit`` is the previous step's ``dt_next``: the variable-dt rule over both of its
        force evaluations, as DualSPHysics' symplectic scheme takes it, so that nothing has to
        come back from the device between the stages (one read per step, after the corrector).
        The first step (``dt_limit`` infinite) evaluates the rule on its own first forces."""
        if self.motions is not None:
            self.sort_boundary()
        self.sort_fluid()
        if self.zones is not None:
            held = self.buffer_held() if self.zones.pumps else None
            self.fill_buffers(self.zones.at(t, held))
        if self.features.boundary == "mdbc":
            self.boundary_correction(everywhere=False)
        self.compute_forces(shift_sums=False)   # the corrector reads the second stage's
        if not math.isfinite(dt_limit):
            dt_limit = self._dt(self.force_stats())
        dt = dt_limit
        if not (dt >= dt_floor) or not math.isfinite(dt):
            acc_max, vel_max, _ = self.force_stats()
            return StepOutcome(dt, dt, 0, True, acc_max, vel_max)
        self.predict(dt)
        self.place_walls(t + 0.5 * dt)
        self.compute_forces()
        flagged, inside, depth_max, stats = self.correct(dt)
        self.place_walls(t + dt)
        full = self.zones is not None and self.pass_zones() < 0
        return StepOutcome(dt, self._dt(stats), flagged, False, stats[0], stats[1], inside,
                           depth_max, full)

    def place_walls(self, t: float):
        """Moving solids' particles at their poses for time ``t`` (nothing if none moves), and
        the DBC wall sensors' sample points on them."""
        if self.motions is not None:
            self.poses = poses = self.motions.poses(t)
            self.wall_speed = self.motions.wall_speed(poses)
            self.move_boundary(poses)
            if self.sensor_solid is not None:
                self.set_sensor_points(self._sensor_points())

    def _sensor_points(self) -> np.ndarray:
        """The DBC sample points (x, y, z columns) at their solids' current poses."""
        return np.ascontiguousarray(np.array(
            [carried(self.poses[s], r0) for s, r0 in zip(self.sensor_solid, self.sensor_ref.T)]).T)

    def drop_removed(self):
        """Open boundaries: the particles the zones removed this step taken out of the active
        ones now (the next step's sort would do it; frames, checkpoints and the ledger must not
        see them). The fluid's order does not change otherwise: the sort is stable and nothing
        has moved since, so the next step's sort finds it sorted."""
        if self.removed_now:
            self.sort_fluid()
            self.removed_now = 0

    def walls_see_zone_changes(self, made: int) -> bool:
        """DBC with open boundaries: whether this step's zones' pass made (``made`` > 0; -1 when
        the slots ran out and the run stops) or removed particles, which the walls beside the
        buffers must then be told of (``wall_kernel_jump_at``)."""
        return self.features.boundary == "dbc" and made >= 0 and bool(made or self.removed_now)

    def wall_from_fluid(self):
        """mDBC: every wall particle's density from the fluid now. A step gives it only to the
        particles its forces and sensors read (the rest keep an older value, which nothing
        reads); set-up and every frame call this, so that what is written is the whole wall
        at one time."""
        if self.features.boundary == "mdbc":
            self.boundary_correction(everywhere=True)

    def initial_host_state(self) -> dict:
        """The initial particle arrays on the host, boundary particles sorted by cell (for fixed
        solids their only sort), and the boundary cell table ``bstart``; with moving solids also
        the reference positions and normals and the solid of each boundary particle. Both
        backends start from it; the fluid is sorted by the backend's own ``sort_fluid``."""
        dim, n, nb, ft = self.dim, self.n, self.nb, self.ftype
        p, g, prm = self.particles, self.grid, self.params
        free = n - len(p.position)      # open boundaries' headroom: slots past the particles
        a = {"pos": np.ascontiguousarray(np.pad(p.position, ((0, free), (0, 0))).T,
                                         dtype=np.float64),
             "vel": np.zeros((dim, n), ft),
             "rho": np.pad(p.density, (0, free), constant_values=prm.rho0).astype(ft),
             "ids": np.arange(n, dtype=np.int64), "keys": np.zeros(n, np.int64),
             "bstart": np.zeros(g.ncells + 2, np.int64), "normal": None, "rho_wall": None,
             "wall_sum": None}
        if self.features.boundary == "mdbc" or self.features.near_wall or self.features.moving:
            a["normal"] = np.ascontiguousarray(p.normal.T)
        a["wall_read"] = None
        if self.features.boundary == "mdbc":
            a["rho_wall"] = a["rho"][:nb].copy()
            a["wall_sum"] = np.zeros(nb, ft)
            a["wall_read"] = np.zeros(nb, np.int8)
        a["ref_pos"] = a["ref_normal"] = a["bsolid"] = None
        if self.features.moving:
            a["ref_pos"] = a["pos"][:, :nb].copy()
            a["ref_normal"] = a["normal"].copy()
            a["bsolid"] = p.solid[:nb].astype(np.int64)
        compute_keys(a["pos"], 0, nb, np.zeros(nb, np.int8), prm.ox, prm.oy, prm.oz,
                     prm.inv_cell, g.nx, g.ny, g.nz, g.ncells, a["keys"])
        order = np.zeros(nb, np.int64)
        counting_sort(a["keys"], 0, nb, g.ncells, order, a["bstart"])
        for name in BOUNDARY_ARRAYS:
            if a[name] is not None:
                (permute_rows if a[name].ndim == 2 else permute)(a[name], order, 0)
        a["kind"] = np.zeros(n if self.zones is not None else 1, np.int16)
        if self.zones is not None:
            a["kind"][:len(p.position)] = p.zone
            a["next_id"] = np.array([len(p.position)], np.int64)
            a["ob_counts"] = ledger_start(p.zone, len(self.zones.zones_def))
        a["brow"] = np.zeros(nb, np.int64)
        a["brow"][a["ids"][:nb]] = np.arange(nb)
        return a

    def sensor_tables(self, ids, weights, start, points, solids, force) -> dict:
        """Host arrays of the wall-pressure sensors (see ``set_sensors``): the ids of the
        boundary particles each reads (their rows follow from ``brow``), their weights and
        offsets, for the wetness and (``force``) for the force; the sample points as (x, y, z)
        columns, at their solids' poses (DBC reads the fluid there; the points move with the
        solid); placeholders where the boundary method reads no such thing."""
        n = len(start) - 1
        pts = np.array([self.point3(p) for p in points], np.float64).reshape(n, 3).T
        moving = self.motions is not None and any(s in self.motions.moving for s in solids)
        if self.features.boundary == "dbc" and moving:
            self.sensor_ref, self.sensor_solid = pts, np.asarray(solids, np.int64)
            pts = self._sensor_points()
        force_ids, force_weights, force_start = force
        return {"ids": np.asarray(ids, np.int64) if len(ids) else np.zeros(1, np.int64),
                "weights": np.asarray(weights, np.float64) if len(ids) else np.zeros(1),
                "start": np.asarray(start, np.int64),
                "force_ids": (np.asarray(force_ids, np.int64) if len(force_ids)
                              else np.zeros(1, np.int64)),
                "force_weights": (np.asarray(force_weights, np.float64) if len(force_ids)
                                  else np.zeros(1)),
                "force_start": np.asarray(force_start, np.int64),
                "points": np.ascontiguousarray(pts)}

    def wall_read_flags(self, ids, brow) -> np.ndarray:
        """mDBC: 1 in the rows (``brow``, host) of the boundary particles that the sensors read
        (``ids``): a step gives them their density whether or not fluid is near."""
        flags = np.zeros(self.nb, np.int8)
        flags[brow[np.asarray(ids, np.int64)]] = 1
        return flags

    def fluid_energy(self, guards) -> float:
        """Kinetic + gravitational + elastic energy of the active fluid (the energy guard)."""
        host = self.host_arrays()
        fluid = slice(self.nb, self.nb + self.nfa)
        return guards.total_energy(self.params.mass, host["position"][fluid],
                                   host["velocity"][fluid], host["density"][fluid])

    def refresh_pressures(self):
        """Pressures of the current densities, where the probes read them."""
        self.pressures_now()

    def point3(self, point):
        """A case point, (x, z) or (x, y, z), as (x, y, z) with y = 0 in 2D."""
        return (point[0], 0.0, point[1]) if self.dim == 2 else tuple(point)
