"""Probes against the hydrostatic column: pressure rho g (H - z), water height H."""

import json

import h5py
import numpy as np
import pytest

from engine.run import Simulation
from tests.engine.cases import tank_2d

H = 0.3
RHO_G = 1000.0 * 9.81
WALL_Z = (0.05, 0.15, 0.25)


@pytest.fixture(scope="module")
def still_tank(tmp_path_factory):
    out = tmp_path_factory.mktemp("still")
    probes = [{"type": "pressure", "name": f"p{k}", "position": [0.3, z]}
              for k, z in enumerate((0.05, 0.15, 0.25))]
    probes += [{"type": "water_height", "name": "h", "position": [0.3]},
               {"type": "kinetic_energy", "name": "ke"}]
    case = tank_2d(dp=0.01, depth=H, boundary="mdbc", end=0.3, probes=probes)
    report = Simulation(case, out).run()
    assert report.verdict == "completed"
    return out, case


def test_pressure_probe_reads_hydrostatic_pressure_within_3_percent(still_tank):
    out, case = still_tank
    with h5py.File(out / "result.h5") as f:
        for k, z in enumerate((0.05, 0.15, 0.25)):
            g = f[f"probes/p{k}"]
            assert g.attrs["units"] == "Pa"
            t, p = g["time"][...], g["value"][...]
            late = p[t > 0.15]
            assert len(late) >= 5
            expected = RHO_G * (H - z)
            # The column rings acoustically (+-1.5 % at c0 = 10 sqrt(gH)) about a weakly
            # compressible equilibrium; the gauge reading is its mean, held to 3 % of
            # rho g (H - z), and no single sample strays more than 5 %.
            assert abs(late.mean() - expected) < 0.03 * expected
            np.testing.assert_allclose(late, expected, rtol=0.05)


def test_water_height_probe_reads_the_depth_within_dp(still_tank):
    out, case = still_tank
    with h5py.File(out / "result.h5") as f:
        h = f["probes/h/value"][...]
        assert f["probes/h"].attrs["units"] == "m"
    assert np.all(np.abs(h - H) < case.dp)


def test_probe_series_are_in_the_csv_too(still_tank):
    out, _ = still_tank
    rows = (out / "probes.csv").read_text().splitlines()
    assert rows[0].split(",") == ["time_s", "p0_Pa", "p1_Pa", "p2_Pa", "h_m", "ke_J_per_m"]
    with h5py.File(out / "result.h5") as f:
        n = len(f["probes/h/time"])
        first = float(f["probes/p0/value"][0])
    assert len(rows) == n + 1
    assert float(rows[1].split(",")[1]) == first


def test_pressure_probe_reports_missing_samples_with_a_reason(tmp_path):
    # Above the water, and on the side wall's surface at mid-depth (where a user would put a
    # sensor, and where the fluid's first layer sits dp/2 away: sum V W = 0.497 there): both
    # have too little fluid around for a Shepard value (sum V W < 0.5), one for want of water
    # ("dry"), the other in the fluid-wall gap ("wall gap": the samples where the first fluid
    # layer, breathing, is across the 0.5 line). Every sample is recorded: a missing one as NaN with its
    # status, counted in the report, blank in probes.csv.
    probes = [{"type": "pressure", "name": "dry", "position": [0.3, 0.45]},
              {"type": "pressure", "name": "gap", "position": [0.0, 0.15]}]
    case = tank_2d(dp=0.02, depth=H, end=0.02, probes=probes)
    report = Simulation(case, tmp_path).run()
    with h5py.File(tmp_path / "result.h5") as f:
        codes = json.loads(f["probes/dry"].attrs["status_codes"])
        for name, reason in (("dry", "dry"), ("gap", "wall gap")):
            g = f[f"probes/{name}"]
            status, value = g["status"][...], g["value"][...]
            missing = status != 0
            assert len(status) == len(g["time"]) == 21
            assert np.array_equal(np.isnan(value), missing)
            assert report.probe_missing[name] == {reason: int(missing.sum())}
            assert missing.sum() > 0
            assert {codes[str(s)] for s in status[missing]} == {reason}
        assert missing[0]
    row = (tmp_path / "probes.csv").read_text().splitlines()[1].split(",")
    assert row[1:] == ["", ""]


@pytest.mark.parametrize("wall_density", ["gradient", "hydrostatic"])
def test_wall_pressure_probe_reads_hydrostatics_on_the_wall_within_1_percent(tmp_path,
                                                                             wall_density):
    # Sensors on the side wall itself (x = 0) and a 5 cm sensor on the bed, mDBC's wall force
    # averaged over each probe interval, against rho g (H - z) at the sensor: the mean over
    # the second half of 2 s (after the acoustic start-up has rung down) within 1 % of rho g H
    # (they read within 0.25 %). At the default coefsound 10: the force on the bed is the
    # column's weight, whatever the weakly compressible column's own pressure (1.7 % above
    # hydrostatics at the bed, which the interface pressure read before reproduced).
    probes = [{"type": "wall_pressure", "name": f"w{k}", "position": [0.0, z]}
              for k, z in enumerate(WALL_Z)]
    probes += [{"type": "wall_pressure", "name": "bed", "position": [0.3, 0.0],
                "diameter": 0.05}]
    case = tank_2d(dp=0.02, depth=H, boundary="mdbc", end=2.0, probes=probes,
                   mdbc_wall_density=wall_density)
    Simulation(case, tmp_path).run()
    with h5py.File(tmp_path / "result.h5") as f:
        for name, z in [(f"w{k}", z) for k, z in enumerate(WALL_Z)] + [("bed", 0.0)]:
            g = f[f"probes/{name}"]
            assert g.attrs["units"] == "Pa" and "mDBC wall force" in g.attrs["method"]
            t, p, raw = g["time"][...], g["value"][...], g["raw"][...]
            late = t > 1.0
            assert np.all(g["status"][...][late] == 0)
            assert abs(p[late].mean() - RHO_G * (H - z)) < 0.01 * RHO_G * H, name
            assert np.all(np.isfinite(raw[late]))
