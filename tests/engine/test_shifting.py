"""Fick particle shifting (Eqs. 13-14) against a brute-force evaluation of its definition, and
what it must not do: smear the free surface of still water."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from engine.backends.features import Features
from engine.geometry import FLUID, build_particles
from engine.kernels import wendland_grad_coef
from engine.run import Simulation, make_backend
from tests.engine.cases import free_block, tank_2d

DT = 2e-4
VELOCITY = (0.3, -0.2)


def _stepped(case, seed=5):
    """A jittered block with a uniform velocity, advanced by one predictor, force evaluation
    and corrector; returns the backend and the positions at that force evaluation."""
    b = make_backend("cpu", case, build_particles(case), Features.from_case(case))
    sl = slice(b.nb, b.nb + b.nfa)
    rng = np.random.default_rng(seed)
    b.pos[:, sl] += 0.15 * case.dp * rng.uniform(-1, 1, b.pos[:, sl].shape)
    b.vel[:, sl] = np.array(VELOCITY)[:, None]
    b.sort_fluid()
    b.compute_forces()
    b.predict(DT)
    at_forces = b.pos.copy(), b.rho.copy()
    b.compute_forces()
    b.correct(DT)
    return b, at_forces


def _brute_force_shift(case, pos, rho, n, vel):
    """Eqs. 13-14 summed over every pair in NumPy: ``grad C_i = sum_j V_j grad_i W_ij``,
    ``div r_i = sum_j V_j (r_j - r_i) . grad_i W_ij``, the shift ``-A h |u_i| dt grad C_i``
    scaled by ``(div r - TFS)/(dim - TFS)``, none below TFS, at most ``max_fraction dp``."""
    sh, h, dim = case.physics.shifting, case.h, case.dimension
    x = pos[:, :n]
    vol = case.fluid.rho0 * case.dp ** dim / rho[:n]
    d = x[:, :, None] - x[:, None, :]                       # r_i - r_j
    r = np.sqrt((d ** 2).sum(axis=0))
    q = r / h
    f = np.where(q < 2, wendland_grad_coef(dim, h) * (1 - q / 2) ** 3, 0.0)
    grad_c = (vol[None, None, :] * f[None] * d).sum(axis=2)
    divr = -(vol[None, :] * f * r ** 2).sum(axis=1)
    tfs = sh.threshold(dim)
    scale = np.where(divr < tfs, 0.0, (divr - tfs) / (dim - tfs))
    speed = np.sqrt((vel[:, :n] ** 2).sum(axis=0))
    s = -sh.coefficient * h * speed * DT * scale * grad_c
    size = np.sqrt((s ** 2).sum(axis=0))
    cap = sh.max_fraction * case.dp
    return s * np.where(size > cap, cap / np.maximum(size, 1e-300), 1.0), divr


@pytest.mark.parametrize("max_fraction", [0.1, 1e-3])
def test_each_particle_moves_by_eqs_13_and_14(max_fraction):
    # The same jittered block stepped with and without shifting: the velocities agree (the
    # shift moves positions only), and the positions differ by the brute-force shift to
    # rounding (1e-9 of dp). With a cap of 1e-3 dp most shifts are capped.
    cases = [free_block(dp=0.02, size=0.24, shifting={"scheme": s, "max_fraction": max_fraction})
             for s in ("none", "fick")]
    (plain, _), (shifted, (pos, rho)) = (_stepped(c) for c in cases)
    n = shifted.nb + shifted.nfa
    assert np.array_equal(plain.ids[:n], shifted.ids[:n])
    assert np.array_equal(plain.vel[:, :n], shifted.vel[:, :n])
    expected, divr = _brute_force_shift(cases[1], pos, rho, n, shifted.vel)
    moved = shifted.pos[:, :n] - plain.pos[:, :n]
    assert np.allclose(moved, expected, rtol=1e-6, atol=1e-9 * cases[1].dp)
    surface = divr < cases[1].physics.shifting.threshold(2)
    assert surface.any() and (~surface).any()         # the block has both
    assert np.all(moved[:, surface] == 0.0)           # no shift at the free surface
    size = np.sqrt((moved ** 2).sum(axis=0))
    assert size.max() <= max_fraction * cases[1].dp * (1 + 1e-12)
    assert (size[~surface] > 0).all()


def test_shifting_evens_out_a_jittered_block():
    # Fick's law moves particles from crowded to sparse places: over a few hundred small
    # steps the spread of the interior particles' nearest-neighbour distances shrinks, and
    # more so with shifting than without. Gravity-free block, uniform drift velocity.
    spread = {}
    for scheme in ("none", "fick"):
        case = free_block(dp=0.02, size=0.24, shifting={"scheme": scheme})
        b, _ = _stepped(case, seed=7)
        for _ in range(300):
            b.sort_fluid()
            b.compute_forces()
            b.predict(DT)
            b.compute_forces()
            b.correct(DT)
        x = b.pos[:, b.nb:b.nb + b.nfa]
        centre = x.mean(axis=1, keepdims=True)
        inner = np.all(np.abs(x - centre) < 0.06, axis=0)
        d = np.sqrt(((x[:, inner, None] - x[:, None, :]) ** 2).sum(axis=0))
        d[d == 0] = np.inf
        nearest = d.min(axis=1)
        spread[scheme] = nearest.std() / nearest.mean()
    assert spread["fick"] < 0.8 * spread["none"], spread


def _surface_heights(case, folder):
    """Ids and heights, at the start and after the run, of the top layer's particles over
    the tank's middle half (away from the side walls' corners)."""
    Simulation(case, folder).run()
    with h5py.File(folder / "result.h5") as f:
        first, last = (f["frames"][k] for k in (sorted(f["frames"])[0], sorted(f["frames"])[-1]))
        fluid = first["kind"][...] == FLUID
        ids, pos = first["id"][...][fluid], first["position"][...][fluid]
        top = (pos[:, 1] > pos[:, 1].max() - 0.5 * case.dp) & (np.abs(pos[:, 0] - 0.3) < 0.15)
        later = dict(zip(last["id"][...], last["position"][...][:, 1]))
        return pos[top, 1], np.array([later[i] for i in ids[top]])


@pytest.mark.parametrize("boundary", ["dbc", "mdbc"])
def test_shifting_does_not_smear_the_free_surface_of_still_water(tmp_path, boundary):
    # Still water 0.3 m deep at dp = 0.02 m for 1 s, with and without shifting. The issue's
    # measure: the surface particles' heights change by less than 0.1 dp. Shifting is off at
    # the surface (div r below TFS), so what it adds is what reaches the surface from below:
    # measured 0.013 dp. The water itself settles a little (the surface moved 0.03 dp with
    # DBC and 0.11 dp with mDBC without shifting), so the 0.1 dp bound holds the difference
    # shifting makes, and with DBC the change itself. With the surface rule off (TFS near 0)
    # the DBC surface rose 0.73 dp.
    z = {s: _surface_heights(tank_2d(dp=0.02, boundary=boundary, shifting={"scheme": s}),
                             tmp_path / s) for s in ("none", "fick")}
    start, fick = z["fick"]
    assert len(start) >= 10
    assert np.abs(fick - z["none"][1]).max() < 0.1 * 0.02
    if boundary == "dbc":
        assert np.abs(fick - start).max() < 0.1 * 0.02
