"""``result.h5``: the run's case, metadata, particle frames, probe series and excluded particles.

Layout (format ``sph-service-result``, version 1; units in ``units`` attributes):

- ``/`` attributes: ``format``, ``format_version``, ``case`` (resolved case, JSON), ``engine_version``,
  ``backend``, ``device``, ``precision``, ``features`` (JSON list), ``kernel_variant``, ``verdict``,
  ``message``, ``dimension``, ``axes`` (``"x,z"`` or ``"x,y,z"``).
- ``/frames/NNNNNN``: attributes ``time`` [s], ``step``; datasets ``position`` (n, dim) [m],
  ``velocity`` (n, dim) [m/s], ``density`` [kg/m^3], ``pressure`` [Pa], ``kind`` (0 boundary,
  1 fluid), ``id`` (particle id, stable through the run); runs with moving solids add
  ``normal`` for the boundary particles (the first ``n_boundary`` rows), turned with them; mDBC
  runs add ``wall_pressure`` [Pa]; runs with open boundaries add ``zone`` (0 fluid, k + 1 a
  buffer particle of zone k of ``open_boundaries.zones``)
  for the boundary particles (the first ``n_boundary`` rows): the pressure on the wall surface
  at each particle's interface point, from the same ghost-node fit as its own density.
- ``/probes/<name>``: attributes ``type``, ``units``, ``definition`` (JSON), ``status_codes``
  (JSON: status code -> ``measured``, ``dry``, ``wall gap``) and, for wall-pressure probes,
  ``method``, ``surface_point``, ``sample_point``, ``normal``, ``sampling``; datasets ``time``
  [s], ``value`` (NaN where the sample is missing), ``status`` (uint8, why it is missing) and,
  for time-averaged probes, ``raw`` (the instantaneous values).
- ``/boundary`` (mDBC runs): ``id``, ``position``, ``normal`` (to the interface), ``ghost``.
- ``/excluded``: ``id``, ``time``, ``reason``, ``position``, ``velocity``, ``density`` of the fluid
  particles taken out of the run.

While a run goes on, each frame is its own small file under ``frames/`` (written to a temporary
name, then renamed), so a killed run never leaves a half-written result; ``result.h5`` is assembled
from them when the run ends.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import h5py
import numpy as np

FORMAT_NAME = "sph-service-result"
FORMAT_VERSION = 1
FRAME_UNITS = {"position": "m", "velocity": "m/s", "density": "kg/m^3", "pressure": "Pa",
               "wall_pressure": "Pa", "normal": "m", "kind": "", "id": ""}


def frame_name(index: int) -> str:
    return f"{index:06d}"


def frame_file(folder: Path, index: int) -> Path:
    """The file a run writes frame ``index`` to while it goes on (group ``frames/NNNNNN``)."""
    return Path(folder) / "frames" / f"frame_{frame_name(index)}.h5"


def write_frame_file(path: Path, index: int, time: float, step: int,
                     arrays: dict[str, np.ndarray]) -> None:
    tmp = path.with_suffix(".tmp")
    with h5py.File(tmp, "w") as f:
        g = f.create_group(f"frames/{frame_name(index)}")
        g.attrs["time"] = time
        g.attrs["step"] = step
        for name, values in arrays.items():
            d = g.create_dataset(name, data=values, compression="gzip", compression_opts=1,
                                 shuffle=True)
            d.attrs["units"] = FRAME_UNITS.get(name, "")
    os.replace(tmp, path)


def assemble_result(path: Path, meta: dict, frame_files: list[Path], probes: list[dict],
                    excluded: dict[str, np.ndarray], boundary: dict[str, np.ndarray] | None):
    """Write ``result.h5`` from the frame files and the in-memory series."""
    tmp = path.with_suffix(".tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT_NAME
        f.attrs["format_version"] = FORMAT_VERSION
        for key, value in meta.items():
            f.attrs[key] = value if isinstance(value, (str, int, float)) else json.dumps(value)
        frames = f.create_group("frames")
        for file in frame_files:
            with h5py.File(file, "r") as src:
                for name in src["frames"]:
                    src.copy(src[f"frames/{name}"], frames, name=name)
        pg = f.create_group("probes")
        for probe in probes:
            g = pg.create_group(probe["name"])
            g.attrs["type"] = probe["type"]
            g.attrs["units"] = probe["units"]
            g.attrs["definition"] = json.dumps(probe["definition"])
            g.attrs["status_codes"] = json.dumps(probe["status_codes"])
            for key, value in probe.get("metadata", {}).items():
                g.attrs[key] = value if isinstance(value, str) else json.dumps(value)
            g.create_dataset("time", data=np.asarray(probe["time"], np.float64)).attrs["units"] = "s"
            g.create_dataset("value", data=np.asarray(probe["value"], np.float64)).attrs["units"] = \
                probe["units"]
            g.create_dataset("status", data=np.asarray(probe["status"], np.uint8))
            if "raw" in probe:
                g.create_dataset("raw", data=np.asarray(probe["raw"], np.float64)).attrs[
                    "units"] = probe["units"]
        eg = f.create_group("excluded")
        for name, values in excluded.items():
            eg.create_dataset(name, data=values)
        if boundary is not None:
            bg = f.create_group("boundary")
            for name, values in boundary.items():
                bg.create_dataset(name, data=values, compression="gzip", compression_opts=1)
    os.replace(tmp, path)


def read_probes(path: Path) -> dict[str, dict]:
    """Probe series of a result file: name -> {type, units, time, value}."""
    out = {}
    with h5py.File(path, "r") as f:
        check_format(f)
        for name, g in f["probes"].items():
            out[name] = {"type": g.attrs["type"], "units": g.attrs["units"],
                         "time": g["time"][...], "value": g["value"][...],
                         "status": g["status"][...] if "status" in g else None}
    return out


def check_format(f: h5py.File) -> None:
    if f.attrs.get("format") != FORMAT_NAME:
        raise ValueError(f"{f.filename} is not a {FORMAT_NAME} file")
    if int(f.attrs.get("format_version", -1)) > FORMAT_VERSION:
        raise ValueError(f"{f.filename} has format version {f.attrs['format_version']}, newer "
                         f"than this engine reads ({FORMAT_VERSION})")
