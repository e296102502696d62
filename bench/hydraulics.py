"""Open boundaries against hydraulics: uniform channel flow, a sharp-crested weir (Rehbock) and
a submerged orifice.

- ``channel``: the ``open_channel_2d`` preset with its inflow ramped to 0.1 m/s over 2 s (a
  sudden start rings the channel for longer than a run: docs/validation.md); over the last
  ``--average`` seconds, the particles removed past the outlet against those made at the inlet
  (the issue's 2 %) and the spread of the three gauges' levels (the issue's one dp).
- ``weir``: the ``weir_2d`` preset at each discharge asked; the head over the crest, measured
  4.5 heads upstream, against the Rehbock weir equation Q = Cd (2/3) sqrt(2 g) h^1.5,
  Cd = 0.611 + 0.08 h/P. The error is that of the discharge the equation gives for the measured
  head (the issue's 10 %), beside that of the head.
- ``orifice``: the ``orifice_2d`` preset at each discharge (its tailwater set by a weir); the
  head difference across the gate gives Cd = Q / (a sqrt(2 g dH)), against 0.6 (the issue's
  15 %).

Each weir and orifice run starts with its upstream pool at nine tenths of the expected head (so
the steady state is reached, not started from) and the head is averaged over the last
``--average`` seconds; the drift over that window (first third against last third) says how
steady it was. Runs go in ``--jobs`` processes of one thread each. Prints a table with the run
time beside each error, and with ``--plot`` writes one PNG per case.

    python bench/hydraulics.py [--cases channel,weir,orifice] [--dp 0.01] [--methods dbc,mdbc]
        [--jobs 2] [--t-end T] [--average A] [--middle-only] [--out runs/hydraulics]
        [--plot docs]
    python bench/hydraulics.py --tabulate runs/a/results.json runs/b/results.json [--plot docs]
    python bench/hydraulics.py --extend runs/a/results.json --t-end 8 --out runs/a8

Each finished run is added to ``OUT/results.json`` at once (a long series cut short keeps what
it has); ``--tabulate`` prints the table and plots from such files without running anything;
``--extend`` continues their weir and orifice runs from their checkpoints to a later end.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench._common import preset_case  # noqa: E402

G = 9.81
WEIR_P = 0.2            # crest height of weir_2d [m]
WEIR_HEADS = (0.07, 0.1, 0.13)         # heads the discharges are chosen for [m]
ORIFICE_A = 0.08        # opening of orifice_2d [m]
ORIFICE_DH = (0.06, 0.12)
CHANNEL_U = (0.1,)      # inflow speed of open_channel_2d [m/s]
CHANNEL_LEVEL = 0.1     # its outlet's level [m]


def rehbock_q(h: float, p: float = WEIR_P) -> float:
    """Discharge per metre over a sharp-crested weir of height ``p`` at head ``h``."""
    return (0.611 + 0.08 * h / p) * (2.0 / 3.0) * math.sqrt(2 * G) * h ** 1.5


def rehbock_head(q: float, p: float = WEIR_P) -> float:
    h = (q / (0.611 * (2.0 / 3.0) * math.sqrt(2 * G))) ** (2.0 / 3.0)
    for _ in range(100):
        h = (q / ((0.611 + 0.08 * h / p) * (2.0 / 3.0) * math.sqrt(2 * G))) ** (2.0 / 3.0)
    return h


def orifice_q(dh: float, cd: float = 0.6) -> float:
    return cd * ORIFICE_A * math.sqrt(2 * G * dh)


def orifice_dh(q: float, cd: float = 0.6) -> float:
    return (q / (cd * ORIFICE_A)) ** 2 / (2 * G)


def _zones(base, flow):
    """The preset's zones with the discharge ``flow`` [m3/s per metre] wherever one imposes a
    flow rate (the inlet)."""
    zones = [dict(z) for z in base["open_boundaries"]["zones"]]
    for z in zones:
        if "flow_rate" in z:
            z["flow_rate"], z["flow_rate_units"] = flow * 1e3, "l/s"
    return {"zones": zones}


def weir_case(head, dp, method, t_end):
    from engine.presets import preset_dict
    base = preset_dict("weir_2d")
    pool = dict(base["geometry"]["fluid"][0])
    pool["max"] = [pool["max"][0], WEIR_P + 0.9 * head]
    return preset_case("weir_2d", resolution={"dp": dp}, physics={"boundary": method},
                       open_boundaries=_zones(base, rehbock_q(head)),
                       geometry={"fluid": [pool], "solids": base["geometry"]["solids"]},
                       time={"end": t_end})


def orifice_case(dh, dp, method, t_end):
    """The orifice at the discharge that gives ``dh`` with Cd = 0.6; its downstream pool starts
    at nine tenths of the tailwater weir's head and its upstream pool nine tenths of ``dh``
    above the steady tailwater."""
    from engine.presets import preset_dict
    base = preset_dict("orifice_2d")
    q = orifice_q(dh)
    tail = WEIR_P + rehbock_head(q)
    fluid = [dict(f) for f in base["geometry"]["fluid"]]
    fluid[0]["max"] = [fluid[0]["max"][0], tail + 0.9 * dh]
    fluid[2]["max"] = [fluid[2]["max"][0], WEIR_P + 0.9 * (tail - WEIR_P)]
    return preset_case("orifice_2d", resolution={"dp": dp}, physics={"boundary": method},
                       open_boundaries=_zones(base, q),
                       geometry={"fluid": fluid, "solids": base["geometry"]["solids"]},
                       time={"end": t_end})


def channel_case(speed, dp, method, t_end):
    from engine.presets import preset_dict
    inlet, outlet = preset_dict("open_channel_2d")["open_boundaries"]["zones"]
    ramped = {**inlet, "velocity": {"time": [0.0, 2.0, 2.0 * t_end],
                                    "value": [0.0, speed, speed]}}
    return preset_case("open_channel_2d", resolution={"dp": dp}, physics={"boundary": method},
                       open_boundaries={"zones": [ramped, outlet]}, time={"end": t_end})


CASES = {"channel": channel_case, "weir": weir_case, "orifice": orifice_case}
TIMES = {"channel": (14.0, 6.0), "weir": (4.0, 2.5), "orifice": (4.0, 2.5)}   # end, window [s]


def _run(case, folder, t_end, average):
    """The run, and for a channel the particles made and carried out over the last
    ``average`` seconds (the run stops there once and resumes, to read the ledger)."""
    from engine.run import Simulation
    if case.name != "open_channel_2d":
        sim = Simulation(case, folder, threads=1)
        return sim, sim.run(), None
    before = Simulation(case, folder, threads=1).run(t_end=t_end - average)
    sim = Simulation.resume(folder, threads=1)
    report = sim.run(t_end=t_end)
    a, b = report.open_boundaries, before.open_boundaries
    window = {"made": a["made"] - b["made"],
              "out": (a["removed"] - a["fluid_removed"]) - (b["removed"] - b["fluid_removed"])}
    report.wall_time_s += before.wall_time_s
    return sim, report, window


def run_one(job):
    """One run in its own process (one thread): the averaged gauge levels and the cost."""
    kind, target, dp, method, t_end, average, out = job
    case = CASES[kind](target, dp, method, t_end)
    folder = Path(out) / f"{kind}_{target:g}_{method}_dp{dp:g}"
    sim, report, window = _run(case, folder, t_end, average)
    return _summary(job, folder, sim, report, window, report.wall_time_s)


def extend_one(job):
    """A saved weir or orifice run continued from its checkpoint to a later end."""
    from engine.run import Simulation
    r, t_end, average = job
    sim = Simulation.resume(r["folder"], threads=1)
    report = sim.run(t_end=t_end)
    key = (r["kind"], r["target"], r["dp"], r["method"], t_end, average, None)
    return _summary(key, Path(r["folder"]), sim, report, None,
                    r["run_time_s"] + report.wall_time_s)


def _summary(job, folder, sim, report, window, run_time):
    kind, target, dp, method, t_end, average, _ = job
    levels, drift, series = {}, {}, {}
    for name, (t, v, *_) in sim.series.items():
        t, v = np.asarray(t), np.asarray(v, float)
        late = t >= t_end - average
        third = max(late.sum() // 3, 1)
        w = v[late]
        levels[name] = float(np.nanmean(w))
        drift[name] = float(np.nanmean(w[-third:]) - np.nanmean(w[:third]))
        series[name] = [t.tolist(), v.tolist()]
    return {"kind": kind, "target": target, "dp": dp, "method": method,
            "verdict": report.verdict, "message": report.message, "levels": levels,
            "drift": drift, "series": series, "window": window,
            "t_end": t_end, "average": average, "run_time_s": run_time,
            "particles": report.n_fluid + report.n_boundary, "ledger": report.open_boundaries,
            "folder": str(folder)}


def channel_row(r):
    t, *gauges = _late(r)
    spread = np.nanmax(gauges, axis=0) - np.nanmin(gauges, axis=0)
    return {"out / in": r["window"]["out"] / r["window"]["made"],
            "mean level - outlet's [mm]": (np.nanmean(gauges) - CHANNEL_LEVEL) * 1e3,
            "largest spread [dp]": float(np.nanmax(spread)) / r["dp"]}


def _late(r):
    """Times and the three channel gauges' levels over the averaging window."""
    t = np.asarray(r["series"]["h25"][0])
    late = t >= t[-1] - r["average"] - 1e-9
    return [t[late]] + [np.asarray(r["series"][g][1], float)[late]
                        for g in ("h25", "h50", "h75")]


def delivered(r) -> float:
    """The discharge the inlet delivered [m3/s per metre]: the particles it made over the run
    (dp^2 each). The flow rate asked for goes through the part of the inlet's face whole
    spacings cover; runs made before that rule had a face of 28 spacings in 0.2 m at
    dp = 0.007 m, and 2 % less."""
    t_end = r.get("t_end", TIMES[r["kind"]][0])      # results saved before t_end was
    return r["ledger"]["made"] * r["dp"] ** 2 / t_end


def weir_row(r):
    q = delivered(r)
    h = r["levels"]["pool"] - WEIR_P
    return {"Q [l/s/m]": q * 1e3, "h Rehbock [mm]": rehbock_head(q) * 1e3, "h SPH [mm]": h * 1e3,
            "head error": h / rehbock_head(q) - 1, "Q error": rehbock_q(h) / q - 1,
            "drift [mm]": r["drift"]["pool"] * 1e3}


def orifice_row(r):
    q = delivered(r)
    dh = r["levels"]["upstream"] - r["levels"]["downstream"]
    cd = q / (ORIFICE_A * math.sqrt(2 * G * max(dh, 1e-12)))
    return {"Q [l/s/m]": q * 1e3, "dH theory [mm]": orifice_dh(q) * 1e3, "dH SPH [mm]": dh * 1e3,
            "Cd SPH": cd, "Cd error": cd / 0.6 - 1,
            "drift [mm]": (r["drift"]["upstream"] - r["drift"]["downstream"]) * 1e3}


def print_table(results):
    for kind, row_of in (("channel", channel_row), ("weir", weir_row),
                         ("orifice", orifice_row)):
        rows = [r for r in results if r["kind"] == kind]
        if not rows:
            continue
        print(f"\n{kind}")
        for r in sorted(rows, key=lambda r: (r["method"], -r["dp"], r["target"])):
            if r["verdict"] != "completed":
                print(f"  {r['method']} dp {r['dp']}: {r['verdict']}: {r['message']}")
                continue
            cells = "  ".join(f"{k} {v:+.3f}" if "error" in k else f"{k} {v:.4g}"
                              for k, v in row_of(r).items())
            print(f"  {r['method']:4s} dp {r['dp']:<6g} {cells}  run {r['run_time_s']:.0f} s "
                  f"({r['particles']:,} particles)")


def _style(r) -> dict:
    """One colour per method; squares at the presets' dp (0.01 m) and coarser, dots finer."""
    return {"color": "C0" if r["method"] == "dbc" else "C3", "linestyle": "none",
            "marker": "s" if r["dp"] >= 0.01 else "o", "label": f"{r['method']} dp {r['dp']:g}"}


def _plot_channel(ax, rows):
    for r in rows:
        t, v = (np.asarray(x, float) for x in r["series"]["h50"])
        ax.plot(t, v * 1e3, color=_style(r)["color"], lw=0.8,
                ls="-" if r["dp"] >= 0.01 else "--", label=_style(r)["label"])
    ax.axhline(CHANNEL_LEVEL * 1e3, color="k", lw=0.8, label="outlet's level")
    t_end = max(r["series"]["h50"][0][-1] for r in rows)
    ax.axvspan(t_end - rows[0]["average"], t_end, color="0.9", label="averaging window")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("level at mid-channel [mm]")


def _plot_law(ax, rows, law, span, label, measured, ylabel, band):
    """A discharge law ``law(x)`` over ``span`` of x with the target's band of ``band`` in Q,
    and each run's measured x at the discharge it delivered."""
    xs = np.linspace(*span, 50)
    q = np.array([law(x) for x in xs]) * 1e3
    ax.fill_betweenx(xs * 1e3, q * (1 - band), q * (1 + band), color="0.9",
                     label=f"Q within {band:.0%}")
    ax.plot(q, xs * 1e3, "k-", label=label)
    for r in rows:
        ax.plot(delivered(r) * 1e3, measured(r) * 1e3, **_style(r))
    ax.set_xlabel("discharge Q [l/s per metre]")
    ax.set_ylabel(ylabel)


def _plot_weir(ax, rows):
    _plot_law(ax, rows, rehbock_q, (0.05, 0.15), "Rehbock",
              lambda r: r["levels"]["pool"] - WEIR_P, "head over the crest h [mm]", 0.10)


def _plot_orifice(ax, rows):
    _plot_law(ax, rows, orifice_q, (0.04, 0.14), "Cd = 0.6",
              lambda r: r["levels"]["upstream"] - r["levels"]["downstream"],
              "head difference dH [mm]", 0.15)


def plot(results, folder: Path):
    """One PNG per case: ``open_channel_2d.png``, ``weir_2d.png``, ``orifice_2d.png``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    for kind, draw, name in (("channel", _plot_channel, "open_channel_2d"),
                             ("weir", _plot_weir, "weir_2d"),
                             ("orifice", _plot_orifice, "orifice_2d")):
        rows = [r for r in results if r["kind"] == kind and r["verdict"] == "completed"]
        if not rows:
            continue
        fig, ax = plt.subplots(figsize=(6, 4))
        draw(ax, rows)
        handles, labels = ax.get_legend_handles_labels()
        seen = dict(zip(labels, handles))
        ax.legend(seen.values(), seen.keys(), fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(folder / f"{name}.png", dpi=120)
        plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="channel,weir,orifice")
    ap.add_argument("--dp", default="0.01")
    ap.add_argument("--methods", default="dbc,mdbc")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--t-end", type=float, help="end time [s]; default 14 for the channel, "
                                                "4 for the others")
    ap.add_argument("--average", type=float, help="averaging window [s] at the end; default "
                                                  "6 for the channel, 2.5 for the others")
    ap.add_argument("--middle-only", action="store_true",
                    help="only the middle discharge of each case (for a finer dp)")
    ap.add_argument("--out", default="runs/hydraulics")
    ap.add_argument("--plot", metavar="FOLDER")
    ap.add_argument("--tabulate", nargs="+", metavar="RESULTS_JSON",
                    help="tabulate (and plot) earlier results instead of running")
    ap.add_argument("--extend", nargs="+", metavar="RESULTS_JSON",
                    help="continue the weir and orifice runs of these results from their "
                         "checkpoints to --t-end (results to OUT/results.json)")
    args = ap.parse_args(argv)
    if args.tabulate:
        results = [r for f in args.tabulate for r in json.loads(Path(f).read_text())]
    elif args.extend:
        results = extend_all(args)
    else:
        results = run_all(args)
    print_table(results)
    if args.plot:
        plot(results, Path(args.plot))


def extend_all(args) -> list[dict]:
    targets = _targets(args)
    saved = [r for f in args.extend for r in json.loads(Path(f).read_text())
             if r["kind"] != "channel" and r["verdict"] == "completed"
             and r["method"] in args.methods.split(",") and r["target"] in targets[r["kind"]]]
    jobs = [(r, args.t_end or TIMES[r["kind"]][0], args.average or TIMES[r["kind"]][1])
            for r in saved]
    return _pool(extend_one, jobs, args)


def _pool(fn, jobs, args) -> list[dict]:
    """``fn`` over ``jobs`` in ``--jobs`` processes, each result saved as it comes."""
    saved = Path(args.out) / "results.json"
    saved.parent.mkdir(parents=True, exist_ok=True)
    results = []
    with ProcessPoolExecutor(args.jobs) as pool:
        for done in as_completed([pool.submit(fn, job) for job in jobs]):
            results.append(done.result())
            saved.write_text(json.dumps(results, indent=2))
    return results


def _targets(args) -> dict:
    targets = {"channel": CHANNEL_U, "weir": WEIR_HEADS, "orifice": ORIFICE_DH}
    if args.middle_only:
        targets = {k: v[len(v) // 2:len(v) // 2 + 1] for k, v in targets.items()}
    return targets


def run_all(args) -> list[dict]:
    targets = _targets(args)
    jobs = [(kind, target, float(dp), method, args.t_end or TIMES[kind][0],
             args.average or TIMES[kind][1], args.out)
            for kind in args.cases.split(",") for dp in args.dp.split(",")
            for method in args.methods.split(",") for target in targets[kind]]
    # Largest first, so the pool's last job is a short one.
    jobs.sort(key=lambda j: j[2])
    return _pool(run_one, jobs, args)


if __name__ == "__main__":
    main()
