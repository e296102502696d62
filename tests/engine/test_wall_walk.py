"""The CPU wall loops walk the walls in interleaved runs (``spread_wall``), so that two threads
share the wet walls evenly. Whatever the count, the walk must reach every wall exactly once:
checked against the plain index range, including counts below, at and around the run count."""

from collections import Counter

import pytest

from engine.backends.cpu_kernels import SPREAD, spread_rows, spread_wall


@pytest.mark.parametrize("nb", [0, 1, 7, SPREAD - 1, SPREAD, SPREAD + 1, 1000, 24463])
def test_the_interleaved_walk_reaches_every_wall_once(nb):
    rows = spread_rows(nb)
    seen = Counter(b for b in (spread_wall(k, rows) for k in range(SPREAD * rows)) if b < nb)
    assert sorted(seen) == list(range(nb)) and set(seen.values()) <= {1}


def test_each_half_of_the_walk_covers_every_part_of_the_wall():
    # prange gives two threads the two halves of k: each must hold walls from every run.
    nb = 24463
    rows = spread_rows(nb)
    half = SPREAD * rows // 2
    for ks in (range(half), range(half, SPREAD * rows)):
        runs = {spread_wall(k, rows) // rows for k in ks if spread_wall(k, rows) < nb}
        assert runs == set(range(SPREAD))
