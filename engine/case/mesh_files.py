"""Geometry files of a case file, read and inlined when the case is loaded, as series files are
(:mod:`engine.case.series_files`), so a resolved case holds its geometry and runs anywhere:
a 3D mesh (STL/OBJ) becomes base64 ``data`` (its format from the extension unless stated), a 2D
polygon's polyline file becomes its ``vertices`` in metres."""

from __future__ import annotations

import base64
import re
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


UNITS = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "in": 0.0254}


def polyline_vertices(text: str, scale: float, field: str) -> list[list[float]]:
    """Vertices of a closed polyline file: one ``x z`` pair per line (comma or whitespace), a
    header line and ``#`` comments skipped, a last vertex repeating the first dropped."""
    out = []
    for k, line in enumerate(text.splitlines()):
        parts = [p for p in re.split(r"[,;\s]+", line.split("#")[0].strip()) if p]
        if not parts:
            continue
        try:
            values = [float(p) for p in parts]
        except ValueError:
            if not out:
                continue                     # a header
            raise CaseError([{"field": field, "message": f"line {k + 1} is not two numbers: "
                                                         f"{line.strip()[:40]!r}"}]) from None
        if len(values) != 2:
            raise CaseError([{"field": field, "message": f"line {k + 1} holds {len(values)} "
                                                         "numbers; a vertex is x and z"}])
        out.append([v * scale for v in values])
    if len(out) > 1 and out[0] == out[-1]:
        out.pop()
    if len(out) < 3:
        raise CaseError([{"field": field, "message": f"holds {len(out)} vertices; a polygon "
                                                     "needs at least 3"}])
    return out


def _polygon_inlined(shape: dict, base_dir: Path | None, field: str) -> dict:
    units = shape.get("units")
    if units not in UNITS:
        raise CaseError([{"field": f"{field}.units",
                          "message": "is required with a polyline file: m, mm, cm or in"}])
    if "vertices" in shape:
        raise CaseError([{"field": f"{field}.file", "message": "give vertices or a file, not "
                                                               "both"}])
    raw = read_case_file(shape["file"], base_dir, f"{field}.file")
    vertices = polyline_vertices(raw.decode("utf-8", "replace"), UNITS[units], f"{field}.file")
    rest = {k: v for k, v in shape.items() if k not in ("file", "units")}
    return {**rest, "name": shape.get("name") or Path(shape["file"]).stem, "vertices": vertices}


def _inline(shape, base_dir: Path | None, field: str):
    if not isinstance(shape, dict) or not isinstance(shape.get("file"), str):
        return shape
    if shape.get("type") == "mesh":
        return _inlined(shape, base_dir, field)
    if shape.get("type") == "polygon":
        return _polygon_inlined(shape, base_dir, field)
    return shape


def inline_mesh_files(data: dict, base_dir: Path | None) -> dict:
    """``data`` with every mesh shape's ``file`` replaced by its base64 ``data`` and every
    polygon's polyline ``file`` by its vertices."""
    geometry = data.get("geometry") if isinstance(data, dict) else None
    if not isinstance(geometry, dict):
        return data
    out = dict(geometry)
    for group in ("fluid", "solids"):
        shapes = geometry.get(group)
        if not isinstance(shapes, list):
            continue
        out[group] = [_inline(s, base_dir, f"geometry.{group}[{i}]")
                      for i, s in enumerate(shapes)]
    return {**data, "geometry": out}
