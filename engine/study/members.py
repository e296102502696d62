"""A study's members: the base case with one combination of the swept values each.

A path must name a field of the case schema: it is looked up in the base case as validated,
with every default filled in, so a field the preset leaves at its default can be varied too.
The value is then set in the base case as written (not in the filled-in copy), so fields
derived from others (a sound speed from the depth) stay derived.
"""

from __future__ import annotations

import copy
import itertools
import json
from dataclasses import dataclass
from typing import Any

from engine.case import CaseError, apply_overrides, case_from_dict
from engine.presets import preset_dict, preset_names
from engine.study.spec import Base, StudySpec


@dataclass
class Member:
    index: int
    values: dict[str, Any]      # swept path -> value
    case: dict                  # the member's case, as written


def validated_base(source: Base, base: dict):
    """The base case as a Case; CaseError naming its fields under ``base.case`` (a whole case)
    or ``base.overrides`` (a preset's case is valid, so what is wrong came with them)."""
    try:
        return case_from_dict(base)
    except CaseError as exc:
        prefix = "base.case" if source.case is not None else "base.overrides"
        raise CaseError([{"field": f"{prefix}.{e['field']}" if e["field"] != "case" else prefix,
                          "message": e["message"]} for e in exc.errors]) from None


def base_case(source: Base) -> dict:
    """The base case as written: the preset's or the given case, with the overrides merged."""
    if source.preset is not None:
        if source.preset not in preset_names():
            raise CaseError([{"field": "base.preset", "message": f"unknown preset "
                              f"{source.preset!r} (presets: {', '.join(preset_names())})"}])
        data = preset_dict(source.preset)
    else:
        data = source.case
    return apply_overrides(data, source.overrides)


def _segments(path: str) -> list[str | int]:
    return [int(p) if p.isdigit() else p for p in path.split(".")]


def _has_path(data, segments) -> bool:
    for s in segments:
        if isinstance(s, int) and isinstance(data, list) and s < len(data):
            data = data[s]
        elif isinstance(s, str) and isinstance(data, dict) and s in data:
            data = data[s]
        else:
            return False
    return True


def _with_value(data: dict, segments, value) -> dict:
    """A deep copy of ``data`` with the field at ``segments`` set (mappings on the way are
    created: the schema has the field, the file left it at its default)."""
    out = copy.deepcopy(data)
    node = out
    for s in segments[:-1]:
        if isinstance(s, str) and not isinstance(node.get(s), (dict, list)):
            node[s] = {}
        node = node[s]
    node[segments[-1]] = copy.deepcopy(value)
    return out


SKIPPED_KEYS = {"name", "description", "type", "data", "file", "format"}  # labels, mesh bytes
LONGEST_LIST = 16       # longer lists are data (series samples), not settings


def field_paths(source: Base) -> list[tuple[str, object]]:
    """The fields of a base case that a sweep can vary, with their values: every
    scalar of the case as validated, defaults filled in (list elements by index, e.g.
    ``geometry.fluid.0.max.1``), sorted by path. CaseError if the base case is invalid."""
    out: list[tuple[str, object]] = []

    def walk(node, path):
        items = enumerate(node) if isinstance(node, list) else node.items()
        for key, value in items:
            if key in SKIPPED_KEYS or (isinstance(value, list) and len(value) > LONGEST_LIST):
                continue
            sub = f"{path}.{key}" if path else str(key)
            if isinstance(value, (dict, list)):
                walk(value, sub)
            else:
                out.append((sub, value))
    walk(json.loads(validated_base(source, base_case(source)).model_dump_json()), "")
    return sorted(out, key=lambda item: item[0])


def check_paths(spec: StudySpec, base: dict) -> None:
    """CaseError naming each swept path that is not a field of the base case."""
    full = json.loads(validated_base(spec.base, base).model_dump_json())
    bad = [p for p in spec.sweep.fields if not _has_path(full, _segments(p))]
    if bad:
        raise CaseError([{"field": f"sweep.fields.{p}", "message": "is not a field of the "
                          "base case (dotted path, e.g. resolution.dp or "
                          "geometry.fluid.0.max)"} for p in bad])


def combinations(spec: StudySpec) -> list[dict[str, Any]]:
    paths = list(spec.sweep.fields)
    columns = [spec.sweep.fields[p] for p in paths]
    rows = zip(*columns) if spec.sweep.mode == "zip" else itertools.product(*columns)
    return [dict(zip(paths, r)) for r in rows]


def expand(spec: StudySpec) -> list[Member]:
    """The members in order; CaseError if the base case or a swept path is invalid. The
    members' own cases are not validated here (:func:`validate_members` does that)."""
    base = base_case(spec.base)
    check_paths(spec, base)
    members = []
    for i, values in enumerate(combinations(spec)):
        case = base
        for path, value in values.items():
            case = _with_value(case, _segments(path), value)
        members.append(Member(i, values, case))
    return members


def validate_members(members: list[Member], max_particles: int) -> list[tuple]:
    """``(Case, counts)`` of every member, or one CaseError listing each member that cannot
    run (``members[i]`` with its swept values): all are checked before any of them runs."""
    from engine.geometry import count_particles
    out, errors = [], []
    for m in members:
        try:
            case = case_from_dict(m.case)
            out.append((case, count_particles(case, max_particles)))
        except CaseError as exc:
            errors += [{"field": f"members[{m.index}].{e['field']}",
                        "message": f"{e['message']} (with {member_label(m.values)})"}
                       for e in exc.errors]
    if errors:
        raise CaseError(errors)
    return out


def member_label(values: dict[str, Any]) -> str:
    return ", ".join(f"{p.rsplit('.', 1)[-1]}={v}" for p, v in values.items())
