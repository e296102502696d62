"""CPU/GPU parity: the CUDA kernels (in the simulator) against the CPU loops, step by step.

Both backends run the same per-particle functions in the same precision; only the order in
which neighbour contributions are summed differs (cell order on the CPU, atomic arrival on the
GPU) and the CPU may contract to FMA. In float64 that is rounding of order 1e-16 per sum, so
after three steps positions agree to 1e-12 m and velocities and densities to 1e-10 of their
scale. In float32 both sum the pairs in float32, which rounds at 6e-8 per operation, in their
different orders (and the CPU with fast-math contraction, the simulator without); the
pressure's seventh power amplifies that rounding sevenfold, and the accelerations come from
pressure differences, so the bound is 5e-4 of the velocity scale (measured 1.1e-4; 1e-5 of rho0
for density).
"""

from __future__ import annotations

import math

import h5py
import numba
import numpy as np
import pytest

from engine.backends.features import Features
from engine.backends.interactions import LEDGER_SIZE
from engine.case import apply_overrides, case_from_dict
from engine.geometry import build_particles
from engine.neighbours import compute_keys, counting_sort
from engine.probes import ProbeSampler
from engine.run import Callbacks, Simulation, make_backend
from tests.engine.cases import preset, rolling_tank, tamper_at, tank_2d

STEPS = 3
# The rolling tank's steps: the simulator runs a Python thread per particle, 4-5 s a step of
# this tank (300 steps took 23 minutes here and agreed to 1e-10); the device does 300 at once.
ROLL_STEPS = 30 if numba.config.ENABLE_CUDASIM else 300


def tank_3d(boundary="mdbc"):
    # h = dp keeps the walls at two layers: the simulator runs a Python thread per particle.
    return case_from_dict({
        "name": "tank3d", "dimension": 3, "resolution": {"dp": 0.025, "h_over_dp": 1.0},
        "geometry": {"fluid": [{"type": "box", "min": [0, 0, 0], "max": [0.1, 0.05, 0.05]}],
                     "solids": [{"type": "tank", "min": [0, 0, 0], "max": [0.125, 0.05, 0.075]}]},
        "physics": {"boundary": boundary},
        "time": {"end": 0.01, "output_interval": 0.01, "probe_interval": 0.01}})


def _case(name):
    dim, boundary, diffusion, precision, *extra = name.split("-")
    if dim == "3d":
        case = tank_3d(boundary)
    else:
        case = tank_2d(dp=0.02, depth=0.1, width=0.2, height=0.15, boundary=boundary)
    # No VTK: the GPU machine's Python has no vtk (bench/gpu_check.sh runs these there).
    return case_from_dict(apply_overrides(case.model_dump(), {"output": {"vtk": False},
        "physics": {"precision": precision, "density_diffusion": {"scheme": diffusion},
                    "shifting": {"scheme": "fick" if "shift" in extra else "none"}}}))


def _backend(case, name):
    return make_backend(name, case, build_particles(case), Features.from_case(case))


def _pair(case):
    return _backend(case, "cpu"), _backend(case, "cuda")


def _by_id(b):
    a = b.host_arrays()
    order = np.argsort(a["id"])
    return {k: np.asarray(v, np.float64)[order] for k, v in a.items() if k != "id"}


VARIANTS = ["2d-dbc-fourtakas-float64", "2d-mdbc-molteni-float64", "3d-mdbc-fourtakas-float64",
            "3d-dbc-none-float64", "2d-mdbc-fourtakas-float32", "3d-mdbc-fourtakas-float64-shift"]


@pytest.mark.parametrize("variant", VARIANTS)
def test_three_steps_agree_with_the_cpu(variant):
    case = _case(variant)
    cpu, gpu = _pair(case)
    assert gpu.name == "cuda" and gpu.device
    dt_c = dt_g = math.inf
    for _ in range(STEPS):
        out_c, out_g = cpu.step(dt_c, 0.0), gpu.step(dt_g, 0.0)
        assert out_c.dt == pytest.approx(out_g.dt, rel=1e-5 if "float32" in variant else 1e-9)
        dt_c, dt_g = out_c.dt_next, out_g.dt_next
    a, b = _by_id(cpu), _by_id(gpu)
    single = variant.endswith("float32")
    rel = 1e-5 if single else 1e-10
    assert np.abs(a["position"] - b["position"]).max() <= (1e-7 if single else 1e-12)
    vscale = max(np.abs(a["velocity"]).max(), 1e-3)
    assert np.abs(a["velocity"] - b["velocity"]).max() <= (5e-4 if single else rel) * vscale
    assert np.abs(a["density"] - b["density"]).max() <= rel * case.fluid.rho0
    if case.physics.boundary == "mdbc":
        # Wall pressures are per boundary particle in sorted order on both (same host sort).
        pa, pb = cpu.wall_pressures(), gpu.wall_pressures()
        assert np.abs(pa - pb).max() <= rel * case.fluid.rho0 * 9.81 * 0.1 * 10


def test_the_device_sort_builds_the_cpu_cell_table():
    case = _case("3d-mdbc-fourtakas-float64")
    cpu, gpu = _pair(case)
    g = gpu.grid
    pos = gpu.pos.copy_to_host()
    keys = np.zeros(pos.shape[1], np.int64)
    nb, nf = gpu.nb, gpu.nfa
    compute_keys(pos, nb, nb + nf, np.zeros(nf, np.int8), gpu.params.ox, gpu.params.oy,
                 gpu.params.oz, gpu.params.inv_cell, g.nx, g.ny, g.nz, g.ncells, keys)
    start = np.zeros(g.ncells + 2, np.int64)
    counting_sort(keys, nb, nb + nf, g.ncells, np.zeros(nf, np.int64), start)
    assert np.array_equal(start, gpu.fstart.copy_to_host())
    # Every particle sits inside its cell's range, so the fluid is ordered by cell.
    assert np.all(np.diff(keys[nb:nb + nf]) >= 0)
    ids_gpu = gpu.ids.copy_to_host()
    ids_cpu = cpu.ids
    assert sorted(ids_gpu[nb:nb + nf]) == sorted(ids_cpu[nb:nb + nf])


@pytest.mark.parametrize("boundary", ["mdbc", "dbc"])
def test_a_run_on_the_cuda_backend_matches_the_cpu_run(tmp_path, boundary):
    # Every probe kind; the wall sensors time-averaged on the device (the step's integrals
    # never leave it) and instantaneous, mDBC's from the wall and DBC's moved into the fluid.
    case = _case(f"2d-{boundary}-fourtakas-float64")
    case = case_from_dict(apply_overrides(case.model_dump(), {
        "probes": [{"type": "pressure", "name": "bed", "position": [0.1, 0.02]},
                   {"type": "water_height", "name": "level", "position": [0.1]},
                   {"type": "kinetic_energy", "name": "ke"},
                   {"type": "wall_pressure", "name": "wall", "position": [0.1, 0.0],
                    "diameter": 0.03},
                   {"type": "wall_pressure", "name": "side", "position": [0.0, 0.05],
                    "sampling": "instant"}],
        "time": {"end": 1.0, "probe_interval": 2e-4, "output_interval": 1e-3}}))
    reports = {b: Simulation(case, tmp_path / b, b).run(max_steps=4) for b in ("cpu", "cuda")}
    assert reports["cuda"].backend == "cuda" and reports["cuda"].verdict == "completed"
    assert reports["cuda"].steps == reports["cpu"].steps == 4
    with h5py.File(tmp_path / "cpu" / "result.h5") as fc, \
            h5py.File(tmp_path / "cuda" / "result.h5") as fg:
        for name in ("bed", "level", "ke", "wall", "side"):
            vc, vg = fc[f"probes/{name}/value"][...], fg[f"probes/{name}/value"][...]
            assert len(vc) == len(vg) > 1
            assert np.allclose(vc, vg, rtol=1e-9, atol=1e-12, equal_nan=True), name
            assert np.isfinite(vc[1:]).all(), name
        assert np.allclose(fc["probes/wall/raw"][...], fg["probes/wall/raw"][...], rtol=1e-9,
                           equal_nan=True)
        assert set(fg["frames"]) == set(fc["frames"])


def test_guards_work_on_the_gpu(tmp_path):
    case = _case("2d-dbc-fourtakas-float64")
    def nan_velocity(b):
        v = b.vel.copy_to_host()
        v[0, b.nb + 2] = np.nan
        b.vel.copy_to_device(v)
    box, hook = tamper_at(2, nan_velocity)
    sim = Simulation(case, tmp_path, "cuda", callbacks=Callbacks(should_stop=hook))
    box["sim"] = sim
    report = sim.run(max_steps=6)
    assert report.verdict == "diverged"
    assert report.message.startswith("diverged: non-finite value:") and "step 3" in report.message


def test_a_dbc_gpu_backend_has_no_mdbc_kernel_or_array():
    gpu = _backend(_case("2d-dbc-fourtakas-float64"), "cuda")
    assert "mdbc_ghost_density" not in gpu.kernels.names and gpu.rho_wall is None
    gpu = _backend(_case("2d-mdbc-fourtakas-float64"), "cuda")
    assert "boundary_continuity" not in gpu.kernels.names



def test_the_energy_guard_sums_the_same_on_the_device():
    from engine.guards import RunGuards
    case = _case("3d-mdbc-fourtakas-float64")
    cpu, gpu = _pair(case)
    guards = RunGuards(case, cpu.nf, cpu.params.mass)
    # Summation order differs (atomic adds): rounding of order 1e-16 per term.
    assert gpu.fluid_energy(guards) == pytest.approx(cpu.fluid_energy(guards), rel=1e-12)


@pytest.mark.parametrize("wall_density", ["gradient", "hydrostatic"])
def test_a_rolling_tank_agrees_with_the_cpu_step_by_step(wall_density):
    # A small closed tank rolling 20 degrees at 10 Hz about its bottom centre, mDBC (both rules
    # for the walls' density): the walls' re-sort and placement run on the device. The domain
    # puts a cell edge 1 mm below the bottom wall's outer row, so within 30 steps (under 4
    # degrees: the wall speed limits dt) about 25 walls change cell, and more over the
    # device's 300. In float64 both backends round the same sums in different orders (1e-16
    # each).
    case = rolling_tank(domain={"min": [-0.22, -0.1135], "max": [0.22, 0.25]},
                        physics={"boundary": "mdbc", "mdbc_wall_density": wall_density})
    cpu, gpu = _pair(case)
    nb = cpu.nb
    cell_at_start = dict(zip(cpu.ids[:nb].tolist(), cpu.keys[:nb].tolist()))
    dt_c = dt_g = math.inf
    t = 0.0
    for _ in range(ROLL_STEPS):
        out_c, out_g = cpu.step(dt_c, 0.0, t), gpu.step(dt_g, 0.0, t)
        t += out_c.dt
        dt_c, dt_g = out_c.dt_next, out_g.dt_next
    a, b = _by_id(cpu), _by_id(gpu)
    assert np.abs(a["position"] - b["position"]).max() <= 1e-10
    assert np.abs(a["velocity"] - b["velocity"]).max() <= 1e-10 * max(
        np.abs(a["velocity"]).max(), 1e-3)
    assert np.abs(a["density"] - b["density"]).max() <= 1e-10 * case.fluid.rho0
    # Both sorted the moved walls into the same cells: the same cell table, each row's cell
    # the same, the same particles in each cell (within a cell the GPU's order is its
    # atomics' arrival order, the CPU's the previous order).
    kc, kg = cpu.keys[:nb], gpu.keys.copy_to_host()[:nb]
    ic, ig = cpu.ids[:nb], gpu.ids.copy_to_host()[:nb]
    assert sum(cell_at_start[i] != k for i, k in zip(ic.tolist(), kc.tolist())) >= 20
    assert np.array_equal(cpu.bstart, gpu.bstart.copy_to_host())
    assert np.array_equal(kc, kg)
    assert sorted(zip(kc.tolist(), ic.tolist())) == sorted(zip(kg.tolist(), ig.tolist()))


def test_a_dbc_wall_sensor_on_a_rolling_tank_moves_on_the_device_as_on_the_cpu():
    case = rolling_tank("dbc", period=4.0, probes=[
        {"type": "wall_pressure", "name": "side", "position": [-0.1, 0.025]}])
    particles = build_particles(case)
    feat = Features.from_case(case)
    cpu, gpu = (make_backend(n, case, particles, feat) for n in ("cpu", "cuda"))
    for b in (cpu, gpu):
        ProbeSampler(case, b, particles)
        b.place_walls(1.0)
    assert np.array_equal(cpu.sensors["points"], gpu.sensors["points"].copy_to_host())
    assert not np.allclose(cpu.sensors["points"], cpu.sensor_ref)      # it did turn


def test_a_gpu_resume_after_an_exclusion_matches_the_uninterrupted_gpu_run(tmp_path):
    # The device sort takes its cell counts from the corrector; a resumed run has none and
    # must count the active particles only, so the one excluded before the checkpoint stays
    # out. The device sums in atomic-arrival order: the two runs agree to rounding.
    case = _case("2d-mdbc-fourtakas-float64")
    whole, half = tmp_path / "whole", tmp_path / "half"
    n = 8

    def one_out(b):
        pos = b.pos.copy_to_host()
        pos[0, b.nb] = -10.0           # one fluid particle far left of the domain
        b.pos.copy_to_device(pos)

    for folder, steps in ((whole, n), (half, n // 2)):
        box, hook = tamper_at(2, one_out)
        box["sim"] = Simulation(case, folder, "cuda", callbacks=Callbacks(should_stop=hook))
        assert box["sim"].run(max_steps=steps).n_excluded == 1
    resumed = Simulation.resume(half, "cuda").run(max_steps=n // 2)
    assert resumed.n_excluded == 1 and resumed.steps == n
    with h5py.File(whole / "result.h5") as fa, h5py.File(half / "result.h5") as fb:
        a, b = (f["frames"][sorted(f["frames"])[-1]] for f in (fa, fb))
        assert a.attrs["step"] == b.attrs["step"] == n
        ia, ib = np.argsort(a["id"][...]), np.argsort(b["id"][...])
        assert np.array_equal(a["id"][...][ia], b["id"][...][ib])
        assert np.abs(a["position"][...][ia] - b["position"][...][ib]).max() <= 1e-12


def test_float32_on_the_gpu_follows_float64_on_the_cpu_on_the_wedge():
    # The GPU in float32 (fields and pair arithmetic) against the CPU in float64, ten steps of
    # the still-water wedge at dp = 0.1 m. float32 rounds a density of 1000 kg/m^3 at 6e-5,
    # c0^2 times that is 0.03 Pa (6e-6 rho g H); ten steps of such roundings, through the
    # momentum equation and (at walls) the ghost's gradient extrapolation, measured 4e-5 rho g H
    # in the fluid and 2e-4 at the wet walls. Bounds: 2e-4 and 1e-3 of rho g H, a tenth of
    # mDBC's 1 % wall accuracy. Walls whose ghost has no real support (kernel sum below the
    # wet rule's 0.25) are left out: a fluid particle at exactly 2h from their ghost is in
    # support in one precision and not in the other, which switches their Shepard value.
    def wedge(precision):
        return preset("still_water_wedge", resolution={"dp": 0.1},
                      physics={"boundary": "mdbc", "precision": precision},
                      time={"end": 1.0, "output_interval": 1.0}, output={"vtk": False})

    double = wedge("float64")
    cpu, gpu = _backend(double, "cpu"), _backend(wedge("float32"), "cuda")
    dt_c = dt_g = math.inf
    for _ in range(10):
        out_c, out_g = cpu.step(dt_c, 0.0), gpu.step(dt_g, 0.0)
        dt_c, dt_g = out_c.dt_next, out_g.dt_next
    rho_g_h = double.fluid.rho0 * 9.81 * 0.5

    def fluid_pressures(b):
        p, ids = np.asarray(b.pressures_now(), np.float64), np.asarray(b.ids_host())
        fluid = slice(b.nb, b.nb + b.nfa)
        return p[fluid][np.argsort(ids[fluid])]

    assert np.abs(fluid_pressures(cpu) - fluid_pressures(gpu)).max() <= 2e-4 * rho_g_h
    wet = np.asarray(cpu.wall_sum) >= 0.25
    assert wet.sum() > 100
    assert np.abs(cpu.wall_pressures() - gpu.wall_pressures())[wet].max() <= 1e-3 * rho_g_h


def test_open_boundaries_on_the_device_follow_the_cpu():
    # A short channel with a fast inlet and an outlet whose speed is imposed, so that within
    # the steps particles are made at the inlet and removed at the outlet. New particles get
    # their ids in atomic order on the device (in cell order on the CPU), so the two are
    # matched by position; everything else as in test_three_steps_agree_with_the_cpu.
    from scipy.spatial import cKDTree
    inlet = {"name": "in", "type": "inlet", "points": [[0.0, 0.0], [0.0, 0.1]],
             "normal": [1.0, 0.0], "velocity": 1.0}
    outlet = {"name": "out", "type": "outlet", "points": [[0.4, 0.0], [0.4, 0.1]],
              "normal": [-1.0, 0.0], "velocity": 1.0}
    case = preset("open_channel_2d", resolution={"dp": 0.02}, output={"vtk": False},
                  geometry={"fluid": [{"type": "box", "min": [0, 0], "max": [0.4, 0.1]}],
                            "solids": [{"type": "box", "name": "bed", "min": [-0.12, -0.08],
                                        "max": [0.52, 0.0]}]},
                  open_boundaries={"zones": [inlet, outlet]}, probes=[])
    cpu, gpu = _pair(case)
    dt_c = dt_g = math.inf
    t = 0.0
    for k in range(25):       # about 0.02 s: the first layers have crossed both faces
        reads = gpu.reads
        out_c, out_g = cpu.step(dt_c, 0.0, t), gpu.step(dt_g, 0.0, t)
        assert out_c.dt == pytest.approx(out_g.dt, rel=1e-9)
        dt_c, dt_g, t = out_c.dt_next, out_g.dt_next, t + out_c.dt
        # The outlet is a pump: the host follows its buffer count in the step's one read.
        assert k == 0 or gpu.reads - reads == 1
    for b in (cpu, gpu):
        b.drop_removed()
    assert list(cpu.ledger_counts()) == list(gpu.ledger_counts())
    assert list(gpu.buffer_held()) == list(gpu.ledger_counts()[LEDGER_SIZE:])
    made, removed = cpu.ledger_counts()[:2]
    assert made > 0 and removed > 0
    a, b = cpu.host_arrays(), gpu.host_arrays()
    assert len(a["id"]) == len(b["id"]) and len(np.unique(b["id"])) == len(b["id"])
    dist, match = cKDTree(np.asarray(b["position"])).query(np.asarray(a["position"]))
    assert dist.max() <= 1e-12
    assert np.array_equal(np.sort(a["id"][:cpu.nb]), np.sort(b["id"][match][:cpu.nb]))
    vscale = max(np.abs(a["velocity"]).max(), 1e-3)
    assert np.abs(a["velocity"] - b["velocity"][match]).max() <= 1e-10 * vscale
    assert np.abs(a["density"] - b["density"][match]).max() <= 1e-10 * case.fluid.rho0
    assert np.array_equal(cpu.zone_kinds(), gpu.zone_kinds()[match])
