"""The case geometry as a JSON-able scene for a viewer (the web page's 3D preview).

``case_scene(case)`` describes, in metres:

- ``shapes``: one entry per fluid and per solid shape: ``name``, ``kind`` (fluid | solid), ``type``
  (box | tank | mesh | polygon) and, in 3D, a triangle soup ``vertices`` ``[[x, y, z], ...]`` and
  ``faces`` ``[[i, j, k], ...]``: a box as 12 triangles, a tank as its wall slabs
  (:func:`engine.geometry.regions.tank_slabs`, so the preview shows the walls the particles fill),
  a mesh as placed by :func:`engine.geometry.meshes.shape_mesh`. In 2D each shape has
  ``outlines``, closed polygons ``[[x, z], ...]`` instead.
- ``domain``: ``{"min", "max"}``, the simulation bounds.
- ``probes``: ``name``, ``type`` and ``position`` (a point), or for a water-height gauge the
  vertical ``line`` it searches (two points); probes without a place (kinetic energy, surge
  front) are left out.

A mesh of more than ``MAX_PREVIEW_TRIANGLES`` triangles is decimated for the preview (libigl's
edge-collapse ``decimate``; every k-th triangle if that fails) and its entry says so:
``"decimated": {"triangles": <in the mesh>, "sent": <in the scene>}``.
"""

from __future__ import annotations

import numpy as np

from engine.case import MeshShape, PolygonShape, TankShape

MAX_PREVIEW_TRIANGLES = 200_000
_DECIMATED: dict[int, tuple] = {}     # id(mesh) -> (mesh, vertices, faces): edits re-send a case

# A unit cube's 8 corners (bit 0: x, bit 1: y, bit 2: z) and its 12 outward-wound triangles.
_CORNERS = np.array([[(i >> 0) & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], float)
_BOX_FACES = [[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6],     # z = 0, z = 1
              [0, 1, 4], [1, 5, 4], [2, 6, 3], [3, 6, 7],     # y = 0, y = 1
              [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]]     # x = 0, x = 1


def box_triangles(lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """An axis-aligned box as 8 vertices and 12 triangles."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return lo + _CORNERS * (hi - lo), np.array(_BOX_FACES, np.int64)


def _merge(parts) -> tuple[np.ndarray, np.ndarray]:
    """Several (vertices, faces) as one triangle soup."""
    vs, fs, n = [], [], 0
    for v, f in parts:
        vs.append(v)
        fs.append(f + n)
        n += len(v)
    if not vs:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    return np.concatenate(vs), np.concatenate(fs)


def _decimate(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    try:
        import igl
        out = igl.decimate(vertices, faces, MAX_PREVIEW_TRIANGLES)
        out = out[1:] if isinstance(out[0], (bool, np.bool_)) else out   # a success flag first
        v, f = np.asarray(out[0], float), np.asarray(out[1], np.int64)
        if 0 < len(f) <= MAX_PREVIEW_TRIANGLES:
            return v, f
    except Exception:   # a non-manifold shell: fall back to a sparse but faithful subset
        pass
    step = -(-len(faces) // MAX_PREVIEW_TRIANGLES)
    return vertices, faces[::step]


def _triangles(shape, case, field: str) -> tuple[tuple[np.ndarray, np.ndarray], dict]:
    """A 3D shape's triangles and any note about them."""
    if isinstance(shape, MeshShape):
        from engine.geometry.meshes import shape_mesh
        mesh = shape_mesh(shape, field)
        v, f = mesh.vertices, mesh.faces
        if len(f) > MAX_PREVIEW_TRIANGLES:
            hit = _DECIMATED.get(id(mesh))
            if hit is None or hit[0] is not mesh:      # shape_mesh caches meshes by content
                if len(_DECIMATED) > 8:
                    _DECIMATED.clear()
                hit = _DECIMATED[id(mesh)] = (mesh, *_decimate(v, f))
            v, f = hit[1:]
            return (v, f), {"decimated": {"triangles": int(len(mesh.faces)), "sent": int(len(f))}}
        return (v, f), {}
    if isinstance(shape, TankShape):
        from engine.geometry.regions import tank_slabs
        slabs = tank_slabs(shape, 0, case.boundary_layers * case.dp, 3)
        return _merge(box_triangles(s.lo, s.hi) for s in slabs), {}
    return box_triangles(shape.min, shape.max), {}


def _outlines(shape, case) -> list[list[list[float]]]:
    """A 2D shape's closed outlines (x, z)."""
    def rect(lo, hi):
        return [[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]
    if isinstance(shape, PolygonShape):
        return [[list(map(float, v)) for v in shape.vertices]]
    if isinstance(shape, TankShape):
        from engine.geometry.regions import tank_slabs
        return [rect(s.lo.tolist(), s.hi.tolist())
                for s in tank_slabs(shape, 0, case.boundary_layers * case.dp, 2)]
    return [rect(list(shape.min), list(shape.max))]


def _shape(shape, kind: str, case, field: str) -> dict:
    out = {"name": shape.name, "kind": kind, "type": shape.type}
    if case.dimension == 2:
        out["outlines"] = _outlines(shape, case)
        return out
    (v, f), note = _triangles(shape, case, field)
    out.update(vertices=np.round(v, 9).tolist(), faces=f.tolist(), **note)
    return out


def _probe(probe, case, lo, hi) -> dict | None:
    position = getattr(probe, "position", None)
    if position is None:
        return None
    out = {"name": probe.name, "type": probe.type}
    if probe.type == "water_height":
        z0 = probe.z_min if probe.z_min is not None else lo[-1]
        z1 = probe.z_max if probe.z_max is not None else hi[-1]
        out["line"] = [list(position) + [z0], list(position) + [z1]]
    else:
        out["position"] = list(position)
    return out


def case_scene(case) -> dict:
    """The geometry of a case for a viewer (see the module's docstring); raises CaseError for a
    mesh that cannot be read."""
    lo, hi = ([round(float(x), 12) for x in b] for b in case.domain_bounds())
    geo = case.geometry
    shapes = [_shape(s, "fluid", case, f"geometry.fluid[{i}]") for i, s in enumerate(geo.fluid)]
    shapes += [_shape(s, "solid", case, f"geometry.solids[{i}]") for i, s in enumerate(geo.solids)]
    probes = [p for p in (_probe(p, case, lo, hi) for p in case.probes) if p is not None]
    return {"dimension": case.dimension, "dp": case.dp, "units": "m",
            "domain": {"min": lo, "max": hi},
            "shapes": shapes, "probes": probes}
