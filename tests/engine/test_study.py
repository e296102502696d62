"""Studies without a service: the sweep's members, the Pareto front against a brute-force
definition, the observed order of convergence against series with a known error, the
uploaded-reference metric against an analytic probe, and ``sph study`` on this machine."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from engine.case import CaseError
from engine.study import StudySpec, build_table, expand, member_row, validate_members
from engine.study.table import pareto

A = 0.05715


def spec(fields, mode="product", metric=None, **base) -> StudySpec:
    return StudySpec.model_validate({
        "base": base or {"preset": "dam_break_2d", "overrides": {"time": {"end": 0.05}}},
        "sweep": {"mode": mode, "fields": fields},
        "metric": metric or {"kind": "dam_break_front"}})


def test_product_and_zip_make_the_members_in_order_with_the_values_set():
    s = spec({"resolution.dp": [A / 6, A / 8], "physics.boundary": ["dbc", "mdbc"]})
    members = expand(s)
    assert [m.values for m in members] == [
        {"resolution.dp": dp, "physics.boundary": b}
        for dp, b in itertools.product([A / 6, A / 8], ["dbc", "mdbc"])]
    assert [(m.case["resolution"]["dp"], m.case["physics"]["boundary"]) for m in members] == \
        [(m.values["resolution.dp"], m.values["physics.boundary"]) for m in members]
    z = expand(spec({"resolution.dp": [A / 6, A / 8], "physics.boundary": ["dbc", "mdbc"]},
                    mode="zip"))
    assert [m.values["physics.boundary"] for m in z] == ["dbc", "mdbc"]


def test_a_field_left_at_its_default_and_a_list_element_can_be_varied():
    # dam_break_2d does not set guards or fluid.rho0; the column is geometry.fluid[0].
    members = expand(spec({"fluid.rho0": [998.0], "guards.dt_floor_factor": [0.02],
                           "geometry.fluid.0.max": [[0.05, 0.1]]}))
    case = members[0].case
    assert case["fluid"]["rho0"] == 998.0 and case["guards"]["dt_floor_factor"] == 0.02
    assert case["geometry"]["fluid"][0]["max"] == [0.05, 0.1]
    assert case["geometry"]["fluid"][0]["min"] == [0.0, 0.0]      # the rest of it is kept
    (checked, counts), = validate_members(members, 10**6)
    assert checked.fluid.rho0 == 998.0 and counts["fluid"] > 0


@pytest.mark.parametrize("path", ["resolution.dpp", "geometry.fluid.3.max", "physics.x.y", ""])
def test_a_path_that_is_not_a_field_is_refused_by_name(path):
    with pytest.raises(CaseError) as e:
        expand(spec({path: [1.0]}))
    assert e.value.errors[0]["field"] == f"sweep.fields.{path}"


def test_every_member_that_cannot_run_is_named_with_its_values():
    members = expand(spec({"resolution.dp": [A / 6, -1.0, 0.0]}))
    with pytest.raises(CaseError) as e:
        validate_members(members, 10**6)
    fields = [err["field"] for err in e.value.errors]
    assert fields == ["members[1].resolution.dp", "members[2].resolution.dp"]
    assert "(with dp=-1.0)" in e.value.errors[0]["message"]


def _row(i, cost, error):
    r = member_row(i, {"resolution.dp": i}, "succeeded", figures={"run_time_s": cost})
    r["errors"] = {"e": error}
    return r


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(0.01, 100), st.floats(1e-6, 1)), min_size=1, max_size=12))
def test_the_pareto_front_is_exactly_the_rows_no_other_row_dominates(points):
    rows = [_row(i, c, e) for i, (c, e) in enumerate(points)]
    front = {r["index"] for r in pareto(rows, "e")}
    for i, (c, e) in enumerate(points):
        dominated = any((c2 <= c and e2 <= e) and (c2 < c or e2 < e) for c2, e2 in points)
        assert (i in front) == (not dominated)


def test_convergence_recovers_the_order_of_a_series_with_a_known_error():
    # Member series v = sin(t) + C dp^2 cos(3t): its RMS difference from the finest run
    # (dp = 1e-4, an error 1e-6 of the coarsest's) is C dp^2 RMS(cos) to 1e-5 relative, so
    # the fitted slope of log(error) against log(dp) must be 2 within 1e-3.
    s = spec({"resolution.dp": [0.04, 0.02, 0.01, 1e-4]},
             metric={"kind": "convergence", "probe": "front"})
    t = np.linspace(0, 2, 2001)
    rows = []
    for i, dp in enumerate([0.04, 0.02, 0.01, 1e-4]):
        v = np.sin(t) + 5.0 * dp ** 2 * np.cos(3 * t)
        rows.append(member_row(i, {"resolution.dp": dp}, "succeeded",
                               figures={"particles": int(1 / dp), "dp": dp, "run_time_s": 1.0},
                               measured={"series": {"time": t.tolist(), "value": v.tolist()}}))
    table = build_table(s, rows)
    by_dp = {r["dp"]: r for r in table["rows"]}
    assert by_dp[1e-4]["finest"] and by_dp[1e-4]["errors"]["rms"] == 0
    rms_cos3 = math.sqrt(np.mean(np.cos(3 * t) ** 2))
    for dp in (0.04, 0.02, 0.01):
        expected = 5.0 * (dp ** 2 - 1e-8) * rms_cos3
        assert by_dp[dp]["errors"]["rms"] == pytest.approx(expected, rel=1e-5)
        assert by_dp[dp]["order"] == pytest.approx(2.0, abs=1e-3)
    assert all("measured" not in r for r in table["rows"])


def test_the_study_command_runs_members_side_by_side_and_writes_table_and_plot(tmp_path):
    from engine.cli import main
    study = {"name": "front", "base": {"preset": "dam_break_2d", "overrides": {
        "time": {"end": 0.05, "output_interval": 0.01}}},
        "sweep": {"fields": {"resolution.dp": [A / 6, A / 8]}},
        "metric": {"kind": "probe_reference", "probe": "front",
                   "reference": {"time": [0.0, 0.05], "value": [A, 2 * A]}}}
    path = tmp_path / "study.json"
    path.write_text(json.dumps(study))
    out = tmp_path / "out"
    assert main(["study", str(path), "--workers", "2", "--out", str(out)]) == 0
    table = json.loads((out / "study.json").read_text())
    assert table["status"] == "completed" and len(table["rows"]) == 2
    for row in table["rows"]:
        assert (out / f"member-{row['index']}" / "result.h5").is_file()
        # The reference rises from A to 2A over 0.05 s; the front starts at A and moves
        # forward, so the run's largest value is near the reference's end.
        assert row["errors"]["peak_time"] < 0.02 and row["errors"]["rms"] < A
    assert (out / "study.png").read_bytes()[:4] == b"\x89PNG"
    assert "resolution.dp" in (out / "study.csv").read_text().splitlines()[0]


def _result_with_series(folder, series: dict[str, tuple], types: dict[str, str]):
    """A ``result.h5`` holding only the given probe series (what the metrics read)."""
    from engine.io_hdf5 import assemble_result
    folder.mkdir(parents=True, exist_ok=True)
    probes = [{"name": n, "type": types[n], "units": "m" if n.startswith("H") else "Pa",
               "definition": {}, "status_codes": {}, "time": t, "value": v,
               "status": np.zeros(len(t))} for n, (t, v) in series.items()]
    assemble_result(folder / "result.h5", {}, [], probes, {}, None)


@pytest.mark.parametrize("kind, reference, probes", [
    ("spheric2", "spheric_test2", ("P2", "P5", "H2", "H4")),
    ("spheric10_sensor1", "spheric_test10", ("sensor1",)),
])
def test_a_run_that_reads_the_experiment_plus_an_offset_scores_that_offset(
        tmp_path, kind, reference, probes):
    # The shipped experiment itself, shifted by delta: the moving mean shifts by delta, so the
    # RMS difference is delta (to rounding), the peaks fall at the same times, and each peak
    # is off by delta / its experimental value.
    from engine.refdata import REFERENCES
    from engine.study.metrics import measure
    delta = {"P2": 50.0, "P5": 50.0, "H2": 0.01, "H4": 0.01, "sensor1": 50.0}
    ref = REFERENCES[reference]
    series = {p: (lambda t, v: (t, v + delta[p]))(*ref.load(p)) for p in probes}
    _result_with_series(tmp_path, series, {p: "pressure" for p in probes})
    metric = StudySpec.model_validate({"base": {"preset": "dam_break_2d"}, "sweep": {
        "fields": {"resolution.dp": [0.01]}}, "metric": {"kind": kind}}).metric
    got = measure(metric, tmp_path)
    if kind == "spheric2":
        for p in probes:
            assert got[f"{p}_rms"] == pytest.approx(delta[p], rel=1e-9)
    else:
        from engine.analysis import moving_mean
        from engine.comparison import peaks
        t, v = ref.load("sensor1")
        found = peaks(t, moving_mean(t, v, 0.005), 0.5)
        assert got["rms"] == pytest.approx(50.0, rel=1e-9)
        assert got["peak_time"] == 0.0
        assert got["peak_value"] == pytest.approx(50.0 / min(p for _, p in found), rel=1e-9)


def test_the_study_command_refuses_a_bad_study_naming_the_field(tmp_path, capsys):
    from engine.cli import main
    path = tmp_path / "study.json"
    path.write_text(json.dumps({"base": {"preset": "dam_break_2d"},
                                "sweep": {"fields": {"resolution.dpx": [0.01]}},
                                "metric": {"kind": "dam_break_front"}}))
    assert main(["study", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "sweep.fields.resolution.dpx: is not a field" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_the_fields_a_sweep_can_vary_include_defaults_and_name_a_bad_base():
    from engine.study.members import field_paths
    from engine.study.spec import Base
    fields = dict(field_paths(Base(preset="dam_break_2d")))
    # Set by the preset, left at a default by it, and a list element by index:
    assert fields["resolution.dp"] == 0.001143
    assert fields["physics.shifting.coefficient"] == 2.0 and fields["fluid.rho0"] == 1000.0
    assert fields["geometry.fluid.0.max.0"] == A
    assert not any(p.endswith(".name") or p.endswith(".type") for p in fields)
    every = expand(spec({p: [v] for p, v in fields.items() if v is not None}))
    assert len(every) == 1          # each offered path is accepted by a sweep
    with pytest.raises(CaseError) as e:
        field_paths(Base(preset="dam_break_2d", overrides={"resolution": {"dp": -1.0}}))
    assert e.value.errors[0]["field"] == "base.overrides.resolution.dp"
