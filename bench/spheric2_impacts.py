"""SPHERIC 2 impact pressures against the experiment, with DBC and mDBC: error against run time.

For each method (and sound speed) it runs the preset with its sensors on the obstacle's faces
(wall_pressure probes) and prints, against the shipped experiment (Kleefsman et al. 2005):
the P2 first-impact peak of the 5 ms moving mean (window 0.35-0.6 s) and its time, the P5 mean
over 1.5-2.5 s, the lowest P1-P8 reading during the first impact (0.35-0.6 s) in units of
rho g H, the run's wall time and time per step; and writes the P2 and P5 series against the
experiment to a PNG.

    python bench/spheric2_impacts.py --dp 0.04 --t-end 6 [--methods dbc,mdbc] [--coefsound 10,20]
        [--threads 2] [--out runs/spheric2] [--plot docs/spheric2_impacts.png]

A method is ``dbc``, ``mdbc`` (the preset's rule for the walls' density), ``mdbc-gradient`` or
``mdbc-hydrostatic`` (``physics.mdbc_wall_density``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench._common import method_physics, preset_case  # noqa: E402
from engine.analysis import measured, moving_mean, peak, window_mean  # noqa: E402
from engine.io_hdf5 import read_probes  # noqa: E402
from engine.refdata import REFERENCES  # noqa: E402
from engine.run import Simulation  # noqa: E402

MEAN_WINDOW = 0.005            # the 5 ms moving mean the comparison is specified with
FIRST_IMPACT = (0.35, 0.6)
P5_WINDOW = (1.5, 2.5)
RHO_G_H = 1000.0 * 9.81 * 0.55


def experiment():
    ref = REFERENCES["spheric_test2"]
    return {name: ref.load(name) for name in ("P2", "P5")}


def figures(series: dict, exp: dict) -> dict:
    out = {}
    t, v = measured(series["P2"]["time"], series["P2"]["value"])
    out["P2_peak"], out["P2_peak_time"] = peak(t, moving_mean(t, v, MEAN_WINDOW), *FIRST_IMPACT)
    te, ve = exp["P2"]
    out["P2_peak_exp"], out["P2_peak_time_exp"] = peak(te, moving_mean(te, ve, MEAN_WINDOW),
                                                       *FIRST_IMPACT)
    t, v = measured(series["P5"]["time"], series["P5"]["value"])
    out["P5_mean"] = window_mean(t, v, *P5_WINDOW)
    out["P5_mean_exp"] = window_mean(*exp["P5"], *P5_WINDOW)
    lows = []
    for name in (f"P{k}" for k in range(1, 9)):
        t, v = measured(series[name]["time"], series[name]["value"])
        _, vw = t[(t >= FIRST_IMPACT[0]) & (t <= FIRST_IMPACT[1])], \
            v[(t >= FIRST_IMPACT[0]) & (t <= FIRST_IMPACT[1])]
        if len(vw):
            lows.append(vw.min())
    out["lowest_rho_g_H"] = min(lows) / RHO_G_H if lows else None
    return out


def run(method, dp, t_end, coefsound, threads, out):
    case = preset_case("spheric_test2_dam_break_3d", resolution={"dp": dp},
                       physics=method_physics(method),
                       fluid={"sound_speed": {"coefsound": coefsound}},
                       time={"end": t_end, "output_interval": max(t_end / 10, 0.05),
                             "probe_interval": 0.001},
                       output={"vtk": False})
    folder = Path(out) / f"{method}_dp{dp}_cs{coefsound:g}"
    report = Simulation(case, folder, threads=threads).run()
    return report, read_probes(folder / "result.h5")


def plot(results, exp, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    for ax, name in zip(axes, ("P2", "P5")):
        te, ve = exp[name]
        ax.plot(te, ve, color="k", lw=1, label="experiment (Kleefsman et al. 2005)")
        for label, (report, series) in results.items():
            t, v = measured(series[name]["time"], series[name]["value"])
            ax.plot(t, moving_mean(t, v, MEAN_WINDOW), lw=1,
                    label=f"{label} ({report.wall_time_s:.0f} s run)")
        ax.set_ylabel(f"{name} [Pa]")
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("SPHERIC 2: pressure on the obstacle, 5 ms moving mean")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"plot: {path}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dp", type=float, default=0.04)
    ap.add_argument("--t-end", type=float, default=6.0)
    ap.add_argument("--methods", default="dbc,mdbc")
    ap.add_argument("--coefsound", default="10")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--out", default="runs/spheric2")
    ap.add_argument("--plot", default=None)
    args = ap.parse_args(argv)
    exp = experiment()
    results = {}
    print("| method | coefsound | dp | P2 peak (5 ms) | exp | time | exp | P5 mean 1.5-2.5 s | "
          "exp | lowest P1-P8 at impact [rho g H] | run [s] | ms/step |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for method in args.methods.split(","):
        for cs in (float(c) for c in args.coefsound.split(",")):
            report, series = run(method, args.dp, args.t_end, cs, args.threads, args.out)
            results[f"{method.upper()} coefsound {cs:g}"] = (report, series)
            f = figures(series, exp)
            fmt = lambda x, spec: "-" if x is None else format(x, spec)  # noqa: E731
            print(f"| {method} | {cs:g} | {args.dp} | {fmt(f['P2_peak'], '.0f')} | "
                  f"{f['P2_peak_exp']:.0f} | {fmt(f['P2_peak_time'], '.3f')} | "
                  f"{f['P2_peak_time_exp']:.3f} | {fmt(f['P5_mean'], '.0f')} | "
                  f"{fmt(f['P5_mean_exp'], '.0f')} | {fmt(f['lowest_rho_g_H'], '.2f')} | "
                  f"{report.wall_time_s:.0f} | {1e3 * report.run_time_s / report.steps:.1f} |",
                  flush=True)
    if args.plot:
        plot(results, exp, args.plot)


if __name__ == "__main__":
    main()
