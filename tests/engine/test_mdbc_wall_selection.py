"""mDBC: a step gives the ghost-node density only to the wall particles that its forces can read
(fluid within ``wall_reach`` of them) or that a sensor reads
(``interactions.wall_density_needed_at``); the others keep an older value. Checked against the brute-force alternative, every wall
particle every step: the fluid must not be able to tell the two apart, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from engine.backends.features import Features
from engine.geometry import build_particles
from engine.run import make_backend
from tests.engine.cases import preset, rolling_tank


def _backend(case):
    return make_backend("cpu", case, build_particles(case), Features.from_case(case))


def _everywhere(b):
    """``b`` made to give every wall particle its density every step (the reference)."""
    correct = b.boundary_correction
    b.boundary_correction = lambda everywhere: correct(everywhere=True)
    return b


def _advance(b, steps, t=0.0):
    dt_next = math.inf
    for _ in range(steps):
        out = b.step(dt_next, 0.0, t)
        assert not out.refused and out.flagged == 0
        t, dt_next = t + out.dt, out.dt_next
    return t


CASES = {
    # the column collapses and its front runs along the bed into fresh wall
    "2D dam break": (lambda: preset("dam_break_2d", resolution={"dp": 0.004}), 600),
    # moving walls: they approach the fluid as well as the fluid them
    "2D rolling tank": (lambda: rolling_tank(dp=0.005, h_over_dp=1.3, period=0.5), 400),
    # 3D, with the obstacle and three-layer walls at h/dp = 1.3
    "3D SPHERIC 2": (lambda: preset("spheric_test2_dam_break_3d",
                                    resolution={"dp": 0.06, "h_over_dp": 1.3}), 60),
}


@pytest.mark.parametrize("name", CASES)
def test_walls_left_out_of_a_step_change_nothing_the_fluid_feels(name):
    make, steps = CASES[name]
    lean, full = _backend(make()), _everywhere(_backend(make()))
    _advance(lean, steps)
    _advance(full, steps)
    nb, fluid = lean.nb, slice(lean.nb, lean.nb + lean.nfa)
    assert lean.nfa == full.nfa
    np.testing.assert_array_equal(lean.ids, full.ids)
    for a, b in ((lean.pos, full.pos), (lean.vel, full.vel)):
        np.testing.assert_array_equal(a[:, fluid], b[:, fluid])
    np.testing.assert_array_equal(lean.rho[fluid], full.rho[fluid])
    # Not vacuous: some wall particles whose ghost nodes are wet (the deepest layer under the
    # water, which no fluid particle reaches) were left out, and hold another density.
    skipped_wet = (lean.rho[:nb] != full.rho[:nb]) & (full.wall_sum > 0)
    assert skipped_wet.sum() > 0.02 * nb


def test_a_wall_particle_a_sensor_reads_gets_its_density_every_step():
    make, steps = CASES["2D dam break"]
    lean, full = _backend(make()), _everywhere(_backend(make()))
    t = _advance(lean, steps)
    _advance(full, steps)
    nb = lean.nb
    skipped = np.nonzero((lean.rho[:nb] != full.rho[:nb]) & (full.wall_sum > 0))[0][:5]
    assert len(skipped) == 5
    ids = lean.ids[skipped]
    # Two read for the sensor's wetness, three for its force: both kinds are kept current.
    lean.set_sensors(ids[:2], np.full(2, 0.5), [0, 2], [[0.0, 0.0]], [0],
                     (ids[2:], np.full(3, 1 / 3), [0, 3]))
    _advance(lean, 1, t)
    _advance(full, 1, t)
    rows = lean.brow[ids]
    np.testing.assert_array_equal(lean.rho[rows], full.rho[rows])
    np.testing.assert_array_equal(lean.wall_sum[rows], full.wall_sum[rows])
