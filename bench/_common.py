"""Shared helpers for the benchmarks: building backends, timing steps, counting pairs."""

from __future__ import annotations

import os
import statistics
import time

import numpy as np


def load_average() -> float:
    return os.getloadavg()[0]


def make(case, backend="cpu", threads=None):
    from engine.backends.features import Features
    from engine.geometry import build_particles
    from engine.run import make_backend
    particles = build_particles(case)
    return make_backend(backend, case, particles, Features.from_case(case), threads=threads)


def time_steps(b, steps: int, warmup: int = 3, repeats: int = 3):
    """Median wall time of ``steps`` steps over ``repeats`` runs (after compiling)."""
    dt_next = np.inf
    for _ in range(warmup):
        out = b.step(dt_next, 0.0)
        dt_next = out.dt_next
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            out = b.step(dt_next, 0.0)
            dt_next = out.dt_next
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls), walls


def pair_count(b) -> int:
    """Pair interactions of one force evaluation: each fluid particle with its fluid and boundary
    neighbours, plus (DBC) each boundary particle with its fluid neighbours."""
    from scipy.spatial import cKDTree
    n = b.nb + b.nfa
    pos = np.ascontiguousarray(b.pos[:, :n].T)
    r = 2.0 * b.params.h
    fluid = pos[b.nb:]
    tree = cKDTree(pos)
    per_fluid = tree.query_ball_point(fluid, r, return_length=True).sum() - len(fluid)
    total = int(per_fluid)
    if b.features.boundary == "dbc" and b.nb:
        ftree = cKDTree(fluid)
        total += int(ftree.query_ball_point(pos[:b.nb], r, return_length=True).sum())
    return total


def method_physics(method: str) -> dict:
    """The physics overrides a benchmark's method name stands for: ``dbc``, ``mdbc`` (with the
    case's rule for the walls' density), or ``mdbc-RULE`` with RULE one of the schema's
    ``physics.mdbc_wall_density`` values (``mdbc-gradient``, ``mdbc-hydrostatic``)."""
    from typing import get_args

    from engine.case.settings import Physics
    rules = get_args(Physics.model_fields["mdbc_wall_density"].annotation)
    boundary, _, rule = method.partition("-")
    if method not in ("dbc", "mdbc") and not (boundary == "mdbc" and rule in rules):
        raise SystemExit(f"--methods: {method!r} is not dbc, mdbc or one of "
                         + ", ".join(f"mdbc-{r}" for r in rules))
    return {"boundary": boundary, **({"mdbc_wall_density": rule} if rule else {})}


def preset_case(name: str, **overrides):
    """A shipped preset with ``overrides`` deep-merged into it."""
    import copy

    from engine.case import apply_overrides, case_from_dict
    from engine.presets import preset_dict
    return case_from_dict(apply_overrides(copy.deepcopy(preset_dict(name)), overrides))
