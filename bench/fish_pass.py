"""The paper's fish pass (Sect. 4.4): water levels in the pools against Table 1, and the cost.

Runs ``fish_pass_pool_weir`` (weir only, Q5) or ``fish_pass_pool_weir_gates`` (gate only, Q2),
optionally at another flow rate of Table 1 with its levels, for ``--t-end`` seconds, then:

- turns the probes at the pool centres (heights in the channel frame, z normal to the bed) into
  Table 1's levels, from the base of weir 3 upwards in the laboratory frame, takes their 0.3 s
  moving mean and compares its last value with Table 1, and the drops from pool to pool;
- prints the time per step and the time the whole run (``--full`` seconds simulated, 30 by
  default) would take at that rate on this machine.

On a 2-core machine run it short, as a smoke test (``--t-end 0.02``); the full run is a GPU
job (the CUDA backend does not run open boundaries yet, so today a long CPU job).

    python bench/fish_pass.py [--variant weir|gate] [--flow Q5] [--dp 0.01] [--t-end 0.02]
        [--threads 2] [--out runs/fish_pass] [--full 30]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench._common import preset_case  # noqa: E402
from engine.presets import preset_dict  # noqa: E402
from engine.run import Simulation  # noqa: E402

SLOPE = math.radians(4.5)
CREST = 0.2             # weir crest above the bed in the presets [m]
POOL = 0.66             # pool length [m]
# Table 1: Q [l/s] and the levels Hin, H1, H2, H3 [mm] from the base of weir 3.
TABLE1 = {"Q1": (1.70, (3.9, -10.4, -24.9, -37.2)), "Q2": (2.45, (46.2, 15.9, -15.9, -44.9)),
          "Q3": (2.267, (169, 115, 63, 13)), "Q4": (1.963, (160, 109, 57, 7)),
          "Q5": (1.634, (154, 103, 51, 1))}
PRESET = {"weir": ("fish_pass_pool_weir", "Q5"), "gate": ("fish_pass_pool_weir_gates", "Q2")}
PROBES = ("inlet_pool", "pool_1", "pool_2", "pool_3")


def to_table_level(z: np.ndarray, x: float) -> np.ndarray:
    """A channel-frame height at distance ``x`` down the channel as Table 1's level [mm]: the
    laboratory height above the base of weir 3 (upstream face of wall 3, x = 3 L, z = CREST)."""
    return 1e3 * ((z - CREST) * math.cos(SLOPE) - (x - 3 * POOL) * math.sin(SLOPE))


def from_table_level(level_mm: float, x: float) -> float:
    return CREST + (1e-3 * level_mm + (x - 3 * POOL) * math.sin(SLOPE)) / math.cos(SLOPE)


def case_for(variant: str, flow: str, dp: float, t_end: float):
    name, _ = PRESET[variant]
    base = preset_dict(name)
    q, levels = TABLE1[flow]
    fluid = [dict(f) for f in base["geometry"]["fluid"]]
    for box, level in zip(fluid, levels):
        xc = 0.5 * (box["min"][0] + box["max"][0])
        box["max"] = [box["max"][0], box["max"][1], round(from_table_level(level, xc), 4)]
    zones = [dict(z, flow_rate=q) for z in base["open_boundaries"]["zones"]]
    return preset_case(name, resolution={"dp": dp}, time={"end": t_end},
                       geometry={"fluid": fluid, "solids": base["geometry"]["solids"]},
                       open_boundaries={"zones": zones})


def moving_mean(t, v, window=0.3):
    t, v = np.asarray(t), np.asarray(v, float)
    out = np.empty_like(v)
    for k in range(len(v)):
        sel = (t > t[k] - window) & (t <= t[k])
        out[k] = np.nanmean(v[sel])
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", choices=sorted(PRESET), default="weir")
    ap.add_argument("--flow", choices=sorted(TABLE1), help="default Q5 (weir), Q2 (gate)")
    ap.add_argument("--dp", type=float, default=0.01)
    ap.add_argument("--t-end", type=float, default=0.02)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--full", type=float, default=30.0)
    ap.add_argument("--out", default="runs/fish_pass")
    args = ap.parse_args(argv)
    flow = args.flow or PRESET[args.variant][1]
    case = case_for(args.variant, flow, args.dp, args.t_end)
    sim = Simulation(case, Path(args.out) / f"{args.variant}_{flow}_dp{args.dp:g}",
                     threads=args.threads)
    r = sim.run()
    per_step = r.run_time_s / max(r.steps - 1, 1)
    dt = r.t_reached / max(r.steps, 1)
    print(f"{PRESET[args.variant][0]} at {flow} ({TABLE1[flow][0]} l/s), dp = {args.dp} m: "
          f"{r.verdict} {r.message}")
    print(f"particles {r.n_fluid + r.n_boundary:,}; {r.steps} steps to t = {r.t_reached:.4g} s "
          f"in {r.wall_time_s:.0f} s (set-up {r.setup_time_s:.0f} s, compile "
          f"{r.compile_time_s:.0f} s); {per_step:.3f} s/step, mean dt {dt:.3g} s")
    print(f"the full {args.full:g} s would take {args.full / dt * per_step / 3600:.1f} h here "
          f"({r.device})")
    print(f"open boundaries: {r.open_boundaries}")
    print("| pool | Table 1 [mm] | SPH, 0.3 s moving mean [mm] | difference [mm] |")
    print("|---|---|---|---|")
    measured = []
    for name, level, box in zip(PROBES, TABLE1[flow][1], case.geometry.fluid):
        t, z, *_ = sim.series[name]
        xc = 0.5 * (box.min[0] + box.max[0])
        now = moving_mean(t, to_table_level(np.asarray(z, float), xc))[-1]
        measured.append(now)
        print(f"| {name} | {level:g} | {now:.1f} | {now - level:+.1f} |")
    table = TABLE1[flow][1]
    drops = [f"{a - b:.1f} (Table 1: {c - d:g})" for a, b, c, d in
             zip(measured, measured[1:], table, table[1:])]
    print("drops from pool to pool [mm]: " + "; ".join(drops))


if __name__ == "__main__":
    main()
