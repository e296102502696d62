"""Moving solids: exact poses, nothing moves when nothing should, Galilean invariance, the
SPHERIC 10 first impact, and bad motions refused by name."""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest

from engine.analysis import measured, moving_mean, peak
from engine.backends.features import Features
from engine.case import CaseError, apply_overrides, case_from_dict
from engine.geometry import FLUID, build_particles
from engine.probes import ProbeSampler
from engine.run import Simulation, make_backend
from tests.engine.cases import preset, rolling_tank, tank_2d


def _tank(motion, end=2.0, **extra):
    data = {"name": "moving", "dimension": 2, "resolution": {"dp": 0.02, "h_over_dp": 2.0},
            "geometry": {"fluid": [{"type": "box", "min": [-0.2, 0.0], "max": [0.2, 0.1]}],
                         "solids": [{"type": "tank", "min": [-0.3, 0.0], "max": [0.3, 0.3],
                                     "open": [], "motion": motion}]},
            "physics": {"boundary": "mdbc"},
            "time": {"end": end, "output_interval": end, "probe_interval": end}}
    return case_from_dict(apply_overrides(data, extra))


def _backend(case):
    return make_backend("cpu", case, build_particles(case), Features.from_case(case))


def test_a_quarter_turn_puts_every_particle_and_normal_where_the_rotation_does():
    # 90 degrees about the tank's bottom centre, reached at t = 1 s by a 4 s sinusoid:
    # (x, z) -> (-z, x) for positions and normals, to round-off.
    case = _tank({"type": "rotation", "axis_point": [0.0, 0.0],
                  "sinusoid": {"amplitude": 90.0, "period": 4.0}})
    b = _backend(case)
    b.place_walls(1.0)
    ref = b.particles.position[b.ids[:b.nb]]
    n0 = b.particles.normal[b.ids[:b.nb]]
    turn = lambda v: np.stack([-v[:, 1], v[:, 0]], axis=1)  # noqa: E731
    np.testing.assert_allclose(b.pos[:, :b.nb].T, turn(ref), rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.normal.T, turn(n0), rtol=0, atol=1e-12)
    # At t = 0.5 s the angular velocity is (pi/2) (2 pi/4) cos(pi/4) rad/s; v = w x (r - c).
    b.place_walls(0.5)
    w = math.pi / 2 * 2 * math.pi / 4 * math.cos(math.pi / 4)
    np.testing.assert_allclose(b.vel[:, :b.nb].T, w * turn(b.pos[:, :b.nb].T), atol=1e-12)


def test_a_translation_moves_every_particle_by_the_displacement():
    case = _tank({"type": "translation", "direction": [3.0, 4.0],
                  "displacement": {"time": [0.0, 2.0], "value": [0.0, 0.1]}})
    b = _backend(case)
    b.place_walls(1.0)
    ref = b.particles.position[b.ids[:b.nb]]
    np.testing.assert_allclose(b.pos[:, :b.nb].T, ref + [0.03, 0.04], rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.vel[:, :b.nb].T, np.tile([0.03, 0.04], (b.nb, 1)), atol=1e-12)
    assert np.array_equal(b.normal.T, b.particles.normal[b.ids[:b.nb]])


def _final_state(folder):
    with h5py.File(folder / "result.h5") as f:
        g = f["frames"][sorted(f["frames"])[-1]]
        order = np.argsort(g["id"][...])
        return {k: g[k][...][order] for k in ("position", "velocity", "density")}


def test_the_automatic_domain_holds_a_rolling_tank_wherever_it_goes():
    # The 0.6 m x 0.3 m tank with 4 x 0.02 m walls (outer corners at x = +-0.38 m, z = -0.08
    # and 0.38 m) rolling +-30 degrees about its bottom centre over 4 s. At -30 degrees its top
    # right corner reaches x = 0.38 (cos 30 + sin 30) = 0.519 m, at +30 the top left -0.519 m
    # and the bottom left goes down to z = -0.38 sin 30 - 0.08 cos 30 = -0.259 m: the domain
    # holds them (sampled poses: within 1e-6 m), and every wall particle stays in the grid at
    # every pose (one outside would drop out of the cell lists and let fluid through its wall).
    case = _tank({"type": "rotation", "axis_point": [0.0, 0.0],
                  "sinusoid": {"amplitude": 30.0, "period": 4.0}}, end=4.0)
    lo, hi = case.domain_bounds()
    c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)
    assert hi[0] == pytest.approx(0.38 * (c + s), abs=1e-6)
    assert lo[0] == pytest.approx(-0.38 * (c + s), abs=1e-6)
    assert lo[1] == pytest.approx(-0.38 * s - 0.08 * c, abs=1e-6)
    b = _backend(case)
    for t in np.linspace(0.0, 4.0, 81):
        b.place_walls(float(t))
        pos = b.pos[:, :b.nb].T
        assert np.all(pos >= np.array(lo) - 1e-12) and np.all(pos <= np.array(hi) + 1e-12), t


def test_a_given_domain_that_a_moving_solid_leaves_is_refused():
    with pytest.raises(CaseError, match=r"geometry\.solids\[0\].*outside the domain at some time "
                                        r"of its motion"):
        _tank({"type": "rotation", "axis_point": [0.0, 0.0],
               "sinusoid": {"amplitude": 30.0, "period": 4.0}},
              domain={"min": [-0.4, -0.1], "max": [0.4, 0.8]})


def test_a_motion_that_does_not_move_changes_nothing_bit_for_bit(tmp_path):
    # The moving code path (wall velocities in the pair terms, boundary re-sorted and placed
    # every step) with a zero-amplitude rotation against the fixed tank: every particle equal.
    still = _tank(None, end=0.1)
    zero = _tank({"type": "rotation", "axis_point": [0.0, 0.0],
                  "sinusoid": {"amplitude": 0.0, "period": 1.0}}, end=0.1)
    assert Features.from_case(zero).moving and not Features.from_case(still).moving
    Simulation(still, tmp_path / "still").run(max_steps=100)
    Simulation(zero, tmp_path / "zero").run(max_steps=100)
    a, b = _final_state(tmp_path / "still"), _final_state(tmp_path / "zero")
    for name in a:
        assert np.array_equal(a[name], b[name]), name


def _pressure_rms_and_mean_vx(case, folder):
    """Last frame: RMS of the water's pressure against hydrostatic below its highest particle
    (+ dp/2), in units of rho g H (H = 0.1 m), and its mean horizontal velocity."""
    Simulation(case, folder).run()
    with h5py.File(folder / "result.h5") as f:
        g = f["frames"][sorted(f["frames"])[-1]]
        fluid = g["kind"][...] == FLUID
        z, p = g["position"][...][fluid, 1], g["pressure"][...][fluid]
        vx = g["velocity"][...][fluid, 0]
    hydrostatic = 1000.0 * 9.81 * (z.max() + 0.005 - z)
    return np.sqrt(np.mean((p - hydrostatic) ** 2)) / (1000.0 * 9.81 * 0.1), vx.mean()


def test_water_in_a_tank_moving_steadily_is_hydrostatic_in_the_tank(tmp_path):
    # Galilean invariance: the tank speeds up to u = 0.05 m/s along a half-cosine velocity ramp
    # over T = 3 s, then glides to 4 s; seen in the tank, the water is then as at rest: its
    # pressure field matches the same tank's at rest (to 0.5 % of rho g H, the frame-to-frame
    # scatter of the resting tank's own 2 % RMS at 10 particles deep) and it moves at u. The
    # ramp is slow against the tank's first sloshing mode (0.4 m wide, 0.1 m deep: omega =
    # 7.1 rad/s), so the slosh it leaves has a velocity amplitude of at most
    # pi^2 / (omega T)^2 = 2.2 % of u (its acceleration pulse's spectrum at omega): bound 3 %.
    u, ramp, end = 0.05, 3.0, 4.0
    t = np.linspace(0.0, end, 401)
    x = np.where(t < ramp, 0.5 * u * (t - ramp / math.pi * np.sin(math.pi * t / ramp)),
                 u * (t - 0.5 * ramp))
    base = tank_2d(dp=0.01, depth=0.1, width=0.4, height=0.2, boundary="mdbc", end=end)
    base = apply_overrides(base.model_dump(), {"domain": {"min": [-0.1, -0.1], "max": [0.8, 0.3]}})
    moving = apply_overrides(base, {"geometry": {"solids": [{**base["geometry"]["solids"][0],
        "motion": {"type": "translation", "direction": [1.0, 0.0],
                   "displacement": {"time": t.tolist(), "value": x.tolist()}}}]}})
    rest_rms, rest_vx = _pressure_rms_and_mean_vx(case_from_dict(base), tmp_path / "rest")
    rms, vx = _pressure_rms_and_mean_vx(case_from_dict(moving), tmp_path / "moving")
    assert abs(rms - rest_rms) < 0.005, (rms, rest_rms)
    assert abs(vx - u) < 0.03 * u and abs(rest_vx) < 0.03 * u, (vx, rest_vx)


def test_a_short_spheric10_run_hits_the_sensor_wall_first_at_the_right_time(tmp_path):
    # dp = 0.008 m (about 2,000 particles), to 2.6 s: about a minute here. The measured roll
    # sends the water first against the left wall, where sensor 1 is: its first impact peak
    # (5 ms moving mean) is at 2.38 s in the experiment. At this resolution the arrival is
    # held to 40 ms and the peak to the experiment's order of magnitude (0.3 to 3 times).
    case = preset("spheric_test10_sloshing", resolution={"dp": 0.008},
                  time={"end": 2.6, "output_interval": 0.5}, output={"vtk": False})
    report = Simulation(case, tmp_path).run()
    assert report.verdict == "completed" and report.n_excluded == 0
    with h5py.File(tmp_path / "result.h5") as f:
        g = f["probes/sensor1"]
        t, v = measured(g["time"][...], g["value"][...])
        right = f["probes/h_left"]["value"][...]
    value, when = peak(t, moving_mean(t, v, 0.005), 2.0, 2.6)
    assert abs(when - 2.38) < 0.04 and 0.3 * 3700 < value < 3 * 3700
    assert t[v > 500].min() > 2.0          # no impact on the sensor wall before
    assert right.max() > 0.093             # the water did pile up on the left


BAD = [
    ({"type": "rotation", "axis_point": [0.0, 0.0],
      "angle": {"time": [0.0, 1.0, 0.5, 3.0], "value": [0, 1, 2, 3]}},
     "geometry.solids[0].motion.angle.time", "must increase"),
    ({"type": "rotation", "axis_point": [0.0, 0.0],
      "angle": {"time": [0.0, 1.0], "value": [0.0, 1.0]}},
     "geometry.solids[0].motion.angle.time", "before time.end"),
    ({"type": "rotation", "axis_point": [0.0, 0.0],
      "angle": {"time": [0.0, 3.0], "value": [0.0, float("nan")]}},
     "geometry.solids[0].motion.angle.value[1]", "finite"),
    ({"type": "translation", "direction": [0.0, 0.0],
      "sinusoid": {"amplitude": 0.1, "period": 1.0}},
     "geometry.solids[0].motion.direction", "zero length"),
    ({"type": "rotation", "axis_point": [0.0, 0.0]},
     "geometry.solids[0].motion", "exactly one of angle"),
    ({"type": "rotation", "axis_point": [0.0, 0.0],
      "angle": {"file": "/etc/passwd"}},
     "geometry.solids[0].motion.angle.file", "only in a case file loaded from disk"),
]


@pytest.mark.parametrize("motion, field, words", BAD)
def test_bad_motions_are_refused_naming_the_field(motion, field, words):
    with pytest.raises(CaseError) as err:
        _tank(motion)
    assert any(e["field"] == field and words in e["message"] for e in err.value.errors), \
        err.value.errors


def test_a_fluid_region_cannot_move():
    data = _tank(None).model_dump()
    data["geometry"]["fluid"][0]["motion"] = {
        "type": "translation", "direction": [1.0, 0.0],
        "sinusoid": {"amplitude": 0.1, "period": 1.0}}
    with pytest.raises(CaseError) as err:
        case_from_dict(data)
    assert err.value.errors[0]["field"] == "geometry.fluid[0].motion"


def test_a_dbc_wall_sensor_reads_the_fluid_where_its_wall_has_moved():
    # DBC reads a wall sensor in the fluid at h from the wall; on a rolling tank that point
    # turns with the wall: after the tank has turned by 20 degrees about its bottom centre,
    # the sample point is the analytic rotation of where it started (2D: +x turns to +z).
    case = rolling_tank("dbc", dp=0.01, h_over_dp=1.3, period=4.0, probes=[
        {"type": "wall_pressure", "name": "side", "position": [-0.1, 0.025]}])
    particles = build_particles(case)
    b = make_backend("cpu", case, particles, Features.from_case(case))
    ProbeSampler(case, b, particles)
    start = np.array([-0.1 + case.h, 0.025])
    assert np.allclose(b.sensors["points"][[0, 2], 0], start, atol=1e-12)
    b.place_walls(1.0)                                     # a quarter period: 20 degrees
    a = math.radians(20.0)
    turned = [start[0] * math.cos(a) - start[1] * math.sin(a),
              start[0] * math.sin(a) + start[1] * math.cos(a)]
    assert np.allclose(b.sensors["points"][[0, 2], 0], turned, atol=1e-12)
