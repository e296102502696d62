"""The simulation driver: set-up, time loop, probes, frames, checkpoints and the final report.

``Simulation(case, out_dir).run()`` writes into ``out_dir``:

- ``case.json`` (the resolved case, written before the run starts),
- ``frames/`` (one HDF5 file per frame while running) and ``vtk/`` (ParaView files),
- ``checkpoint/`` (the latest full state, with ``checkpoint_every``),
- at the end ``result.h5``, ``probes.csv`` and ``report.json``.

The loop stops at the end time, on request (``should_stop``; verdict ``cancelled``) or when the run
diverges (a non-finite value, or the time step under its floor; verdict ``diverged`` with a message
saying what, where and when). Nothing non-finite is written: frames come only from states that
passed the checks.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from engine import __version__
from engine.backends.interactions import LEFT_DOMAIN, NOT_FINITE, RHO_OUT
from engine.backends.features import Features
from engine.case import Case, CaseError, case_from_dict
from engine.eos import tait_b
from engine.geometry import BOUNDARY, FLUID, build_particles
from engine.guards import RunGuards, run_warnings
from engine.io_hdf5 import assemble_result, frame_file, write_frame_file
from engine.open_boundaries import ledger, storage_full_message
from engine.probes import STATUS, ProbeSampler, write_probes_csv

REASONS = {RHO_OUT: "density", LEFT_DOMAIN: "domain"}
# Report figures a resumed run carries on from its checkpoint.
_CARRIED = ("dt_min", "dt_max", "excluded_by_reason", "inside_solid_max",
            "inside_solid_depth_max", "mach_max", "probe_missing")


class Abandoned(Exception):
    """Raised by ``should_stop`` when the caller no longer owns the run (a service worker that
    lost its lease): the run stops and writes nothing more, not even its final results."""


@dataclass
class Progress:
    time: float
    t_end: float
    step: int
    particles: int
    n_excluded: int
    wall_time_s: float
    eta_s: float | None


@dataclass
class Callbacks:
    """Hooks for a caller (the CLI progress bar, the service worker)."""
    on_progress: Callable[[Progress], None] | None = None
    on_probe: Callable[[str, int, float, float], None] | None = None   # name, index, t, value
    on_frame: Callable[[int, float], None] | None = None
    should_stop: Callable[[], bool] | None = None     # may raise Abandoned
    progress_every_s: float = 0.5


@dataclass
class Report:
    verdict: str = "completed"
    message: str = ""
    backend: str = ""
    device: str = ""
    features: list = field(default_factory=list)
    kernel_variant: str = ""
    precision: str = ""
    n_fluid: int = 0
    n_boundary: int = 0
    n_excluded: int = 0
    excluded_by_reason: dict = field(default_factory=dict)
    steps: int = 0
    t_end: float = 0.0
    t_reached: float = 0.0
    dt_min: float | None = None
    dt_max: float | None = None
    wall_time_s: float = 0.0
    setup_time_s: float = 0.0
    compile_time_s: float = 0.0
    run_time_s: float = 0.0
    particle_steps_per_s: float = 0.0
    frames: int = 0
    warnings: list = field(default_factory=list)
    energy_growth_max: float = 0.0     # largest rise of the energy guard, fraction of its scale
    inside_solid_max: int = 0          # most fluid particles inside solids after any one step
    inside_solid_depth_max: float = 0.0    # the deepest of them behind its wall [dp]
    mach_max: float = 0.0              # largest |v|max / c0 of any step
    probe_missing: dict = field(default_factory=dict)   # probe -> {reason: samples missing}
    # Open boundaries: particles made and removed, and between fluid and buffers
    # (engine.open_boundaries.LEDGER), and the active count at the end.
    open_boundaries: dict | None = None
    resumed_from_step: int | None = None
    engine_version: str = __version__


def make_backend(name: str, case: Case, particles, features: Features, threads=None):
    """The backend for ``cpu``, ``cuda`` or ``auto`` (the GPU when one is usable)."""
    if name == "auto":
        from engine.backends.cuda import cuda_available
        name = "cuda" if cuda_available() else "cpu"
    if name == "cpu":
        from engine.backends.cpu import CpuBackend
        return CpuBackend(case, particles, features, threads=threads)
    if name == "cuda":
        from engine.backends.cuda import CudaBackend
        return CudaBackend(case, particles, features)
    raise ValueError(f"unknown backend {name!r} (cpu, cuda or auto)")


class Simulation:
    def __init__(self, case: Case, out_dir: str | Path, backend: str = "cpu", *,
                 threads: int | None = None, max_particles: int | None = None,
                 checkpoint_every: float | None = None, callbacks: Callbacks | None = None):
        self.case = case
        self.out = Path(out_dir)
        self.backend_name = backend
        self.threads = threads
        self.max_particles = max_particles
        self.checkpoint_every = checkpoint_every
        self.cb = callbacks or Callbacks()
        self.report = Report()
        self.t = 0.0
        self.step = 0
        self.dt_next = math.inf
        self.probe_index = 0
        self.frame_index = 0
        # Per probe: sample times, values (NaN where missing), status codes, raw values.
        self.series = {p.name: ([], [], [], []) for p in case.probes}
        self.excluded: list[tuple] = []
        self.pvd: list[tuple[float, int, str]] = []
        self.last_frame_time = -math.inf

    # Set-up ---------------------------------------------------------------------------------
    def _setup(self):
        t0 = time.perf_counter()
        case = self.case
        self.features = Features.from_case(case)
        self.particles = build_particles(case, self.max_particles)
        self.backend = make_backend(self.backend_name, case, self.particles, self.features,
                                    self.threads)
        self.sampler = ProbeSampler(case, self.backend, self.particles)
        self.dt_floor = case.guards.dt_floor_factor * case.h / case.c0
        self.guards = RunGuards(case, self.particles.n_fluid, self.backend.params.mass)
        r = self.report
        r.backend, r.device = self.backend.name, self.backend.device
        r.features, r.kernel_variant = self.features.active(), self.features.variant
        r.precision = case.physics.precision
        r.n_fluid, r.n_boundary = self.particles.n_fluid, self.particles.n_boundary
        r.t_end = case.time.end
        for sub in ("frames", "vtk"):
            (self.out / sub).mkdir(parents=True, exist_ok=True)
        r.setup_time_s = time.perf_counter() - t0

    def _write_case(self):
        self.out.mkdir(parents=True, exist_ok=True)
        tmp = self.out / "case.json.tmp"
        tmp.write_text(self.case.model_dump_json(indent=2))
        os.replace(tmp, self.out / "case.json")

    # Output ---------------------------------------------------------------------------------
    def _frame_arrays(self) -> dict[str, np.ndarray] | None:
        b = self.backend
        b.drop_removed()
        b.wall_from_fluid()
        host = b.host_arrays()
        press = b.pressures_now()[:len(host["id"])]
        kind = np.full(len(host["id"]), FLUID, np.uint8)
        kind[:b.nb] = BOUNDARY
        out = {"position": np.array(host["position"]), "kind": kind, "id": np.array(host["id"])}
        if b.motions is not None:        # moving walls' normals turn with them
            out["normal"] = b.boundary_normals()
        if b.zones is not None:
            out["zone"] = b.zone_kinds()
        fields = self.case.output.fields
        if "velocity" in fields:
            out["velocity"] = np.array(host["velocity"], np.float64)
        if "density" in fields:
            out["density"] = np.array(host["density"], np.float64)
        if "pressure" in fields:
            out["pressure"] = np.array(press, np.float64)
            if b.rho_wall is not None:
                out["wall_pressure"] = np.asarray(b.wall_pressures(), np.float64)
        for name, values in out.items():
            if values.dtype.kind == "f" and not np.isfinite(values).all():
                return None
        return out

    def _write_frame(self) -> bool:
        arrays = self._frame_arrays()
        if arrays is None:
            return False
        k = self.frame_index
        write_frame_file(frame_file(self.out, k), k, self.t, self.step, arrays)
        if self.case.output.vtk:
            self._write_vtk(k, arrays)
        self.frame_index += 1
        self.last_frame_time = self.t
        if self.cb.on_frame:
            self.cb.on_frame(k, self.t)
        return True

    def _write_vtk(self, k, arrays):
        # Imported here: vtk is large and optional where no VTK is written (the GPU image).
        from engine.io_vtk import write_frame_vtk
        write_frame_vtk(self.out / "vtk", k, self.t, arrays, self.pvd, self.particles.normal)

    def _sample_probes(self):
        missing = self.report.probe_missing
        for name, (value, status, raw) in self.sampler.sample().items():
            times, values, codes, raws = self.series[name]
            times.append(self.t)
            values.append(math.nan if value is None else value)
            codes.append(status)
            raws.append(math.nan if raw is None else raw)
            if value is None:
                reasons = missing.setdefault(name, {})
                reasons[STATUS[status]] = reasons.get(STATUS[status], 0) + 1
            if self.cb.on_probe:
                self.cb.on_probe(name, len(values) - 1, self.t, value)
        self.probe_index += 1

    # Checkpoints ----------------------------------------------------------------------------
    def _host_state(self) -> dict:
        return {"t": self.t, "step": self.step, "dt_next": self.dt_next,
                "probe_index": self.probe_index, "frame_index": self.frame_index,
                "nfa": self.backend.nfa, "series": self.series, "excluded": self.excluded,
                "pvd": self.pvd, "last_frame_time": self.last_frame_time,
                "report": {k: getattr(self.report, k) for k in _CARRIED}}

    def write_checkpoint(self):
        self.backend.drop_removed()
        folder = self.out / "checkpoint"
        tmp = self.out / "checkpoint.tmp"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        np.savez(tmp / "state.npz", **self.backend.export_arrays())
        (tmp / "host.json").write_text(json.dumps(self._host_state()))
        old = self.out / "checkpoint.old"
        shutil.rmtree(old, ignore_errors=True)
        if folder.exists():
            os.replace(folder, old)
        os.replace(tmp, folder)
        shutil.rmtree(old, ignore_errors=True)

    def _restore(self, folder: Path):
        host = json.loads((folder / "host.json").read_text())
        with np.load(folder / "state.npz") as data:
            self.backend.import_arrays({k: data[k] for k in data.files})
        self.t, self.step, self.dt_next = host["t"], host["step"], host["dt_next"]
        self.probe_index, self.frame_index = host["probe_index"], host["frame_index"]
        self.backend.nfa = host["nfa"]
        if self.backend.nb + self.backend.nfa > self.backend.n:
            raise CaseError([{"field": "open_boundaries.headroom",
                              "message": f"leaves {self.backend.n:,} particle slots, fewer than "
                                         f"the checkpoint's {self.backend.nb + host['nfa']:,} "
                                         "active particles: raise it"}])
        self.series = {k: tuple(list(s) for s in v) for k, v in host["series"].items()}
        self.excluded = [tuple(e) for e in host["excluded"]]
        self.pvd = [tuple(e) for e in host["pvd"]]
        self.last_frame_time = host["last_frame_time"]
        for k in _CARRIED:
            setattr(self.report, k, host["report"][k])
        self.report.n_excluded = len(self.excluded)
        self.report.resumed_from_step = self.step

    @classmethod
    def resume(cls, out_dir: str | Path, backend: str = "cpu", **kwargs) -> "Simulation":
        """A simulation that continues from ``out_dir/checkpoint`` when run."""
        out = Path(out_dir)
        if not (out / "checkpoint" / "host.json").exists():
            raise FileNotFoundError(f"no checkpoint in {out}")
        case = case_from_dict(json.loads((out / "case.json").read_text()))
        sim = cls(case, out, backend, **kwargs)
        sim._resume_from = out / "checkpoint"
        return sim

    # The loop -------------------------------------------------------------------------------
    def run(self, t_end: float | None = None, max_steps: int | None = None) -> Report:
        """Run to the end time (or ``t_end``), or for at most ``max_steps`` steps."""
        wall0 = time.perf_counter()
        self.max_steps = max_steps
        if t_end is not None:
            self.case = case_from_dict({**self.case.model_dump(), "time": {
                **self.case.time.model_dump(), "end": t_end}})
        self._write_case()
        self._setup()
        resume = getattr(self, "_resume_from", None)
        if resume is not None:
            self._restore(resume)
        else:
            self._sample_probes()
            self._write_frame()
        try:
            self._loop(wall0)
        except Abandoned:
            raise
        except BaseException:
            self._finish(wall0)
            raise
        self._finish(wall0)
        return self.report

    def _loop(self, wall0):
        case, r, b = self.case, self.report, self.backend
        t_end = case.time.end
        probe_dt, frame_dt = case.time.probe_interval, case.time.output_interval
        next_probe = self.probe_index * probe_dt
        next_frame = self.frame_index * frame_dt
        last_progress = last_ckpt = time.perf_counter()
        steps_at_start, t_start, run_t0 = self.step, self.t, None
        stop_step = self.step + self.max_steps if self.max_steps else None
        # Moving walls do work on the fluid and inlets bring energy in: its energy may rise, so
        # the energy guard (which holds the fluid to "no source") is off for them.
        sources = self.features.moving or self.features.open_boundaries
        every = 0 if sources else case.guards.energy_check_every
        if every:
            self._check_energy()     # the baseline: energy may only fall from here
        while self.t < t_end * (1 - 1e-12) and self.step != stop_step:
            if self.cb.should_stop and self.cb.should_stop():
                r.verdict, r.message = "cancelled", f"cancelled at t = {self.t:.6g} s"
                break
            out = b.step(self.dt_next, self.dt_floor, self.t)
            if run_t0 is None:  # the first step includes the kernels' compilation
                r.compile_time_s = time.perf_counter() - wall0 - r.setup_time_s
                run_t0 = time.perf_counter()
            if out.refused:
                self._diverged_dt(out)
                break
            if out.storage_full:
                self._diverged(storage_full_message(b.n, b.zones.headroom))
                break
            self.t += out.dt
            self.step += 1
            self.sampler.accumulate(out.dt)
            self.dt_next = out.dt_next
            r.dt_min = out.dt if r.dt_min is None else min(r.dt_min, out.dt)
            r.dt_max = out.dt if r.dt_max is None else max(r.dt_max, out.dt)
            if out.flagged and not self._handle_flags():
                break
            if not self._account_step(out):
                break
            if every and self.step % every == 0 and not self._check_energy():
                break
            if self.t >= next_probe - 1e-12 * t_end:
                self._sample_probes()
                next_probe = self.probe_index * probe_dt
            if self.t >= next_frame - 1e-12 * t_end:
                if not self._write_frame():
                    self._diverged("non-finite value in the particle fields (frame not "
                                   "written; the last good frame is kept)")
                    break
                next_frame = self.frame_index * frame_dt
            now = time.perf_counter()
            if self.checkpoint_every and now - last_ckpt >= self.checkpoint_every:
                self.write_checkpoint()
                last_ckpt = now
            if self.cb.on_progress and now - last_progress >= self.cb.progress_every_s:
                self._progress(now, run_t0, t_start)
                last_progress = now
        if self.cb.on_progress:  # the final state, however short the run
            self._progress(time.perf_counter(), run_t0, t_start)
        if run_t0 is not None:
            r.run_time_s = time.perf_counter() - run_t0
            done = self.step - steps_at_start
            if r.run_time_s > 0:
                r.particle_steps_per_s = done * (b.nb + b.nfa) / r.run_time_s

    def _progress(self, now, run_t0, t_start):
        b = self.backend
        elapsed = now - run_t0 if run_t0 is not None else 0.0
        rate = (self.t - t_start) / elapsed if elapsed > 0 else 0.0
        eta = max(self.case.time.end - self.t, 0.0) / rate if rate > 0 else None
        self.cb.on_progress(Progress(self.t, self.case.time.end, self.step, b.nb + b.nfa,
                                     len(self.excluded), elapsed, eta))

    def _handle_flags(self) -> bool:
        """Exclude flagged particles; returns False when the run diverged."""
        ids, codes, pos, vel, rho = self.backend.flagged()
        bad = np.nonzero(codes == NOT_FINITE)[0]
        if len(bad):
            k = bad[0]
            after = self.backend.host_arrays()
            row = int(np.nonzero(after["id"] == ids[k])[0][0])
            what = ", ".join(n for n in ("position", "velocity", "density")
                             if not np.isfinite(after[n][row]).all())
            self._diverged(f"non-finite value: {what} of particle {int(ids[k])} (last finite "
                           "position given)", pos[k] if np.isfinite(pos[k]).all() else None)
            return False
        r = self.report
        reasons = []
        for i, c, p, v, d in zip(ids, codes, pos, vel, rho):
            reason = REASONS[int(c)]
            reasons.append(reason)
            self.excluded.append((int(i), self.t, reason, p.tolist(), v.tolist(), float(d)))
            r.excluded_by_reason[reason] = r.excluded_by_reason.get(reason, 0) + 1
        r.n_excluded = len(self.excluded)
        failure = self.guards.exclusions(self.t, reasons,
                                         r.excluded_by_reason.get("density", 0))
        if failure:
            self._diverged(f"{failure}; the last was particle {int(ids[-1])}", pos[-1])
            return False
        return True

    def _account_step(self, out) -> bool:
        """Mach number and fluid inside solids after a step; False when the run diverged."""
        r = self.report
        r.mach_max = max(r.mach_max, out.vel_max / self.case.c0)
        if out.inside > r.inside_solid_max:
            r.inside_solid_max = out.inside
        if out.depth_max > 0:
            r.inside_solid_depth_max = max(r.inside_solid_depth_max, out.depth_max / self.case.dp)
        limit = self.case.guards.max_inside_fraction
        if limit is None or out.inside <= limit * max(self.backend.nfa, 1):
            return True
        self._diverged(f"fluid inside solids: {out.inside} fluid particles "
                       f"({100 * out.inside / self.backend.nfa:.3g} %) are more than "
                       f"{self.case.guards.inside_depth:g} dp behind the interface of their "
                       f"nearest wall (limit {100 * limit:g} %); the deepest is "
                       f"{out.depth_max / self.case.dp:.3g} dp in")
        return False

    def _check_energy(self) -> bool:
        b = self.backend
        failure = self.guards.energy(b.fluid_energy(self.guards))
        if failure is None:
            return True
        fastest = self._fastest_particle()      # finite here: the corrector checked
        self._diverged(f"{failure}; the fastest particle is {fastest[0]}", fastest[1])
        return False

    def _fastest_particle(self):
        """(id, position, speed) of the fastest active fluid particle, or None if none is
        finite."""
        b = self.backend
        host = b.host_arrays()
        fluid = slice(b.nb, b.nb + b.nfa)
        speed = np.linalg.norm(np.asarray(host["velocity"][fluid], np.float64), axis=1)
        if not (len(speed) and np.isfinite(speed).any()):
            return None
        k = int(np.nanargmax(speed))
        return int(host["id"][fluid][k]), np.asarray(host["position"][fluid][k]), speed[k]

    def _diverged(self, what: str, position=None):
        r = self.report
        r.verdict = "diverged"
        where = ""
        if position is not None:
            where = " at (" + ", ".join(f"{c:.4g}" for c in position) + ") m"
        r.message = f"diverged: {what}{where}, at t = {self.t:.6g} s, step {self.step}"

    def _diverged_dt(self, out):
        if not np.isfinite(out.dt):
            what = "the time step is not finite (non-finite forces)"
        else:
            what = (f"the time step {out.dt:.3g} s fell below its floor {self.dt_floor:.3g} s "
                    f"({self.case.guards.dt_floor_factor} h/c0)")
        fastest = self._fastest_particle()
        if fastest is None:
            self._diverged(what)
            return
        pid, position, speed = fastest
        self._diverged(f"{what}; fastest particle {pid} moves at {speed:.3g} m/s, largest "
                       f"acceleration {out.acc_max:.3g} m/s^2", position)

    # The end --------------------------------------------------------------------------------
    def _finish(self, wall0):
        r = self.report
        if not hasattr(self, "backend"):
            return
        r.steps, r.t_reached = self.step, self.t
        if self.backend.zones is not None:
            self.backend.drop_removed()
            r.open_boundaries = {**ledger(self.backend.ledger_counts()),
                                 "active_end": int(self.backend.nfa),
                                 "headroom": self.backend.zones.headroom}
        r.energy_growth_max = self.guards.max_growth
        r.warnings = run_warnings(self.case, r)
        if r.verdict in ("completed", "cancelled") and self.last_frame_time < self.t:
            self._write_frame()
        r.frames = self.frame_index
        if r.verdict != "diverged":
            self.write_checkpoint()
        r.wall_time_s = time.perf_counter() - wall0
        self._write_result()
        self._write_probes_csv()
        tmp = self.out / "report.json.tmp"
        tmp.write_text(json.dumps(asdict(r), indent=2))
        os.replace(tmp, self.out / "report.json")

    def _probe_records(self):
        out = []
        for p in self.case.probes:
            times, values, codes, raws = self.series[p.name]
            record = {"name": p.name, "type": p.type, "units": self.sampler.units[p.name],
                      "definition": p.model_dump(), "time": times, "value": values,
                      "status": codes, "status_codes": STATUS,
                      "metadata": self.sampler.metadata(p)}
            if getattr(p, "sampling", None) == "mean":
                record["raw"] = raws
            out.append(record)
        return out

    def _write_result(self):
        r = self.report
        meta = {"case": self.case.model_dump_json(), "engine_version": __version__,
                "backend": r.backend, "device": r.device, "precision": r.precision,
                "features": r.features, "kernel_variant": r.kernel_variant,
                "verdict": r.verdict, "message": r.message, "dimension": self.case.dimension,
                "axes": "x,z" if self.case.dimension == 2 else "x,y,z",
                "b_coef": tait_b(self.case.c0, self.case.fluid.rho0), "c0": self.case.c0,
                "h": self.case.h, "dp": self.case.dp}
        frames = [frame_file(self.out, k) for k in range(self.frame_index)]
        ex = self.excluded
        dim = self.case.dimension
        excluded = {"id": np.array([e[0] for e in ex], np.int64),
                    "time": np.array([e[1] for e in ex], np.float64),
                    "reason": np.array([e[2] for e in ex], dtype="S8"),
                    "position": np.array([e[3] for e in ex], np.float64).reshape(-1, dim),
                    "velocity": np.array([e[4] for e in ex], np.float64).reshape(-1, dim),
                    "density": np.array([e[5] for e in ex], np.float64)}
        boundary = None
        if self.particles.normal is not None:
            p = self.particles
            nb = p.n_boundary
            boundary = {"id": np.arange(nb, dtype=np.int64), "position": p.position[:nb],
                        "normal": p.normal, "ghost": p.position[:nb] + 2.0 * p.normal}
        assemble_result(self.out / "result.h5", meta, frames, self._probe_records(), excluded,
                        boundary)

    def _write_probes_csv(self):
        tmp = self.out / "probes.csv.tmp"
        with open(tmp, "w", newline="") as f:
            write_probes_csv(f, self._probe_records())
        os.replace(tmp, self.out / "probes.csv")
