"""mDBC against DBC: run time per step over a whole SPHERIC 2 run, on the same threads.

    python bench/mdbc_cost.py [--dp 0.04] [--h-over-dp 1.3] [--end 6] [--threads 1,2]
        [--slice 0.25]

For each thread count it builds the preset (no probes, no output: the step alone) once with DBC
and once with mDBC, and advances the two in turn, ``--slice`` seconds of simulated time each,
to ``--end``, so that both see the machine in the same state. It prints, per slice and for the
whole run, the steps and the wall time of each and the mDBC/DBC ratio of the time per step (the
two take different steps: mDBC's walls give other accelerations). Run it on an idle machine; it
prints the load average first.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numba  # noqa: E402

from bench._common import load_average, make, preset_case  # noqa: E402


class Runner:
    """One backend advanced slice by slice, with its steps and wall time counted."""

    def __init__(self, boundary, dp, h_over_dp):
        case = preset_case("spheric_test2_dam_break_3d", probes=[],
                           resolution={"dp": dp, "h_over_dp": h_over_dp},
                           physics={"boundary": boundary})
        self.b = make(case)
        self.t, self.dt_next, self.steps, self.wall = 0.0, math.inf, 0, 0.0

    def warm_up(self):
        """One step, which compiles the kernels (the runner is then thrown away)."""
        self.b.step(math.inf, 0.0, 0.0)

    def advance(self, until):
        steps, t0 = 0, time.perf_counter()
        while self.t < until:
            out = self.b.step(self.dt_next, 0.0, self.t)
            if out.refused:
                raise RuntimeError(f"step refused at t = {self.t:.4f} s")
            self.t, self.dt_next, steps = self.t + out.dt, out.dt_next, steps + 1
        wall = time.perf_counter() - t0
        self.steps, self.wall = self.steps + steps, self.wall + wall
        return steps, wall


def ratio(m_steps, m_wall, d_steps, d_wall):
    return (m_wall / m_steps) / (d_wall / d_steps)


def run(threads, args):
    numba.set_num_threads(threads)
    for boundary in ("dbc", "mdbc"):      # compile both before anything is timed
        Runner(boundary, args.dp, args.h_over_dp).warm_up()
    dbc, mdbc = (Runner(b, args.dp, args.h_over_dp) for b in ("dbc", "mdbc"))
    print(f"\n{threads} thread(s): {dbc.b.nb:,} wall and {dbc.b.nf:,} fluid particles")
    print("| t [s] | DBC steps | DBC [s] | mDBC steps | mDBC [s] | mDBC/DBC per step |")
    print("|---|---|---|---|---|---|")
    until = 0.0
    while until < args.end - 1e-9:
        until = min(until + args.slice, args.end)
        ds, dw = dbc.advance(until)
        ms, mw = mdbc.advance(until)
        print(f"| {until:.2f} | {ds} | {dw:.1f} | {ms} | {mw:.1f} | "
              f"{ratio(ms, mw, ds, dw):.3f} |", flush=True)
    print(f"| whole run | {dbc.steps} | {dbc.wall:.1f} | {mdbc.steps} | {mdbc.wall:.1f} | "
          f"**{ratio(mdbc.steps, mdbc.wall, dbc.steps, dbc.wall):.3f}** |", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=float, default=0.04)
    ap.add_argument("--h-over-dp", type=float, default=1.3)
    ap.add_argument("--end", type=float, default=6.0)
    ap.add_argument("--slice", type=float, default=0.25)
    ap.add_argument("--threads", default="1,2")
    args = ap.parse_args()
    print(f"load average {load_average():.2f}; SPHERIC 2, dp = {args.dp} m, "
          f"h/dp = {args.h_over_dp}, to t = {args.end} s")
    for threads in (int(x) for x in args.threads.split(",")):
        run(threads, args)


if __name__ == "__main__":
    main()
