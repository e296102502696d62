"""A job's downloadable files: a fixed list of names, so no request can reach outside its folder.

``vtk.zip`` is not kept: it is built from ``result.h5`` when asked for (``server.storage``).
"""

from __future__ import annotations

from pathlib import Path

FILES = {
    "result.h5": "application/x-hdf5",
    "report.json": "application/json",
    "probes.csv": "text/csv",
    "case.json": "application/json",
    "vtk.zip": "application/zip",
}
BUILT = {"vtk.zip": "result.h5"}     # built on request from this file


def available(folder: Path) -> list[str]:
    return [n for n in FILES if (folder / BUILT.get(n, n)).is_file()]


def resolve(folder: Path, name: str) -> Path | None:
    """The stored file behind a download name (for a built file, its source), or None
    (unknown name or not produced yet)."""
    if name not in FILES or name not in available(folder):
        return None
    return folder / BUILT.get(name, name)
