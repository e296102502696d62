"""GPU checks and figures, in one run on a machine with an NVIDIA GPU (bench/gpu_check.sh).

    python bench/gpu_benchmark.py --part headline --record R.json   # versions, then SPHERIC 2
    python bench/gpu_benchmark.py --part rest --record R.json --deadline-s 300
    NUMBA_ENABLE_CUDASIM=1 python bench/gpu_benchmark.py --tiny ...  # dry run at minute sizes

headline: the machine's numba, numba-cuda, numpy, CUDA driver and runtime versions, then
   SPHERIC test 2 at dp = 0.02 m, h/dp = 1.3 (about 170,000 particles, the paper's Sect. 4.3
   settings) for 6 s with mDBC: wall time, steps, particle-steps/s, compile time, GPU memory
   per particle; recorded for the rest's mDBC/DBC ratio.
rest, each part started only while the deadline leaves it time (a skipped part says so):
1. parity: the wedge (2D, mDBC, float64) 50 steps on the CPU and the GPU; the largest
   relative difference of positions, velocities and densities by particle id;
2. the same SPHERIC 2 run with DBC, and the mDBC/DBC run-time ratio;
3. a size series (about 0.1, 1, 4 and 16 million particles, a few steps each): microseconds
   per particle-step and GPU bytes per particle, float32;
4. float32 against float64 on the still-water wedge (dp = 0.02 m, 4 s): wall-pressure error and
   particle-steps/s;
5. the kernel cache: the headline's features run in this other process, whose first step
   should take a fraction of the headline's (kernels loaded, not compiled).
Every line is flushed as it is printed, so a run stopped at its time limit keeps what it found.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numba  # noqa: E402

from bench._common import make, time_steps  # noqa: E402
from engine.case import apply_overrides, case_from_dict  # noqa: E402
from engine.presets import preset_dict  # noqa: E402
from engine.run import Callbacks, Simulation  # noqa: E402
from engine.still_water import still_water_metrics  # noqa: E402

WEDGE, SPHERIC = "still_water_wedge", "spheric_test2_dam_break_3d"


def case(preset, dp, h_over_dp, boundary="mdbc", precision="float64", **time):
    return case_from_dict(apply_overrides(preset_dict(preset), {
        "resolution": {"dp": dp, "h_over_dp": h_over_dp}, "output": {"vtk": False},
        "physics": {"boundary": boundary, "precision": precision},
        **({"time": time} if time else {})}))


def gpu_bytes_used() -> int:
    from numba import cuda
    if numba.config.ENABLE_CUDASIM:
        return 0
    free, total = cuda.current_context().get_memory_info()
    return total - free


def by_id(b):
    a = b.host_arrays()
    order = np.argsort(a["id"])
    return {k: np.asarray(v, np.float64)[order] for k, v in a.items() if k != "id"}


def parity(c, steps):
    cpu, gpu = make(c, "cpu"), make(c, "cuda")
    dt_c = dt_g = math.inf
    for _ in range(steps):
        oc, og = cpu.step(dt_c, 0.0), gpu.step(dt_g, 0.0)
        dt_c, dt_g = oc.dt_next, og.dt_next
    a, b = by_id(cpu), by_id(gpu)
    rel = {k: float(np.abs(a[k] - b[k]).max() / max(np.abs(a[k]).max(), 1e-30))
           for k in ("position", "velocity", "density")}
    print(f"1. parity, {c.name} {cpu.nb + cpu.nfa:,} particles, {steps} steps, float64: max "
          f"relative difference position {rel['position']:.2e}, velocity "
          f"{rel['velocity']:.2e}, density {rel['density']:.2e}", flush=True)


def timed_run(c, label):
    peak = [gpu_bytes_used()]
    cb = Callbacks(on_progress=lambda p: peak.append(gpu_bytes_used()), progress_every_s=2.0)
    with tempfile.TemporaryDirectory() as d:
        r = Simulation(c, d, "cuda", callbacks=cb).run()
    n = r.n_fluid + r.n_boundary
    print(f"   {label}: {r.verdict}, wall {r.wall_time_s:.1f} s (compile {r.compile_time_s:.1f} s,"
          f" run {r.run_time_s:.1f} s), {r.steps:,} steps, {r.particle_steps_per_s:,.0f} "
          f"particle-steps/s, GPU memory {max(peak) / n:.0f} bytes/particle", flush=True)
    return r


def versions():
    from numba import cuda
    names = ("numba", "numba-cuda", "numpy", "llvmlite")
    found = ", ".join(f"{n} {importlib.metadata.version(n)}" for n in names)
    if numba.config.ENABLE_CUDASIM:
        cuda_versions = "CUDA simulator: no driver or runtime"
    else:
        drv = ".".join(map(str, cuda.cudadrv.driver.driver.get_version()))
        rt = ".".join(map(str, cuda.runtime.get_version()))
        cuda_versions = f"CUDA driver {drv}, runtime {rt}"
    from engine.backends.cuda import device_name
    print(f"Python {sys.version.split()[0]}; {found}; {cuda_versions}", flush=True)
    print(f"device: {device_name()}; CPU: {os.cpu_count()} cores, "
          f"{numba.get_num_threads()} Numba threads", flush=True)


def spheric(sizes, boundary):
    preset, dp, h_over_dp, t_end = sizes["spheric"]
    return case(preset, dp, h_over_dp, boundary, end=t_end, output_interval=t_end / 4)


def headline(sizes, record):
    preset, dp, h_over_dp, t_end = sizes["spheric"]
    print(f"headline: {preset}, dp = {dp} m, h/dp = {h_over_dp}, {t_end} s", flush=True)
    c = spheric(sizes, "mdbc")
    r = timed_run(c, "mDBC")
    print(f"   {r.n_fluid + r.n_boundary:,} particles, c0 = {c.c0:.2f} m/s", flush=True)
    record.write_text(json.dumps({"mdbc_run_time_s": r.run_time_s,
                                  "mdbc_compile_time_s": r.compile_time_s}))


def dbc_ratio(sizes, record):
    preset, dp, h_over_dp, t_end = sizes["spheric"]
    print(f"2. {preset}, dp = {dp} m, h/dp = {h_over_dp}, {t_end} s, DBC", flush=True)
    r = timed_run(spheric(sizes, "dbc"), "DBC")
    if record.exists():
        mdbc = json.loads(record.read_text())["mdbc_run_time_s"]
        print(f"   mDBC/DBC run-time ratio {mdbc / r.run_time_s:.2f}", flush=True)
    else:
        print("   mDBC/DBC run-time ratio: no headline run recorded", flush=True)


def step_counts(b):
    """Kernel launches and blocking reads of one more step of a running backend ``b``."""
    dt = b._dt(b.force_stats())          # the last step's dt rule (read before counting)
    launches, reads = b.launches, b.reads
    b.step(dt, 0.0)
    return b.launches - launches, b.reads - reads


def size_series(preset, h_over_dp, dps, steps, deadline):
    print(f"3. size series ({preset}, h/dp = {h_over_dp}, mDBC, float32)")
    for dp in dps:
        if time.time() >= deadline:
            print(f"   dp = {dp}: skipped, the time limit is reached", flush=True)
            continue
        c = case(preset, dp, h_over_dp, "mdbc", "float32")
        base = gpu_bytes_used()
        b = make(c, "cuda")
        n = b.nb + b.nfa
        used = gpu_bytes_used() - base
        wall, _ = time_steps(b, steps, warmup=2, repeats=1)
        launches, reads = step_counts(b)
        print(f"   dp = {dp}: {n:,} particles, {1e6 * wall / (steps * n):.4f} us/particle-step, "
              f"{used / n:.0f} bytes/particle, {launches} launches and {reads} blocking reads "
              "per step", flush=True)
        del b


def precision_on_wedge(dp, t_end):
    print(f"4. still-water wedge dp = {dp} m, {t_end} s, on the GPU")
    for precision in ("float64", "float32"):
        c = case(WEDGE, dp, 2.0, "mdbc", precision, end=t_end, output_interval=t_end)
        with tempfile.TemporaryDirectory() as d:
            r = Simulation(c, d, "cuda").run()
            m = still_water_metrics(Path(d) / "result.h5")
        print(f"   {precision}: wall pressure RMS {100 * m['wall_flat']:.2f} % flat, "
              f"{100 * m['wall_corner']:.2f} % corners, fluid {100 * m['fluid']:.2f} %, "
              f"{r.particle_steps_per_s:,.0f} particle-steps/s", flush=True)


def kernel_cache(sizes, record):
    """A process that did not compile the headline's kernels runs its features (the same case
    at twice the spacing, a few steps): its first step's time against the headline's."""
    preset, dp, h_over_dp, _ = sizes["spheric"]
    print("5. kernel cache: the headline's features in another process", flush=True)
    c = case(preset, 2 * dp, h_over_dp, "mdbc", end=1.0, output_interval=1.0)
    with tempfile.TemporaryDirectory() as d:
        r = Simulation(c, d, "cuda").run(max_steps=3)
    head = json.loads(record.read_text()).get("mdbc_compile_time_s") if record.exists() else None
    print(f"   first step here {r.compile_time_s:.2f} s (compile, if any, and one step); in the "
          f"headline's process {'-' if head is None else f'{head:.2f}'} s", flush=True)


FULL = {"parity": (0.02, 50), "spheric": (SPHERIC, 0.02, 1.3, 6.0),
        "sizes": (SPHERIC, 1.3, [0.024, 0.0105, 0.0066, 0.0042], 5), "wedge": (0.02, 4.0)}
TINY = {"parity": (0.1, 2), "spheric": (WEDGE, 0.1, 2.0, 0.002),
        "sizes": (WEDGE, 2.0, [0.1], 1), "wedge": (0.1, 0.002)}


def rest(sizes, record, deadline):
    """The other parts in order; each starts only with ``deadline`` not yet reached."""
    parts = [("1. parity", lambda: parity(case(WEDGE, sizes["parity"][0], 2.0),
                                          sizes["parity"][1])),
             ("2. DBC run", lambda: dbc_ratio(sizes, record)),
             ("3. size series", lambda: size_series(*sizes["sizes"], deadline)),
             ("4. precision", lambda: precision_on_wedge(*sizes["wedge"])),
             ("5. kernel cache", lambda: kernel_cache(sizes, record))]
    for name, run in parts:
        if time.time() >= deadline:
            print(f"{name}: skipped, the time limit is reached", flush=True)
            continue
        run()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("headline", "rest"), required=True)
    ap.add_argument("--record", type=Path, default=Path(tempfile.gettempdir()) / "gpu_head.json",
                    help="JSON file: the headline writes its mDBC run time, the rest reads it")
    ap.add_argument("--deadline-s", type=float, default=math.inf,
                    help="rest: start no part after this many seconds")
    ap.add_argument("--tiny", action="store_true", help="minute sizes (simulator dry run)")
    args = ap.parse_args()
    from engine.backends.cuda import cuda_available
    if not cuda_available():
        sys.exit("no usable CUDA device (numba.cuda.is_available() is False)")
    sizes = TINY if args.tiny else FULL
    t0 = time.perf_counter()
    if args.part == "headline":
        versions()
        headline(sizes, args.record)
    else:
        rest(sizes, args.record, time.time() + args.deadline_s)
    print(f"{args.part}: {time.perf_counter() - t0:.0f} s", flush=True)


if __name__ == "__main__":
    main()
