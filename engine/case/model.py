"""The case model: geometry, settings and probes together, with the quantities derived from them."""

from __future__ import annotations

import math
from functools import cached_property
from typing import Literal

from pydantic import Field, ValidationError, model_validator

from engine.case.base import StrictModel, Vector
from engine.case.checks import consistency_errors
from engine.case.open_boundaries import OpenBoundaries, buffer_bounds
from engine.case.probes import Probe
from engine.case.settings import (Domain, FluidProperties, Guards, Output, Physics, Resolution,
                                  Time)
from engine.case.shapes import FluidShape, SolidShape, shape_bounds, solid_reach


class Geometry(StrictModel):
    fluid: list[FluidShape] = Field(min_length=1, description="Fluid regions: boxes, 2D polygons.")
    solids: list[SolidShape] = Field(default_factory=list,
                                     description="Walls and obstacles: tanks, boxes, 2D polygons. "
                                                 "Solids take precedence over fluid where they "
                                                 "overlap (an obstacle carves the water).")


class Case(StrictModel):
    """A simulation case. Units: SI throughout."""
    name: str = Field("case", min_length=1, max_length=80, description="Short name.")
    description: str = Field("", max_length=2000)
    dimension: Literal[2, 3] = Field(description="2 (x, z) or 3 (x, y, z); z is vertical.")
    resolution: Resolution
    domain: Domain | None = Field(None, description="Simulation bounds; default: the bounding box "
                                                    "of the geometry, with the height above it "
                                                    "doubled for splashes.")
    gravity: Vector | None = Field(None, description="Gravity [m/s^2]; default (0, -9.81) in 2D, "
                                                     "(0, 0, -9.81) in 3D.")
    fluid: FluidProperties = Field(default_factory=FluidProperties)
    geometry: Geometry
    physics: Physics = Field(default_factory=Physics)
    guards: Guards = Field(default_factory=Guards)
    time: Time
    probes: list[Probe] = Field(default_factory=list)
    open_boundaries: OpenBoundaries | None = Field(
        None, description="Inlets and outlets; default none (a closed volume of water).")
    output: Output = Field(default_factory=Output)

    @model_validator(mode="after")
    def _check_consistency(self) -> "Case":
        errors = consistency_errors(self)
        if errors:
            raise ValidationError.from_exception_data("Case", errors)
        return self

    # Derived quantities -------------------------------------------------------------------
    @property
    def dp(self) -> float:
        return self.resolution.dp

    @property
    def h(self) -> float:
        return self.resolution.h_over_dp * self.resolution.dp

    @property
    def gravity_vector(self) -> list[float]:
        if self.gravity is not None:
            return list(self.gravity)
        return [0.0, -9.81] if self.dimension == 2 else [0.0, 0.0, -9.81]

    @property
    def boundary_layers(self) -> int:
        """Wall thickness in particle layers: enough to cover the kernel support 2h."""
        return int(math.ceil(2.0 * self.resolution.h_over_dp - 1e-9))

    def fluid_height(self) -> float:
        lo, hi = math.inf, -math.inf
        for shape in self.geometry.fluid:
            b = shape_bounds(shape)
            lo, hi = min(lo, b[0][-1]), max(hi, b[1][-1])
        return hi - lo

    @property
    def c0(self) -> float:
        s = self.fluid.sound_speed
        if s.c0 is not None:
            return s.c0
        depth = s.depth if s.depth is not None else self.fluid_height()
        return s.coefsound * math.sqrt(self.gravity_magnitude * depth)

    @property
    def gravity_magnitude(self) -> float:
        return math.sqrt(sum(c * c for c in self.gravity_vector))

    def domain_bounds(self) -> tuple[list[float], list[float]]:
        if self.domain is not None:
            return list(self.domain.min), list(self.domain.max)
        lo, hi = self._geometry_bounds
        return list(lo), list(hi[:-1]) + [hi[-1] + (hi[-1] - lo[-1])]

    @cached_property
    def solid_reaches(self) -> list[tuple[list, list]]:
        """Each solid's bounds over the run (a moving solid's are sampled: computed once)."""
        return [solid_reach(self, s) for s in self.geometry.solids]

    @cached_property
    def _geometry_bounds(self) -> tuple[list[float], list[float]]:
        return _geometry_bounds(self)


def _geometry_bounds(case: Case):
    dim = case.dimension
    lo, hi = [math.inf] * dim, [-math.inf] * dim
    buffers = [buffer_bounds(case, z) for z in case.open_boundaries.zones] \
        if case.open_boundaries is not None else []
    for b in [shape_bounds(f) for f in case.geometry.fluid] + case.solid_reaches + buffers:
        lo = [min(a, c) for a, c in zip(lo, b[0])]
        hi = [max(a, c) for a, c in zip(hi, b[1])]
    return lo, hi

