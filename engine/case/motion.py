"""Prescribed motion of a solid: rotation or translation, from a time series or a sinusoid.

A time series is part of the case (``time`` and ``value`` arrays), so that a case is complete in
itself wherever it is sent; a case file may instead name a CSV ``file``, which loading reads and
inlines (a local path from the CLI or the library; ``refdata:<folder>/<file>`` for the data the
engine ships; the REST API reads no paths). Between samples the value is interpolated linearly.
A series must cover the whole run: one that ends before ``time.end`` is refused rather than held,
because a motion that stops early is almost always a mistake in the file.

Every motion may wait until ``start`` and then grow over ``ramp`` seconds: the displacement or
angle is multiplied by ``(1 - cos(pi s / ramp)) / 2`` for ``s = t - start`` in [0, ramp], so that
velocity and acceleration start from zero.
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field

from engine.case.base import StrictModel, Vector


class Series(StrictModel):
    """Samples of a quantity in time, linearly interpolated between them."""
    time: list[float] | None = Field(None, description="Sample times [s], increasing.")
    value: list[float] | None = Field(None, description="Samples (an angle in ``angle_units``, "
                                                        "or a displacement [m]).")
    file: str | None = Field(None, description="Instead of time/value: a CSV file with a header "
                                               "row, read when the case is loaded (a local "
                                               "path, or refdata:<folder>/<file> for shipped "
                                               "data; not over the REST API).")
    time_column: str = Field("time_s", description="The file's time column. Default time_s.")
    column: str | None = Field(None, description="The file's value column; default the second.")
    scale: float = Field(1.0, description="Factor applied to the values (a sign flip, a unit "
                                          "change) [-]. Default 1.")


class Sinusoid(StrictModel):
    amplitude: float = Field(description="Amplitude (an angle in ``angle_units``, or [m]).")
    period: float = Field(gt=0, description="Period [s].")
    phase: float = Field(0.0, description="Phase [rad]: value = amplitude sin(2 pi (t - start) "
                                          "/ period + phase). Default 0.")


class RotationMotion(StrictModel):
    """Rotation about an axis: in 2D about the point ``axis_point``, a positive angle turning +x
    towards +z (counter-clockwise with x to the right and z up); in 3D about the line through
    ``axis_point`` along ``axis_direction``, right-handed."""
    type: Literal["rotation"] = "rotation"
    axis_point: Vector = Field(description="A point of the axis [m]: (x, z) or (x, y, z).")
    axis_direction: Vector | None = Field(None, description="3D: direction of the axis (any "
                                                            "length but zero).")
    angle: Series | None = Field(None, description="The angle against time.")
    sinusoid: Sinusoid | None = Field(None, description="Or a sinusoidal angle.")
    angle_units: Literal["deg", "rad"] = Field("deg", description="Units of the angle values "
                                                                  "and amplitude. Default deg.")
    start: float = Field(0.0, ge=0, description="Time the motion begins [s]. Default 0.")
    ramp: float = Field(0.0, ge=0, description="Time over which it grows from rest [s]. "
                                               "Default 0.")


class TranslationMotion(StrictModel):
    """Translation along ``direction`` (a piston wave maker)."""
    type: Literal["translation"] = "translation"
    direction: Vector = Field(description="Direction of the motion (any length but zero).")
    displacement: Series | None = Field(None, description="The displacement along the "
                                                          "direction against time [m].")
    sinusoid: Sinusoid | None = Field(None, description="Or a sinusoidal displacement [m].")
    start: float = Field(0.0, ge=0, description="Time the motion begins [s]. Default 0.")
    ramp: float = Field(0.0, ge=0, description="Time over which it grows from rest [s]. "
                                               "Default 0.")


Motion = Annotated[Union[RotationMotion, TranslationMotion], Field(discriminator="type")]
