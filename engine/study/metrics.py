"""What a study measures in each member's results, against reference data the project ships
or the study uploads. Every error is a number in the units its column states; smaller is better.

:func:`measure` reads one member's output folder (``result.h5``, ``report.json``) where it ran;
:func:`finish` then works across members (convergence against the study's finest run), so a
study's table can be computed from the stored measurements alone.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from engine.analysis import measured, moving_mean, peak, rms_difference
from engine.comparison import compare_with_reference, wall_reading
from engine.io_hdf5 import read_probes

SERIES_POINTS = 4000    # a convergence member's series is stored resampled to this many points

# Columns per metric kind: key -> (label, unit). The first is the one a plot shows first.
COLUMNS = {
    "still_water_wedge": {"wall_flat": ("wall pressure RMS, flat walls", "rho g H"),
                          "wall_corner": ("wall pressure RMS, wedge and corners", "rho g H"),
                          "fluid": ("fluid pressure RMS", "rho g H"),
                          "gap": ("|fluid-wall gap|", "dp")},
    "dam_break_front": {"front_mean": ("surge front, mean |error|", "1"),
                        "front_max": ("surge front, max |error|", "1")},
    "spheric2": {"P2_rms": ("P2 RMS", "Pa"), "P5_rms": ("P5 RMS", "Pa"),
                 "H2_rms": ("H2 RMS", "m"), "H4_rms": ("H4 RMS", "m")},
    "spheric10_sensor1": {"rms": ("sensor 1 RMS", "Pa"),
                          "peak_time": ("impact peaks, max |time error|", "s"),
                          "peak_value": ("impact peaks, max |relative error|", "1")},
    "probe_reference": {"rms": ("RMS difference", "probe units"),
                        "peak_value": ("peak value, relative error", "1"),
                        "peak_time": ("peak time error", "s")},
    "convergence": {"rms": ("RMS difference from the finest run", "probe units"),
                    "relative": ("RMS difference / finest run's RMS", "1")},
}


class MetricError(ValueError):
    """A member's results cannot be measured (a probe missing, no samples): the message says
    which."""


def report_figures(folder: Path) -> dict:
    """What a member cost: particles, steps, device, wall time and time-stepping time (the
    wall time less the one-off kernel compilation), and its dp."""
    import h5py
    r = json.loads((Path(folder) / "report.json").read_text())
    dp = None
    if (Path(folder) / "result.h5").is_file():
        with h5py.File(Path(folder) / "result.h5", "r") as f:
            dp = float(f.attrs["dp"]) if "dp" in f.attrs else None
    return {"particles": r["n_fluid"] + r["n_boundary"], "steps": r["steps"],
            "wall_time_s": r["wall_time_s"], "run_time_s": r.get("run_time_s", 0.0),
            "device": r.get("device") or r.get("backend", ""), "dp": dp}


def measure_folder(metric, folder: Path, succeeded: bool = True) -> dict:
    """A member's row fields from its folder: ``figures`` (cost), ``measured`` and
    ``metric_error`` (a run that did not complete is not measured)."""
    out = {"figures": report_figures(folder), "measured": None, "metric_error": None}
    if succeeded:
        try:
            out["measured"] = measure(metric, folder)
        except (MetricError, KeyError, ValueError, OSError) as exc:
            out["metric_error"] = f"cannot measure {metric.kind}: {exc}"
    return out


def measure(metric, folder: Path) -> dict:
    """The member's error figures (``COLUMNS[metric.kind]``) plus, for convergence, its series."""
    folder = Path(folder)
    return _MEASURES[metric.kind](metric, folder)


def _still_water(metric, folder):
    from engine.still_water import still_water_metrics
    m = still_water_metrics(folder / "result.h5")
    # The gap is signed (fluid sunk into the bed reads negative): its error is its size.
    return {**{k: m[k] for k in ("wall_flat", "wall_corner", "fluid")}, "gap": abs(m["gap"])}


def _case(folder):
    import h5py

    from engine.case import case_from_dict
    with h5py.File(folder / "result.h5", "r") as f:
        return case_from_dict(json.loads(f.attrs["case"]))


def _dam_break(metric, folder):
    from engine.dam_break import surge_front_errors
    a = metric.column_width
    if a is None:
        box = next((s for s in _case(folder).geometry.fluid if s.type == "box"), None)
        if box is None:
            raise MetricError("the case has no fluid box: give metric.column_width")
        a = box.max[0] - box.min[0]
    e = np.abs(surge_front_errors(folder / "result.h5", a))
    return {"front_mean": float(e.mean()), "front_max": float(e.max())}


def _compare(folder, reference, probe, window):
    try:
        return compare_with_reference(folder, reference, probe, window)
    except KeyError as exc:
        raise MetricError(exc.args[0]) from None


def _spheric2(metric, folder):
    out = {}
    for probe in ("P2", "P5", "H2", "H4"):
        out[f"{probe}_rms"] = _compare(folder, "spheric_test2", probe, metric.window)["rms"]
    return out


def _peak_errors(pairs) -> tuple[float | None, float | None]:
    found = [p for p in pairs if p.time is not None]
    if not found:
        return None, None
    return (max(abs(p.time_error) for p in found), max(abs(p.value_error) for p in found))


def _spheric10(metric, folder):
    c = _compare(folder, "spheric_test10", "sensor1", metric.window)
    t_err, v_err = _peak_errors(c["pairs"])
    return {"rms": c["rms"], "peak_time": t_err, "peak_value": v_err}


def _probe_series(folder, name, window):
    series = read_probes(folder / "result.h5")
    if name not in series:
        raise MetricError(f"the run has no probe {name!r} (it has {', '.join(series)})")
    t, v = measured(series[name]["time"], wall_reading(series[name]))
    if len(t) == 0:
        raise MetricError(f"probe {name!r} has no sample with a value")
    return t, moving_mean(t, v, window)


def _span(metric, t, t_ref):
    if metric.span is not None:
        return metric.span
    return max(t[0], t_ref[0]), min(t[-1], t_ref[-1])


def _probe_reference(metric, folder):
    t, v = _probe_series(folder, metric.probe, metric.window)
    te = np.asarray(metric.reference.time)
    ve = moving_mean(te, np.asarray(metric.reference.value), metric.window)
    lo, hi = _span(metric, t, te)
    p_run, t_run = peak(t, v, lo, hi)
    p_ref, t_ref = peak(te, ve, lo, hi)
    if p_run is None or p_ref is None:
        raise MetricError(f"no samples of probe {metric.probe!r} or of the reference in "
                          f"[{lo:g}, {hi:g}] s")
    return {"rms": rms_difference(t, v, te, ve, lo, hi),
            "peak_value": abs(p_run - p_ref) / abs(p_ref) if p_ref else None,
            "peak_time": abs(t_run - t_ref)}


def _convergence(metric, folder):
    t, v = _probe_series(folder, metric.probe, metric.window)
    if len(t) > SERIES_POINTS:
        grid = np.linspace(t[0], t[-1], SERIES_POINTS)
        t, v = grid, np.interp(grid, t, v)
    return {"series": {"time": t.tolist(), "value": v.tolist()}}


_MEASURES = {"still_water_wedge": _still_water, "dam_break_front": _dam_break,
             "spheric2": _spheric2, "spheric10_sensor1": _spheric10,
             "probe_reference": _probe_reference, "convergence": _convergence}


def finish(metric, rows: list[dict]) -> None:
    """Cross-member figures, in place: for convergence, each measured row's difference from the
    finest run of its group (the most particles among rows whose swept values other than
    ``resolution.dp`` agree) and the group's observed order of convergence, the slope of
    log(error) against log(dp) over the rows other than the finest (needs two of them)."""
    if metric.kind != "convergence":
        return
    groups: dict[str, list[dict]] = {}
    for r in rows:
        if r.get("measured") and "series" in r["measured"]:
            key = json.dumps({k: v for k, v in r["values"].items() if k != "resolution.dp"},
                             sort_keys=True, default=str)
            groups.setdefault(key, []).append(r)
    for group in groups.values():
        finest = max(group, key=lambda r: r["particles"])
        tf, vf = (np.asarray(finest["measured"]["series"][k]) for k in ("time", "value"))
        scale = float(np.sqrt(np.mean(vf ** 2))) or 1.0
        for r in group:
            t, v = (np.asarray(r["measured"]["series"][k]) for k in ("time", "value"))
            lo, hi = _span(metric, t, tf)
            rms = rms_difference(t, v, tf, vf, lo, hi)
            r["errors"] = {"rms": rms, "relative": None if rms is None else rms / scale}
            r["finest"] = r is finest
        _observed_order([r for r in group if r is not finest])


def _observed_order(rows) -> None:
    pts = [(r["dp"], r["errors"]["rms"]) for r in rows
           if r.get("dp") and r["errors"]["rms"] and r["errors"]["rms"] > 0]
    if len({dp for dp, _ in pts}) < 2:
        return
    slope = float(np.polyfit(np.log([p[0] for p in pts]), np.log([p[1] for p in pts]), 1)[0])
    for r in rows:
        r["order"] = slope
