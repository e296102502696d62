"""Series comparison against closed-form answers (server.compare)."""

from __future__ import annotations

import numpy as np
import pytest

from server.compare import compare_series

A, OMEGA = 2.0, 2 * np.pi          # amplitude, one period per second


def _sine(t, phase=0.0, amplitude=A):
    return {"label": f"phase {phase}", "time": t, "value": amplitude * np.sin(OMEGA * t + phase)}


def test_rms_of_a_phase_shift_matches_the_closed_form():
    # Over whole periods, RMS(A sin x - A sin(x + phi)) = sqrt(2) A |sin(phi / 2)|.
    t = np.linspace(0.0, 4.0, 40_001)
    phi = 0.3
    out = compare_series([_sine(t), _sine(t, phi)])
    expected = np.sqrt(2) * A * abs(np.sin(phi / 2))
    # Trapezoid-free sample mean over 4 whole periods: error O(1/N), N = 40 001 samples.
    assert out["series"][1]["rms_difference"] == pytest.approx(expected, rel=1e-4)


def test_peaks_and_their_times_are_found_and_differenced():
    t = np.linspace(0.0, 1.0, 10_001)
    out = compare_series([_sine(t), _sine(t, 0.0, amplitude=3.0)])
    base, other = out["series"]
    assert base["peak"] == pytest.approx(A, rel=1e-6)          # sin peaks at t = 0.25 s
    assert base["peak_time"] == pytest.approx(0.25, abs=1e-4)  # one sample spacing
    assert other["peak_difference"] == pytest.approx(1.0, rel=1e-6)
    assert other["peak_time_difference"] == pytest.approx(0.0, abs=1e-4)


def test_series_on_other_times_are_interpolated_inside_the_overlap_only():
    base = {"label": "base", "time": np.linspace(0, 2, 201), "value": np.linspace(0, 2, 201)}
    # A linear series is reproduced exactly by linear interpolation, on its own range only.
    other = {"label": "coarse", "time": np.linspace(0.5, 1.5, 11),
             "value": np.linspace(0.5, 1.5, 11) + 1.0}
    out = compare_series([base, other])
    common = np.array(out["time"])
    assert common.min() == pytest.approx(0.5) and common.max() == pytest.approx(1.5)
    assert np.allclose(out["series"][1]["values"], common + 1.0, atol=1e-12)
    assert out["series"][1]["rms_difference"] == pytest.approx(1.0, abs=1e-12)


def test_a_dimensionless_reference_gets_the_runs_series_divided_by_its_scales():
    from engine.refdata import MARTIN_MOYCE, MM_A, MM_G
    from server.compare import UnitsMismatch, check_units, to_reference_units
    t = np.array([0.0, 0.1, 0.2])
    x = np.array([MM_A, 2 * MM_A, 3 * MM_A])
    run = {"label": "run", "time": t, "value": x, "units": "m"}
    out = to_reference_units(run, MARTIN_MOYCE)
    # T = t sqrt(2 g / a) and Z = x / a, written out.
    assert np.allclose(out["time"], t * np.sqrt(2 * MM_G / MM_A), rtol=1e-14)
    assert np.allclose(out["value"], [1.0, 2.0, 3.0], rtol=1e-14) and out["units"] == "-"
    with pytest.raises(UnitsMismatch, match="Pa"):
        to_reference_units({**run, "units": "Pa"}, MARTIN_MOYCE)
    with pytest.raises(UnitsMismatch, match="run: m"):
        check_units([{"label": "ref", "units": "-"}, run])


def test_no_overlap_and_no_samples_are_said():
    a = {"label": "a", "time": np.linspace(0, 1, 11), "value": np.zeros(11)}
    b = {"label": "b", "time": np.linspace(2, 3, 11), "value": np.zeros(11)}
    assert "do not overlap" in compare_series([a, b])["note"]
    empty = {"label": "c", "time": np.zeros(0), "value": np.zeros(0)}
    assert compare_series([a, empty])["note"] == "c has no samples"
    assert compare_series([a, a])["note"] is None
