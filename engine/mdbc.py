"""Modified dynamic boundary condition: ghost-node density (English et al. 2022, Eqs. 8-12).

At the ghost node ``g`` of a boundary particle the loops accumulate, over fluid neighbours only,
the first-order consistent system of Eq. 9/10 in a scaled, dimensionless form: positions divided
by ``h`` and kernel gradients multiplied by ``h``. For full support the scaled matrix is close to
``diag(1, -1, -1[, -1])``, so its infinity-norm condition number is a resolution-independent test
of how well the ghost is supported (``physics.mdbc_condition_max`` in the case). With

``A[r][0] = sum_j V_j w_r,  A[r][c] = sum_j V_j w_r (x_jc - x_gc)/h,  b[r] = sum_j V_j rho_j w_r``

where ``w_0 = W_gj`` and ``w_c = h dW_gj/dx_c``, the solution is ``[rho_g, h d_x rho_g, ...]``.
A linear density field is reproduced exactly whatever the neighbour layout.

The functions call no other Python function so that each compiles alone for either target.
"""

import math

from engine.literals import ZERO, ONE

_INF = math.inf
# |det A| against Hadamard's bound (the product of the row norms): below this the matrix is
# singular to round-off. Needed because for a rank-deficient matrix the adjugate vanishes too,
# so adj/det would be round-off over round-off, not a large number.
_SINGULAR = 1e-12


def solve_ghost_system_2d(a00, a01, a02, a10, a11, a12, a20, a21, a22, b0, b1, b2):
    """Solve the scaled 3x3 system of Eq. 9/10 through its inverse.

    Returns ``(rho_g, s_x, s_z, cond)``: the ghost density, the scaled gradient ``h grad rho_g``
    and the infinity-norm condition number of the matrix (infinite when it is singular to
    round-off, ``|det A|`` below 1e-12 of Hadamard's bound).
    """
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    hadamard = math.sqrt((a00 * a00 + a01 * a01 + a02 * a02) * (a10 * a10 + a11 * a11 + a12 * a12)
                         * (a20 * a20 + a21 * a21 + a22 * a22))
    if not abs(det) > _SINGULAR * hadamard:
        return ZERO, ZERO, ZERO, _INF
    inv = ONE / det
    i00 = c00 * inv
    i01 = (a02 * a21 - a01 * a22) * inv
    i02 = (a01 * a12 - a02 * a11) * inv
    i10 = c01 * inv
    i11 = (a00 * a22 - a02 * a20) * inv
    i12 = (a02 * a10 - a00 * a12) * inv
    i20 = c02 * inv
    i21 = (a01 * a20 - a00 * a21) * inv
    i22 = (a00 * a11 - a01 * a10) * inv
    norm_a = max((abs(a00) + abs(a01) + abs(a02)), max((abs(a10) + abs(a11) + abs(a12)), (abs(a20) + abs(a21) + abs(a22))))
    norm_i = max((abs(i00) + abs(i01) + abs(i02)), max((abs(i10) + abs(i11) + abs(i12)), (abs(i20) + abs(i21) + abs(i22))))
    rho_g = i00 * b0 + i01 * b1 + i02 * b2
    s_x = i10 * b0 + i11 * b1 + i12 * b2
    s_z = i20 * b0 + i21 * b1 + i22 * b2
    return rho_g, s_x, s_z, norm_a * norm_i


def solve_ghost_system_3d(a00, a01, a02, a03, a10, a11, a12, a13,
                          a20, a21, a22, a23, a30, a31, a32, a33, b0, b1, b2, b3):
    """Solve the scaled 4x4 system of Eq. 9/10 through its inverse (2x2-minor expansion).

    Returns ``(rho_g, s_x, s_y, s_z, cond)`` as :func:`solve_ghost_system_2d`.
    """
    s0 = a00 * a11 - a10 * a01
    s1 = a00 * a12 - a10 * a02
    s2 = a00 * a13 - a10 * a03
    s3 = a01 * a12 - a11 * a02
    s4 = a01 * a13 - a11 * a03
    s5 = a02 * a13 - a12 * a03
    c5 = a22 * a33 - a32 * a23
    c4 = a21 * a33 - a31 * a23
    c3 = a21 * a32 - a31 * a22
    c2 = a20 * a33 - a30 * a23
    c1 = a20 * a32 - a30 * a22
    c0 = a20 * a31 - a30 * a21
    det = s0 * c5 - s1 * c4 + s2 * c3 + s3 * c2 - s4 * c1 + s5 * c0
    hadamard = math.sqrt((a00 * a00 + a01 * a01 + a02 * a02 + a03 * a03)
                         * (a10 * a10 + a11 * a11 + a12 * a12 + a13 * a13)
                         * (a20 * a20 + a21 * a21 + a22 * a22 + a23 * a23)
                         * (a30 * a30 + a31 * a31 + a32 * a32 + a33 * a33))
    if not abs(det) > _SINGULAR * hadamard:
        return ZERO, ZERO, ZERO, ZERO, _INF
    inv = ONE / det
    i00 = (a11 * c5 - a12 * c4 + a13 * c3) * inv
    i01 = (-a01 * c5 + a02 * c4 - a03 * c3) * inv
    i02 = (a31 * s5 - a32 * s4 + a33 * s3) * inv
    i03 = (-a21 * s5 + a22 * s4 - a23 * s3) * inv
    i10 = (-a10 * c5 + a12 * c2 - a13 * c1) * inv
    i11 = (a00 * c5 - a02 * c2 + a03 * c1) * inv
    i12 = (-a30 * s5 + a32 * s2 - a33 * s1) * inv
    i13 = (a20 * s5 - a22 * s2 + a23 * s1) * inv
    i20 = (a10 * c4 - a11 * c2 + a13 * c0) * inv
    i21 = (-a00 * c4 + a01 * c2 - a03 * c0) * inv
    i22 = (a30 * s4 - a31 * s2 + a33 * s0) * inv
    i23 = (-a20 * s4 + a21 * s2 - a23 * s0) * inv
    i30 = (-a10 * c3 + a11 * c1 - a12 * c0) * inv
    i31 = (a00 * c3 - a01 * c1 + a02 * c0) * inv
    i32 = (-a30 * s3 + a31 * s1 - a32 * s0) * inv
    i33 = (a20 * s3 - a21 * s1 + a22 * s0) * inv
    norm_a = max(max((abs(a00) + abs(a01) + abs(a02) + abs(a03)), (abs(a10) + abs(a11) + abs(a12) + abs(a13))),
                 max((abs(a20) + abs(a21) + abs(a22) + abs(a23)), (abs(a30) + abs(a31) + abs(a32) + abs(a33))))
    norm_i = max(max((abs(i00) + abs(i01) + abs(i02) + abs(i03)), (abs(i10) + abs(i11) + abs(i12) + abs(i13))),
                 max((abs(i20) + abs(i21) + abs(i22) + abs(i23)), (abs(i30) + abs(i31) + abs(i32) + abs(i33))))
    rho_g = i00 * b0 + i01 * b1 + i02 * b2 + i03 * b3
    s_x = i10 * b0 + i11 * b1 + i12 * b2 + i13 * b3
    s_y = i20 * b0 + i21 * b1 + i22 * b2 + i23 * b3
    s_z = i30 * b0 + i31 * b1 + i32 * b2 + i33 * b3
    return rho_g, s_x, s_y, s_z, norm_a * norm_i


def boundary_density(kernel_sum, shepard_sum, rho_g, slope_dot_offset, lift, cond, cond_max,
                     rho0, floor):
    """Density of a boundary particle from its ghost node (Eqs. 11 and 12).

    - no fluid neighbour (``kernel_sum == 0``): rho0, the rest state of a dry wall (the paper
      keeps the previous density; a density left over from an impact then pushes the next
      fluid to arrive with a pressure no fluid holds, the spurious spot of its Fig. 8;
      DualSPHysics sets rho0 too);
    - ill-conditioned system (``cond > cond_max``): the Shepard value ``shepard_sum/kernel_sum``
      of Eq. 11 with zero gradient;
    - otherwise Eq. 12: ``rho_b = rho_g + (r_b - r_g) . grad rho_g`` where
      ``slope_dot_offset = (r_b - r_g) . grad rho_g``.
    Wet, ``lift`` is added in either case: 0 for the paper's rule; the hydrostatic density
    difference over ``r_b - r_g`` for pressure cloning (``physics.mdbc_wall_density``), which
    passes a zero slope. The result is kept at or above ``floor``: rho0 keeps the wall from
    pulling fluid in with a negative pressure; 0 lets it hold the tension the fluid beside it
    holds.
    """
    if kernel_sum == ZERO:
        return rho0
    if cond <= cond_max:
        rho_b = rho_g + slope_dot_offset
    else:
        rho_b = shepard_sum / kernel_sum
    return max(rho_b + lift, floor)
