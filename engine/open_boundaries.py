"""Open boundaries at run time: the zone table the kernels read, the inlets' speeds at a time,
and the ledger of particles made and removed.

The buffer particles live among the fluid (rows ``nb .. nb + nfa``) with their zone in
``kind`` (1-based; 0 is fluid). Each step (``Backend.step``): after the fluid is sorted, every
buffer particle takes its density and velocity from the fluid (``buffer_state_at``); the
predictor and corrector carry it at that velocity; after the corrector the zones move particles
between fluid and buffer, remove those that left and make new inlet particles in the free slots
past the active ones (``zone_transition_at``). Storage is preallocated: ``headroom`` free slots
(``engine.case.open_boundaries.default_headroom``); a run that needs more stops and says so.

An outlet that imposes its outflow is a pump: its buffer particles are removed at its far side,
so moving them at the imposed speed removes the imposed flow only while the buffer is full. The
fluid follows a buffer through the pressure deficit of the gaps it leaves, which it needs to
flow at all, so at the imposed speed the buffer stays thinner than full and takes less (89 % of
the flow in a tank's drain and in a drain under a jet). The pump's buffer therefore moves at
the imposed speed times its full count over its count now (at most ``PUMP_BOOST`` times): it
removes the imposed flow whatever its fill, and its fill settles where the gaps draw that flow.
"""

from __future__ import annotations

import math

import numpy as np

from engine.backends.interactions import (INLET, LEDGER_SIZE, OUTLET, Z_COLUMNS, Z_CORNER,
                                          Z_DEPTH, Z_EDGE1, Z_EDGE2, Z_IMPOSED, Z_LEN1, Z_LEN2,
                                          Z_LEVEL, Z_NORMAL)
from engine.case.open_boundaries import buffer_layers, default_headroom

# The ledger's entries, in the order the kernels count them.
LEDGER = ("made", "removed", "buffer_to_fluid", "fluid_to_buffer", "fluid_removed")
assert len(LEDGER) == LEDGER_SIZE
# A pump's buffer moves at most this many times its imposed speed (a nearly empty one, above
# which the water has run dry, would otherwise fling its last particles out).
PUMP_BOOST = 4.0


class OpenBoundaryZones:
    """The zones of a case as the kernels read them."""

    def __init__(self, case, zone: np.ndarray):
        """``zone``: each particle's zone at the start (0 fluid, k + 1 zone k's buffer)."""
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
        self.full = buffer_counts(zone, len(ob.zones))
        self.pumps = [k for k, z in enumerate(ob.zones) if z.type == "outlet" and z.imposed()]

    def at(self, t: float, counts=None) -> np.ndarray:
        """The zones' speeds through their faces at time ``t`` (0 where none is imposed); a
        pump's scaled by its buffer's full count over its count now (``counts``: each zone's
        buffer count, ``Backend.buffer_held``, needed when there are pumps)."""
        dim = self.case.dimension
        for k, z in enumerate(self.zones_def):
            self.speed[k] = z.speed(dim, self.case.dp, t)
        for k in self.pumps:
            held = max(int(counts[k]), 1)
            self.speed[k] *= min(self.full[k] / held, PUMP_BOOST)
        return self.speed


def buffer_counts(zone: np.ndarray, n_zones: int) -> np.ndarray:
    """Each zone's buffer particles, from every particle's zone (0 fluid, k + 1 zone k)."""
    return np.bincount(np.asarray(zone, np.int64), minlength=n_zones + 1)[1:]


def ledger_start(zone: np.ndarray, n_zones: int) -> np.ndarray:
    """The open boundaries' counts at the start: the ledger at zero, then each zone's buffer
    particles."""
    return np.concatenate([np.zeros(LEDGER_SIZE, np.int64), buffer_counts(zone, n_zones)])


def storage_full_message(capacity: int, headroom: int) -> str:
    return (f"open boundaries: the particle storage is full ({capacity:,} slots, "
            f"{headroom:,} of them headroom for the inflow); raise open_boundaries.headroom")


def ledger(counts) -> dict:
    return {name: int(c) for name, c in zip(LEDGER, counts)}
