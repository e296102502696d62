"""VTK output for ParaView: one PolyData file (.vtp) per particle kind per frame, with vertex
cells so the points render, indexed by ``particles.pvd`` (rewritten whole after every frame)."""

from __future__ import annotations

import os
from pathlib import Path
from xml.sax.saxutils import quoteattr

import h5py
import numpy as np
import vtk
from vtk.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray

from engine.geometry import BOUNDARY, FLUID

PVD = "particles.pvd"


def _points3(position: np.ndarray) -> np.ndarray:
    """(n, 2) positions (x, z) become (x, 0, z); (n, 3) stay."""
    if position.shape[1] == 3:
        return np.ascontiguousarray(position, dtype=np.float64)
    out = np.zeros((len(position), 3))
    out[:, 0], out[:, 2] = position[:, 0], position[:, 1]
    return out


def write_vtp(path: Path, position: np.ndarray, fields: dict[str, np.ndarray]) -> None:
    """Write points with vertex cells and point-data arrays (vectors as 3 components)."""
    n = len(position)
    points = vtk.vtkPoints()
    points.SetData(numpy_to_vtk(_points3(position), deep=True))
    cells = vtk.vtkCellArray()
    offsets = numpy_to_vtkIdTypeArray(np.arange(n + 1, dtype=np.int64), deep=True)
    conn = numpy_to_vtkIdTypeArray(np.arange(n, dtype=np.int64), deep=True)
    cells.SetData(offsets, conn)
    poly = vtk.vtkPolyData()
    poly.SetPoints(points)
    poly.SetVerts(cells)
    for name, values in fields.items():
        values = np.asarray(values)
        if values.ndim == 2:
            values = _points3(values)
        arr = numpy_to_vtk(np.ascontiguousarray(values), deep=True)
        arr.SetName(name)
        poly.GetPointData().AddArray(arr)
    writer = vtk.vtkXMLPolyDataWriter()
    tmp = path.with_suffix(".tmp.vtp")
    writer.SetFileName(str(tmp))
    writer.SetInputData(poly)
    writer.SetDataModeToAppended()
    writer.SetCompressorTypeToZLib()
    if not writer.Write():
        raise OSError(f"VTK writer failed for {path}")
    os.replace(tmp, path)


def write_pvd(folder: Path, entries: list[tuple[float, int, str]]) -> None:
    """Time collection: (time, part, file) per entry; part 0 is fluid, 1 boundary."""
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
             "  <Collection>"]
    for time, part, name in entries:
        lines.append(f'    <DataSet timestep="{time!r}" group="" part="{part}" '
                     f"file={quoteattr(name)}/>")
    lines += ["  </Collection>", "</VTKFile>", ""]
    tmp = folder / (PVD + ".tmp")
    tmp.write_text("\n".join(lines))
    os.replace(tmp, folder / PVD)


def write_frame_vtk(folder: Path, k: int, t: float, arrays: dict[str, np.ndarray],
                    pvd: list[tuple[float, int, str]], normals: np.ndarray | None = None) -> None:
    """Frame ``k`` (the frame arrays of ``result.h5``) as ``fluid_k.vtp`` and ``boundary_k.vtp``;
    ``pvd`` gains their entries and is rewritten. The boundary file carries each particle's
    ``normal`` and ``ghost`` (``r + 2 n``): from the frame's own ``normal`` where the solids move,
    else from ``normals`` (the boundary particles' normals, indexed by id) when the run has
    them."""
    names = (f"fluid_{k:06d}.vtp", f"boundary_{k:06d}.vtp")
    pvd[:] = [e for e in pvd if e[2] not in names]
    for part, kind in enumerate((FLUID, BOUNDARY)):
        sel = arrays["kind"] == kind
        fields = {n: v[sel] for n, v in arrays.items()
                  if n not in ("position", "wall_pressure", "normal")}
        if kind == BOUNDARY:
            if "wall_pressure" in arrays:
                fields["wall_pressure"] = arrays["wall_pressure"]
            normal = arrays["normal"] if "normal" in arrays else (
                normals[arrays["id"][sel]] if normals is not None else None)
            if normal is not None:
                fields["normal"] = normal
                fields["ghost"] = arrays["position"][sel] + 2.0 * normal
        write_vtp(folder / names[part], arrays["position"][sel], fields)
        pvd.append((t, part, names[part]))
    write_pvd(folder, pvd)


def export_vtk(result: Path, folder: Path) -> None:
    """The VTK collection of every frame of a ``result.h5``, written into ``folder``."""
    pvd: list[tuple[float, int, str]] = []
    with h5py.File(result, "r") as f:
        normals = f["boundary/normal"][...] if "boundary" in f else None
        for name, g in f["frames"].items():
            write_frame_vtk(folder, int(name), float(g.attrs["time"]),
                            {n: d[...] for n, d in g.items()}, pvd, normals)
