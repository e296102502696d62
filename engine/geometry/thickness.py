"""Walls thick enough for the kernel: every wetted surface has ceil(2h/dp) layers behind it.

A fluid particle next to a wall needs the wall's particles across its whole support (2h); behind
a thinner solid its support reaches the fluid on the far side, through the solid, and the far
side's pressure pushes through the wall. So a solid that cannot hold the layers is refused before
a run, naming it, rather than run wrong. The test marches inward from points along each wetted
facet, (k + 1/2) dp deep for every layer k; every such point must lie inside a solid. Points within
a wall thickness of a facet's ends are left out (the tip of a wedge is thinner than the wall near
its point, unavoidably and harmlessly); a facet shorter than that is tested at its middle. A mesh
triangle is tested at its centroid and, where it is large, at points every dp at least a wall
thickness from its edges.
"""

from __future__ import annotations

import numpy as np

from engine.case import Case, MeshShape
from engine.geometry.facets import Facets
from engine.geometry.meshes import shape_mesh
from engine.geometry.regions import TOL, Region, covered


def _samples(a, b, dim: int, margin: float, dp: float) -> np.ndarray:
    """Points of the facet a..b (segment, or axis-aligned rectangle) at least ``margin`` from
    its ends, every dp (its middle when it is too small)."""
    if dim == 2:
        length = float(np.linalg.norm(b - a))
        ts = np.arange(margin, length - margin + 1e-12, dp) / length if length > 2 * margin \
            else np.array([0.5])
        return a + ts[:, None] * (b - a)
    axes = []
    for d in range(3):
        lo, hi = min(a[d], b[d]), max(a[d], b[d])
        axes.append(np.arange(lo + margin, hi - margin + 1e-12, dp) if hi - lo > 2 * margin
                    else np.array([0.5 * (lo + hi)]))
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def _triangle_samples(mesh, margin: float, dp: float):
    """Sample points of mesh triangles and the normal at each (see the module docstring)."""
    v = mesh.vertices[mesh.faces]
    pts, normals = [v.mean(axis=1)], [mesh.normals]
    edges = np.linalg.norm(v - np.roll(v, 1, axis=1), axis=2)
    inradius = 2 * mesh.area / edges.sum(axis=1)
    for f in np.nonzero(inradius > margin + dp)[0]:
        m = int(np.ceil(edges[f].max() / dp))
        i, j = np.meshgrid(np.arange(m + 1), np.arange(m + 1), indexing="ij")
        sel = i + j <= m
        w = np.column_stack([i[sel], j[sel], m - i[sel] - j[sel]]) / m
        p = w @ v[f]
        # distance to the edge opposite vertex q: w_q times the triangle's height over it
        heights = 2 * mesh.area[f] / np.roll(edges[f], -2)
        p = p[np.all(w * heights >= margin, axis=1)]
        pts.append(p)
        normals.append(np.repeat(mesh.normals[f][None], len(p), axis=0))
    return np.concatenate(pts), np.concatenate(normals)


def _held_layers(regions, pts, n, depths, dp):
    """The sample point with the fewest wall layers behind it, and how many it has."""
    probes = pts[:, None, :] - depths[None, :, None] * n[:, None, :]
    layers = len(depths)
    inside = covered(regions, probes.reshape(-1, pts.shape[1]), TOL * dp).reshape(len(pts),
                                                                                 layers)
    if inside.all():
        return None
    held = np.where(inside.all(axis=1), layers, np.argmin(inside, axis=1))
    row = int(np.argmin(held))
    return int(held[row]), pts[row]


def wall_thickness_errors(case: Case, regions: list[Region], facets: Facets) -> list[dict]:
    """One error per solid that is thinner than the wall layers behind part of its surface."""
    dim, dp, layers = case.dimension, case.dp, case.boundary_layers
    depths = (np.arange(layers) + 0.5) * dp
    thin: dict[int, tuple[float, np.ndarray]] = {}
    tests = [(_samples(a, b, dim, layers * dp, dp), n, k)
             for a, b, n, k in zip(facets.a, facets.b, facets.normal, facets.solid)]
    tests += [(*_triangle_samples(mesh, layers * dp, dp), k) for k, mesh in facets.meshes]
    for pts, n, k in tests:
        found = _held_layers(regions, pts, np.broadcast_to(n, pts.shape), depths, dp)
        if found is not None and (k not in thin or found[0] < thin[k][0]):
            thin[int(k)] = found
    errors = []
    for k, (held, where) in sorted(thin.items()):
        shape = case.geometry.solids[k]
        at = ", ".join(f"{c:.4g}" for c in where)
        errors.append({"field": f"geometry.solids[{k}]",
                       "message": f"{shape.type} {shape.name!r} holds only {held} of the "
                                  f"{layers} wall layers of {dp:g} m behind its surface at "
                                  f"({at}) m: walls must be at least ceil(2h/dp) dp = "
                                  f"{layers * dp:.4g} m thick so that the kernel support of the "
                                  f"fluid beside them does not reach through; make the solid "
                                  f"thicker, or lower dp or h/dp{_units_hint(shape, layers * dp)}"})
    return errors


def _units_hint(shape, wall: float) -> str:
    """For a mesh smaller than two walls: its size and units, which may be wrong."""
    if not isinstance(shape, MeshShape):
        return ""
    lo, hi = shape_mesh(shape).bounds
    size = float(max(hi - lo))
    if size >= 2 * wall:
        return ""
    return (f" (the whole mesh is {size:.3g} m across, read in units {shape.units!r}: are its "
            "units right?)")
