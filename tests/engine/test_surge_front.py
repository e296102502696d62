"""The surge-front probe's rule on point sets built by hand, where the answer is known."""

import numpy as np
import pytest

from engine.case import SurgeFrontProbe
from engine.probes import connected_front, surge_front

DP, H = 0.01, 0.02        # the default largest gap is the kernel support 2h = 0.04 m


def _body(x0, x1, z=0.005):
    """A row of particles dp apart from x0 to x1 at height z, as (x, z) positions."""
    x = np.arange(x0, x1 + 1e-12, DP)
    return np.column_stack([x, np.full_like(x, z)])


def test_the_front_is_the_last_particle_before_the_first_wide_gap():
    coords = np.array([0.0, 0.01, 0.02, 0.05, 0.20, 0.21])   # gaps 0.01, 0.01, 0.03, 0.15
    assert connected_front(coords, 0.04) == pytest.approx(0.05)
    assert connected_front(coords, 0.2) == pytest.approx(0.21)
    assert connected_front(np.array([]), 0.04) is None


def test_spray_ahead_of_the_bulk_is_not_the_front_and_the_edge_is_half_a_spacing_out():
    fluid = np.vstack([_body(0.0, 0.30), [[0.45, 0.01]]])     # a drop 0.15 m ahead
    probe = SurgeFrontProbe(name="front")
    assert surge_front(probe, DP, H, fluid) == pytest.approx(0.30 + DP / 2)


def test_direction_and_elevation_limit():
    bed = _body(0.20, 0.50)
    jet = _body(0.00, 0.60, z=0.30)        # fluid higher up reaches further
    fluid = np.vstack([bed, jet])
    probe = SurgeFrontProbe(name="f", direction="decreasing", z_max=0.1)
    assert surge_front(probe, DP, H, fluid) == pytest.approx(0.20 - DP / 2)
    assert surge_front(SurgeFrontProbe(name="f"), DP, H, fluid) == pytest.approx(0.60 + DP / 2)
    assert surge_front(SurgeFrontProbe(name="f", z_max=-1.0), DP, H, fluid) is None
