"""Numba's CUDA simulator runs every GPU thread as a Python thread, all behind one GIL. Spread
over several cores they hand the GIL across cores at every barrier and lose more time waiting
for each other the busier the machine is; on one core they do not. Measured here (a launch
count test): 18.3 s unpinned, 11.2 s pinned; with both cores busy, 33.9 s against 15.1 s."""

from __future__ import annotations

import os


def pin_to_one_core() -> None:
    """``preexec_fn`` for a simulator child process: its threads and children share one core."""
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
