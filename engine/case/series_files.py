"""Series files of a case file: read and inlined when the case is loaded.

A motion's series may name a CSV ``file`` (a header row, then numbers). Loading replaces the name
by the ``time`` and ``value`` arrays, so the resolved case (``case.json``, a job's record) holds
its data and runs anywhere. ``refdata:<folder>/<file>`` names data the engine ships; any other
name is a path relative to the case file, read only when loading from a file (``load_case``): a
case arriving as data (the REST API) may not make the server read its disk.
"""

from __future__ import annotations

import csv
import io
from importlib import resources
from pathlib import Path

from engine.case.base import CaseError

REFDATA = "refdata:"


def read_case_file(name: str, base_dir: Path | None, field: str) -> bytes:
    """The bytes of a file a case names: shipped (``refdata:``) or beside the case file."""
    if name.startswith(REFDATA):
        folder, _, file = name[len(REFDATA):].partition("/")
        target = resources.files("engine.refdata").joinpath(folder, file)
        if ".." in Path(name[len(REFDATA):]).parts or not target.is_file():
            raise CaseError([{"field": field, "message": f"no shipped data file {name!r}"}])
        return target.read_bytes()
    if base_dir is None:
        raise CaseError([{"field": field, "message": "a file can be named only in a case file "
                                                     "loaded from disk (or refdata:...); send "
                                                     "its contents instead (series: the time "
                                                     "and value arrays; meshes: data)"}])
    try:
        return (base_dir / name).read_bytes()
    except OSError as exc:
        raise CaseError([{"field": field, "message": f"cannot read {name!r}: {exc.strerror}"}])


def _columns(text: str, series: dict, field: str) -> tuple[list[float], list[float]]:
    rows = list(csv.reader(io.StringIO(text)))
    if len(rows) < 3:
        raise CaseError([{"field": field, "message": "needs a header row and two samples"}])
    header = [h.strip() for h in rows[0]]
    time_col = series.get("time_column", "time_s")
    value_col = series.get("column") or (header[1] if len(header) > 1 else None)
    for col in (time_col, value_col):
        if col not in header:
            raise CaseError([{"field": field, "message": f"has no column {col!r} (columns: "
                                                         f"{', '.join(header)})"}])
    it, iv = header.index(time_col), header.index(value_col)
    try:
        data = [(float(r[it]), float(r[iv])) for r in rows[1:] if r]
    except (ValueError, IndexError):
        raise CaseError([{"field": field, "message": "holds a row that is not numbers"}]) from None
    return [d[0] for d in data], [d[1] for d in data]


def inline_series_files(data: dict, base_dir: Path | None) -> dict:
    """``data`` with every motion series ``file`` replaced by its arrays (a copy where needed)."""
    solids = (data.get("geometry") or {}).get("solids") if isinstance(data, dict) else None
    if not isinstance(solids, list):
        return data
    out_solids = []
    for i, solid in enumerate(solids):
        motion = solid.get("motion") if isinstance(solid, dict) else None
        if isinstance(motion, dict):
            for key in ("angle", "displacement"):
                series = motion.get(key)
                if isinstance(series, dict) and isinstance(series.get("file"), str):
                    field = f"geometry.solids[{i}].motion.{key}.file"
                    text = read_case_file(series["file"], base_dir, field).decode("utf-8", "replace")
                    t, v = _columns(text, series, field)
                    rest = {k: s for k, s in series.items()
                            if k not in ("file", "time_column", "column")}
                    motion = {**motion, key: {**rest, "time": t, "value": v}}
            solid = {**solid, "motion": motion}
        out_solids.append(solid)
    return {**data, "geometry": {**data["geometry"], "solids": out_solids}}
