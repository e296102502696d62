"""The ``sph`` command line: run, check, presets, preset (and ``serve`` from the service)."""

from __future__ import annotations

import argparse
import signal
import sys
from importlib.metadata import entry_points
from pathlib import Path

from engine.case import CaseError, load_case, case_from_dict
from engine.presets import preset_dict, preset_names, preset_text


def _load(spec: str):
    """A case from a file path, or from a preset name."""
    path = Path(spec)
    if path.exists():
        return load_case(path)
    if spec in preset_names():
        return case_from_dict(preset_dict(spec))
    raise CaseError([{"field": "case", "message": f"no file {spec!r} and no preset of that name "
                                                  f"(presets: {', '.join(preset_names())})"}])


def _memory_estimate(case, counts) -> int:
    """Bytes the CPU backend allocates for the particle arrays (about)."""
    from engine.neighbours import make_grid
    dim = case.dimension
    f = 4 if case.physics.precision == "float32" else 8
    free = counts.get("buffer", 0) + counts.get("headroom", 0)
    n, nf = counts["total"] + counts.get("headroom", 0), counts["fluid"] + free
    per_all = 8 * dim + f * dim + 3 * f + 8 + 8 + 8     # pos, vel, rho/press/drho, rho_n, ids, keys
    per_fluid = 8 * dim + 2 * f * dim + f + 1 + 8        # pos_n, vel_n/acc, vrate, status, order
    mdbc = 8 * dim * (n - nf) if case.physics.boundary == "mdbc" else 0
    grid = make_grid(*case.domain_bounds(), case.h, dim)
    return n * per_all + nf * per_fluid + mdbc + 2 * 8 * (grid.ncells + 2)


def cmd_check(args) -> int:
    from engine.geometry import build_particles
    case = _load(args.case)
    p = build_particles(case, args.max_particles)
    mem = _memory_estimate(case, p.counts)
    print(f"case {case.name!r}: {case.dimension}D, dp = {case.dp} m, h = {case.h:.4g} m, "
          f"c0 = {case.c0:.4g} m/s, boundary {case.physics.boundary}")
    buffer = f"{p.counts['buffer']:,} buffer, " if p.counts["buffer"] else ""
    print(f"particles: {p.counts['total']:,} ({p.counts['fluid']:,} fluid, {buffer}"
          f"{p.counts['boundary']:,} boundary in {case.boundary_layers} layers)")
    for i, n in enumerate(p.counts["fluid_regions"]):
        print(f"  fluid region {i}: {n:,}")
    for i, n in enumerate(p.counts["solids"]):
        s = case.geometry.solids[i]
        print(f"  solid {i} ({s.type} {s.name!r}): {n:,}")
    if case.open_boundaries is not None:
        zones = ", ".join(f"{z.type} {z.name!r}" for z in case.open_boundaries.zones)
        print(f"open boundaries ({zones}): {p.counts['buffer']:,} buffer particles; "
              f"{p.counts['headroom']:,} free slots for the inflow (headroom)")
    print(f"memory estimate: {mem / 2**20:.1f} MiB")
    from engine.guards import case_warnings
    for warning in case_warnings(case):
        print(f"warning: {warning}")
    if args.preview:
        try:
            from engine.preview import write_preview
        except ImportError as exc:
            print(f"error: --preview needs matplotlib ({exc})", file=sys.stderr)
            return 2
        print(f"preview: {write_preview(case, p, args.preview)}")
    return 0


def cmd_run(args) -> int:
    from tqdm import tqdm
    from engine.run import Callbacks, Simulation
    if args.resume:
        sim = Simulation.resume(args.resume, args.backend, threads=args.threads,
                                checkpoint_every=args.checkpoint_every,
                                max_particles=args.max_particles)
        t_end = args.t_end
    else:
        if not args.case or not args.out:
            print("error: sph run needs CASE and --out DIR (or --resume DIR)", file=sys.stderr)
            return 2
        case = _load(args.case)
        sim = Simulation(case, args.out, args.backend, threads=args.threads,
                         checkpoint_every=args.checkpoint_every,
                         max_particles=args.max_particles)
        t_end = args.t_end
    stop = {"now": False}

    def on_signal(signum, frame):
        stop["now"] = True
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    end = t_end if t_end is not None else sim.case.time.end
    bar = tqdm(total=end, unit="s", unit_scale=False, bar_format=(
        "{l_bar}{bar}| {n:.4g}/{total:.4g} s {postfix}"), disable=args.quiet)

    def on_progress(p):
        bar.n = min(p.time, end)
        eta = f"{p.eta_s:.0f}s" if p.eta_s is not None else "?"
        bar.set_postfix_str(f"step {p.step}, {p.particles:,} particles, ETA {eta}")
        bar.refresh()

    sim.cb = Callbacks(on_progress=on_progress, should_stop=lambda: stop["now"])
    report = sim.run(t_end, max_steps=args.max_steps)
    bar.n = min(report.t_reached, end)
    bar.close()
    print(f"{report.verdict}: {report.steps} steps to t = {report.t_reached:.4g} s in "
          f"{report.wall_time_s:.1f} s ({report.particle_steps_per_s:,.0f} particle-steps/s, "
          f"compile {report.compile_time_s:.1f} s), {report.n_excluded} excluded")
    if report.message:
        print(report.message)
    for warning in report.warnings:
        print(f"warning: {warning}")
    print(f"results in {sim.out}")
    return 0 if report.verdict == "completed" else 1


def cmd_compare(args) -> int:
    from engine.comparison import compare_with_reference, plot_comparison, print_comparison
    from engine.refdata import REFERENCES
    if args.reference not in REFERENCES:
        print(f"error: no reference {args.reference!r} (references: {', '.join(REFERENCES)})",
              file=sys.stderr)
        return 2
    probes = [args.probe] if args.probe else list(REFERENCES[args.reference].series)
    try:
        results = [compare_with_reference(args.result, args.reference, p, args.window,
                                          args.separation, args.span) for p in probes]
    except (KeyError, ValueError) as exc:
        print(f"error: {exc.args[0]}", file=sys.stderr)
        return 2
    for c in results:
        print_comparison(c)
        out = Path(args.result) / f"compare_{args.reference}_{c['probe']}.png"
        plot_comparison(c, out, label=Path(args.result).name)
        print(f"  plot: {out}")
    return 0


def cmd_presets(args) -> int:
    for name in preset_names():
        desc = preset_dict(name).get("description", "").strip().split(". ")[0]
        print(f"{name:28s} {desc}")
    return 0


def cmd_preset(args) -> int:
    sys.stdout.write(preset_text(args.name))
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="sph", description="Weakly-compressible SPH with mDBC walls")
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a case (a YAML/JSON file or a preset name)")
    r.add_argument("case", nargs="?")
    r.add_argument("--out", help="output folder")
    r.add_argument("--backend", default="cpu", choices=["cpu", "cuda", "auto"])
    r.add_argument("--t-end", type=float, help="override the end time [s]")
    r.add_argument("--threads", type=int, help="CPU threads (default: all cores)")
    r.add_argument("--checkpoint-every", type=float, metavar="SECONDS",
                   help="keep the latest full state every SECONDS of wall time")
    r.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its checkpoint")
    r.add_argument("--max-particles", type=int, default=50_000_000)
    r.add_argument("--max-steps", type=int, help="stop after this many steps")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_run)
    c = sub.add_parser("check", help="validate a case; print particle counts and memory")
    c.add_argument("case")
    c.add_argument("--max-particles", type=int, default=50_000_000)
    c.add_argument("--preview", metavar="PNG", help="also draw the particles (boundary coloured "
                                                    "by layer, fluid, mDBC normals) into PNG")
    c.set_defaults(func=cmd_check)
    k = sub.add_parser("compare", help="a run's probes against a shipped reference: peaks, RMS, "
                                       "an overlay plot")
    k.add_argument("result", help="the run's output folder (holds result.h5)")
    k.add_argument("--reference", required=True, help="e.g. spheric_test10, spheric_test2")
    k.add_argument("--probe", help="one probe (default: every series of the reference)")
    k.add_argument("--window", type=float, default=0.005, help="moving mean [s] (0.005)")
    k.add_argument("--separation", type=float, default=0.5,
                   help="least time between two peaks [s] (0.5)")
    k.add_argument("--span", type=float, nargs=2, metavar=("T0", "T1"),
                   help="compare within [T0, T1] s (default: where both have data)")
    k.set_defaults(func=cmd_compare)
    sub.add_parser("presets", help="list the shipped cases").set_defaults(func=cmd_presets)
    p = sub.add_parser("preset", help="print a preset's YAML")
    p.add_argument("name", choices=preset_names())
    p.set_defaults(func=cmd_preset)
    for ep in entry_points(group="sph.commands"):
        ep.load()(sub)
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except CaseError as exc:
        print("the case is not valid:", file=sys.stderr)
        for e in exc.errors:
            print(f"  {e['field']}: {e['message']}", file=sys.stderr)
        return 2
    except FileNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
