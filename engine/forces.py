"""Pair terms of the continuity and momentum equations (English et al. 2022, Eqs. 1, 3-6).

Every function takes scalars so that one source serves 2D and 3D, the CPU (``numba.njit``) and
the GPU (``numba.cuda.jit(device=True)``). Notation: ``r_ij = r_i - r_j``, ``v_ij = v_i - v_j``,
``vdotr = v_ij . r_ij``, ``r2 = |r_ij|^2``, ``F`` the kernel gradient factor
(``grad_i W_ij = F r_ij``, ``F <= 0``), ``eta2 = 0.01 h^2``.
"""

from engine.literals import ONE, SEVENTH, ZERO

# Binomial series of (1 + x)^(1/7) - 1 (see hydrostatic_density_difference).
_B1 = (SEVENTH - 1.0) / 2.0
_B2 = (SEVENTH - 2.0) / 3.0
_B3 = (SEVENTH - 3.0) / 4.0
_B4 = (SEVENTH - 4.0) / 5.0
_B5 = (SEVENTH - 5.0) / 6.0
_SERIES_LIMIT = 0.1


def continuity_term(mass_j, vdotr, fac):
    """``m_j v_ij . grad_i W_ij``: the convective part of Eq. 1 [kg/(m^3 s)]."""
    return mass_j * vdotr * fac


def density_diffusion_term(drho, r2, fac, vol_j, diff_coef, eta2):
    """Density diffusion of Eq. 1: ``2 delta h c0 psi_ij . grad_i W_ij V_j`` [kg/(m^3 s)].

    ``psi_ij = drho r_ji/(r2 + eta2)`` with ``drho = rho_j - rho_i`` for Molteni & Colagrossi
    (Eq. 3) or ``(rho_j - rho_i) - (rho^H_j - rho^H_i)`` for Fourtakas et al. (Eq. 4, see
    :func:`hydrostatic_density_difference`); ``diff_coef = 2 delta h c0``. Since
    ``r_ji . r_ij = -r2`` and ``F <= 0`` the term has the sign of ``drho``: it moves ``rho_i``
    towards ``rho_j``.
    """
    return -diff_coef * drho * r2 * fac * vol_j / (r2 + eta2)


def hydrostatic_density_difference(x, rho_i):
    """Hydrostatic part ``rho^H_j - rho^H_i`` of Eq. 4, taken about particle i's own state.

    For a column obeying Eq. 7 with ``P_j - P_i = rho0 g (z_i - z_j)`` this is exactly
    ``rho_i ((1 + x)^(1/gamma) - 1)`` with ``x = rho0 g (z_i - z_j) / B * (rho0/rho_i)^gamma``.
    Where ``rho_i = rho0`` (the free surface) it is the paper's expression
    ``rho0 ((1 + rho0 g z_ij / B)^(1/gamma) - 1)``; deeper down the paper's form leaves a few per
    cent of the hydrostatic difference to diffuse, this form none.

    ``(1 + x)^(1/7) - 1`` is evaluated by its binomial series (six terms, relative truncation
    error below 1e-7 for ``|x| < 0.1``; ``|x|`` is about 0.03 for ``c0 = 10 sqrt(gH)``) and by
    ``pow`` beyond, because a ``pow`` per pair would cost more than the rest of the interaction.
    """
    if abs(x) < _SERIES_LIMIT:
        s = ONE + _B5 * x
        s = ONE + _B4 * x * s
        s = ONE + _B3 * x * s
        s = ONE + _B2 * x * s
        s = ONE + _B1 * x * s
        return rho_i * SEVENTH * x * s
    return rho_i * ((ONE + x) ** SEVENTH - ONE)


def hydrostatic_scale(rho_i, rho0):
    """``(rho0/rho_i)^gamma`` for gamma = 7: the per-particle factor of the Fourtakas term."""
    r = rho0 / rho_i
    r2 = r * r
    return r2 * r2 * r2 * r


def artificial_viscosity(vdotr, r2, h, alpha_c0, rhobar, eta2):
    """Monaghan's ``Pi_ij`` of Eq. 6 [m^5/(kg s^2)]: ``-alpha cbar mu_ij / rhobar`` when approaching.

    ``mu_ij = h v_ij . r_ij/(r2 + eta2)``; ``alpha_c0 = alpha c0`` (``cbar = c0``, as DualSPHysics).
    """
    # min() rather than a branch: approach or recession is a coin toss per pair, and a
    # mispredicted branch costs more than the arithmetic it would skip.
    mu = h * min(vdotr, ZERO) / (r2 + eta2)
    return -alpha_c0 * mu / rhobar


def momentum_factor(p_i, p_j, inv_rho_i, inv_rho_j, pi_ij, mass_j, fac):
    """Scalar ``S`` with ``dv_i/dt += S r_ij``: Eq. 5, ``-m_j ((P_i+P_j)/(rho_i rho_j) + Pi_ij) F``,
    from the inverse densities (the caller needs ``1/rho_j`` for the volume as well)."""
    return -mass_j * ((p_i + p_j) * inv_rho_i * inv_rho_j + pi_ij) * fac


def viscous_dt_rate(vdotr, r2, h, eta2):
    """``|h v_ij . r_ij/(r2 + eta2)|`` [m/s]: the pair's share of the acoustic time-step limit."""
    return abs(h * vdotr / (r2 + eta2))


def concentration_sums(gx, gy, gz, divr, vol_fac, rx, ry, rz, r2):
    """Pair ``j``'s share of particle shifting's sums (Eq. 14), added to the running ones:
    the concentration gradient ``grad C_i = sum_j V_j grad_i W_ij`` (``vol_fac = V_j F``) and
    the position divergence ``div r_i = sum_j V_j r_ji . grad_i W_ij = -sum_j V_j F r2``."""
    return gx + vol_fac * rx, gy + vol_fac * ry, gz + vol_fac * rz, divr - vol_fac * r2
