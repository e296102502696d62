"""mDBC in whole runs: the coarse still-water wedge against DBC, a dry wall, and no leaks."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from engine.case import apply_overrides, case_from_dict
from engine.geometry import BOUNDARY, FLUID
from engine.presets import preset_dict
from engine.run import Simulation
from engine.still_water import still_water_metrics
from tests.engine.cases import preset


def _wedge(dp, boundary, end, precision="float64", **physics):
    return preset("still_water_wedge", resolution={"dp": dp},
                  physics={"boundary": boundary, "precision": precision, **physics},
                  time={"end": end, "output_interval": end}, output={"vtk": False})


def _metrics(folder, case):
    report = Simulation(case, folder).run()
    assert report.verdict == "completed" and report.n_excluded == 0
    return still_water_metrics(folder / "result.h5")


def _both_methods(folder, dp, end):
    """Still-water metrics of the wedge with DBC and with mDBC (each run keeps every particle)."""
    return [_metrics(folder / m, _wedge(dp, m, end)) for m in ("dbc", "mdbc")]


@pytest.fixture(scope="module")
def wedge_0_02(tmp_path_factory):
    """The paper's Sect. 4.1 case as specified: dp = 0.02 m, h/dp = 2, 4 s (about 40 s per
    method on two threads), with DBC and with mDBC: the baseline of the tests below."""
    return _both_methods(tmp_path_factory.mktemp("wedge"), 0.02, 4.0)


def test_coarse_still_water_mdbc_walls_beat_dbc_and_close_the_gap(tmp_path):
    # dp = 0.04 m (1,202 particles), 2 s: about 10 s per method here. The kinetic energies are
    # not compared at this resolution: the 0.24 m wedge is six spacings tall, its body-fitted
    # layers overlap throughout, and both methods carry a slow circulation around it
    # (docs/validation.md, "Body-fitted solids"); at dp = 0.02 (the next test) they are.
    dbc, mdbc = _both_methods(tmp_path, 0.04, 2.0)
    assert mdbc["wall_flat"] < dbc["wall_flat"] and mdbc["wall_corner"] < dbc["wall_corner"]
    assert abs(mdbc["gap"]) < 0.5


def test_the_wedge_at_dp_0_02_meets_the_acceptance_figures(wedge_0_02):
    # Bounds from the issue: wall RMS < 2 % of rho g H (flat) and < 5 % (wedge and corners),
    # fluid < 2 %, gap < 0.25 dp, kinetic energy below DBC's.
    dbc, mdbc = wedge_0_02
    assert mdbc["wall_flat"] < 0.02 and mdbc["wall_corner"] < 0.05, mdbc
    assert mdbc["fluid"] < 0.02 and abs(mdbc["gap"]) < 0.25, mdbc
    assert mdbc["kinetic_energy"] < dbc["kinetic_energy"]
    assert dbc["wall_flat"] > 3 * mdbc["wall_flat"]      # DBC, beside it: 10.7 % here


@pytest.mark.parametrize("change, keys", [
    # float32 fields and float32 pair arithmetic (as the GPU runs them): the wall RMS errors
    # (flat, and wedge and corners) within 10 % of float64's, the issue's bound.
    ({"precision": "float32"}, ("wall_flat", "wall_corner")),
    # Fick shifting (Eqs. 13-14) must not break still water: the mDBC figures within 10 % of
    # the run without it (issue 12's bound). Resting water hardly moves, so D = A h |u| dt is
    # tiny; what could break is the wall and the surface: shifting acts at the walls (whose
    # particles count in grad C) and is off at the free surface.
    ({"shifting": {"scheme": "fick"}}, ("wall_flat", "wall_corner", "fluid")),
])
def test_a_variant_keeps_the_wedges_mdbc_errors_within_10_percent(tmp_path, wedge_0_02,
                                                                  change, keys):
    base = wedge_0_02[1]
    change = dict(change)
    precision = change.pop("precision", "float64")
    got = _metrics(tmp_path, _wedge(0.02, "mdbc", 4.0, precision, **change))
    for key in keys:
        assert abs(got[key] - base[key]) <= 0.1 * base[key], (key, got, base)


def test_a_wall_with_no_fluid_in_reach_keeps_a_finite_density(tmp_path):
    # A tall tank with a shallow layer of water, and a block hanging in the air far above it:
    # the block and the upper walls have no fluid neighbour, so their ghost systems are empty.
    data = preset_dict("still_water_wedge")
    data = apply_overrides(data, {"resolution": {"dp": 0.04}, "physics": {"boundary": "mdbc"},
                                  "time": {"end": 0.2, "output_interval": 0.1},
                                  "output": {"vtk": False}})
    data["geometry"]["solids"].append({"type": "polygon", "name": "hanging block", "vertices": [
        [1.0, 1.0], [1.4, 1.0], [1.4, 1.16], [1.0, 1.16]]})   # 4 layers of dp = 0.04 thick
    case = case_from_dict(data)
    report = Simulation(case, tmp_path).run()
    assert report.verdict == "completed"
    with h5py.File(tmp_path / "result.h5") as f:
        for name in f["frames"]:
            g = f["frames"][name]
            kind, rho, pos = g["kind"][...], g["density"][...], g["position"][...]
            assert np.isfinite(rho).all()
            # Boundary particles more than 2h above the highest fluid particle stay at rho0.
            dry = (kind == BOUNDARY) & (pos[:, 1] > pos[kind == FLUID, 1].max() + 2 * case.h)
            assert dry.sum() > 50
            assert rho[dry] == pytest.approx(case.fluid.rho0, abs=0.0)


def test_no_fluid_leaks_through_the_walls_or_the_obstacle_of_spheric_test2(tmp_path):
    # dp = 0.04 m, h/dp = 2, mDBC, 0.3 s (the column has hit the obstacle): about 2.5 min on
    # one thread. Walls have ceil(2h/dp) = 4 layers and boundary densities never fall below
    # rho0, so no wall attracts fluid (docs/validation.md, "Leaks").
    case = preset("spheric_test2_dam_break_3d", resolution={"dp": 0.04, "h_over_dp": 2.0},
                  physics={"boundary": "mdbc"}, time={"end": 0.3, "output_interval": 0.1},
                  output={"vtk": False})
    report = Simulation(case, tmp_path).run()
    assert report.verdict == "completed" and report.n_excluded == 0
    tank = case.geometry.solids[0]
    obstacle = case.geometry.solids[1]
    with h5py.File(tmp_path / "result.h5") as f:
        for name in f["frames"]:
            g = f["frames"][name]
            pos = g["position"][...][g["kind"][...] == FLUID]
            assert len(pos) == report.n_fluid
            # No centre deeper than dp/2 into a wall (the first layer's centre is at dp/2).
            slack = case.dp / 2
            assert (pos >= np.array(tank.min) - slack).all()
            assert (pos[:, :2] <= np.array(tank.max[:2]) + slack).all()
            inside = np.all((pos > np.array(obstacle.min) + slack) &
                            (pos < np.array(obstacle.max) - slack), axis=1)
            assert not inside.any(), f"{inside.sum()} particles inside the obstacle at {name}"
