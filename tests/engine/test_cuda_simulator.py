"""Runs tests/cuda_sim in a process with NUMBA_ENABLE_CUDASIM=1 (Numba reads it at import, so
it cannot be switched on inside this process): the CUDA backend against the CPU backend."""

import os
import subprocess
import sys
from pathlib import Path

from tests.cuda_sim.one_core import pin_to_one_core

ROOT = Path(__file__).resolve().parents[2]


def test_cuda_kernels_in_the_simulator_agree_with_the_cpu():
    env = {**os.environ, "NUMBA_ENABLE_CUDASIM": "1", "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                        str(ROOT / "tests" / "cuda_sim")], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=2700,
                       preexec_fn=pin_to_one_core)
    assert r.returncode == 0, r.stdout[-6000:] + r.stderr[-3000:]
    assert " passed" in r.stdout and "skipped" not in r.stdout, r.stdout[-2000:]
