"""The feature set of a run: what the kernels are specialised for, and the run's scalar constants.

A :class:`Features` value decides at compile time which code exists in the kernels (dimension,
boundary method, density-diffusion variant, precision, probe kinds). Everything else about a case
(sizes, speeds, coefficients) travels at run time in :class:`Params`, so two cases with the same
features share one compiled variant.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

from engine.case import Case
from engine.eos import tait_b
from engine.kernels import wendland_alpha, wendland_grad_coef
from engine.neighbours import Grid

DIFFUSION_CODES = {"none": 0, "molteni": 1, "fourtakas": 2}


@dataclass(frozen=True)
class Features:
    dim: int
    boundary: str        # "dbc" | "mdbc"
    diffusion: str       # "none" | "molteni" | "fourtakas"
    precision: str       # "float64" | "float32"
    probes: tuple[str, ...] = ()
    no_penetration: bool = False   # mDBC: fluid kept out of the walls in the corrector
    inside_count: bool = False     # fluid inside solids counted in the corrector
    moving: bool = False           # some solid has a prescribed motion
    wall_diffusion: bool = False   # mDBC: density diffusion between fluid and walls too
    shifting: bool = False         # Fick particle shifting in the corrector
    open_boundaries: bool = False  # inlets/outlets: buffer particles move as the zones say

    @property
    def predictor_stage(self) -> "Features":
        """The features of a step's first force evaluation: shifting's sums are read only by
        the corrector, after the second one, so the first leaves them out."""
        return replace(self, shifting=False)

    @property
    def near_wall(self) -> bool:
        """The fluid loop records each particle's nearest boundary particle."""
        return self.no_penetration or self.inside_count

    @classmethod
    def from_case(cls, case: Case) -> "Features":
        diffusion = case.physics.density_diffusion
        scheme = diffusion.scheme if diffusion.delta > 0 else "none"
        kinds = tuple(sorted({p.type for p in case.probes}))
        mdbc = case.physics.boundary == "mdbc"
        return cls(case.dimension, case.physics.boundary, scheme, case.physics.precision, kinds,
                   no_penetration=mdbc and case.physics.no_penetration,
                   inside_count=case.guards.max_inside_fraction is not None,
                   moving=any(s.motion is not None for s in case.geometry.solids),
                   wall_diffusion=mdbc and scheme != "none" and diffusion.walls,
                   shifting=case.physics.shifting.scheme == "fick",
                   open_boundaries=case.open_boundaries is not None)

    @property
    def variant(self) -> str:
        """Name of the compiled kernel variant, e.g. ``2d-mdbc-fourtakas-float64``."""
        flags = ("-np" if self.no_penetration else "") + ("-in" if self.inside_count else "") \
            + ("-mv" if self.moving else "") + ("-wd" if self.wall_diffusion else "") \
            + ("-sh" if self.shifting else "") + ("-ob" if self.open_boundaries else "")
        return f"{self.dim}d-{self.boundary}-{self.diffusion}-{self.precision}{flags}"

    def active(self) -> list[str]:
        out = [f"{self.dim}D", self.boundary.upper(), "symplectic", "wendland", "tait",
               "artificial-viscosity"]
        if self.diffusion != "none":
            out.append(f"density-diffusion-{self.diffusion}")
        if self.no_penetration:
            out.append("no-penetration")
        if self.inside_count:
            out.append("inside-solid-count")
        if self.moving:
            out.append("moving-boundaries")
        if self.wall_diffusion:
            out.append("wall-density-diffusion")
        if self.shifting:
            out.append("particle-shifting-fick")
        if self.open_boundaries:
            out.append("open-boundaries")
        out.append(self.precision)
        out += [f"probe-{k}" for k in self.probes]
        return out


class Params(NamedTuple):
    """Scalar constants of a run, passed to every kernel (SI units)."""
    h: float
    inv_h: float
    support2: float          # (2h)^2
    alpha_d: float           # Wendland normalisation
    grad_coef: float         # -5 alpha_D / h^2
    eta2: float              # 0.01 h^2
    mass: float              # particle mass [kg] (per metre in 2D)
    rho0: float
    inv_rho0: float
    b_coef: float            # Tait stiffness B
    c0: float
    alpha_c0: float          # alpha * c0 (fluid-fluid viscosity)
    alpha_c0_bound: float    # alpha * factor * c0 (fluid-boundary)
    diff_coef: float         # 2 delta h c0
    hydro_coef: float        # rho0 / B (Fourtakas hydrostatic term)
    gx: float
    gy: float
    gz: float
    ox: float                # grid origin
    oy: float
    oz: float
    cell: float              # cell size 2h
    inv_cell: float
    cond_max: float          # mDBC condition-number limit
    wall_reach2: float       # mDBC: a wall particle with fluid nearer than this gets its density
    contact: float           # dp/2: distance from a wall's interface within which no-penetration acts
    inside_depth: float      # depth behind a wall's interface counted as inside a solid
    wall_floor: float        # least mDBC wall density (rho0, or 0 with wall tension)
    wall_slope: float        # mDBC: 1 for Eq. 12's fitted slope, 0 with pressure cloning
    wall_lift: float         # mDBC: rho0/c0^2 with pressure cloning (hydrostatic lift), else 0
    shift_ah: float          # shifting: A h (Eq. 13's D = A h |u| dt)
    shift_tfs: float         # shifting: free-surface threshold of div r
    shift_inv_span: float    # shifting: 1 / (dim - TFS)
    shift_cap: float         # shifting: largest shift in one step [m]
    rho_min: float           # exclusion range
    rho_max: float
    lo_x: float              # domain bounds
    lo_y: float
    lo_z: float
    hi_x: float
    hi_y: float
    hi_z: float


def make_params(case: Case, grid: Grid) -> Params:
    dim, h = case.dimension, case.h
    rho0, c0 = case.fluid.rho0, case.c0
    b = tait_b(c0, rho0)
    g = case.gravity_vector
    gx, gy, gz = (g[0], 0.0, g[1]) if dim == 2 else tuple(g)
    lo, hi = case.domain_bounds()
    if dim == 2:
        lo, hi = (lo[0], 0.0, lo[1]), (hi[0], 0.0, hi[1])
    alpha = case.physics.viscosity_alpha
    delta = case.physics.density_diffusion.delta
    shifting = case.physics.shifting
    tfs = shifting.threshold(dim)
    cloning = case.physics.mdbc_wall_density == "hydrostatic"
    return Params(
        h=h, inv_h=1.0 / h, support2=4.0 * h * h, alpha_d=wendland_alpha(dim, h),
        grad_coef=wendland_grad_coef(dim, h), eta2=0.01 * h * h,
        mass=rho0 * case.dp ** dim, rho0=rho0, inv_rho0=1.0 / rho0, b_coef=b, c0=c0,
        alpha_c0=alpha * c0, alpha_c0_bound=alpha * case.physics.viscosity_boundary_factor * c0,
        diff_coef=2.0 * delta * h * c0, hydro_coef=rho0 / b, gx=gx, gy=gy, gz=gz,
        ox=grid.origin[0], oy=grid.origin[1], oz=grid.origin[2], cell=grid.cell,
        inv_cell=grid.inv_cell,
        cond_max=case.physics.mdbc_condition_max, wall_reach2=wall_reach(case) ** 2,
        contact=0.5 * case.dp,
        inside_depth=case.guards.inside_depth * case.dp,
        wall_floor=0.0 if case.physics.wall_tension else rho0,
        wall_slope=0.0 if cloning else 1.0, wall_lift=rho0 / c0 ** 2 if cloning else 0.0,
        shift_ah=shifting.coefficient * h, shift_tfs=tfs, shift_inv_span=1.0 / (dim - tfs),
        shift_cap=shifting.max_fraction * case.dp,
        rho_min=case.guards.density_range[0], rho_max=case.guards.density_range[1],
        lo_x=lo[0], lo_y=lo[1], lo_z=lo[2], hi_x=hi[0], hi_y=hi[1], hi_z=hi[2])


def wall_reach(case: Case) -> float:
    """Distance within which a fluid particle makes an mDBC wall particle's density needed in a
    step: the support 2h plus five times the most that the two can approach between the step's
    two force evaluations. That is cfl h/10: dt <= cfl h/(10 |v|max) (``timestep``, where |v|max
    counts the walls' speed) and each of the two moves half a step at most |v|max."""
    return (2.0 + 0.5 * case.physics.cfl) * case.h
