"""Wall pressure at an impact against acoustic theory: a piston set moving into water.

A wall that starts moving at speed v into water at rest sends a compression wave into it; behind
the wave the water moves with the wall, and the wall feels the pressure of a simple wave, from
the Riemann invariant of the Tait equation (gamma = 7):

    v = 2 c0 / (gamma - 1) ((rho/rho0)^((gamma - 1)/2) - 1),   p = B ((rho/rho0)^gamma - 1),

about rho0 c0 v (the water hammer) at low Mach number. It lasts until the relief wave from the
water's free far end returns, 2L/c0 after contact. The channel is closed above and below and
has no gravity, so the flow is one-dimensional and the value is exact for the model."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from engine.case import case_from_dict
from engine.run import Simulation

RHO0, C0, GAMMA, V, L, H = 1000.0, 20.0, 7.0, 0.5, 0.5, 0.2


def simple_wave_pressure() -> float:
    b = RHO0 * C0 ** 2 / GAMMA
    k = (GAMMA - 1) / 2
    r = brentq(lambda x: C0 / k * (x ** k - 1) - V, 1.0, 1.5)
    return b * (r ** GAMMA - 1)


def piston_case(method: str, gap: float, t_end: float, wall_density: str = "gradient"):
    """Water from ``gap`` to ``gap + L`` in a channel H high, a piston face at x = 0 moving
    at V from t = 0; a wall sensor on the face and a pressure probe in the water."""
    return case_from_dict({
        "name": "piston water hammer", "dimension": 2, "gravity": [0.0, 0.0],
        "resolution": {"dp": 0.01, "h_over_dp": 2.0},
        "fluid": {"sound_speed": {"c0": C0}},
        "geometry": {
            "fluid": [{"type": "box", "name": "slab", "min": [gap, 0.0], "max": [gap + L, H]}],
            "solids": [
                {"type": "tank", "name": "channel", "min": [-0.3, 0.0], "max": [1.5, H],
                 "open": ["left"]},
                {"type": "box", "name": "piston", "min": [-0.1, 0.0], "max": [0.0, H],
                 "motion": {"type": "translation", "direction": [1.0, 0.0],
                            "displacement": {"time": [0.0, 10.0], "value": [0.0, 10 * V]}}}]},
        "physics": {"boundary": method, "mdbc_wall_density": wall_density},
        "time": {"end": t_end, "probe_interval": 2e-4, "output_interval": t_end},
        "output": {"vtk": False},
        "probes": [{"type": "wall_pressure", "name": "piston", "position": [0.0, H / 2]}]})


def piston_series(tmp_path, method, gap, t_end, wall_density="gradient"):
    Simulation(piston_case(method, gap, t_end, wall_density), tmp_path, threads=1).run()
    d = np.genfromtxt(tmp_path / "probes.csv", delimiter=",", names=True)
    return d["time_s"], d["piston_Pa"]


@pytest.mark.parametrize("method, wall_density", [("dbc", "gradient"), ("mdbc", "gradient"),
                                                  ("mdbc", "hydrostatic")])
def test_a_wall_set_moving_into_water_feels_the_water_hammer(tmp_path, method, wall_density):
    # Water against the face from the start. The mean over the middle 80 % of the 2L/c0 the
    # wave lasts within 15 % of theory: SPH spreads the wave's front over the kernel (2h =
    # 0.04 m, a twelfth of L) and the impulsive start rings at the kernel's acoustic period;
    # DBC reads h into the water, which the wave reaches later (0.87 of theory on average
    # here, mDBC 0.92).
    p_wave = simple_wave_pressure()
    t, p = piston_series(tmp_path, method, 0.0, 1.8 * L / C0, wall_density)
    plateau = (t > 0.1 * 2 * L / C0) & (t < 0.9 * 2 * L / C0)
    assert np.all(np.isfinite(p[plateau]))
    assert abs(p[plateau].mean() / p_wave - 1) < 0.15
    assert np.nanmax(p) < 1.3 * p_wave


@pytest.mark.parametrize("wall_density", ["gradient", "hydrostatic"])
def test_a_wall_reaching_water_across_a_gap_reads_the_water_hammer_not_more(tmp_path,
                                                                             wall_density):
    # The piston closes a 5 cm gap at V. The fluid's front keeps its distance as the wall comes
    # within the kernel's reach, so the ghost nodes of the wall's outer layer lie outside the
    # water: the interface pressure extrapolated there read 3.4 times theory (35.8 kPa against
    # 10.5 kPa). The wall's force on the fluid is the momentum it gives the water: its peak
    # stays within the ringing of the contact from rest above (30 %).
    p_wave = simple_wave_pressure()
    t, p = piston_series(tmp_path, "mdbc", 0.05, 0.05 / V + 0.8 * L / C0, wall_density)
    wet = np.isfinite(p)
    assert wet.any() and not wet[0]                 # dry until the water is within reach
    assert 0.8 * p_wave < np.nanmax(p) < 1.3 * p_wave


@pytest.mark.parametrize("diameter", [0.0, 0.05])
def test_a_wall_sensor_reads_the_whole_wall_behind_its_face(diameter):
    # On a tank's side wall (x = 0, layers at x = -dp/2, -3dp/2, ...), between two rows of
    # wall particles: every layer of those rows is read, nothing of the bed's layers or of
    # the corner, and each layer's weights add up to 1/dp (one spacing of wall).
    from engine.geometry import build_particles
    from engine.sensors import wall_sensor
    from tests.engine.cases import tank_2d
    case = tank_2d(dp=0.02, boundary="mdbc", probes=[
        {"type": "wall_pressure", "name": "side", "position": [0.0, 0.152],
         "diameter": diameter}])
    particles = build_particles(case)
    s = wall_sensor(case, 0, particles)
    pos = particles.position[s.force_ids]
    rows = np.unique(np.round(particles.position[s.ids][:, 1], 9))
    assert np.all(pos[:, 0] < 0) and np.all(np.isin(np.round(pos[:, 1], 9), rows))
    layers = np.unique(np.round(pos[:, 0], 9))
    assert len(layers) == case.boundary_layers
    assert len(s.force_ids) == case.boundary_layers * len(rows)
    assert s.force_weights.sum() == pytest.approx(case.boundary_layers / case.dp, rel=1e-12)
