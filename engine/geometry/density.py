"""Initial density: hydrostatic (Eq. 7) in the fluid, rho0 in the walls."""

from __future__ import annotations

import numpy as np

from engine.case import Case
from engine.eos import hydrostatic_density, tait_b
from engine.geometry.lattice import lattice_origin

FLUID = 1
BOUNDARY = 0


def _surface_height_columns(fluid: np.ndarray, dp: float, origin):
    """Free-surface height (top particle + dp/2) of each horizontal lattice column of fluid;
    returns the heights and the index of the first column."""
    horiz = np.floor((fluid[:, :-1] - origin[:-1]) / dp).astype(np.int64)
    lo = horiz.min(axis=0)
    shape = tuple(horiz.max(axis=0) - lo + 1)
    top = np.full(shape, -np.inf)
    np.maximum.at(top, tuple((horiz - lo).T), fluid[:, -1] + 0.5 * dp)
    return top, lo


def initial_density(case: Case, pos: np.ndarray, kind: np.ndarray) -> np.ndarray:
    """Hydrostatic density (Eq. 7) below the free surface of the fluid column above each fluid
    particle. Boundary particles start at rho0, as in DualSPHysics: with DBC the fluid then
    compresses them until they hold it (which opens the gap the paper describes, Sect. 3); with
    mDBC the first ghost correction sets every wet one, and a dry one rightly stays at rest
    pressure."""
    rho = np.full(len(pos), case.fluid.rho0)
    fluid = kind == FLUID
    if not fluid.any():
        return rho
    dp = case.dp
    origin = lattice_origin(case)
    top, lo = _surface_height_columns(pos[fluid], dp, origin)
    idx = tuple((np.floor((pos[fluid, :-1] - origin[:-1]) / dp).astype(np.int64) - lo).T)
    depth = top[idx] - pos[fluid, -1]
    rho[fluid] = hydrostatic_density(depth, case.fluid.rho0, case.gravity_magnitude,
                                     tait_b(case.c0, case.fluid.rho0))
    return rho


