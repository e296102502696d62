"""Pyflakes' checks (ruff's F rules) over the whole tree: an undefined name on a path the tests
happen not to run (the CUDA backend's zone-free set-up once read a constant it never imported)
fails here rather than on a user's GPU."""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHECKED = ["engine", "server", "worker", "bench", "scripts", "tests"]


def test_no_undefined_names_unused_imports_or_other_pyflakes_errors():
    done = subprocess.run([sys.executable, "-m", "ruff", "check", "--select", "F", "--no-cache",
                           "--output-format", "concise", *CHECKED],
                          cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
