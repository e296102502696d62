"""Comparing probe series: several jobs, and optionally a measured reference, on one time base.

The base series is the reference when one is given, else the first job. Every other series is
linearly interpolated onto the base's sampling times inside the overlap of their time ranges.
For each series: its peak (largest absolute value) and when it happens; against the base: the RMS
of the difference on the common times, and the differences of peak value and peak time.

Series are compared only in the same units: :func:`check_units` refuses a mix (metres against
pascals, or SI against a dimensionless reference that says nothing of how it was made
dimensionless), naming each series' units; a reference with its own scaling gets the jobs'
series divided by its scales first (:func:`to_reference_units`).
"""

from __future__ import annotations

import numpy as np

from engine.analysis import measured


class UnitsMismatch(ValueError):
    pass


def peak(t: np.ndarray, v: np.ndarray) -> tuple[float | None, float | None]:
    if len(v) == 0:
        return None, None
    k = int(np.argmax(np.abs(v)))
    return float(v[k]), float(t[k])


def _measured(s: dict) -> dict:
    """The series without its missing samples (None or NaN)."""
    t, v = measured(s["time"], s["value"])
    return {**s, "time": t, "value": v}


def to_reference_units(series: dict, scaling) -> dict:
    """A probe series in SI units as the dimensionless reference reports its data."""
    if series["units"] != scaling.si_units:
        raise UnitsMismatch(f"{series['label']} is in {series['units'] or 'no units'}, but the "
                            f"reference's {scaling.value_label} is made from a quantity in "
                            f"{scaling.si_units}")
    return {**series, "time": np.asarray(series["time"], float) / scaling.time_scale_s,
            "value": np.asarray(series["value"], float) / scaling.value_scale,
            "units": "-"}


def check_units(series: list[dict]) -> None:
    units = {s["units"] for s in series}
    if len(units) > 1:
        raise UnitsMismatch("the series are in different units (" + ", ".join(
            f"{s['label']}: {s['units'] or 'dimensionless'}" for s in series) + ")")


def _empty_reason(series: list[dict], common: np.ndarray) -> str | None:
    if len(common):
        return None
    for s in series:
        if not len(s["time"]):
            return f"{s['label']} has no samples"
    spans = ", ".join(f"{s['label']} {np.min(s['time']):.4g}-{np.max(s['time']):.4g}"
                      for s in series)
    return f"the series do not overlap in time ({spans})"


def compare_series(series: list[dict]) -> dict:
    """``series``: [{label, time, value}], the first is the base; missing samples (None, NaN)
    are left out. Returns the common time base, each series on it, the statistics, and ``note``
    saying why nothing overlaps if so."""
    series = [_measured(s) for s in series]
    base = series[0]
    tb, vb = np.asarray(base["time"], float), np.asarray(base["value"], float)
    lo = max([tb.min()] + [np.min(s["time"]) for s in series[1:] if len(s["time"])]) \
        if len(tb) else 0.0
    hi = min([tb.max()] + [np.max(s["time"]) for s in series[1:] if len(s["time"])]) \
        if len(tb) else 0.0
    common = tb[(tb >= lo) & (tb <= hi)] if len(tb) else tb
    if any(not len(s["time"]) for s in series):
        common = common[:0]
    b_on = np.interp(common, tb, vb) if len(common) else common
    bp, bpt = peak(tb, vb)
    out = {"time": common.tolist(), "series": [], "base": base["label"],
           "note": _empty_reason(series, common)}
    for s in series:
        t, v = np.asarray(s["time"], float), np.asarray(s["value"], float)
        on = np.interp(common, t, v) if len(common) and len(t) else np.zeros(0)
        p, pt = peak(t, v)
        entry = {"label": s["label"], "units": s.get("units", ""), "values": on.tolist(),
                 "peak": p, "peak_time": pt, "samples": int(len(t))}
        for key in ("job", "changes"):
            if key in s:
                entry[key] = s[key]
        if s is not base:
            entry["rms_difference"] = (float(np.sqrt(np.mean((on - b_on) ** 2)))
                                       if len(on) else None)
            entry["peak_difference"] = None if p is None or bp is None else p - bp
            entry["peak_time_difference"] = None if pt is None or bpt is None else pt - bpt
        out["series"].append(entry)
    return out
