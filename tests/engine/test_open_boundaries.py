"""Open boundaries (inlets, outlets and their buffers) against hydrostatics, the particle
ledger, an uninterrupted run and the mass balance of uniform channel flow."""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest

from engine.case import CaseError
from engine.geometry import build_particles
from engine.run import Simulation
from tests.engine.cases import preset

INLET = {"name": "inlet", "type": "inlet", "points": [[0.0, 0.0], [0.0, 0.1]],
         "normal": [1.0, 0.0], "velocity": 0.1}
OUTLET = {"name": "outlet", "type": "outlet", "points": [[1.0, 0.0], [1.0, 0.1]],
          "normal": [-1.0, 0.0], "level": 0.1}
BED = {"type": "box", "name": "bed", "min": [-0.1, -0.04], "max": [1.1, 0.0]}
WATER = {"type": "box", "min": [0.0, 0.0], "max": [1.0, 0.1]}
# The inflow grows over 2 s: a sudden start rings the channel (an imposed velocity at one end
# and an imposed level at the other reflect long waves) for longer than a test can wait.
RAMPED = {**INLET, "velocity": {"time": [0.0, 2.0, 100.0], "value": [0.0, 0.1, 0.1]}}


def channel(boundary="dbc", zones=(RAMPED, OUTLET), solids=(BED,), **overrides):
    return preset("open_channel_2d", physics={"boundary": boundary},
                  open_boundaries={"zones": list(zones)},
                  geometry={"fluid": [WATER], "solids": list(solids)}, **overrides)


def _last_frame(path):
    with h5py.File(path / "result.h5") as f:
        g = f["frames"][sorted(f["frames"])[-1]]
        return {k: g[k][...] for k in ("position", "velocity", "density", "id", "zone",
                                       "kind")}


@pytest.mark.parametrize("boundary", ["dbc", "mdbc"])
def test_a_still_inlet_against_a_wall_keeps_the_water_hydrostatic(tmp_path, boundary):
    # Zero inflow and a wall where the outlet would be: the open-boundary code must change
    # nothing. The reference for the motion is the same channel closed by a wall instead of the
    # inlet (the still water every wall test accepts); for the pressure, rho g (H - z).
    wall = {"type": "box", "name": "end", "min": [1.0, -0.04], "max": [1.04, 0.2]}
    start = {"type": "box", "name": "start", "min": [-0.04, -0.04], "max": [0.0, 0.2]}
    probes = [{"type": "pressure", "name": "p", "position": [0.5, 0.03]},
              {"type": "kinetic_energy", "name": "ke"}]
    still = {**INLET, "velocity": 0.0}
    runs = {}
    for name, ob, solids in (("open", {"zones": [still]}, [BED, wall]),
                             ("closed", None, [BED, wall, start])):
        case = preset("open_channel_2d", open_boundaries=ob, probes=probes, time={"end": 1.0},
                      geometry={"fluid": [WATER], "solids": solids},
                      physics={"boundary": boundary})
        sim = Simulation(case, tmp_path / name)
        runs[name] = (sim.run(), sim.series)
    report, series = runs["open"]
    assert report.verdict == "completed"
    ledger = report.open_boundaries
    assert ledger["made"] == ledger["removed"] == ledger["buffer_to_fluid"] == \
        ledger["fluid_to_buffer"] == 0
    # DBC and mDBC hold still water's pressure within 1 % here; 2 % leaves room for the wall
    # gap's small settling.
    p_end = series["p"][1][-1]
    assert p_end == pytest.approx(1000.0 * 9.81 * 0.07, rel=0.02)
    # The inlet disturbs the water no more than a wall does (it measured 0.5-0.9 times the
    # wall's kinetic energy; 1.2 leaves room for the start's settling).
    assert max(series["ke"][1]) <= 1.2 * max(runs["closed"][1]["ke"][1])


def test_the_ledger_balances_exactly_and_ids_stay_unique(tmp_path):
    case = channel(zones=(INLET, OUTLET), time={"end": 1.5})
    start = build_particles(case)
    n0 = start.n_fluid
    fluid0 = int(np.count_nonzero(start.zone == 0) - start.n_boundary)
    report = Simulation(case, tmp_path).run()
    led = report.open_boundaries
    frame = _last_frame(tmp_path)
    fluid = frame["kind"] == 1
    ids = frame["id"]
    assert len(np.unique(ids)) == len(ids)
    # Particles made minus particles removed is the change of the active count, exactly; the
    # fluid (not buffer) count changes by what crossed the faces.
    assert led["active_end"] - n0 == led["made"] - led["removed"] == fluid.sum() - n0
    assert led["made"] > 0 and led["removed"] > 0
    n_fluid_now = int(np.count_nonzero(frame["zone"][fluid] == 0))
    assert n_fluid_now - fluid0 == led["buffer_to_fluid"] - led["fluid_to_buffer"] \
        - led["fluid_removed"]
    # New particles carry new ids: every id past the initial ones belongs to one made here.
    assert np.count_nonzero(ids >= len(start.position)) <= led["made"]


def _wall_kernel_sums(b) -> np.ndarray:
    """Brute force: each boundary particle's m sum_j W_bj over the fluid and buffer particles."""
    from scipy.spatial import cKDTree

    from engine.kernels import wendland_w
    a, prm = b.host_arrays(), b.params
    pos = np.asarray(a["position"])
    tree = cKDTree(pos[b.nb:])
    sums = np.zeros(b.nb)
    for k, near in enumerate(tree.query_ball_point(pos[:b.nb], 2 * prm.h)):
        r = np.linalg.norm(pos[b.nb:][near] - pos[k], axis=1)
        sums[k] = prm.mass * wendland_w(r / prm.h, prm.alpha_d).sum()
    return sums


def test_dbc_walls_beside_the_buffers_see_the_particles_made_and_removed_there():
    # For a fixed wall particle DBC's continuity sum is exactly d/dt of its kernel sum
    # m sum_j W_bj, so over a run its density changes as that sum does, but only if it is also
    # told of the particles the zones make and remove within its support (continuity follows
    # neighbours that move, not ones that appear or vanish). A fast inlet and outlet over a bed
    # that runs on under both buffers make and remove 90-120 particles in 150 steps. The walls
    # are lifted 150 kg/m^3 first, a bookkeeping device: DBC keeps a wall at or above rho0, and
    # a wall held there no longer follows its sum.
    from engine.backends.features import Features
    from engine.run import make_backend
    inlet = {**INLET, "points": [[0.0, 0.0], [0.0, 0.3]], "velocity": 0.5}
    outlet = {"name": "out", "type": "outlet", "points": [[0.4, 0.0], [0.4, 0.3]],
              "normal": [-1.0, 0.0], "velocity": 0.5}
    bed = {"type": "box", "name": "bed", "min": [-0.12, -0.04], "max": [0.52, 0.0]}
    case = preset("open_channel_2d", open_boundaries={"zones": [inlet, outlet]}, probes=[],
                  geometry={"fluid": [{"type": "box", "min": [0, 0], "max": [0.4, 0.3]}],
                            "solids": [bed]},
                  fluid={"sound_speed": {"c0": 5.0}})
    b = make_backend("cpu", case, build_particles(case), Features.from_case(case), threads=1)
    b.rho[:b.nb] += 150.0
    sums0, rho0 = _wall_kernel_sums(b), np.array(b.rho[:b.nb])
    lowest = rho0.copy()
    dt, t = math.inf, 0.0
    for _ in range(150):
        out = b.step(dt, 0.0, t)
        dt, t = out.dt_next, t + out.dt
        lowest = np.minimum(lowest, b.rho[:b.nb])
    b.drop_removed()
    made, removed = b.ledger_counts()[:2]
    assert made >= 50 and removed >= 50
    x = np.asarray(b.host_arrays()["position"])[:b.nb, 0]
    beside = (np.abs(x + 0.04) < 0.03) | (np.abs(x - 0.44) < 0.03)   # the buffers' far sides
    followed = lowest > case.fluid.rho0
    assert np.count_nonzero(beside & followed) >= 40
    error = np.abs((b.rho[:b.nb] - rho0) - (_wall_kernel_sums(b) - sums0))
    # 0.5 kg/m^3 bounds the time integration's error over the run (0.3 at the walls no particle
    # is made or removed near); one particle made at 0.9 of the support unaccounted for is
    # m W = 0.4 kg/m^3, at half the support 26, and without this the walls were 422 off.
    assert error[followed].max() <= 0.5


def test_resume_in_the_middle_of_an_open_boundary_run_gives_the_uninterrupted_run(tmp_path):
    case = channel(zones=(INLET, OUTLET), time={"end": 2.0})
    whole, half = tmp_path / "whole", tmp_path / "half"
    n = 1200       # about 0.47 s: particles have been made and removed by then
    Simulation(case, whole).run(max_steps=n)
    Simulation(case, half).run(max_steps=n // 2)
    Simulation.resume(half).run(max_steps=n // 2)
    a, b = _last_frame(whole), _last_frame(half)
    assert len(a["id"]) == len(b["id"])
    oa, ob = np.argsort(a["id"]), np.argsort(b["id"])
    assert np.array_equal(a["id"][oa], b["id"][ob])
    assert np.abs(a["position"][oa] - b["position"][ob]).max() <= 1e-12


@pytest.mark.parametrize("boundary", ["dbc", "mdbc"])
def test_uniform_channel_flow_carries_out_what_comes_in_at_a_flat_level(tmp_path, boundary):
    case = channel(boundary, time={"end": 14.0})
    dp = case.dp
    Simulation(case, tmp_path).run(t_end=8.0)
    before = Simulation.resume(tmp_path).run(t_end=8.0).open_boundaries
    sim = Simulation.resume(tmp_path)
    after = sim.run(t_end=14.0).open_boundaries
    made = after["made"] - before["made"]
    out = (after["removed"] - after["fluid_removed"]) - (before["removed"]
                                                          - before["fluid_removed"])
    # The 2 %, after the transient: over 8-14 s (one and a half of the channel's
    # slowest seiche, 4 L / sqrt(g h) = 4 s). Over 4-10 s mDBC's channel was still filling
    # (0.970); over 8-14 s it measured 0.997.
    assert made == 600      # 0.1 m/s x 0.1 m x 6 s / dp^2, exactly: the inlet is a lattice
    assert out == pytest.approx(made, rel=0.02)
    levels = np.array([sim.series[g][1] for g in ("h25", "h50", "h75")])
    times = np.array(sim.series["h25"][0])
    late = levels[:, times >= 8.0]
    # Flat within one dp over the middle half at every sample (the measure; the mean
    # level sits within 0.2 dp of the outlet's: docs/validation.md).
    assert (late.max(axis=0) - late.min(axis=0)).max() < dp



@pytest.mark.parametrize("boundary", ["dbc", "mdbc"])
def test_a_drain_that_imposes_its_outflow_takes_that_flow(tmp_path, boundary):
    # A tank 0.4 m long and 0.2 m deep emptied through a drain in its bed that imposes
    # 10 l/s per metre (0.1 m/s through 0.1 m): over 0.5-2 s it must take Q t / dp^2 = 150
    # particles. Tolerance: one row of the drain (10 particles), which leaves the buffer's
    # far side nearly at once. Moving the buffer at the imposed speed alone took 89 % (the
    # fluid lags the buffer by the gaps that draw it in: engine/open_boundaries.py).
    drain = {"name": "drain", "type": "outlet", "points": [[0.3, 0.0], [0.4, 0.0]],
             "normal": [0.0, 1.0], "flow_rate": 10.0, "flow_rate_units": "l/s"}
    walls = [{"type": "box", "name": "bed", "min": [-0.04, -0.04], "max": [0.3, 0.0]},
             {"type": "box", "name": "left", "min": [-0.04, 0.0], "max": [0.0, 0.3]},
             {"type": "box", "name": "right", "min": [0.4, -0.04], "max": [0.44, 0.3]}]
    case = preset("open_channel_2d", physics={"boundary": boundary}, probes=[],
                  open_boundaries={"zones": [drain]}, time={"end": 2.0},
                  geometry={"fluid": [{"type": "box", "min": [0.0, 0.0], "max": [0.4, 0.2]}],
                            "solids": walls})
    before = Simulation(case, tmp_path).run(t_end=0.5).open_boundaries
    after = Simulation.resume(tmp_path).run(t_end=2.0).open_boundaries
    assert abs(after["removed"] - before["removed"] - 150) <= 10
    assert after["fluid_removed"] == 0


def test_a_flow_rate_through_a_face_of_no_whole_spacings_carries_that_flow(tmp_path):
    # An inlet 0.05 m wide in a tank's bed at dp = 0.02 m holds two particles across (0.04 m);
    # 5 l/s per metre over 2 s must make Q t / dp^2 = 25 particles, within one row (2). At the
    # speed Q / 0.05 m it would make 20: the flow goes through the part of the face the
    # particles cover.
    inlet = {"name": "inlet", "type": "inlet", "points": [[0.1, 0.0], [0.15, 0.0]],
             "normal": [0.0, 1.0], "flow_rate": 5.0, "flow_rate_units": "l/s"}
    walls = [{"type": "box", "name": "bed", "min": [-0.08, -0.1], "max": [0.1, 0.0]},
             {"type": "box", "name": "bed 2", "min": [0.15, -0.1], "max": [0.48, 0.0]},
             {"type": "box", "name": "left", "min": [-0.08, 0.0], "max": [0.0, 0.4]},
             {"type": "box", "name": "right", "min": [0.4, 0.0], "max": [0.48, 0.4]}]
    case = preset("open_channel_2d", resolution={"dp": 0.02}, probes=[], time={"end": 2.0},
                  open_boundaries={"zones": [inlet]},
                  geometry={"fluid": [{"type": "box", "min": [0.0, 0.0], "max": [0.4, 0.2]}],
                            "solids": walls})
    made = Simulation(case, tmp_path).run().open_boundaries["made"]
    assert abs(made - 25) <= 2

BAD = [
    ({"points": [[0.0, 0.3], [0.0, 0.4]]}, "zones[0].points", "does not touch the fluid"),
    ({"normal": [-1.0, 0.0]}, "zones[0].normal", "points out of the fluid"),
    ({"normal": [1.0, 0.2]}, "zones[0].normal", "perpendicular"),
    ({"points": [[0.0, 0.05], [0.0, 0.05]], "velocity": None, "flow_rate": 2.0,
      "flow_rate_units": "l/s"}, "zones[0].points", "no area"),
    ({"velocity": None}, "zones[0].velocity", "either velocity or flow_rate"),
    ({"level": 0.1}, "zones[0].level", "for outlets"),
    ({"velocity": -0.1}, "zones[0].velocity", "into the fluid"),
    ({"points": [[0.5, 0.0], [0.5, 0.1]]}, "zones[0].points", "goes on behind the face"),
    ({"points": [[0.0, 0.0], [0.0, 0.005]]}, "zones[0].points", "shorter than one particle"),
]


@pytest.mark.parametrize("change, field, words", BAD)
def test_bad_zones_are_refused_naming_the_field(change, field, words):
    with pytest.raises(CaseError) as exc:
        channel(zones=({**INLET, **change}, OUTLET))
    errors = exc.value.errors
    assert any(field in e["field"] and words in e["message"] for e in errors), errors


def test_overlapping_buffers_are_refused():
    twin = {**OUTLET, "name": "outlet2", "points": [[1.0, 0.05], [1.0, 0.1]]}
    with pytest.raises(CaseError, match="overlaps that of zone 1"):
        channel(zones=(INLET, OUTLET, twin))


def test_a_buffer_that_cuts_a_solid_is_refused_before_anything_is_allocated():
    post = {"type": "box", "name": "post", "min": [-0.06, 0.0], "max": [-0.02, 0.2]}
    case = channel(solids=(BED, post))
    with pytest.raises(CaseError) as exc:
        build_particles(case)
    assert exc.value.errors[0]["field"] == "open_boundaries.zones[0]"
    assert "cuts a solid" in exc.value.errors[0]["message"]


def test_a_run_that_outgrows_its_headroom_stops_and_says_so(tmp_path):
    case = preset("open_channel_2d", open_boundaries={"zones": [INLET, OUTLET], "headroom": 5},
                  time={"end": 1.0})
    report = Simulation(case, tmp_path).run()
    assert report.verdict == "diverged"
    assert "storage is full" in report.message and "open_boundaries.headroom" in report.message


def test_a_3d_channel_lets_water_through_its_rectangular_faces(tmp_path):
    # 3D faces are parallelograms (a corner and its two edges' far ends): an inlet and an
    # outlet across a channel between side walls. Checked: the lattice inflow count, the
    # ledger, unique ids, and nothing lost otherwise.
    tank = {"type": "tank", "name": "channel", "min": [-0.12, 0.0, 0.0],
            "max": [0.52, 0.1, 0.2], "open": ["left", "right", "top"]}
    inlet = {"name": "inlet", "type": "inlet", "normal": [1.0, 0.0, 0.0], "velocity": 0.2,
             "points": [[0.0, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]]}
    outlet = {"name": "outlet", "type": "outlet", "normal": [-1.0, 0.0, 0.0], "level": 0.1,
              "points": [[0.4, 0.0, 0.0], [0.4, 0.1, 0.0], [0.4, 0.0, 0.1]]}
    case = preset("open_channel_2d", dimension=3,
                  resolution={"dp": 0.02, "h_over_dp": 1.3},
                  geometry={"fluid": [{"type": "box", "min": [0, 0, 0], "max": [0.4, 0.1, 0.1]}],
                            "solids": [tank]},
                  open_boundaries={"zones": [inlet, outlet]}, probes=[],
                  time={"end": 0.3, "output_interval": 0.1, "probe_interval": 0.1})
    n0 = build_particles(case).n_fluid
    report = Simulation(case, tmp_path).run()
    assert report.verdict == "completed", report.message
    led = report.open_boundaries
    # 0.2 m/s for 0.3 s is three layers of the 5 x 5 face: 75 made, give or take the one
    # layer a step's timing can leave on either side of the face.
    assert abs(led["made"] - 75) <= 25
    frame = _last_frame(tmp_path)
    ids = frame["id"]
    assert len(np.unique(ids)) == len(ids)
    assert led["active_end"] - n0 == led["made"] - led["removed"] == \
        np.count_nonzero(frame["kind"] == 1) - n0
    assert report.n_excluded == 0


def _rehbock_q(h, p):
    return (0.611 + 0.08 * h / p) * (2.0 / 3.0) * math.sqrt(2 * 9.81) * h ** 1.5


def test_a_short_weir_run_settles_on_the_rehbock_head(tmp_path):
    # The weir_2d preset (mDBC): 60.8 l/s/m over a plate 0.2 m high should stand 0.1 m over
    # the crest. The tolerance: the discharge the Rehbock equation gives for the
    # measured head within 10 % of the imposed one, over each half of the last 1.5 s (steady,
    # not passing through). Measured: about -5 % (the head 3 % low; docs/validation.md).
    case = preset("weir_2d", physics={"boundary": "mdbc"}, time={"end": 3.0})
    sim = Simulation(case, tmp_path)
    report = sim.run()
    assert report.verdict == "completed", report.message
    q = case.open_boundaries.zones[0].flow_rate * 1e-3
    t, level, *_ = sim.series["pool"]
    t, head = np.asarray(t), np.asarray(level) - 0.2
    for a, b in ((1.5, 2.25), (2.25, 3.01)):
        h = np.nanmean(head[(t >= a) & (t < b)])
        assert _rehbock_q(h, 0.2) == pytest.approx(q, rel=0.10), (a, b, h)
