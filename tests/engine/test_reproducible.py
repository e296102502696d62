"""Reproducible runs: the same case gives bit-identical particles run after run, whatever its
probe list and whatever the number of CPU threads (every loop is a per-particle gather; the only
reductions that feed back, the time step's maxima, do not depend on order)."""

from __future__ import annotations

import h5py
import numpy as np

from engine.run import Simulation
from tests.engine.cases import preset

STEPS = 150


def _spheric2(probes):
    case = preset("spheric_test2_dam_break_3d", resolution={"dp": 0.06},
                  time={"end": 10.0, "output_interval": 10.0, "probe_interval": 0.002},
                  output={"vtk": False})
    keep = [p for p in case.probes if p.name in probes]
    return case.model_copy(update={"probes": keep})


def _state(folder):
    with h5py.File(folder / "result.h5") as f:
        g = f["frames"][sorted(f["frames"])[-1]]
        order = np.argsort(g["id"][...])
        return g.attrs["step"], {k: g[k][...][order] for k in
                                 ("position", "velocity", "density", "pressure")}


def _run(folder, probes, threads):
    Simulation(_spheric2(probes), folder, threads=threads).run(max_steps=STEPS)
    return _state(folder)


def test_mdbc_runs_with_different_probes_and_threads_are_bit_identical(tmp_path):
    # SPHERIC 2 with mDBC at dp = 0.06 m (15,000 particles), 150 steps, about 20 s each: one
    # run with every gauge and sensor sampled every 2 ms on two threads, one with no probe on
    # one thread.
    all_probes = {"H1", "H2", "H3", "H4", "P1", "P2", "P5", "kinetic_energy"}
    step_a, a = _run(tmp_path / "a", all_probes, 2)
    step_b, b = _run(tmp_path / "b", set(), 1)
    assert step_a == step_b == STEPS
    for name in a:
        assert np.array_equal(a[name], b[name]), name
