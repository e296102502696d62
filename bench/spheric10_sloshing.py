"""SPHERIC 10 sloshing (the paper's Sect. 4.2) against the experiment, with DBC and mDBC.

Runs the ``spheric_test10_sloshing`` preset (the tank rolling with the measured angle, sensor 1
a wall_pressure probe on the left wall) for each method and prints, against the shipped
experiment (``sph compare``'s rule: 5 ms moving means, peaks standing out by a quarter of the
largest), each impact peak's time and value with their errors, the RMS difference over
2.0-7.6 s, and the run's wall time and time per step; writes both methods against the
experiment to one PNG, like the paper's Fig. 9. ``--cost-span S`` also runs the first S seconds
rolling and with the tank held fixed, and prints the time per step of each: what moving walls
cost (placing them twice a step, re-sorting them into cells).

    python bench/spheric10_sloshing.py [--dp 0.004] [--methods dbc,mdbc] [--t-end 7.6]
        [--threads 2] [--out runs/spheric10] [--plot docs/spheric10_sensor1.png]
        [--cost-span 0.5] [--c0 22.3] [--reuse]

A method is ``dbc``, ``mdbc`` (the preset's rule for the walls' density, the paper's),
``mdbc-gradient`` or ``mdbc-hydrostatic`` (pressure cloning; ``physics.mdbc_wall_density``).

``--reuse`` takes a method's finished run from its folder (its ``report.json``) instead of
running it again: runs made side by side, one method each, are then tabled and plotted together.

``--c0`` sets the speed of sound [m/s] (default: the preset's, 10 sqrt(g H) from the 0.093 m
fill, 9.55 m/s): what a stiffer fluid does to the impact peaks, at a proportionally smaller dt.

``--fluid-points 0.0039,0.004`` also reads, at every probe sample, the fluid's Shepard pressure
at points carried with the tank these distances [m] from sensor 1 along the wall's normal
(DualSPHysics compares 3.9 mm into the fluid), and tables their peaks beside the wall's (a dry
point reads 0 Pa, as the dry sensor does).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench._common import method_physics, preset_case  # noqa: E402
from engine.analysis import moving_mean  # noqa: E402
from engine.comparison import compare_with_reference, pair_peaks, peaks  # noqa: E402
from engine.motion import carried  # noqa: E402
from engine.presets import preset_dict  # noqa: E402
from engine.probes import SHEPARD_MIN  # noqa: E402
from engine.run import Callbacks, Simulation  # noqa: E402

SPAN = (2.0, 7.6)


def sloshing_case(method, dp, fixed=False, **overrides):
    """The preset at ``dp`` with ``method``; ``fixed``: its tank held still (no motion)."""
    if fixed:
        tank = dict(preset_dict("spheric_test10_sloshing")["geometry"]["solids"][0])
        tank["motion"] = None
        overrides["geometry"] = {"solids": [tank]}
    return preset_case("spheric_test10_sloshing", resolution={"dp": dp},
                       physics=method_physics(method), **overrides)


SENSOR, NORMAL = np.array([-0.45, 0.0, 0.093]), np.array([1.0, 0.0, 0.0])


class FluidPoints:
    """The fluid's Shepard pressure at points carried with the tank, ``offsets`` [m] from
    sensor 1 along the wall's normal, at each of the sensor's samples."""

    def __init__(self, offsets):
        self.offsets, self.sim = offsets, None
        self.t, self.p = [], [[] for _ in offsets]

    def __call__(self, name, index, t, value):
        if name != "sensor1":
            return
        b = self.sim.backend
        self.t.append(t)
        for o, out in zip(self.offsets, self.p):
            x, _, z = carried(b.poses[0], SENSOR + o * NORMAL)
            sw, spw = b.probe_point_sums([x, z])
            out.append(float(spw / sw) if sw >= SHEPARD_MIN else 0.0)


def run(method, dp, t_end, threads, folder, fixed=False, c0=None, points=None):
    extra = {"fluid": {"sound_speed": {"c0": c0}}} if c0 else {}
    case = sloshing_case(method, dp, fixed,
                         time={"end": t_end, "output_interval": max(t_end / 4, 0.05)},
                         output={"vtk": False}, **extra)
    sim = Simulation(case, folder, threads=threads,
                     callbacks=Callbacks(on_probe=points) if points else None)
    if points:
        points.sim = sim
    report = sim.run()
    if points:
        (Path(folder) / "fluid_points.json").write_text(json.dumps(
            {"offsets": points.offsets, "time": points.t, "pressure": points.p}))
    return report


def fluid_point_pairs(folder: Path, c: dict):
    """``(offset, peak pairs)`` of each fluid point of a run, against the experiment's peaks."""
    rec = json.loads((folder / "fluid_points.json").read_text())
    ref = [(p.time_ref, p.value_ref) for p in c["pairs"]]
    t = np.asarray(rec["time"])
    inside = (t >= SPAN[0]) & (t <= SPAN[1])
    for o, p in zip(rec["offsets"], rec["pressure"]):
        sm = moving_mean(t, np.asarray(p), c["window"])
        yield o, pair_peaks(ref, peaks(t[inside], sm[inside], 0.5), 0.5)


def finished(folder: Path):
    """The report of the finished run in ``folder``, or None."""
    path = folder / "report.json"
    return SimpleNamespace(**json.loads(path.read_text())) if path.exists() else None


def ms_per_step(report) -> float:
    return 1e3 * report.run_time_s / max(report.steps, 1)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dp", type=float, default=0.004)
    ap.add_argument("--methods", default="dbc,mdbc")
    ap.add_argument("--t-end", type=float, default=7.6)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--out", default="runs/spheric10")
    ap.add_argument("--plot", default=None)
    ap.add_argument("--cost-span", type=float, default=0.0)
    ap.add_argument("--c0", type=float, default=None)
    ap.add_argument("--reuse", action="store_true")
    ap.add_argument("--fluid-points", default="",
                    help="distances [m] from sensor 1 into the fluid to read it at too")
    args = ap.parse_args(argv)
    results = []
    print("| method | dp [m] | t_exp [s] | t [s] | dt [ms] | p_exp [Pa] | p [Pa] | dp [%] | "
          "RMS [Pa] | run [s] | ms/step |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for method in args.methods.split(","):
        folder = Path(args.out) / f"{method}_dp{args.dp:g}{f'_c{args.c0:g}' if args.c0 else ''}"
        offsets = [float(o) for o in args.fluid_points.split(",") if o]
        report = (args.reuse and finished(folder)) or run(
            method, args.dp, args.t_end, args.threads, folder, c0=args.c0,
            points=FluidPoints(offsets) if offsets else None)
        c = compare_with_reference(folder, "spheric_test10", "sensor1", span=SPAN)
        label = method + (f" c0 {args.c0:g}" if args.c0 else "")
        results.append((method, c, report))
        rows = [(label, c["pairs"])]
        if offsets:
            rows += [(f"{label}, fluid {1e3 * o:g} mm", pairs)
                     for o, pairs in fluid_point_pairs(folder, c)]
        for name, pairs in rows:
            print_rows(name, args.dp, pairs, c["rms"], report)
    if args.plot:
        plot(results, args.dp, args.plot)
    if args.cost_span > 0:
        for method in args.methods.split(","):
            cost = {}
            for fixed in (False, True):
                folder = Path(args.out) / f"cost_{method}_{'fixed' if fixed else 'rolling'}"
                cost[fixed] = ms_per_step(run(method, args.dp, args.cost_span, args.threads,
                                              folder, fixed=fixed))
            print(f"{method} dp {args.dp:g}, first {args.cost_span:g} s: rolling "
                  f"{cost[False]:.3f} ms/step, fixed {cost[True]:.3f} ms/step, ratio "
                  f"{cost[False] / cost[True]:.3f}", flush=True)


def print_rows(label, dp, pairs, rms, report):
    for p in pairs:
        t = "-" if p.time is None else f"{p.time:.3f}"
        dt = "-" if p.time is None else f"{1e3 * p.time_error:+.0f}"
        v = "-" if p.value is None else f"{p.value:.0f}"
        dv = "-" if p.value is None else f"{100 * p.value_error:+.0f}"
        print(f"| {label} | {dp:g} | {p.time_ref:.3f} | {t} | {dt} | {p.value_ref:.0f} "
              f"| {v} | {dv} | {rms:.0f} | {report.wall_time_s:.0f} | "
              f"{ms_per_step(report):.2f} |", flush=True)


def plot(results, dp, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(11, 4))
    te, ve = results[0][1]["reference_series"]
    ax.plot(te, ve, color="k", lw=1, label="experiment (5 ms mean)")
    for k, (method, c, report) in enumerate(results):
        t, v = c["series"]
        ax.plot(t, v, lw=1, color=f"C{k}",
                label=f"{method.upper()} dp = {dp:g} m ({report.wall_time_s:.0f} s run)")
    ax.set_xlim(*SPAN)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("sensor 1 [Pa]")
    ax.set_title("SPHERIC 10, sensor 1 on the wall: 5 ms moving means")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"plot: {path}")


if __name__ == "__main__":
    main()
