"""Shapes of fluid regions and solids: boxes, 2D polygons, tanks (walls around an interior), and
3D triangle meshes (STL/OBJ files)."""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field

from engine.case.base import StrictModel, Vector
from engine.case.motion import Motion

MOTION = Field(None, description="Solids only: a prescribed rotation or translation; without "
                                 "one the solid is fixed. Default none.")


class BoxShape(StrictModel):
    """An axis-aligned box (a rectangle in 2D)."""
    type: Literal["box"] = "box"
    name: str = Field("", description="Label used in messages and outputs.")
    min: Vector = Field(description="Lower corner [m]: (x, z) in 2D, (x, y, z) in 3D.")
    max: Vector = Field(description="Upper corner [m].")
    motion: Motion | None = MOTION


class PolygonShape(StrictModel):
    """A simple polygon (2D only), vertices in order; it is closed automatically."""
    type: Literal["polygon"] = "polygon"
    name: str = Field("", description="Label used in messages and outputs.")
    vertices: list[Vector] = Field(min_length=3, description="Vertices (x, z) [m].")
    file: str | None = Field(None, description="CLI only: a closed polyline file instead of "
                                               "vertices, one vertex per line (x and z, comma "
                                               "or space separated; a header line and # "
                                               "comments are skipped), in `units`. Loading "
                                               "replaces it by vertices in metres.")
    units: Literal["m", "mm", "cm", "in"] | None = Field(None, description="Length unit of the "
                                                          "polyline file; required with file.")
    motion: Motion | None = MOTION


class TankShape(StrictModel):
    """Container walls around an interior box; the faces listed in ``open`` have no wall."""
    type: Literal["tank"] = "tank"
    name: str = Field("", description="Label used in messages and outputs.")
    min: Vector = Field(description="Lower corner of the interior [m].")
    max: Vector = Field(description="Upper corner of the interior [m].")
    open: list[str] = Field(default_factory=lambda: ["top"],
                            description="Faces without a wall: left, right, bottom, top "
                                        "(and front, back in 3D; y = min is front). Default: top.")
    motion: Motion | None = MOTION


class MeshTransform(StrictModel):
    """Placement of a mesh, applied after its units: scale, then rotate, then translate."""
    scale: float = Field(1.0, gt=0, description="Uniform scale factor (after the units). "
                                                "Default 1.")
    rotate: Vector = Field(default_factory=lambda: [0.0, 0.0, 0.0],
                           description="Rotations [degrees] about the x, then y, then z axis "
                                       "through the origin. Default none.")
    translate: Vector = Field(default_factory=lambda: [0.0, 0.0, 0.0],
                              description="Translation [m] applied last. Default none.")


class MeshShape(StrictModel):
    """A triangle mesh from an STL or OBJ file (3D only): a closed body, or an open shell given
    a wall thickness (solids only)."""
    type: Literal["mesh"] = "mesh"
    name: str = Field("", description="Label used in messages and outputs.")
    file: str | None = Field(None, description="The mesh file: a path relative to the case file "
                                               "(CLI), or refdata:<folder>/<file> for a shipped "
                                               "one. Loading replaces it by data. A case sent "
                                               "over the API sends data instead.")
    data: str | None = Field(None, description="The file's bytes, base64-encoded (what the API "
                                               "and the web form send).")
    format: Literal["stl", "obj"] | None = Field(None, description="File format; taken from "
                                                                   "the file's extension when "
                                                                   "omitted.")
    units: Literal["m", "mm", "cm", "in"] = Field(description="Length unit of the file's "
                                                           "coordinates. Required: CAD exports "
                                                           "differ and there is no safe default.")
    transform: MeshTransform = Field(default_factory=MeshTransform,
                                     description="Scale, rotation and translation applied "
                                                 "after the units.")
    body: Literal["closed", "shell"] = Field("closed", description="closed: the mesh bounds a "
                                             "volume (it must be watertight); shell: an open "
                                             "surface given walls of `thickness` on its back "
                                             "side (against its triangles' normals). Fluid "
                                             "meshes are closed. Default closed.")
    thickness: float | None = Field(None, gt=0, description="Shell only: wall thickness [m]. "
                                                            "Default: the wall layers, "
                                                            "ceil(2h/dp) dp.")
    motion: Motion | None = MOTION


FluidShape = Annotated[Union[BoxShape, PolygonShape, MeshShape], Field(discriminator="type")]
SolidShape = Annotated[Union[TankShape, BoxShape, PolygonShape, MeshShape],
                       Field(discriminator="type")]


def shape_bounds(shape) -> tuple[list[float], list[float]]:
    """Axis-aligned bounds of a shape (a tank's include its walls only in geometry.py)."""
    if isinstance(shape, MeshShape):
        from engine.geometry.meshes import shape_mesh   # parsing needs the mesh library
        lo, hi = shape_mesh(shape).bounds
        return lo.tolist(), hi.tolist()
    if isinstance(shape, PolygonShape):
        xs = [v[0] for v in shape.vertices]
        zs = [v[1] for v in shape.vertices]
        return [min(xs), min(zs)], [max(xs), max(zs)]
    return list(shape.min), list(shape.max)


def tank_outer_bounds(tank: TankShape, thickness: float, dim: int):
    """Bounds of a tank including the walls on its closed faces."""
    lo, hi = list(tank.min), list(tank.max)
    lo_faces = {2: ("left", "bottom"), 3: ("left", "front", "bottom")}[dim]
    hi_faces = {2: ("right", "top"), 3: ("right", "back", "top")}[dim]
    for axis in range(dim):
        if lo_faces[axis] not in tank.open:
            lo[axis] -= thickness
        if hi_faces[axis] not in tank.open:
            hi[axis] += thickness
    return lo, hi


def solid_reach(case, shape) -> tuple[list, list]:
    """Bounds of a shape (a tank with its walls), over the whole run for a moving solid: the
    automatic domain holds it wherever it goes, and a given domain must."""
    if isinstance(shape, TankShape):
        lo, hi = tank_outer_bounds(shape, case.boundary_layers * case.dp, case.dimension)
    else:
        lo, hi = shape_bounds(shape)
    if getattr(shape, "motion", None) is None:
        return lo, hi
    from engine.motion import swept_bounds   # engine.motion builds on this package
    return swept_bounds(shape.motion, case.dimension, lo, hi, case.time.end)
