"""Tait equation of state (English et al. 2022, Eq. 7).

``P = B ((rho/rho0)^gamma - 1)`` with ``B = c0^2 rho0 / gamma`` and gamma = 7 (water).
"""

import numpy as np

from engine.literals import ONE

GAMMA = 7


def tait_b(c0, rho0):
    """Stiffness ``B = c0^2 rho0 / gamma`` [Pa]."""
    return c0 * c0 * rho0 / GAMMA


def tait_pressure(rho, b_coef, inv_rho0):
    """Pressure from density, Eq. 7, with gamma = 7 as products (no pow) [Pa]."""
    x = rho * inv_rho0
    x2 = x * x
    return b_coef * (x2 * x2 * x2 * x - ONE)


def tait_density(pressure, b_coef, rho0):
    """Inverse of Eq. 7: density for a pressure [kg/m^3]. Scalars or arrays: the set-up fills
    with it, and the kernels compile it for the open boundaries' hydrostatic buffers."""
    return rho0 * (1.0 + pressure / b_coef) ** (1.0 / GAMMA)


def hydrostatic_density(depth, rho0, gravity, b_coef):
    """Density of still water at ``depth`` below the free surface, consistent with Eq. 7."""
    return tait_density(rho0 * gravity * np.maximum(depth, 0.0), b_coef, rho0)


def tait_internal_energy(rho, b_coef, rho0):
    """Elastic energy per unit mass stored by compression, ``e = int p / rho^2 d rho`` from rho0
    [J/kg]: ``(B / rho0) ((r^(gamma-1) - 1) / (gamma - 1) + 1/r - 1)`` with ``r = rho/rho0``
    (``r^6`` as products, gamma = 7). Scalars or arrays; the GPU compiles it as a device function.
    Zero at rho0 and positive either side, so kinetic + potential + this is what a
    dissipative scheme may only lose."""
    r = rho / rho0
    r2 = r * r
    return (b_coef / rho0) * ((r2 * r2 * r2 - 1.0) / (GAMMA - 1) + 1.0 / r - 1.0)
