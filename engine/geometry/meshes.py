"""Triangle meshes (STL/OBJ) as shapes: reading, units and placement, the checks that catch bad
CAD before a run, and the inside and closest-point queries the particle builder needs.

Reading is trimesh's; the queries are libigl's (a fast winding number for inside/outside, an
AABB tree for closest points), which take a million points in seconds where trimesh's own take
minutes. Self-intersections are found by libigl's CGAL binding (detect only).

A mesh is refused, naming its shape, when the file is not a readable mesh, is empty, holds more
than MAX_TRIANGLES triangles, has non-finite coordinates, or (a closed body) is not watertight or
intersects itself. An inside-out closed mesh (negative volume) is turned right way out, with a
warning: STL exporters differ in their winding and the intent is unambiguous.
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import io
import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from engine.case.base import CaseError
from engine.case.mesh_files import UNITS

MAX_TRIANGLES = 2_000_000       # a 100 MB binary STL: beyond any case this service runs


@dataclass
class SolidMesh:
    """A mesh in metres, placed: vertices ``(nv, 3)``, triangles ``(nf, 3)``, outward normals."""
    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    closed: bool
    warnings: list[str] = field(default_factory=list)
    _tree: object = None
    _winding: object = None
    _centroids: object = None
    _radius: float = 0.0

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    @property
    def area(self) -> np.ndarray:
        """Area of every triangle."""
        v = self.vertices[self.faces]
        return 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)

    @cached_property
    def rectangles(self):
        """:func:`mesh_rectangles` of this mesh, found once (three builders ask for it)."""
        return mesh_rectangles(self)

    @property
    def volume(self) -> float:
        """Enclosed volume (divergence theorem; meaningful for a closed mesh)."""
        v = self.vertices[self.faces]
        return float(np.einsum("nd,nd->n", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0)

    def subset(self, faces: np.ndarray) -> "SolidMesh":
        """The mesh of the triangles selected by ``faces`` (a mask or indices)."""
        return SolidMesh(self.vertices, self.faces[faces], self.normals[faces], self.closed)

    def winding(self, points: np.ndarray) -> np.ndarray:
        """Generalised winding number: 1 inside a closed mesh, 0 outside."""
        if len(points) == 0:
            return np.zeros(0)
        if self._winding is None:
            import igl
            self._winding = igl.FastWindingNumberBVH()
            self._winding.init(self.vertices, self.faces)
        return self._winding.winding_number(np.ascontiguousarray(points, float))

    def closest(self, points: np.ndarray, reach: float = np.inf):
        """Distance, triangle index and closest point of the mesh for every point within
        ``reach`` of it; farther points get an infinite distance, triangle -1 and no point.

        The AABB search is slow for points far from a fine mesh (every box is about as near),
        so those are told apart first by a lower bound: the distance to the nearest triangle
        centroid less the largest centroid-to-vertex distance."""
        n = len(points)
        dist, face, foot = np.full(n, np.inf), np.full(n, -1, np.int64), np.full((n, 3), np.nan)
        if n == 0 or len(self.faces) == 0:
            return dist, face, foot
        self._build()
        idx = np.arange(n)
        if np.isfinite(reach):
            d = self._centroids.query(points, distance_upper_bound=reach + self._radius)[0]
            idx = np.nonzero(d - self._radius < reach)[0]
        d2, f, c = self._tree.squared_distance(self.vertices, self.faces,
                                               np.ascontiguousarray(points[idx], float))
        near = d2 <= reach * reach
        idx = idx[near]
        dist[idx], face[idx], foot[idx] = np.sqrt(d2[near]), f[near], c[near]
        return dist, face, foot

    def _build(self):
        if self._tree is None:
            import igl
            from scipy.spatial import cKDTree
            centroids = self.vertices[self.faces].mean(axis=1)
            self._radius = float(np.max(np.linalg.norm(
                self.vertices[self.faces] - centroids[:, None], axis=2)))
            self._centroids = cKDTree(centroids)
            self._tree = igl.AABB()
            self._tree.init(self.vertices, self.faces)


def _decode(shape, field_name: str) -> bytes:
    if shape.data is None:
        raise CaseError([{"field": field_name, "message": "has no mesh: give file (a path, from "
                                                          "the CLI) or data (base64)"}])
    try:
        raw = base64.b64decode(shape.data, validate=True)
    except (binascii.Error, ValueError):
        raise CaseError([{"field": f"{field_name}.data",
                          "message": "is not base64 text (send the file's bytes base64-encoded)"}]
                        ) from None
    if not raw.strip():
        raise CaseError([{"field": f"{field_name}.data", "message": "is an empty file"}])
    return raw


def _precheck(raw: bytes, fmt: str, field_name: str) -> None:
    """Refuse a file too large or not what it says before parsing it: a binary STL declares
    its triangle count in its header, and its size must match it."""
    def refuse(message):
        raise CaseError([{"field": f"{field_name}.data", "message": message}])
    if fmt == "stl" and raw[:5].lower() != b"solid":
        if len(raw) < 84:
            refuse(f"is not an STL file ({len(raw)} bytes, shorter than a binary STL's header)")
        count = int(np.frombuffer(raw[80:84], "<u4")[0])
        if len(raw) != 84 + 50 * count:
            refuse(f"is not a binary STL file: {len(raw)} bytes where the {count:,} triangles "
                   f"its header declares take {84 + 50 * count:,}")
    else:
        count = raw.count(b"facet normal") if fmt == "stl" else raw.count(b"\nf ")
        if count > MAX_TRIANGLES:
            refuse(f"has more than {MAX_TRIANGLES:,} triangles ({count:,}): simplify the mesh")
    if fmt == "stl" and raw[:5].lower() != b"solid" and count > MAX_TRIANGLES:
        refuse(f"has more than {MAX_TRIANGLES:,} triangles ({count:,}): simplify the mesh")


def _parse(raw: bytes, fmt: str, field_name: str):
    import trimesh
    _precheck(raw, fmt, field_name)
    try:
        mesh = trimesh.load(io.BytesIO(raw), file_type=fmt, force="mesh", process=True)
    except Exception as exc:   # trimesh raises many kinds on garbage; all mean the same here
        raise CaseError([{"field": f"{field_name}.data",
                          "message": f"is not a readable {fmt.upper()} file ({type(exc).__name__})"
                          }]) from None
    if not hasattr(mesh, "faces") or len(mesh.faces) == 0:
        raise CaseError([{"field": f"{field_name}.data",
                          "message": f"holds no triangles (not an {fmt.upper()} mesh, or empty)"}])
    if len(mesh.faces) > MAX_TRIANGLES:
        raise CaseError([{"field": f"{field_name}.data",
                          "message": f"has more than {MAX_TRIANGLES:,} triangles: simplify the "
                                     "mesh"}])
    return mesh


def _rotation(degrees) -> np.ndarray:
    out = np.eye(3)
    for axis, angle in enumerate(degrees):
        c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        r = np.eye(3)
        r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
        out = r @ out
    return out


def _place(vertices, shape) -> np.ndarray:
    t = shape.transform
    v = vertices * (UNITS[shape.units] * t.scale)
    return v @ _rotation(t.rotate).T + np.asarray(t.translate, float)


def open_edge_count(mesh) -> int:
    """Edges used by one triangle only (a watertight mesh has none)."""
    import trimesh
    return len(trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1))


def self_intersections(vertices: np.ndarray, faces: np.ndarray) -> int:
    """Pairs of triangles that intersect other than along shared edges or vertices."""
    from igl.copyleft.cgal import remesh_self_intersections
    return len(remesh_self_intersections(vertices, faces, detect_only=True)[2])


def _closed_checks(mesh, vertices, faces, field_name: str, warnings: list[str]):
    """Watertight, not self-intersecting, outward normals (an inside-out mesh is turned)."""
    holes = open_edge_count(mesh)
    if holes:
        raise CaseError([{"field": field_name,
                          "message": f"is not watertight: {holes} open edges (holes or gaps in "
                                     "the surface); repair the mesh, or declare it body: shell "
                                     "with a thickness"}])
    crossings = self_intersections(vertices, faces)
    if crossings:
        raise CaseError([{"field": field_name,
                          "message": f"intersects itself ({crossings} pairs of crossing "
                                     "triangles): its inside is not defined; repair the mesh"}])
    if mesh.volume < 0:
        warnings.append("the mesh was inside out (negative volume: triangles wound clockwise "
                        "seen from outside); its normals were turned outward")
        return faces[:, ::-1].copy()
    return faces


_CACHE: dict[tuple, SolidMesh] = {}


def shape_mesh(shape, field_name: str = "geometry") -> SolidMesh:
    """The mesh of a ``mesh`` shape in metres, placed and checked; cached by content."""
    key = (hashlib.sha256((shape.data or "").encode()).hexdigest(), shape.format, shape.units,
           shape.transform.model_dump_json(), shape.body)
    if key in _CACHE:
        return _CACHE[key]
    fmt = shape.format or "stl"
    mesh = _parse(_decode(shape, field_name), fmt, field_name)
    vertices = np.ascontiguousarray(_place(np.asarray(mesh.vertices, float), shape))
    faces = np.ascontiguousarray(mesh.faces, np.int64)
    if not np.isfinite(vertices).all():
        raise CaseError([{"field": field_name, "message": "has non-finite vertex coordinates"}])
    warnings: list[str] = []
    if shape.body == "closed":
        faces = _closed_checks(mesh, vertices, faces, field_name, warnings)
    v = vertices[faces]
    normals = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    length = np.linalg.norm(normals, axis=1)
    keep = length > 0                          # degenerate slivers carry no surface
    normals = normals[keep] / length[keep, None]
    out = SolidMesh(vertices, np.ascontiguousarray(faces[keep]), normals,
                    shape.body == "closed", warnings)
    if len(_CACHE) > 16:
        _CACHE.clear()
    _CACHE[key] = out
    return out


def mesh_rectangles(mesh):
    """The mesh's planes whose triangles tile one axis-aligned rectangle, as ``(lo, hi,
    normal)`` rows, and the mask of the triangles that are not in one."""
    rest = np.ones(len(mesh.faces), bool)
    rows = []
    axis = np.argmax(np.abs(mesh.normals), axis=1)
    aligned = np.abs(mesh.normals[np.arange(len(axis)), axis]) > 1 - 1e-12
    v = mesh.vertices[mesh.faces]
    area = mesh.area
    keys = {}
    for f in np.nonzero(aligned)[0]:
        ax = int(axis[f])
        keys.setdefault((ax, mesh.normals[f, ax] > 0, round(float(v[f, 0, ax]), 9)), []).append(f)
    for (ax, up, _), faces in keys.items():
        pts = v[faces].reshape(-1, 3)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        span = np.delete(hi - lo, ax)
        if abs(area[faces].sum() - span.prod()) <= 1e-9 * span.prod():
            n = np.zeros(3)
            n[ax] = 1.0 if up else -1.0
            rows.append((lo, hi, n))
            rest[faces] = False
    return rows, rest


UNIT_RATIO = 100.0   # a mesh this many times larger or smaller than the water is suspect


def mesh_warnings(case) -> list[str]:
    """Warnings about the case's meshes: turned inside out, or of a size that suggests the
    wrong units (against the largest of the case's other shapes)."""
    from engine.case import MeshShape, shape_bounds
    others = [shape_bounds(s) for s in list(case.geometry.fluid) + list(case.geometry.solids)
              if not isinstance(s, MeshShape)]
    scale = max((max(np.subtract(hi, lo)) for lo, hi in others), default=None)
    out = []
    for group in ("fluid", "solids"):
        for i, shape in enumerate(getattr(case.geometry, group)):
            if not isinstance(shape, MeshShape):
                continue
            where = f"geometry.{group}[{i}] (mesh {shape.name!r})"
            mesh = shape_mesh(shape)
            out += [f"{where}: {w}" for w in mesh.warnings]
            size = float(max(mesh.bounds[1] - mesh.bounds[0]))
            if scale is not None and not scale / UNIT_RATIO < size < scale * UNIT_RATIO:
                out.append(f"{where}: it is {size:.4g} m across, against {scale:.4g} m for the "
                           f"largest other shape: are its units ({shape.units!r}) right?")
    return out
