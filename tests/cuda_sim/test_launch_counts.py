"""The lean GPU step: kernel launches and blocking device-to-host reads per step.

A step is at most eight launches and one blocking read once the run is going (the first step
reads the time-step maxima once more, as it has no previous step to take its dt from;
``engine.backends.cuda_kernels`` lists the eight). Counted twice: by the backend's own
counters, and independently by wrapping the simulator's kernel launch and device-to-host
copy, so that a launch or read that bypasses the counters still shows.
"""

from __future__ import annotations

import math

import pytest
from numba.cuda.simulator import kernel as sim_kernel
from numba.cuda.simulator.cudadrv import devicearray as sim_array

from tests.cuda_sim.test_cuda_parity import _backend, _case

# The step's launches in the common case (nothing flagged, fixed walls): the sort's prefix sum,
# scatter and permute, the mDBC ghost pass, two force evaluations, predictor and corrector.
EXPECTED = {"dbc": 7, "mdbc": 8}


@pytest.fixture
def simulator_counts(monkeypatch):
    """Launches and device-to-host copies as the simulator sees them."""
    seen = {"launches": 0, "reads": 0}
    launch, copy = sim_kernel.FakeCUDAKernel.__call__, sim_array.FakeCUDAArray.copy_to_host

    def counted_launch(self, *args):
        seen["launches"] += not self._device      # device functions are called per thread
        return launch(self, *args)

    def counted_copy(self, *args, **kwargs):
        seen["reads"] += 1
        return copy(self, *args, **kwargs)

    monkeypatch.setattr(sim_kernel.FakeCUDAKernel, "__call__", counted_launch)
    monkeypatch.setattr(sim_array.FakeCUDAArray, "copy_to_host", counted_copy)
    return seen


@pytest.mark.parametrize("variant", ["2d-dbc-fourtakas-float64", "2d-mdbc-molteni-float64",
                                     "3d-dbc-none-float64", "3d-mdbc-fourtakas-float64"])
def test_a_step_is_at_most_eight_launches_and_one_read(variant, simulator_counts):
    gpu = _backend(_case(variant), "cuda")
    out = gpu.step(math.inf, 0.0)
    assert gpu.reads == 2                      # the first step's own dt, and the tally
    dt = out.dt_next
    for _ in range(3):
        launches, reads = gpu.launches, gpu.reads
        seen = dict(simulator_counts)
        out = gpu.step(dt, 0.0)
        assert not out.refused and out.flagged == 0
        dt = out.dt_next
        boundary = variant.split("-")[1]
        assert gpu.launches - launches == EXPECTED[boundary]
        assert gpu.reads - reads == 1
        assert simulator_counts["launches"] - seen["launches"] == EXPECTED[boundary]
        assert simulator_counts["reads"] - seen["reads"] == 1
