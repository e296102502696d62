"""CPU throughput: particle-steps per second, microseconds per particle-step, pair interactions.

    python bench/throughput.py [--quick] [--threads 1,2] [--repeats 3]
        [--sections dbc,mdbc,rolling,open]

Each figure is the median of ``--repeats`` timed runs of a fixed number of symplectic steps (two
force evaluations each) after the kernels are compiled and warmed up; probes and output are not
included. Full physics: Wendland, Tait, artificial viscosity, Fourtakas density diffusion, DBC
(and mDBC for the mDBC/DBC ratio). ``rolling``: the SPHERIC 10 tank at dp = 0.004 m rolling with
its measured angle against the same tank held fixed, DBC and mDBC, time per step of each, the
rolling and fixed runs alternating so that a drift of the machine reaches both. ``open``: the
``open_channel_2d`` preset at dp = 0.0025 m (about 20,000 particles) with its inlet, outlet and
Fick shifting, and without shifting, against the same channel closed by walls at both ends
without shifting, time per step (the median of 5 x ``--repeats`` alternating runs of 60 steps),
with each step phase's time. Run it on an idle machine: it prints the load average first.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numba  # noqa: E402

from bench._common import load_average, make, pair_count, time_steps  # noqa: E402
from bench.spheric10_sloshing import sloshing_case  # noqa: E402
from engine.case import apply_overrides, case_from_dict  # noqa: E402
from engine.presets import preset_dict  # noqa: E402

# DualSPHysics 5.0 CPU, one thread, on a machine of this kind (DBC, symplectic, Wendland).
DUALSPHYSICS = {"wedge 2D dp=0.02": 432_000, "SPHERIC 2 3D dp=0.04 h/dp=2": 176_000}


def case(preset, dp, h_over_dp, boundary="dbc"):
    data = apply_overrides(preset_dict(preset), {
        "resolution": {"dp": dp, "h_over_dp": h_over_dp},
        "physics": {"boundary": boundary}})
    return case_from_dict(data)


def cases(quick: bool):
    wedge, spheric = "still_water_wedge", "spheric_test2_dam_break_3d"
    main = [("wedge 2D dp=0.02", case(wedge, 0.02, 2.0), 400),
            ("wedge 2D dp=0.005", case(wedge, 0.005, 2.0), 30),
            ("SPHERIC 2 3D dp=0.04 h/dp=2", case(spheric, 0.04, 2.0), 20),
            ("SPHERIC 2 3D dp=0.02 h/dp=1.3", case(spheric, 0.02, 1.3), 8)]
    series = [(f"size series 3D dp={dp}", case(spheric, dp, 1.3), steps)
              for dp, steps in ((0.05, 60), (0.03, 20), (0.02, 8), (0.014, 3), (0.011, 2))]
    if quick:
        return main[:1] + main[2:3], series[:2]
    return main, series


def rolling_cost(threads, repeats, steps=150):
    """Rolling / fixed time per step of the SPHERIC 10 tank, per method and thread count."""
    print("\nMoving walls: SPHERIC 10 tank at dp = 0.004 m, rolling against held fixed\n"
          "| method | threads | particles | rolling ms/step | fixed ms/step | ratio |\n"
          "|---|---|---|---|---|---|")
    for boundary in ("dbc", "mdbc"):
        for t in threads:
            runs = {fixed: make(sloshing_case(boundary, 0.004, fixed), threads=t)
                    for fixed in (False, True)}
            clocks = {fixed: (math.inf, 0.0) for fixed in runs}      # (dt_next, t) of each
            walls = {False: [], True: []}
            for k in range(repeats + 1):       # the first round compiles and warms up
                for fixed, b in runs.items():
                    dt_next, now = clocks[fixed]
                    t0 = time.perf_counter()
                    for _ in range(steps):
                        out = b.step(dt_next, 0.0, now)
                        dt_next, now = out.dt_next, now + out.dt
                    if k:
                        walls[fixed].append(time.perf_counter() - t0)
                    clocks[fixed] = dt_next, now
            ms = {k: 1e3 * statistics.median(v) / steps for k, v in walls.items()}
            n = runs[False].nb + runs[False].nfa
            print(f"| {boundary} | {t} | {n:,} | {ms[False]:.3f} | {ms[True]:.3f} | "
                  f"{ms[False] / ms[True]:.3f} |", flush=True)


def channel(open_ends: bool, shifting: bool = True, dp=0.0025):
    """The open channel preset at ``dp``: with its zones (and Fick shifting unless not
    ``shifting``), or closed by walls at both ends (where the buffers were) without shifting."""
    data = preset_dict("open_channel_2d")
    over = {"resolution": {"dp": dp}}
    if open_ends:
        over["physics"] = {"shifting": {"scheme": "fick" if shifting else "none"}}
    else:
        bed = data["geometry"]["solids"][0]
        ends = [{"type": "box", "name": name, "min": [x, -0.04], "max": [x + 0.04, 0.2]}
                for name, x in (("start", -0.04), ("end", 1.0))]
        over["open_boundaries"] = None
        over["geometry"] = {"solids": [bed] + ends}
    return case_from_dict(apply_overrides(data, over))


# A step's phases (``Backend.step``), timed one by one for the open channel's breakdown.
PHASES = ("sort_fluid", "fill_buffers", "compute_forces", "predict", "correct", "pass_zones")


def timed_phases(b) -> dict:
    """Wraps ``b``'s step phases so that each adds its wall time to the dict returned."""
    spent = dict.fromkeys(PHASES, 0.0)
    for name in PHASES:
        def timed(*args, _method=getattr(b, name), _name=name, **kwargs):
            t0 = time.perf_counter()
            out = _method(*args, **kwargs)
            spent[_name] += time.perf_counter() - t0
            return out
        setattr(b, name, timed)
    return spent


def open_cost(threads, repeats, steps=60):
    """Open channel (inlet, outlet, shifting; and without shifting) / closed channel time per
    step, with where each one's step goes. The three alternate in short runs (5 per repeat),
    so that the shared machine's drift, which lasts seconds, reaches all three alike."""
    repeats *= 5
    variants = {"open": (True, True), "open, no shifting": (True, False),
                "closed": (False, False)}
    print("\nOpen boundaries: open_channel_2d at dp = 0.0025 m, inlet + outlet + Fick shifting "
          "against closed ends without shifting; ms/step median (least) of the runs\n"
          "| threads | channel | particles | ms/step | per step vs closed | "
          + " | ".join(PHASES) + " |\n|---|---|---|---|---|" + "---|" * len(PHASES))
    for t in threads:
        runs = {name: make(channel(*v), threads=t) for name, v in variants.items()}
        dt_next = {name: math.inf for name in runs}
        walls = {name: [] for name in runs}
        for k in range(repeats + 1):       # the first round compiles and warms up
            if k == 1:
                spent = {name: timed_phases(b) for name, b in runs.items()}
            for name, b in runs.items():
                t0 = time.perf_counter()
                for _ in range(steps):
                    dt_next[name] = b.step(dt_next[name], 0.0).dt_next
                if k:
                    walls[name].append(time.perf_counter() - t0)
        ms = {name: 1e3 * statistics.median(v) / steps for name, v in walls.items()}
        least = {name: 1e3 * min(v) / steps for name, v in walls.items()}
        for name, b in runs.items():
            phases = " | ".join(f"{1e3 * spent[name][p] / (steps * repeats):.2f}"
                                for p in PHASES)
            print(f"| {t} | {name} | {b.nb + b.nfa:,} | {ms[name]:.2f} ({least[name]:.2f}) | "
                  f"{ms[name] / ms['closed']:.3f} ({least[name] / least['closed']:.3f}) | "
                  f"{phases} |", flush=True)


def array_bytes(b) -> int:
    import numpy as np
    return sum(v.nbytes for v in vars(b).values() if isinstance(v, np.ndarray))


def measure(label, c, steps, threads, repeats):
    b = make(c, threads=threads)
    wall, _ = time_steps(b, steps, repeats=repeats)
    n = b.nb + b.nfa
    pairs = pair_count(b)
    rate = steps * n / wall
    return {"case": label, "n": n, "nf": b.nfa, "threads": numba.get_num_threads(),
            "rate": rate, "us": 1e6 / rate, "pairs": 2 * pairs * steps / wall,
            "bytes": array_bytes(b) / n, "wall": wall, "steps": steps}


def row(r, ref=None):
    vs = f"{r['rate'] / ref:.2f}x" if ref else ""
    return (f"| {r['case']} | {r['n']:,} | {r['nf']:,} | {r['threads']} | {r['rate']:,.0f} | "
            f"{r['us']:.2f} | {r['pairs']:.3g} | {r['bytes']:.0f} | {vs} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two cases and a short series")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sections", default="dbc,mdbc,rolling")
    args = ap.parse_args()
    threads = [int(t) for t in args.threads.split(",")]
    sections = args.sections.split(",")
    print(f"load average before: {load_average():.2f}; cores: {os.cpu_count()}; "
          f"figures are medians of {args.repeats} runs")
    if "dbc" in sections:
        dbc_and_mdbc(threads, args.repeats, args.quick, "mdbc" in sections)
    if "rolling" in sections:
        rolling_cost(threads, args.repeats)
    if "open" in sections:
        open_cost(threads, args.repeats)
    print(f"\nload average after: {load_average():.2f}")


def dbc_and_mdbc(threads, repeats, quick, with_mdbc):
    main_cases, series = cases(quick)
    head = ("| case | particles | fluid | threads | particle-steps/s | us/particle-step | "
            "pair interactions/s | array bytes/particle | vs DualSPHysics (1 thread) |\n"
            "|---|---|---|---|---|---|---|---|---|")
    print("\nDBC, full physics\n" + head)
    results = {}
    for label, c, steps in main_cases + series:
        for t in threads:
            r = measure(label, c, steps, t, repeats)
            results[(label, t)] = r
            print(row(r, DUALSPHYSICS.get(label)), flush=True)
    if not with_mdbc:
        return
    print("\nmDBC / DBC run time per step (same case, same threads)")
    for label, c, steps in main_cases:
        for t in threads:
            mdbc = measure(label, c.model_copy(update={
                "physics": c.physics.model_copy(update={"boundary": "mdbc"})}), steps, t,
                repeats)
            ratio = results[(label, t)]["rate"] / mdbc["rate"]
            print(f"| {label} | {t} thread(s) | mDBC {mdbc['rate']:,.0f} particle-steps/s | "
                  f"mDBC/DBC time ratio {ratio:.2f} |", flush=True)


if __name__ == "__main__":
    main()
