"""A study file: a base case, what to vary, and what to measure each run against.

```yaml
name: still water, error against run time
base: {preset: still_water_wedge, overrides: {time: {end: 4.0}}}
sweep:
  mode: product            # every combination (zip: the i-th value of every field together)
  fields:
    resolution.dp: [0.04, 0.02, 0.01]
    physics.boundary: [dbc, mdbc]
metric: {kind: still_water_wedge}
```

Field paths are the case schema's own, dotted (``geometry.fluid.0.max`` indexes a list).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, field_validator, model_validator

from engine.case import StrictModel

Backend = Literal["cpu", "cuda", "auto"]


class Base(StrictModel):
    preset: str | None = Field(None, description="Name of a shipped preset (`sph presets`).")
    case: dict[str, Any] | None = Field(None, description="A whole case (the case schema), "
                                                          "instead of a preset.")
    overrides: dict[str, Any] = Field(default_factory=dict, description="Fields merged into "
                                      "the preset or case before the sweep is applied.")

    @model_validator(mode="after")
    def _one_source(self):
        if (self.preset is None) == (self.case is None):
            raise ValueError("give exactly one of preset or case")
        return self


class Sweep(StrictModel):
    mode: Literal["product", "zip"] = Field("product", description="product: every "
                                            "combination of the values; zip: the i-th values "
                                            "of all fields together (equal lengths).")
    fields: dict[str, list[Any]] = Field(..., description="Dotted case field path -> the "
                                         "values it takes, in order.")

    @field_validator("fields")
    @classmethod
    def _not_empty(cls, fields):
        if not fields:
            raise ValueError("name at least one field to vary")
        for path, values in fields.items():
            if not values:
                raise ValueError(f"{path!r} has no values")
        return fields

    @model_validator(mode="after")
    def _zip_lengths(self):
        lengths = {len(v) for v in self.fields.values()}
        if self.mode == "zip" and len(lengths) > 1:
            raise ValueError("zip needs the same number of values for every field (got "
                             + ", ".join(f"{k}: {len(v)}" for k, v in self.fields.items()) + ")")
        return self

    @property
    def size(self) -> int:
        n = [len(v) for v in self.fields.values()]
        if self.mode == "zip":
            return n[0]
        out = 1
        for k in n:
            out *= k
        return out


class StillWaterMetric(StrictModel):
    kind: Literal["still_water_wedge"] = "still_water_wedge"


class DamBreakFrontMetric(StrictModel):
    kind: Literal["dam_break_front"] = "dam_break_front"
    column_width: float | None = Field(None, gt=0, description="Width a of the water column "
                                       "[m]; default: the x extent of the first fluid box.")


class Spheric2Metric(StrictModel):
    kind: Literal["spheric2"] = "spheric2"
    window: float = Field(0.005, ge=0, description="Moving mean applied to run and "
                                                   "experiment before comparing [s].")


class Spheric10Metric(StrictModel):
    kind: Literal["spheric10_sensor1"] = "spheric10_sensor1"
    window: float = Field(0.005, ge=0, description="Moving mean applied to run and "
                                                   "experiment before comparing [s].")


class ReferenceSeries(StrictModel):
    time: list[float] = Field(..., min_length=2, description="Sample times [s], increasing.")
    value: list[float] = Field(..., min_length=2, description="Values, in the probe's units.")

    @model_validator(mode="after")
    def _consistent(self):
        if len(self.time) != len(self.value):
            raise ValueError(f"time has {len(self.time)} samples and value {len(self.value)}")
        if any(b <= a for a, b in zip(self.time, self.time[1:])):
            raise ValueError("time must increase strictly")
        return self


class ProbeReferenceMetric(StrictModel):
    kind: Literal["probe_reference"] = "probe_reference"
    probe: str = Field(..., description="Name of the case's probe to compare.")
    reference: ReferenceSeries = Field(..., description="The reference series (uploaded "
                                                        "with the study).")
    span: tuple[float, float] | None = Field(None, description="Compare within [t0, t1] s; "
                                             "default: where both have samples.")
    window: float = Field(0.0, ge=0, description="Moving mean applied to both first [s].")


class ConvergenceMetric(StrictModel):
    kind: Literal["convergence"] = "convergence"
    probe: str = Field(..., description="Name of the case's probe whose series is compared "
                                        "with the finest run's.")
    span: tuple[float, float] | None = Field(None, description="Compare within [t0, t1] s.")
    window: float = Field(0.0, ge=0, description="Moving mean applied to both first [s].")


Metric = Annotated[StillWaterMetric | DamBreakFrontMetric | Spheric2Metric | Spheric10Metric
                   | ProbeReferenceMetric | ConvergenceMetric, Field(discriminator="kind")]


class StudySpec(StrictModel):
    name: str = Field("study", min_length=1, max_length=80, description="Label of the study.")
    description: str = Field("", max_length=2000)
    base: Base
    sweep: Sweep
    metric: Metric
    backend: Backend = Field("cpu", description="Backend of every member job.")
