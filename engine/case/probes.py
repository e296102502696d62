"""Probes sampled during a run: what each measures, where, in which units."""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field

from engine.case.base import StrictModel, Vector

ProbeName = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")


class PressureProbe(StrictModel):
    """Shepard-normalised pressure of the fluid at a point."""
    type: Literal["pressure"] = "pressure"
    name: str = ProbeName
    position: Vector = Field(description="Point (x, z) or (x, y, z) [m].")


class WaterHeightProbe(StrictModel):
    """Free-surface elevation along a vertical line, from the kernel-summed fluid volume."""
    type: Literal["water_height"] = "water_height"
    name: str = ProbeName
    position: Vector = Field(description="Horizontal position: (x) in 2D, (x, y) in 3D [m].")
    z_min: float | None = Field(None, description="Bottom of the search line [m]; default the "
                                                  "domain bottom.")
    z_max: float | None = Field(None, description="Top of the search line [m]; default the "
                                                  "domain top.")


class KineticEnergyProbe(StrictModel):
    """Total kinetic energy of the fluid (per metre of width in 2D)."""
    type: Literal["kinetic_energy"] = "kinetic_energy"
    name: str = ProbeName


class WallPressureProbe(StrictModel):
    """Pressure on a solid's surface, where a physical sensor sits (docs/validation.md).

    With mDBC it reads the wall itself: the fluid's normal force on the wall particles under
    the sensor over the area they stand for (engine.sensors), averaged over the sensor's face
    and linearly interpolated across one spacing at its rim; with DBC, which has
    no pressure on the surface, it reads the fluid (Shepard) at the sensor moved h into the
    fluid along the wall's normal, as DualSPHysics does, and says so in the result."""
    type: Literal["wall_pressure"] = "wall_pressure"
    name: str = ProbeName
    position: Vector = Field(description="The sensor's centre on a solid's wetted surface "
                                         "[m]; within dp/2 of it (it is projected onto it).")
    diameter: float = Field(0.0, ge=0, description="Sensor diameter [m] (the face it averages "
                                                   "over); 0: a point. Default 0.")
    sampling: Literal["mean", "instant"] = Field(
        "mean", description="mean: each sample is the time average over the probe interval "
                            "ending at it (a sensor's integration time; dry instants count as "
                            "0 Pa), and the instantaneous values are kept as the raw series; "
                            "instant: the value at the sample time. Default mean.")


class SurgeFrontProbe(StrictModel):
    """Leading edge of the fluid along a horizontal axis (a dam-break surge front).

    Rule: the active fluid particles (those below ``z_max`` if given) are sorted along the axis,
    in ``direction``; from the rearmost one, the front is the last particle reached before the
    first gap wider than ``max_gap`` between neighbours along the axis, plus dp/2 (the edge of
    its volume). Spray and drops ahead of that gap are not the front."""
    type: Literal["surge_front"] = "surge_front"
    name: str = ProbeName
    axis: Literal["x", "y"] = Field("x", description="Horizontal axis of the front (y: 3D "
                                                     "only). Default x.")
    direction: Literal["increasing", "decreasing"] = Field(
        "increasing", description="Way the front moves along the axis. Default increasing.")
    z_max: float | None = Field(None, description="Only fluid below this elevation counts [m]; "
                                                  "default: all.")
    max_gap: float | None = Field(None, gt=0, description="Widest gap along the axis still "
                                                          "connected [m]; default the kernel "
                                                          "support 2h.")


Probe = Annotated[Union[PressureProbe, WaterHeightProbe, KineticEnergyProbe, WallPressureProbe,
                        SurgeFrontProbe],
                  Field(discriminator="type")]

