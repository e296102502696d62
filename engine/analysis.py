"""Reading probe series as an experimenter does: moving means, peaks in a window, window means,
RMS differences on a common time base. Missing samples (NaN) are left out everywhere.

Used by ``sph compare``, the validation benchmarks and the service's comparisons.
"""

from __future__ import annotations

import numpy as np


def measured(t, v) -> tuple[np.ndarray, np.ndarray]:
    """The samples that have a value (NaN and None left out), as float arrays."""
    t = np.asarray(t, float)
    v = np.asarray([np.nan if x is None else x for x in v], float)
    ok = np.isfinite(v) & np.isfinite(t)
    return t[ok], v[ok]


def moving_mean(t, v, window: float) -> np.ndarray:
    """Centred moving mean of ``v`` over ``window`` seconds (each sample: the mean of the samples
    within +-window/2 of it); ``window <= 0`` returns ``v``. Works on uneven sampling."""
    t, v = np.asarray(t, float), np.asarray(v, float)
    if window <= 0 or len(v) == 0:
        return v.copy()
    c = np.concatenate([[0.0], np.cumsum(v)])
    lo = np.searchsorted(t, t - 0.5 * window, side="left")
    hi = np.searchsorted(t, t + 0.5 * window, side="right")
    return (c[hi] - c[lo]) / (hi - lo)


def window(t, v, t0: float, t1: float):
    sel = (t >= t0) & (t <= t1)
    return t[sel], v[sel]


def peak(t, v, t0: float = -np.inf, t1: float = np.inf) -> tuple[float | None, float | None]:
    """Largest value in [t0, t1] and its time (None, None without samples)."""
    tw, vw = window(np.asarray(t, float), np.asarray(v, float), t0, t1)
    if len(vw) == 0:
        return None, None
    k = int(np.argmax(vw))
    return float(vw[k]), float(tw[k])


def window_mean(t, v, t0: float, t1: float) -> float | None:
    _, vw = window(np.asarray(t, float), np.asarray(v, float), t0, t1)
    return float(vw.mean()) if len(vw) else None


def rms_difference(t, v, t_ref, v_ref, t0: float = -np.inf, t1: float = np.inf) -> float | None:
    """RMS of ``v`` minus the reference linearly interpolated onto ``t``, over [t0, t1] and the
    reference's time range."""
    t, v = np.asarray(t, float), np.asarray(v, float)
    t_ref, v_ref = np.asarray(t_ref, float), np.asarray(v_ref, float)
    if len(t_ref) == 0:
        return None
    sel = (t >= max(t0, t_ref[0])) & (t <= min(t1, t_ref[-1]))
    if not sel.any():
        return None
    return float(np.sqrt(np.mean((v[sel] - np.interp(t[sel], t_ref, v_ref)) ** 2)))
