"""What every part of the case schema shares: the strict base model, the error type, axes."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

Vector = list[float]

AXES = {2: ("x", "z"), 3: ("x", "y", "z")}
TANK_FACES = {2: ("left", "right", "bottom", "top"),
              3: ("left", "right", "front", "back", "bottom", "top")}


class CaseError(ValueError):
    """A case that cannot run, with one plain-words message per bad field."""

    def __init__(self, errors: list[dict[str, str]]):
        self.errors = errors
        super().__init__("\n".join(f"{e['field']}: {e['message']}" for e in errors))


class StrictModel(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_assignment=False)

