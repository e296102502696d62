"""Each run-time guard fires on a case built to trip it, says what, where and when, and leaves
no non-finite number in the output files."""

from __future__ import annotations

import re

import h5py
import numpy as np
import vtk
from vtk.util.numpy_support import vtk_to_numpy

from engine.case import apply_overrides, case_from_dict
from engine.run import Callbacks, Simulation
from tests.engine.cases import tamper_at, tank_2d

WHEN = re.compile(r"at t = [0-9.e+-]+ s, step \d+$")
WHERE = re.compile(r"at \([-0-9.e+]+, [-0-9.e+]+\) m")


def _run(tmp_path, case, step=None, change=None):
    box, hook = tamper_at(step, change) if change else ({}, None)
    sim = Simulation(case, tmp_path, callbacks=Callbacks(should_stop=hook))
    box["sim"] = sim
    return sim.run()


def _fluid(b, fraction=1.0):
    n = max(int(b.nfa * fraction), 1)
    return slice(b.nb, b.nb + n)


def _all_finite_outputs(folder):
    with h5py.File(folder / "result.h5") as f:
        def check(name, obj):
            if isinstance(obj, h5py.Dataset) and obj.dtype.kind == "f":
                assert np.isfinite(obj[...]).all(), name
        f.visititems(check)
    for path in (folder / "vtk").glob("*.vtp"):
        reader = vtk.vtkXMLPolyDataReader()
        reader.SetFileName(str(path))
        reader.Update()
        data = reader.GetOutput()
        assert np.isfinite(vtk_to_numpy(data.GetPoints().GetData())).all(), path
        pd = data.GetPointData()
        for k in range(pd.GetNumberOfArrays()):
            assert np.isfinite(vtk_to_numpy(pd.GetArray(k))).all(), (path, pd.GetArrayName(k))


def _case(**guards):
    case = tank_2d(dp=0.02, depth=0.3, end=0.2)
    data = case.model_dump()
    data["time"]["output_interval"] = 0.002       # frames right up to the failure
    return case_from_dict(apply_overrides(data, {"guards": guards}) if guards else data)


def _set_nan(b):
    b.vel[0, b.nb + 3] = np.nan


def test_an_injected_nan_stops_the_run_and_nothing_non_finite_is_written(tmp_path):
    report = _run(tmp_path, _case(), 30, _set_nan)
    assert report.verdict == "diverged"
    # The NaN velocity spreads to position and density within its step; all are named.
    assert report.message.startswith("diverged: non-finite value: position, velocity")
    assert WHEN.search(report.message) and WHERE.search(report.message)
    assert report.t_reached < 0.2 and report.frames >= 2
    _all_finite_outputs(tmp_path)


def test_a_time_step_under_its_floor_stops_the_run(tmp_path):
    # The CFL step is about 0.2 h/c0 here, so a floor of 0.5 h/c0 is crossed at once.
    report = _run(tmp_path, _case(dt_floor_factor=0.5))
    assert report.verdict == "diverged" and report.steps == 0
    assert "fell below its floor" in report.message and WHERE.search(report.message)
    _all_finite_outputs(tmp_path)


def _out_of_domain(b):
    b.pos[-1, _fluid(b, 0.2)] = 10.0          # far above the domain's top


def test_particles_leaving_the_domain_too_fast_stop_the_run(tmp_path):
    report = _run(tmp_path, _case(), 10, _out_of_domain)
    assert report.verdict == "diverged"
    assert report.message.startswith("diverged: exit rate:") and WHERE.search(report.message)
    assert report.excluded_by_reason["domain"] == report.n_excluded > 0
    _all_finite_outputs(tmp_path)


def _a_few_out(b):
    b.pos[-1, _fluid(b, 0.0)] = 10.0          # one particle


def test_a_single_exclusion_is_counted_and_warned_not_fatal(tmp_path):
    report = _run(tmp_path, _case(), 10, _a_few_out)
    assert report.verdict == "completed" and report.n_excluded == 1
    assert report.warnings and "1 fluid particles excluded (1 for domain)" in report.warnings[0]
    with h5py.File(tmp_path / "result.h5") as f:
        assert f["excluded/reason"][0] == b"domain"


def _compress(b):
    b.rho[_fluid(b, 0.1)] = 2000.0             # outside 700-1300 kg/m^3


def test_too_many_density_exclusions_stop_the_run(tmp_path):
    report = _run(tmp_path, _case(), 10, _compress)
    assert report.verdict == "diverged"
    assert report.message.startswith("diverged: excluded fraction:")
    assert "more than 5 %" in report.message and WHEN.search(report.message)


def _kick(b):
    rng = np.random.default_rng(1)
    sl = _fluid(b)
    b.vel[:, sl] += rng.normal(0.0, 3.0, size=b.vel[:, sl].shape)


def test_energy_growing_without_a_source_stops_the_run(tmp_path):
    # Random 3 m/s kicks add kinetic energy comparable to the scale M (g H + c0^2/200).
    report = _run(tmp_path, _case(), 15, _kick)
    assert report.verdict == "diverged"
    assert report.message.startswith("diverged: energy growth:") and WHERE.search(report.message)
    _all_finite_outputs(tmp_path)


def test_an_untouched_run_trips_no_guard(tmp_path):
    report = _run(tmp_path, _case())
    assert report.verdict == "completed" and report.n_excluded == 0 and not report.warnings
