"""The case definition: one pydantic v2 schema, SI units, loaded from YAML or JSON.

Every field carries its unit and default in its description; the CLI, the REST API and the web form
all derive from this model. Checks that need only the case itself (shapes, sizes, overlaps) run
here (:mod:`engine.case.checks`); the particle count limit is checked by :mod:`engine.geometry`
before anything is allocated.

- :mod:`~engine.case.shapes`: boxes, polygons, tanks;
- :mod:`~engine.case.settings`: resolution, fluid, physics, guards, time, output, domain;
- :mod:`~engine.case.probes`: what is measured during a run;
- :mod:`~engine.case.motion`: prescribed motions of solids (:mod:`~engine.case.series_files`
  reads their CSV series);
- :mod:`~engine.case.model`: the :class:`Case` and its derived quantities;
- :mod:`~engine.case.loading`: YAML/JSON/mapping to a validated case, plain-words errors.
"""

from engine.case.base import AXES, TANK_FACES, CaseError, StrictModel, Vector
from engine.case.loading import (apply_overrides, case_from_dict, errors_from_validation,
                                 load_case, parse_case_text)
from engine.case.model import Case, Geometry
from engine.case.motion import Motion, RotationMotion, Series, Sinusoid, TranslationMotion
from engine.case.probes import (KineticEnergyProbe, PressureProbe, Probe, SurgeFrontProbe,
                                WallPressureProbe, WaterHeightProbe)
from engine.case.settings import (FRAME_FIELDS, DensityDiffusion, Domain, FluidProperties, Guards,
                                  Output, Physics, Resolution, Shifting, SoundSpeed, Time)
from engine.case.shapes import (BoxShape, FluidShape, MeshShape, MeshTransform, PolygonShape,
                                SolidShape, TankShape,
                                shape_bounds, tank_outer_bounds)

__all__ = [
    "AXES", "TANK_FACES", "CaseError", "StrictModel", "Vector", "apply_overrides",
    "case_from_dict", "errors_from_validation", "load_case", "parse_case_text", "Case",
    "Geometry", "Motion", "RotationMotion", "Series", "Sinusoid", "TranslationMotion",
    "KineticEnergyProbe", "PressureProbe", "Probe", "SurgeFrontProbe", "WallPressureProbe",
    "WaterHeightProbe",
    "FRAME_FIELDS", "DensityDiffusion", "Domain", "FluidProperties", "Guards", "Output",
    "Physics", "Resolution", "Shifting", "SoundSpeed", "Time", "BoxShape", "FluidShape",
    "MeshShape", "MeshTransform", "PolygonShape",
    "SolidShape", "TankShape", "shape_bounds", "tank_outer_bounds",
]
