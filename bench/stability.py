"""The stability suite: stiff and extreme cases, each run to its end time (or its divergence).

    .venv/bin/python bench/stability.py [--backend cpu|cuda] [--threads 2] [--only 1,5]
                                        [--max-steps N] [--docs docs]

Cases are the files in ``bench/stability/`` (case 4, the 200 s still water, runs in float64 and
in float32). For each it prints the verdict, time reached, steps, min/max dt, excluded
particles, max |v| and max |rho - rho0| / rho0 of the fluid over all frames, the wall probe's
pressure noise (standard deviation over the last second), the largest rise of the energy guard
(fraction of its scale; the limit is 0.05), and the wall time. With ``--docs``
the table goes to ``DOCS/stability_table.md`` (``docs/stability.md`` explains each case).
Also measured: the cost of the energy guard, the one guard that is not part of the kernels'
own per-particle checks (particle-steps per second with it every 20 steps and with it off).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from engine.case import apply_overrides, case_from_dict, load_case  # noqa: E402
from engine.geometry import FLUID  # noqa: E402
from engine.io_hdf5 import read_probes  # noqa: E402
from engine.run import Simulation  # noqa: E402

CASES = ROOT / "bench" / "stability"
HEADER = ["case", "verdict", "t reached [s]", "steps", "dt min [s]", "dt max [s]", "excluded",
          "max abs(v) [m/s]", "max abs(rho/rho0 - 1)", "wall p noise [Pa]", "energy rise",
          "wall time [s]"]


def suite(only=None):
    """(label, case) for every suite entry, in order."""
    out = []
    for path in sorted(CASES.glob("*.yaml")):
        number = int(path.name[:2])
        if only and number not in only:
            continue
        case = load_case(path)
        if case.name == "long_still_water":
            for precision in ("float64", "float32"):
                out.append((f"{number} {case.name} {precision}", case_from_dict(apply_overrides(
                    case.model_dump(), {"physics": {"precision": precision}}))))
        else:
            out.append((f"{number} {case.name}", case))
    return out


def frame_extremes(result: Path, rho0: float) -> tuple[float, float]:
    vmax = dmax = 0.0
    with h5py.File(result) as f:
        for name in f["frames"]:
            g = f["frames"][name]
            fluid = g["kind"][...] == FLUID
            if "velocity" in g:
                vmax = max(vmax, float(np.linalg.norm(g["velocity"][...][fluid], axis=1).max()))
            if "density" in g:
                dmax = max(dmax, float(np.abs(g["density"][...][fluid] / rho0 - 1).max()))
    return vmax, dmax


def wall_noise(result: Path) -> float:
    wall = read_probes(result)["wall"]
    t, p = wall["time"], wall["value"]
    last = t >= t[-1] - 1.0 if len(t) else t
    return float(np.std(p[last])) if np.count_nonzero(last) > 1 else float("nan")


def run_case(label, case, folder, backend, threads, max_steps):
    sim = Simulation(case, folder, backend, threads=threads)
    t0 = time.perf_counter()
    r = sim.run(max_steps=max_steps)
    wall = time.perf_counter() - t0
    vmax, dmax = frame_extremes(folder / "result.h5", case.fluid.rho0)
    return {"case": label, "verdict": r.verdict, "t reached [s]": r.t_reached,
            "steps": r.steps, "dt min [s]": r.dt_min, "dt max [s]": r.dt_max,
            "excluded": r.n_excluded, "max abs(v) [m/s]": vmax,
            "max abs(rho/rho0 - 1)": dmax, "wall p noise [Pa]": wall_noise(folder / "result.h5"),
            "energy rise": r.energy_growth_max, "wall time [s]": wall, "message": r.message}


def fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    return "-" if v is None else str(v)


def guard_cost(threads) -> str:
    """Particle-steps per second of one case with the energy guard every 20 steps and off."""
    case = load_case(CASES / "03_violent_impact.yaml")
    rates = {}
    for every in (20, 0, 20, 0):
        c = case_from_dict(apply_overrides(case.model_dump(), {
            "guards": {"energy_check_every": every}, "time": {"end": 0.3}}))
        with tempfile.TemporaryDirectory() as d:
            r = Simulation(c, d, threads=threads).run()
        rates.setdefault(every, []).append(r.particle_steps_per_s)
    on, off = max(rates[20]), max(rates[0])
    return (f"energy guard cost (violent_impact, 0.3 s, best of 2): {on:,.0f} particle-steps/s "
            f"with it every 20 steps, {off:,.0f} without ({100 * (1 - on / off):+.1f} %)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", default="cpu")
    ap.add_argument("--threads", type=int)
    ap.add_argument("--only", help="comma-separated case numbers")
    ap.add_argument("--max-steps", type=int)
    ap.add_argument("--docs", type=Path)
    ap.add_argument("--no-guard-cost", action="store_true")
    args = ap.parse_args()
    only = {int(x) for x in args.only.split(",")} if args.only else None
    rows = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for k, (label, case) in enumerate(suite(only)):
            row = run_case(label, case, Path(tmp) / str(k), args.backend, args.threads,
                           args.max_steps)
            rows.append(row)
            print(" | ".join(f"{h}: {fmt(row[h])}" for h in HEADER), flush=True)
            if row["message"]:
                print(f"    {row['message']}", flush=True)
    total = time.perf_counter() - t0
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    lines += ["| " + " | ".join(fmt(r[h]) for h in HEADER) + " |" for r in rows]
    lines += ["", f"backend {args.backend}, {args.threads or 'all'} threads, suite wall time "
                  f"{total:.0f} s"]
    lines += [f"- {r['case']}: {r['message']}" for r in rows if r["message"]]
    if not args.no_guard_cost:
        lines.append(guard_cost(args.threads))
    print("\n".join(lines))
    if args.docs:
        args.docs.mkdir(parents=True, exist_ok=True)
        (args.docs / "stability_table.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
