"""Loading a case from YAML, JSON or a mapping, with one plain-words message per bad field."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from engine.case.base import CaseError
from engine.case.model import Case
from engine.case.mesh_files import inline_mesh_files
from engine.case.series_files import inline_series_files

def _loc_to_field(loc) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "case"


# Discriminator tags pydantic puts in error locations (``probes.0.pressure.position``): a user
# wrote ``probes[0].position``.
_TAGS = ("box", "polygon", "tank", "pressure", "water_height", "kinetic_energy", "wall_pressure",
         "surge_front", "rotation", "translation", "mesh")


def _friendly(err: dict) -> dict[str, str]:
    loc = tuple(p for p in err["loc"] if p not in _TAGS)
    msg = err["msg"]
    kind = err["type"]
    if kind == "extra_forbidden":
        msg = "unknown field"
    elif kind == "missing":
        msg = "is required"
    elif kind == "union_tag_invalid":
        ctx = err.get("ctx", {})
        msg = f"unknown type {ctx.get('tag')!r}; expected one of {ctx.get('expected_tags')}"
    elif kind == "finite_number":
        msg = "must be a finite number (not NaN or infinity)"
    elif msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    return {"field": _loc_to_field(loc), "message": msg[0].lower() + msg[1:] if msg else msg}


def errors_from_validation(exc: ValidationError) -> list[dict[str, str]]:
    return [_friendly(e) for e in exc.errors(include_url=False)]


def case_from_dict(data: Any, base_dir: Path | None = None) -> Case:
    """Validate a mapping into a :class:`Case`; raises :class:`CaseError` with per-field messages.

    Types are strict, as the mapping would read in JSON: a number written as a string
    (``dp: "0.002"``) is refused, not converted. YAML-only values (dates) arrive as strings.
    Motion series and mesh files are read and inlined: shipped ones (``refdata:``) always, local paths
    (relative to ``base_dir``) only when it is given."""
    if not isinstance(data, dict):
        raise CaseError([{"field": "case", "message": "must be a mapping of fields"}])
    data = inline_mesh_files(inline_series_files(data, base_dir), base_dir)
    try:
        return Case.model_validate_json(json.dumps(data, default=str), strict=True)
    except ValidationError as exc:
        raise CaseError(errors_from_validation(exc)) from None


def parse_case_text(text: str, suffix: str = ".yaml") -> Any:
    try:
        if suffix.lower() == ".json":
            return json.loads(text)
        return yaml.safe_load(text)
    except (yaml.YAMLError, json.JSONDecodeError) as exc:
        raise CaseError([{"field": "case", "message": f"cannot be parsed: {exc}"}]) from None


def load_case(path: str | Path) -> Case:
    """Load a case from a YAML or JSON file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise CaseError([{"field": "case", "message": f"cannot read {path}: {exc.strerror}"}])
    return case_from_dict(parse_case_text(text, path.suffix), base_dir=path.parent)


def apply_overrides(data: dict, overrides: dict) -> dict:
    """Deep-merge ``overrides`` into a copy of ``data`` (mappings merge, everything else replaces)."""
    out = dict(data)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = apply_overrides(out[key], value)
        else:
            out[key] = value
    return out
