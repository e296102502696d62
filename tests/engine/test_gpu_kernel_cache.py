"""The GPU kernels are cached on disk, each feature variant in its own entry.

Built here with Numba-CUDA's real target (no GPU is needed to build a dispatcher, only to
compile it): every kernel and device function has an enabled on-disk cache in the engine's
Numba cache folder (``engine._numba_cache``: one folder per engine source), and the variants'
index files are distinct, so that one feature set's kernels never overwrite another's. That a
second process then loads them without compiling needs a GPU: part 5 of bench/gpu_check.sh
measures it there.
"""

from __future__ import annotations

import os
from pathlib import Path

from numba.cuda.dispatcher import CUDADispatcher

from engine.backends import cuda_kernels as gk
from engine.backends.features import Features

VARIANTS = [Features(2, "mdbc", "fourtakas", "float32"),
            Features(2, "mdbc", "fourtakas", "float64"),
            Features(3, "dbc", "none", "float64", probes=("wall_pressure",), moving=True)]


def _cached(dispatcher) -> str:
    """The index file name of ``dispatcher``'s enabled cache in the engine's cache folder."""
    assert isinstance(dispatcher, CUDADispatcher)
    cache = dispatcher._cache
    assert cache._enabled, dispatcher
    assert Path(cache._cache_path).is_relative_to(os.environ["NUMBA_CACHE_DIR"])
    return cache._cache_file._index_name


def test_every_gpu_kernel_has_its_own_on_disk_cache_entry():
    names = []
    for feat in VARIANTS:
        kernels = gk.cuda_kernels(feat)
        names += [_cached(getattr(kernels, name)) for name in kernels.names]
    names += [_cached(getattr(gk, name)) for name in ("prefix_sum", "scatter", "cell_keys")]
    for precision in ("float32", "float64"):
        names += [_cached(fn) for fn in gk.PHYSICS[precision].values()]
    assert len(names) == len(set(names))
