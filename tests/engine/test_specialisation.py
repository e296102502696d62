"""Feature specialisation is real: a DBC run has no mDBC loop and no mDBC array, and the
report names the active features and the compiled variant."""

from __future__ import annotations

import json

from engine.backends.features import Features
from engine.geometry import build_particles
from engine.run import Simulation, make_backend
from tests.engine.cases import tank_2d


def test_a_dbc_backend_has_no_mdbc_kernel_or_array():
    case = tank_2d(dp=0.02, boundary="dbc", end=0.01)
    b = make_backend("cpu", case, build_particles(case), Features.from_case(case))
    assert "mdbc_ghost_density" not in b.kernels.names
    assert "boundary_continuity" in b.kernels.names
    assert b.rho_wall is None and b.wall_sum is None


def test_an_mdbc_backend_has_no_boundary_continuity_loop():
    case = tank_2d(dp=0.02, boundary="mdbc", end=0.01)
    b = make_backend("cpu", case, build_particles(case), Features.from_case(case))
    assert "boundary_continuity" not in b.kernels.names
    assert b.normal.shape == (2, b.nb) and b.rho_wall.shape == (b.nb,)


def test_the_report_lists_the_features_and_the_variant(tmp_path):
    case = tank_2d(dp=0.02, boundary="dbc", end=0.01, density_diffusion={"scheme": "none"})
    Simulation(case, tmp_path).run(max_steps=2)
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["kernel_variant"] == "2d-dbc-none-float64-in"
    assert "DBC" in report["features"] and not any("diffusion" in f for f in report["features"])
    assert "inside-solid-count" in report["features"]
    assert "no-penetration" not in report["features"]      # an mDBC feature
    assert report["compile_time_s"] >= 0 and report["run_time_s"] >= 0


def test_cuda_without_a_gpu_fails_at_once_and_auto_takes_what_there_is(tmp_path):
    import pytest

    from engine.backends.cuda import cuda_available
    case = tank_2d(dp=0.02, boundary="dbc", end=0.01)
    if not cuda_available():   # CI: no GPU
        with pytest.raises(RuntimeError, match="no usable CUDA GPU"):
            make_backend("cuda", case, build_particles(case), Features.from_case(case))
    report = Simulation(case, tmp_path, "auto").run(max_steps=1)
    assert report.backend == ("cuda" if cuda_available() else "cpu")
