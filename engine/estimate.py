"""How long a case will run, before it runs: the number of steps, and the cost of a particle-step.

Steps: the variable time step (``engine.timestep``) is ``CFL min(sqrt(h/|F|), h/(max(c0,
10 |v|) + ...))``. Before the run, ``|v|`` is the speed of water falling from the top of the
fluid to the lowest point of the geometry, ``sqrt(2 g H)`` (a dam-break front moves at about
that; sloshing and still water are slower, so this errs towards more steps), and ``|F|`` is
gravity plus the pressure gradient of a column standing still (``g``, doubled for the impacts
that follow). The viscous term of the acoustic bound is left out (it is small before impacts).

Cost: microseconds per particle-step on one CPU thread from ``bench/throughput.py`` (README,
Performance: 2D wedge h/dp = 2 1.09-1.21 us; 3D SPHERIC 2 h/dp = 1.3 1.90 us, h/dp = 2 2.84
us), scaled linearly with h/dp between them (the measured 3D ratio 1.49 for h/dp 2 / 1.3 is
within 4 % of linear), divided by the threads at the measured 1.85x for two. A GPU has no
measured figure yet (README, GPU backend): its estimate comes only from finished GPU jobs.
"""

from __future__ import annotations

import math

from engine.case.shapes import shape_bounds

# One CPU thread, full physics, DBC: (h/dp of the benchmark, us per particle-step).
CPU_US_PER_PARTICLE_STEP = {2: (2.0, 1.15), 3: (1.3, 1.90)}
THREAD_EFFICIENCY = 0.925       # two threads ran 1.8-1.9x one
MDBC_FACTOR = {2: 1.02, 3: 1.15}  # mDBC against DBC (README, Performance)


def expected_speed(case) -> float:
    """``sqrt(2 g H)`` [m/s] with H from the top of the fluid to the bottom of the domain."""
    lo, _ = case.domain_bounds()
    top = max(shape_bounds(shape)[1][-1] for shape in case.geometry.fluid)
    return math.sqrt(2.0 * case.gravity_magnitude * max(top - lo[-1], case.dp))


def time_step(case) -> float:
    """The time step the run will take about [s] (see the module's docstring)."""
    v = expected_speed(case)
    acoustic = case.h / max(case.c0, 10.0 * v)
    force = math.sqrt(case.h / (2.0 * max(case.gravity_magnitude, 1e-12)))
    return case.physics.cfl * min(acoustic, force)


MAX_STEPS = 10**18      # "more than anyone will run": keeps absurd cases' figures finite


def steps(case, t_from: float = 0.0) -> int:
    n = max(case.time.end - t_from, 0.0) / time_step(case)
    return int(math.ceil(n)) if n < MAX_STEPS else MAX_STEPS


def cpu_us_per_particle_step(case, threads: int) -> float:
    """Microseconds per particle-step of a CPU worker with ``threads`` threads (benchmark)."""
    ref_h, us = CPU_US_PER_PARTICLE_STEP[case.dimension]
    us *= case.resolution.h_over_dp / ref_h
    if case.physics.boundary == "mdbc":
        us *= MDBC_FACTOR[case.dimension]
    return us / (1.0 + (max(threads, 1) - 1) * THREAD_EFFICIENCY)
