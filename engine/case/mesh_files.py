"""Mesh files of a case file: read and inlined (base64 ``data``) when the case is loaded, as
series files are (:mod:`engine.case.series_files`), so a resolved case holds its geometry and
runs anywhere. The format comes from the file's extension unless the case states it."""

from __future__ import annotations

import base64
from pathlib import Path

from engine.case.base import CaseError
from engine.case.series_files import read_case_file

FORMATS = {".stl": "stl", ".obj": "obj"}


def _inlined(shape: dict, base_dir: Path | None, field: str) -> dict:
    name = shape["file"]
    fmt = shape.get("format") or FORMATS.get(Path(name).suffix.lower())
    if fmt is None:
        raise CaseError([{"field": f"{field}.format",
                          "message": f"cannot tell the format of {name!r}: name an .stl or .obj "
                                     "file, or give format"}])
    raw = read_case_file(name, base_dir, f"{field}.file")
    rest = {k: v for k, v in shape.items() if k != "file"}
    return {**rest, "name": shape.get("name") or Path(name).stem, "format": fmt,
            "data": base64.b64encode(raw).decode("ascii")}


def inline_mesh_files(data: dict, base_dir: Path | None) -> dict:
    """``data`` with every mesh shape's ``file`` replaced by its base64 ``data``."""
    geometry = data.get("geometry") if isinstance(data, dict) else None
    if not isinstance(geometry, dict):
        return data
    out = dict(geometry)
    for group in ("fluid", "solids"):
        shapes = geometry.get(group)
        if not isinstance(shapes, list):
            continue
        out[group] = [_inlined(s, base_dir, f"geometry.{group}[{i}]")
                      if isinstance(s, dict) and s.get("type") == "mesh"
                      and isinstance(s.get("file"), str) else s
                      for i, s in enumerate(shapes)]
    return {**data, "geometry": out}
