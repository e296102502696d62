"""Open boundaries at run time: the zone table the kernels read, the inlets' speeds at a time,
and the ledger of particles made and removed.

The buffer particles live among the fluid (rows ``nb .. nb + nfa``) with their zone in
``kind`` (1-based; 0 is fluid). Each step (``Backend.step``): after the fluid is sorted, every
buffer particle takes its density and velocity from the fluid (``buffer_state_at``); the
predictor and corrector carry it at that velocity; after the corrector the zones move particles
between fluid and buffer, remove those that left and make new inlet particles in the free slots
past the active ones (``zone_transition_at``). Storage is preallocated: ``headroom`` free slots
(``engine.case.open_boundaries.default_headroom``); a run that needs more stops and says so.
"""

from __future__ import annotations

import math

import numpy as np

from engine.backends.interactions import (INLET, OUTLET, Z_COLUMNS, Z_CORNER, Z_DEPTH, Z_EDGE1,
                                          Z_EDGE2, Z_IMPOSED, Z_LEN1, Z_LEN2, Z_LEVEL,
                                          Z_NORMAL)
from engine.case.open_boundaries import buffer_layers, default_headroom

# The ledger's entries, in the order the kernels count them.
LEDGER = ("made", "removed", "buffer_to_fluid", "fluid_to_buffer", "fluid_removed")


class OpenBoundaryZones:
    """The zones of a case as the kernels read them."""

    def __init__(self, case):
        ob = case.open_boundaries
        self.case, self.zones_def = case, ob.zones
        dim = case.dimension
        self.table = np.zeros((len(ob.zones), Z_COLUMNS))
        self.types = np.array([INLET if z.type == "inlet" else OUTLET for z in ob.zones],
                              np.int64)
        for k, z in enumerate(ob.zones):
            o, n, e1, e2, (l1, l2) = z.frame(dim)
            row = self.table[k]
            row[Z_CORNER:Z_CORNER + 3], row[Z_NORMAL:Z_NORMAL + 3] = o, n
            row[Z_EDGE1:Z_EDGE1 + 3], row[Z_EDGE2:Z_EDGE2 + 3] = e1, e2
            row[Z_LEN1], row[Z_LEN2] = l1, l2
            row[Z_DEPTH] = buffer_layers(case) * case.dp
            row[Z_LEVEL] = math.nan if z.level is None else z.level
            row[Z_IMPOSED] = float(z.imposed())
        self.speed = np.zeros(len(ob.zones))
        self.headroom = default_headroom(case)

    def at(self, t: float) -> np.ndarray:
        """The zones' imposed speeds through their faces at time ``t`` (0 where none is)."""
        dim = self.case.dimension
        for k, z in enumerate(self.zones_def):
            self.speed[k] = z.speed(dim, t)
        return self.speed


def storage_full_message(capacity: int, headroom: int) -> str:
    return (f"open boundaries: the particle storage is full ({capacity:,} slots, "
            f"{headroom:,} of them headroom for the inflow); raise open_boundaries.headroom")


def ledger(counts) -> dict:
    return {name: int(c) for name, c in zip(LEDGER, counts)}
