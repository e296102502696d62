"""Comparing probe series: several jobs, and optionally a measured reference, on one time base.

The base series is the reference when one is given, else the first job. Every other series is
linearly interpolated onto the base's sampling times inside the overlap of their time ranges.
For each series: its peak (largest absolute value) and when it happens; against the base: the RMS
of the difference on the common times, and the differences of peak value and peak time.
"""

from __future__ import annotations

import numpy as np


def peak(t: np.ndarray, v: np.ndarray) -> tuple[float | None, float | None]:
    if len(v) == 0:
        return None, None
    k = int(np.argmax(np.abs(v)))
    return float(v[k]), float(t[k])


def _measured(s: dict) -> dict:
    """The series without its missing samples (None or NaN)."""
    t = np.asarray(s["time"], float)
    v = np.asarray([np.nan if x is None else x for x in s["value"]], float)
    ok = np.isfinite(v)
    return {**s, "time": t[ok], "value": v[ok]}


def compare_series(series: list[dict]) -> dict:
    """``series``: [{label, time, value}], the first is the base; missing samples are left out.
    Returns the common time base, each series on it, and the statistics."""
    series = [_measured(s) for s in series]
    base = series[0]
    tb, vb = np.asarray(base["time"], float), np.asarray(base["value"], float)
    lo = max([tb.min()] + [np.min(s["time"]) for s in series[1:] if len(s["time"])]) \
        if len(tb) else 0.0
    hi = min([tb.max()] + [np.max(s["time"]) for s in series[1:] if len(s["time"])]) \
        if len(tb) else 0.0
    common = tb[(tb >= lo) & (tb <= hi)] if len(tb) else tb
    b_on = np.interp(common, tb, vb) if len(common) else common
    bp, bpt = peak(tb, vb)
    out = {"time": common.tolist(), "series": [], "base": base["label"]}
    for s in series:
        t, v = np.asarray(s["time"], float), np.asarray(s["value"], float)
        on = np.interp(common, t, v) if len(common) and len(t) else np.zeros(0)
        p, pt = peak(t, v)
        entry = {"label": s["label"], "units": s.get("units", ""), "values": on.tolist(),
                 "peak": p, "peak_time": pt, "samples": int(len(t))}
        if s is not base:
            entry["rms_difference"] = (float(np.sqrt(np.mean((on - b_on) ** 2)))
                                       if len(on) else None)
            entry["peak_difference"] = None if p is None or bp is None else p - bp
            entry["peak_time_difference"] = None if pt is None or bpt is None else pt - bpt
        out["series"].append(entry)
    return out
