"""Shapes of fluid regions and solids: boxes, 2D polygons, tanks (walls around an interior)."""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field

from engine.case.base import StrictModel, Vector
from engine.case.motion import Motion

MOTION = Field(None, description="Solids only: a prescribed rotation or translation; without "
                                 "one the solid is fixed. Default none.")


class BoxShape(StrictModel):
    """An axis-aligned box (a rectangle in 2D)."""
    type: Literal["box"] = "box"
    name: str = Field("", description="Label used in messages and outputs.")
    min: Vector = Field(description="Lower corner [m]: (x, z) in 2D, (x, y, z) in 3D.")
    max: Vector = Field(description="Upper corner [m].")
    motion: Motion | None = MOTION


class PolygonShape(StrictModel):
    """A simple polygon (2D only), vertices in order; it is closed automatically."""
    type: Literal["polygon"] = "polygon"
    name: str = Field("", description="Label used in messages and outputs.")
    vertices: list[Vector] = Field(min_length=3, description="Vertices (x, z) [m].")
    motion: Motion | None = MOTION


class TankShape(StrictModel):
    """Container walls around an interior box; the faces listed in ``open`` have no wall."""
    type: Literal["tank"] = "tank"
    name: str = Field("", description="Label used in messages and outputs.")
    min: Vector = Field(description="Lower corner of the interior [m].")
    max: Vector = Field(description="Upper corner of the interior [m].")
    open: list[str] = Field(default_factory=lambda: ["top"],
                            description="Faces without a wall: left, right, bottom, top "
                                        "(and front, back in 3D; y = min is front). Default: top.")
    motion: Motion | None = MOTION


FluidShape = Annotated[Union[BoxShape, PolygonShape], Field(discriminator="type")]
SolidShape = Annotated[Union[TankShape, BoxShape, PolygonShape], Field(discriminator="type")]


def shape_bounds(shape) -> tuple[list[float], list[float]]:
    """Axis-aligned bounds of a shape (a tank's include its walls only in geometry.py)."""
    if isinstance(shape, PolygonShape):
        xs = [v[0] for v in shape.vertices]
        zs = [v[1] for v in shape.vertices]
        return [min(xs), min(zs)], [max(xs), max(zs)]
    return list(shape.min), list(shape.max)


def tank_outer_bounds(tank: TankShape, thickness: float, dim: int):
    """Bounds of a tank including the walls on its closed faces."""
    lo, hi = list(tank.min), list(tank.max)
    lo_faces = {2: ("left", "bottom"), 3: ("left", "front", "bottom")}[dim]
    hi_faces = {2: ("right", "top"), 3: ("right", "back", "top")}[dim]
    for axis in range(dim):
        if lo_faces[axis] not in tank.open:
            lo[axis] -= thickness
        if hi_faces[axis] not in tank.open:
            hi[axis] += thickness
    return lo, hi


def solid_reach(case, shape) -> tuple[list, list]:
    """Bounds of a shape (a tank with its walls), over the whole run for a moving solid: the
    automatic domain holds it wherever it goes, and a given domain must."""
    if isinstance(shape, TankShape):
        lo, hi = tank_outer_bounds(shape, case.boundary_layers * case.dp, case.dimension)
    else:
        lo, hi = shape_bounds(shape)
    if getattr(shape, "motion", None) is None:
        return lo, hi
    from engine.motion import swept_bounds   # engine.motion builds on this package
    return swept_bounds(shape.motion, case.dimension, lo, hi, case.time.end)
