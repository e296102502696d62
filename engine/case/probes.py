"""Probes sampled during a run: what each measures, where, in which units."""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field

from engine.case.base import StrictModel, Vector

class PressureProbe(StrictModel):
    """Shepard-normalised pressure of the fluid at a point."""
    type: Literal["pressure"] = "pressure"
    name: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")
    position: Vector = Field(description="Point (x, z) or (x, y, z) [m].")


class WaterHeightProbe(StrictModel):
    """Free-surface elevation along a vertical line, from the kernel-summed fluid volume."""
    type: Literal["water_height"] = "water_height"
    name: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")
    position: Vector = Field(description="Horizontal position: (x) in 2D, (x, y) in 3D [m].")
    z_min: float | None = Field(None, description="Bottom of the search line [m]; default the "
                                                  "domain bottom.")
    z_max: float | None = Field(None, description="Top of the search line [m]; default the "
                                                  "domain top.")


class KineticEnergyProbe(StrictModel):
    """Total kinetic energy of the fluid (per metre of width in 2D)."""
    type: Literal["kinetic_energy"] = "kinetic_energy"
    name: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")


Probe = Annotated[Union[PressureProbe, WaterHeightProbe, KineticEnergyProbe],
                  Field(discriminator="type")]

