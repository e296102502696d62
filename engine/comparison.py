"""A run's probe against a measured reference: impact peaks, RMS over a window, an overlay plot.

A dry wall sensor reads 0 Pa (:func:`wall_reading`). Peaks are read as an experimenter reads them: on the moving mean of each series (``window``
seconds, 5 ms by default, the averaging the SPHERIC benchmarks are compared with), the local
maxima that stand out by at least a quarter of the series' largest value and lie at least
``separation`` seconds apart. Each of the reference's peaks is paired with the run's peak
nearest in time (within ``separation``), giving the timing and value errors.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.signal import find_peaks

from engine.analysis import measured, moving_mean, rms_difference
from engine.io_hdf5 import read_probes
from engine.probes import DRY
from engine.refdata import REFERENCES

PROMINENCE = 0.25


@dataclass
class PeakPair:
    time_ref: float
    value_ref: float
    time: float | None
    value: float | None

    @property
    def time_error(self) -> float | None:
        return None if self.time is None else self.time - self.time_ref

    @property
    def value_error(self) -> float | None:
        return None if self.value is None else (self.value - self.value_ref) / self.value_ref


def wall_reading(series: dict) -> np.ndarray:
    """A probe's values as a physical sensor gives them: a wall sensor that is dry reads the
    ambient pressure, 0 Pa gauge (the series marks it dry instead, so that a wet 0 is told
    apart); other probes' missing samples stay missing."""
    value = np.asarray(series["value"], float)
    if series["type"] == "wall_pressure" and series.get("status") is not None:
        value = np.where(series["status"] == DRY, 0.0, value)
    return value


def peaks(t, v, separation: float) -> list[tuple[float, float]]:
    """``(time, value)`` of the prominent local maxima of a (smoothed) series."""
    if len(v) < 3:
        return []
    spacing = float(np.median(np.diff(t)))
    k, _ = find_peaks(v, prominence=PROMINENCE * float(np.max(v)),
                      distance=max(int(separation / spacing), 1))
    return [(float(t[i]), float(v[i])) for i in k]


def pair_peaks(ref: list, run: list, separation: float) -> list[PeakPair]:
    out = []
    for tr, vr in ref:
        near = [(abs(t - tr), t, v) for t, v in run if abs(t - tr) < separation]
        _, t, v = min(near) if near else (None, None, None)
        out.append(PeakPair(tr, vr, t, v))
    return out


def compare_with_reference(result_dir: Path, reference: str, probe: str, window: float = 0.005,
                           separation: float = 0.5, span: tuple[float, float] | None = None):
    """Peaks and RMS of ``probe`` of the run in ``result_dir`` against ``reference``'s series of
    the same name (within ``span`` if given). Returns a dict of figures and the series."""
    ref = REFERENCES[reference]
    if probe not in ref.series:
        raise KeyError(f"reference {reference!r} has no series {probe!r} (it has "
                       f"{', '.join(ref.series)})")
    if ref.scaling is not None:
        raise ValueError(f"reference {reference!r} is dimensionless; compare it on the service "
                         "or with the bench that scales it")
    series = read_probes(Path(result_dir) / "result.h5")
    if probe not in series:
        raise KeyError(f"the run has no probe {probe!r} (it has {', '.join(series)})")
    t, v = measured(series[probe]["time"], wall_reading(series[probe]))
    te, ve = ref.load(probe)
    lo, hi = span if span else (max(t.min(), te.min()), min(t.max(), te.max()))
    sm, sme = moving_mean(t, v, window), moving_mean(te, ve, window)
    inside = lambda tt: (tt >= lo) & (tt <= hi)  # noqa: E731
    pairs = pair_peaks(peaks(te[inside(te)], sme[inside(te)], separation),
                       peaks(t[inside(t)], sm[inside(t)], separation), separation)
    return {"probe": probe, "reference": reference, "units": series[probe]["units"],
            "window": window, "span": (lo, hi), "pairs": pairs,
            "rms": rms_difference(t, sm, te, sme, lo, hi),
            "series": (t, sm), "reference_series": (te, sme)}


def print_comparison(c: dict) -> None:
    u = c["units"]
    print(f"{c['probe']} against {c['reference']}, {1e3 * c['window']:g} ms moving mean, "
          f"{c['span'][0]:.3g}-{c['span'][1]:.3g} s")
    print(f"  RMS difference: {c['rms']:.4g} {u}" if c["rms"] is not None else "  no overlap")
    print(f"  {'peak t_ref [s]':>15} {'value_ref':>11} {'t [s]':>9} {'value':>11} "
          f"{'dt [ms]':>8} {'dvalue':>8}")
    for p in c["pairs"]:
        if p.time is None:
            print(f"  {p.time_ref:15.3f} {p.value_ref:11.4g} {'-':>9} {'-':>11}")
            continue
        print(f"  {p.time_ref:15.3f} {p.value_ref:11.4g} {p.time:9.3f} {p.value:11.4g} "
              f"{1e3 * p.time_error:8.1f} {100 * p.value_error:7.1f}%")


def plot_comparison(c: dict, path: Path, label: str = "simulation") -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(11, 4))
    te, ve = c["reference_series"]
    t, v = c["series"]
    ax.plot(te, ve, color="k", lw=1, label=f"{c['reference']} (experiment)")
    ax.plot(t, v, color="C3", lw=1, label=label)
    for p in c["pairs"]:
        if p.time is not None:
            ax.plot([p.time], [p.value], "v", color="C3")
        ax.plot([p.time_ref], [p.value_ref], "v", color="k")
    ax.set_xlim(*c["span"])
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"{c['probe']} [{c['units']}]")
    ax.set_title(f"{c['probe']}: {1e3 * c['window']:g} ms moving mean")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
