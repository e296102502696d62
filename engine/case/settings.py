"""Numerical and physical settings of a case: resolution, fluid, physics, guards, time, output."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from engine.case.base import StrictModel, Vector

class Resolution(StrictModel):
    dp: float = Field(gt=0, description="Initial particle spacing [m].")
    h_over_dp: float = Field(2.0, ge=1.0, le=3.0,
                             description="Smoothing length over spacing, h = h_over_dp * dp "
                                         "(the paper: 2 in 2D, 1.3 in 3D). Default 2.")


class SoundSpeed(StrictModel):
    """``c0 = coefsound * sqrt(g * depth)``, or an explicit ``c0``."""
    coefsound: float = Field(10.0, gt=0, le=1000,
                             description="Multiple of the shallow-water wave speed. Default 10.")
    depth: float | None = Field(None, gt=0,
                                description="Reference depth H [m]; default: the height of the "
                                            "fluid regions (highest top minus lowest bottom).")
    c0: float | None = Field(None, gt=0, description="Explicit speed of sound [m/s]; overrides "
                                                     "coefsound and depth.")


class FluidProperties(StrictModel):
    rho0: float = Field(1000.0, gt=0, description="Reference density [kg/m^3]. Default 1000.")
    sound_speed: SoundSpeed = Field(default_factory=SoundSpeed)


class DensityDiffusion(StrictModel):
    scheme: Literal["none", "molteni", "fourtakas"] = Field(
        "fourtakas", description="Density diffusion term of Eq. 1 (Eq. 3 Molteni, Eq. 4 "
                                 "Fourtakas). Default fourtakas.")
    delta: float = Field(0.1, ge=0, le=1, description="Coefficient delta [-]. Default 0.1.")
    walls: bool = Field(False, description="mDBC: also between fluid and wall particles (whose "
                                           "densities are the fluid's, extrapolated), not only "
                                           "within the fluid. Default off.")


class Shifting(StrictModel):
    """Fick particle shifting (Eqs. 13-14, Skillen et al. 2013): each fluid particle is moved
    down its concentration gradient, ``delta r = -A h |u| dt grad C``, in the corrector."""
    scheme: Literal["none", "fick"] = Field("none", description="none, or fick. Default none.")
    coefficient: float = Field(2.0, gt=0, le=10, description="A of Eq. 13 [-]. Default 2, as "
                                                             "the paper.")
    free_surface: float | None = Field(
        None, gt=0, description="Threshold TFS of the particle's position divergence: below "
                                "it a particle is at the free surface and is not shifted; "
                                "between it and the dimension shifting is scaled by "
                                "(div r - TFS)/(dim - TFS) (DualSPHysics' rule). Default 1.5 in "
                                "2D, 2.75 in 3D.")
    max_fraction: float = Field(0.1, gt=0, le=1, description="Largest shift in one step, as a "
                                                             "fraction of dp [-]. Default 0.1.")

    def threshold(self, dim: int) -> float:
        return self.free_surface if self.free_surface is not None else \
            (1.5 if dim == 2 else 2.75)


class Physics(StrictModel):
    boundary: Literal["dbc", "mdbc"] = Field("dbc", description="Boundary method. Default dbc.")
    viscosity_alpha: float = Field(0.01, ge=0, le=1,
                                   description="Artificial viscosity alpha of Eq. 6 [-]. "
                                               "Default 0.01.")
    viscosity_boundary_factor: float = Field(1.0, ge=0, le=1,
                                             description="Multiplier of alpha between fluid and "
                                                         "boundary particles [-]. Default 1.")
    density_diffusion: DensityDiffusion = Field(default_factory=DensityDiffusion)
    cfl: float = Field(0.2, gt=0, le=5, description="CFL number of the variable time step [-]. "
                                                    "Default 0.2.")
    precision: Literal["float64", "float32"] = Field(
        "float64", description="Floating point type of the fields. Positions are always float64 "
                               "so that relative distances stay exact far from the origin.")
    mdbc_condition_max: float = Field(
        100.0, gt=1, description="mDBC: largest condition number of the scaled ghost system "
                                 "(Eq. 9/10) that is solved; above it the Shepard value (Eq. 11) "
                                 "is used. Default 100.")
    mdbc_wall_density: Literal["gradient", "hydrostatic"] = Field(
        "gradient", description="mDBC: how a wall particle's density is carried from its ghost "
                                "node. gradient: the paper's Eq. 12, the ghost's value plus the "
                                "fitted density gradient over the offset (up to 7 dp for the "
                                "deepest layer). hydrostatic: DualSPHysics 5.4's pressure "
                                "cloning, the ghost's value plus the hydrostatic pressure of "
                                "gravity over the offset, rho0 g . (r_b - r_g) (the walls' own "
                                "acceleration is not added), so that the steep gradient of an "
                                "impact front is not carried into the wall. The two agree in "
                                "still water. Default gradient.")
    wall_tension: bool = Field(
        False, description="mDBC: let the walls' extrapolated density fall below rho0, i.e. "
                           "hold the tension of the fluid beside them, instead of flooring it "
                           "at rho0. Default off.")
    shifting: Shifting = Field(default_factory=Shifting)
    no_penetration: bool = Field(
        True, description="mDBC: keep fluid out of the walls. A fluid particle found behind "
                          "the interface of its nearest boundary particle is put back on it and "
                          "loses its velocity towards the wall (mDBC's wall pushes only through "
                          "the extrapolated pressure, which a fast or lonely particle can "
                          "outrun). Default on.")


class Guards(StrictModel):
    density_range: tuple[float, float] = Field(
        (700.0, 1300.0), description="Fluid particles whose density leaves this range are "
                                     "excluded and counted [kg/m^3]. Default 700-1300.")
    dt_floor_factor: float = Field(
        0.01, gt=0, lt=1, description="A time step below this multiple of h/c0 stops the run "
                                      "as diverged [-]. Default 0.01.")
    max_excluded_fraction: float = Field(
        0.05, ge=0, le=1, description="More than this fraction of the fluid excluded for its "
                                      "density stops the run as diverged [-]. Default 0.05.")
    max_exit_rate: float = Field(
        0.5, gt=0, description="Fluid leaving the domain faster than this fraction of the "
                               "fluid per second (over exit_window) stops the run [1/s].")
    exit_window: float = Field(0.1, gt=0, description="Window of the exit rate [s].")
    max_energy_growth: float = Field(
        0.05, gt=0, description="Kinetic + potential + elastic energy rising more than this "
                                "fraction of M (|g| H + c0^2/200) above its lowest value stops "
                                "the run [-]. Default 0.05 (healthy suite cases stay below "
                                "0.025, see docs/stability.md).")
    energy_check_every: int = Field(
        20, ge=0, description="Steps between energy checks; 0 turns the check off.")
    inside_depth: float = Field(
        0.5, gt=0, description="A fluid particle more than this many dp behind the interface of "
                               "its nearest boundary particle counts as inside a solid [dp]. "
                               "Default 0.5.")
    max_inside_fraction: float | None = Field(
        0.01, ge=0, le=1, description="More than this fraction of the fluid inside solids at "
                                      "once stops the run as diverged [-]; null turns the count "
                                      "off. Default 0.01.")


class Time(StrictModel):
    end: float = Field(gt=0, description="Simulated end time [s].")
    output_interval: float = Field(gt=0, description="Interval between particle frames [s].")
    probe_interval: float = Field(gt=0, description="Interval between probe samples [s].")


FRAME_FIELDS = ("velocity", "density", "pressure")


class Output(StrictModel):
    fields: list[Literal["velocity", "density", "pressure"]] = Field(
        default_factory=lambda: list(FRAME_FIELDS),
        description="Fields written per frame besides position, kind and id.")
    vtk: bool = Field(True, description="Write VTK PolyData frames and particles.pvd.")


class Domain(StrictModel):
    min: Vector = Field(description="Lower corner [m]. Particles leaving the domain are excluded.")
    max: Vector = Field(description="Upper corner [m].")


