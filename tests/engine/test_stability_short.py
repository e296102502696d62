"""Short versions (300 steps) of stability-suite cases 1, 2, 5 and 10 (bench/stability/).

The full runs and their table are in docs/stability.md; here each case must reach its expected
verdict quickly: the stiff, undamped and starved cases stay finite and keep every particle, and
the CFL 2.0 case ends ``diverged`` with a message naming the check, time and step, and writes
nothing non-finite.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from engine.case import load_case
from engine.run import Simulation

CASES = Path(__file__).resolve().parents[2] / "bench" / "stability"


def _finite(result: Path) -> bool:
    """Every float dataset finite, but probe values where their status says missing (NaN
    there is the record of a missing sample, not a blown-up one)."""
    ok = True

    def check(name, obj):
        nonlocal ok
        if isinstance(obj, h5py.Dataset) and obj.dtype.kind == "f":
            values = obj[...]
            if name.startswith("probes/") and name.rsplit("/", 1)[1] in ("value", "raw"):
                values = values[obj.parent["status"][...] == 0]
            ok &= bool(np.isfinite(values).all())
    with h5py.File(result) as f:
        f.visititems(check)
    return ok


@pytest.mark.parametrize("name", ["01_stiff_eos", "02_low_dissipation", "05_starved_ghosts"])
def test_stiff_undamped_and_starved_cases_stay_stable(tmp_path, name):
    report = Simulation(load_case(CASES / f"{name}.yaml"), tmp_path).run(max_steps=300)
    assert report.verdict == "completed" and report.steps == 300
    assert report.n_excluded == 0
    assert _finite(tmp_path / "result.h5")


def test_cfl_two_diverges_with_a_clear_message(tmp_path):
    report = Simulation(load_case(CASES / "10_unstable_cfl.yaml"), tmp_path).run(max_steps=300)
    assert report.verdict == "diverged"
    assert report.message.startswith("diverged: ") and ", step " in report.message
    assert " at (" in report.message and "t = " in report.message
    assert _finite(tmp_path / "result.h5")
