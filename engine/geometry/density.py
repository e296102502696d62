"""Initial density: hydrostatic (Eq. 7) in the fluid, rho0 in the walls."""

from __future__ import annotations

import numpy as np

from engine.case import Case
from engine.eos import hydrostatic_density, tait_b

FLUID = 1
BOUNDARY = 0


def free_surface_above(fluid: np.ndarray, dp: float, origin) -> np.ndarray:
    """Height of the free surface above each fluid point: the top of the unbroken run of fluid
    above it in its lattice column, plus dp/2. A gap of more than half a spacing ends a run, so
    a pool under a falling column, or under a ledge of water held up by a solid, gets its own
    surface, not the column's."""
    column = np.floor((fluid[:, :-1] - origin[:-1]) / dp).astype(np.int64)
    z = fluid[:, -1]
    order = np.lexsort((z, *column.T[::-1]))
    col, zs = column[order], z[order]
    new_run = np.ones(len(zs), bool)
    new_run[1:] = np.any(col[1:] != col[:-1], axis=1) | (zs[1:] - zs[:-1] > 1.5 * dp)
    starts = np.nonzero(new_run)[0]
    tops = np.maximum.reduceat(zs, starts)
    run = np.cumsum(new_run) - 1
    out = np.empty(len(zs))
    out[order] = tops[run] + 0.5 * dp
    return out


def initial_density(case: Case, kind: np.ndarray, z: np.ndarray,
                    surface: np.ndarray) -> np.ndarray:
    """Hydrostatic density (Eq. 7) of each fluid particle below the free surface above it
    (``surface``, one per fluid particle, from :func:`free_surface_above`); ``z`` the heights.
    Boundary particles start at rho0, as in DualSPHysics: with DBC the fluid then compresses
    them until they hold it (which opens the gap the paper describes, Sect. 3); with mDBC the
    first ghost correction sets every wet one, and a dry one rightly stays at rest pressure."""
    rho = np.full(len(kind), case.fluid.rho0)
    fluid = kind == FLUID
    rho[fluid] = hydrostatic_density(surface - z[fluid], case.fluid.rho0,
                                     case.gravity_magnitude, tait_b(case.c0, case.fluid.rho0))
    return rho
