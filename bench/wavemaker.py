"""Piston wave maker against linear theory: H/S = 2 (cosh 2kd - 1) / (sinh 2kd + 2kd).

Runs the ``piston_wavemaker_2d`` preset for each period asked (the gauges placed at one, one and a
half and two wavelengths from the piston, the wavelength from the dispersion relation
w^2 = g k tanh(kd)), and measures the wave height at each gauge as the mean crest-to-trough
height of the zero up-crossing waves in a window: from when the wave train, travelling at the
group velocity, has passed the gauge for two periods after the piston's ramp, until the
reflection from the beach could return. Prints H against theory, the error, and the run time;
writes the gauge series to a PNG.

    python bench/wavemaker.py [--periods 1.0,1.5] [--dp 0.01] [--t-end 10] [--out runs/waves]
        [--plot docs/wavemaker.png] [--beach 5.0]

``--beach X`` moves the beach (and the flume's end) to start X m from the piston, for longer
waves, whose reflection would otherwise return before a gauge has seen whole waves.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench._common import preset_case  # noqa: E402
from engine.io_hdf5 import read_probes  # noqa: E402
from engine.presets import preset_dict  # noqa: E402
from engine.run import Simulation  # noqa: E402

G = 9.81
GAUGES = (1.0, 1.5, 2.0)      # wavelengths from the piston
BEACH = 5.0                   # where the preset's beach starts [m]


def wavenumber(period: float, depth: float) -> float:
    w = 2 * math.pi / period
    k = w * w / G
    for _ in range(200):
        k = w * w / (G * math.tanh(k * depth))
    return k


def theory(period: float, depth: float) -> dict:
    k = wavenumber(period, depth)
    kd = k * depth
    ratio = 2 * (math.cosh(2 * kd) - 1) / (math.sinh(2 * kd) + 2 * kd)
    cg = 0.5 * (1 + 2 * kd / math.sinh(2 * kd)) * (2 * math.pi / k) / period
    return {"k": k, "kd": kd, "L": 2 * math.pi / k, "H_over_S": ratio, "cg": cg}


def wave_height(t, eta, t0, t1) -> tuple[float | None, int]:
    """Mean crest-to-trough height of the whole zero up-crossing waves in [t0, t1]."""
    sel = (t >= t0) & (t <= t1)
    if not sel.any():
        return None, 0
    eta = eta[sel] - np.mean(eta[sel])
    up = np.nonzero((eta[:-1] < 0) & (eta[1:] >= 0))[0]
    heights = [eta[a:b].max() - eta[a:b].min() for a, b in zip(up[:-1], up[1:])]
    return (float(np.mean(heights)) if heights else None), len(heights)


def lengthened(base: dict, beach: float) -> dict:
    """The preset with its beach, the flume's end, the water and the domain moved by
    ``beach - BEACH`` along x."""
    shift = beach - BEACH
    flume, slope = (dict(s) for s in base["geometry"]["solids"][:2])
    flume["max"] = [flume["max"][0] + shift, flume["max"][1]]
    slope["vertices"] = [[x + shift, z] for x, z in slope["vertices"]]
    water = dict(base["geometry"]["fluid"][0])
    water["max"] = [water["max"][0] + shift, water["max"][1]]
    domain = {"min": base["domain"]["min"],
              "max": [base["domain"]["max"][0] + shift, base["domain"]["max"][1]]}
    return {**base, "domain": domain, "geometry": {
        "fluid": [water], "solids": [flume, slope] + base["geometry"]["solids"][2:]}}


def run(period, dp, t_end, out, beach=BEACH):
    base = lengthened(preset_dict("piston_wavemaker_2d"), beach)
    depth = base["geometry"]["fluid"][0]["max"][1]
    th = theory(period, depth)
    probes = [{"type": "water_height", "name": f"g{n:g}", "position": [n * th["L"]]}
              for n in GAUGES]
    piston = dict(base["geometry"]["solids"][2])
    # As thick as the wall layers the kernel needs at this dp (the preset's 0.04 m holds them
    # at its own dp = 0.01 m), growing backwards from its face at x = 0.
    layers = math.ceil(2 * base["resolution"]["h_over_dp"])
    piston["min"] = [min(piston["min"][0], -layers * dp), piston["min"][1]]
    piston["motion"] = {**piston["motion"], "sinusoid": {
        **piston["motion"]["sinusoid"], "period": period}, "ramp": 2 * period}
    case = preset_case("piston_wavemaker_2d", resolution={"dp": dp},
                       time={"end": t_end, "output_interval": t_end},
                       output={"vtk": False}, probes=probes, domain=base["domain"],
                       geometry={"fluid": base["geometry"]["fluid"],
                                 "solids": base["geometry"]["solids"][:2] + [piston]})
    folder = Path(out) / f"T{period:g}_dp{dp:g}_beach{beach:g}"
    report = Simulation(case, folder).run()
    stroke = 2 * piston["motion"]["sinusoid"]["amplitude"]
    rows = []
    series = read_probes(folder / "result.h5")
    for n in GAUGES:
        x = n * th["L"]
        t0 = 3 * period + x / th["cg"] + 2 * period
        t1 = min(t_end, (2 * beach - x) / th["cg"])
        s = series[f"g{n:g}"]
        h, waves = wave_height(np.asarray(s["time"]), np.asarray(s["value"]), t0, t1)
        rows.append((n, x, h, waves, t0, t1))
    return th, stroke, rows, report, series


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--periods", default="1.0,1.5")
    ap.add_argument("--dp", type=float, default=0.01)
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--out", default="runs/waves")
    ap.add_argument("--plot", default=None)
    ap.add_argument("--beach", type=float, default=BEACH)
    args = ap.parse_args(argv)
    print("| T [s] | kd | L [m] | S [m] | H theory [m] | gauge | x [m] | window [s] | waves | "
          "H [m] | error | run [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    results = []
    for period in (float(p) for p in args.periods.split(",")):
        th, stroke, rows, report, series = run(period, args.dp, args.t_end, args.out,
                                               args.beach)
        results.append((period, th, series))
        h_th = th["H_over_S"] * stroke
        for n, x, h, waves, t0, t1 in rows:
            err = "-" if h is None else f"{100 * (h - h_th) / h_th:+.1f} %"
            hs = "-" if h is None else f"{h:.4f}"
            print(f"| {period:g} | {th['kd']:.2f} | {th['L']:.3f} | {stroke:.3f} | {h_th:.4f} | "
                  f"{n:g} L | {x:.2f} | {t0:.1f}-{t1:.1f} | {waves} | {hs} | {err} | "
                  f"{report.wall_time_s:.0f} |", flush=True)
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(len(results), 1, figsize=(11, 3.2 * len(results)), squeeze=False)
        for ax, (period, th, series) in zip(axes[:, 0], results):
            for name, s in series.items():
                if name.startswith("g"):
                    ax.plot(s["time"], np.asarray(s["value"]) - 0.3, lw=0.8, label=name)
            ax.set_title(f"T = {period:g} s, kd = {th['kd']:.2f}: surface elevation at the gauges")
            ax.set_ylabel("eta [m]")
            ax.legend(fontsize=8)
        axes[-1, 0].set_xlabel("t [s]")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=110)
        print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()
