"""bench/gpu_check.sh on the GPU machine's own Python image, rehearsed here: a virtual
environment holding only that image's packages (bench/gpu_image.txt) and the wheels
scripts/gpu_wheels.sh fetches, the whole check run at minute sizes in Numba's CUDA simulator.
It proves the check starts there with nothing else installed (no vtk, no service packages),
prints the versions and the headline first, and leaves each part's log in $OUT."""

from __future__ import annotations

import glob
import os
import shutil
import subprocess
import sys
from pathlib import Path

from tests.cuda_sim.one_core import pin_to_one_core

ROOT = Path(__file__).resolve().parents[2]
IMAGE_PYTHON = "3.12"   # the image's CPython (KINDS.md: 3.12.3)


def _python():
    """The image's CPython where this machine has it (pyenv's), else this one's own, with
    wheels fetched for whichever it is: what is rehearsed is the package set."""
    for found in [shutil.which(f"python{IMAGE_PYTHON}"),
                  *sorted(glob.glob(f"/root/.pyenv/versions/{IMAGE_PYTHON}.*/bin/python3"))]:
        if found and subprocess.run([found, "-c", ""], capture_output=True).returncode == 0:
            return found, IMAGE_PYTHON
    return sys._base_executable, f"{sys.version_info.major}.{sys.version_info.minor}"


def _run(cmd, env, timeout, **kwargs):
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout,
                       **kwargs)
    assert r.returncode == 0, f"{cmd}: {r.stdout[-4000:]}{r.stderr[-3000:]}"
    return r.stdout


def test_the_gpu_check_runs_on_the_gpu_images_packages_plus_the_wheels(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    venv, wheels, out = tmp_path / "venv", tmp_path / "whl", tmp_path / "out"
    out.mkdir()
    python, version = _python()
    _run([python, "-m", "venv", str(venv)], env, 120)
    py = str(venv / "bin" / "python")
    _run([py, "-m", "pip", "install", "-q", "--disable-pip-version-check", "-r",
          str(ROOT / "bench" / "gpu_image.txt")], env, 900)
    _run([str(ROOT / "scripts" / "gpu_wheels.sh"), str(wheels)],
         {**env, "PYTHON_VERSION": version}, 300)
    assert sum(f.stat().st_size for f in wheels.iterdir()) < 32 * 2**20  # carry limit 64 MiB
    stdout = _run([str(ROOT / "bench" / "gpu_check.sh")], {
        **env, "PY": py, "OUT": str(out), "GPU_CHECK_WHEELS": str(wheels),
        "GPU_CHECK_SITE": str(tmp_path / "site"), "GPU_CHECK_TINY": "1",
        # Room for the simulator on a loaded machine (its speed varies several-fold).
        "GPU_CHECK_BUDGET_S": "2400", "NUMBA_ENABLE_CUDASIM": "1"}, 2700,
        preexec_fn=pin_to_one_core)
    head = (out / "headline.log").read_text().splitlines()
    assert head[0].startswith(f"Python {version}.") and "numba-cuda 0.30.4" in head[0]
    assert head[1].startswith("device: CUDA simulator")
    assert head[2].startswith("headline:") and "mDBC: completed" in head[3]
    assert " passed" in (out / "parity.log").read_text()
    rest = (out / "gpu_benchmark.log").read_text()
    for part in ("1. parity", "2. ", "mDBC/DBC run-time ratio", "3. size series", "4. still",
                 "5. kernel cache"):
        assert part in rest, part
    assert "skipped" not in rest and "failed" not in stdout
    # Nothing of this project's own environment leaked in: vtk is absent there.
    probe = subprocess.run([py, "-c", "import vtk"], capture_output=True, env=env)
    assert probe.returncode != 0
