"""A job's downloadable files: a fixed list of names, so no request can reach outside its folder.

``vtk.zip`` is not kept: it is built from ``result.h5`` when asked for (``server.storage``).
"""

from __future__ import annotations

FILES = {
    "result.h5": "application/x-hdf5",
    "report.json": "application/json",
    "probes.csv": "text/csv",
    "case.json": "application/json",
    "vtk.zip": "application/zip",
}
BUILT = {"vtk.zip": "result.h5"}     # built on request from this file
STORED = [n for n in FILES if n not in BUILT]     # kept in a job's folder


def available(stored) -> list[str]:
    """The download names there are files for, given the names of the stored ones (a folder's
    or an object store's listing)."""
    return [n for n in FILES if BUILT.get(n, n) in stored]
