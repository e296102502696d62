"""Checks of a case that need only the case itself: vector sizes, shapes, overlaps, placement."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from pydantic_core import InitErrorDetails, PydanticCustomError

from engine.case.base import AXES, TANK_FACES
from engine.case.open_boundaries import zone_errors, zone_placement_errors
from engine.case.probes import PressureProbe, SurgeFrontProbe, WallPressureProbe, WaterHeightProbe
from engine.case.shapes import MeshShape, PolygonShape, TankShape, shape_bounds

if TYPE_CHECKING:
    from engine.case.model import Case

def _err(loc: tuple, message: str, value: Any = None) -> InitErrorDetails:
    return InitErrorDetails(type=PydanticCustomError("case", message), loc=loc, input=value)


def _check_vector(errors, loc, vec, n, what="point"):
    if len(vec) != n:
        axes = ", ".join(AXES[n] if n in AXES else ("x",) * n)
        errors.append(_err(loc, f"needs {n} components ({axes}) in this {what}, got {len(vec)}",
                           vec))
        return False
    return True


def _check_box(errors, loc, shape, dim):
    ok = _check_vector(errors, loc + ("min",), shape.min, dim)
    ok = _check_vector(errors, loc + ("max",), shape.max, dim) and ok
    if ok:
        for axis, (a, b) in enumerate(zip(shape.min, shape.max)):
            if not b > a:
                errors.append(_err(loc + ("max",), f"must be greater than min along "
                                                   f"{AXES[dim][axis]} (got {b} <= {a})",
                                   shape.max))
                return False
    return ok


def _check_polygon(errors, loc, shape, dim):
    if shape.file is not None or shape.units is not None:
        errors.append(_err(loc + ("file",), "was not read: load the case with load_case or "
                                            "case_from_dict, which read polyline files (units "
                                            "go with a file only)"))
        return False
    if dim != 2:
        errors.append(_err(loc + ("type",), "polygons are 2D only; use boxes in 3D", "polygon"))
        return False
    for k, v in enumerate(shape.vertices):
        if not _check_vector(errors, loc + ("vertices", k), v, 2, "vertex"):
            return False
    from shapely.geometry import Polygon
    from shapely.validation import explain_validity
    poly = Polygon(shape.vertices)
    if not poly.is_valid or poly.area <= 0:
        errors.append(_err(loc + ("vertices",), "is not a simple polygon of positive area ("
                           + explain_validity(poly) + ")", shape.vertices))
        return False
    return True


def _check_mesh(errors, loc, shape, dim, solid: bool):
    if dim != 3:
        errors.append(_err(loc + ("type",), "meshes are 3D only; in 2D use a polygon", "mesh"))
        return False
    ok = _check_vector(errors, loc + ("transform", "rotate"), shape.transform.rotate, 3,
                       "rotation")
    ok = _check_vector(errors, loc + ("transform", "translate"), shape.transform.translate, 3,
                       "translation") and ok
    if shape.body == "shell" and not solid:
        errors.append(_err(loc + ("body",), "a fluid volume must be a closed mesh", "shell"))
        ok = False
    if shape.thickness is not None and shape.body != "shell":
        errors.append(_err(loc + ("thickness",), "is for body: shell; a closed body is filled "
                                                 "with wall layers", shape.thickness))
        ok = False
    if shape.file is not None:
        errors.append(_err(loc + ("file",), "was not read: load the case with load_case or "
                                            "case_from_dict, which inline mesh files"))
        return False
    if not ok:
        return False
    from engine.case.base import CaseError
    from engine.geometry.meshes import shape_mesh
    try:
        shape_mesh(shape, "geometry")
    except CaseError as exc:
        for e in exc.errors:
            errors.append(_err(loc + (("data",) if e["field"].endswith(".data") else ()),
                               e["message"]))
        return False
    return True


def _check_shape(errors, loc, shape, dim, solid: bool = True):
    if isinstance(shape, MeshShape):
        return _check_mesh(errors, loc, shape, dim, solid)
    if isinstance(shape, PolygonShape):
        return _check_polygon(errors, loc, shape, dim)
    ok = _check_box(errors, loc, shape, dim)
    if isinstance(shape, TankShape):
        allowed = TANK_FACES[dim]
        for face in shape.open:
            if face not in allowed:
                errors.append(_err(loc + ("open",), f"unknown face '{face}'; faces are "
                                   + ", ".join(allowed), shape.open))
                ok = False
    return ok


def _inside(inner_lo, inner_hi, outer_lo, outer_hi, tol):
    return all(a >= b - tol for a, b in zip(inner_lo, outer_lo)) and \
        all(a <= b + tol for a, b in zip(inner_hi, outer_hi))


def consistency_errors(case: Case) -> list[InitErrorDetails]:
    dim = case.dimension
    errors: list[InitErrorDetails] = []
    if case.gravity is not None:
        if _check_vector(errors, ("gravity",), case.gravity, dim, "vector") and \
                case.fluid.sound_speed.c0 is None and not any(case.gravity):
            errors.append(_err(("fluid", "sound_speed", "c0"),
                               "is required when gravity is zero (c0 = coefsound sqrt(g H) "
                               "would vanish)"))
    shapes_ok = True
    for i, shape in enumerate(case.geometry.fluid):
        shapes_ok = _check_shape(errors, ("geometry", "fluid", i), shape, dim, solid=False) \
            and shapes_ok
        if isinstance(shape, TankShape):
            errors.append(_err(("geometry", "fluid", i, "type"), "a tank is a solid", "tank"))
    for i, shape in enumerate(case.geometry.solids):
        shapes_ok = _check_shape(errors, ("geometry", "solids", i), shape, dim) and shapes_ok
    if case.domain is not None:
        ok = _check_vector(errors, ("domain", "min"), case.domain.min, dim)
        ok = _check_vector(errors, ("domain", "max"), case.domain.max, dim) and ok
        if ok and not all(b > a for a, b in zip(case.domain.min, case.domain.max)):
            errors.append(_err(("domain", "max"), "must be greater than min in every axis",
                               case.domain.max))
            shapes_ok = False
        shapes_ok = shapes_ok and ok
    for i, probe in enumerate(case.probes):
        if isinstance(probe, (PressureProbe, WallPressureProbe)):
            _check_vector(errors, ("probes", i, "position"), probe.position, dim)
        elif isinstance(probe, WaterHeightProbe):
            _check_vector(errors, ("probes", i, "position"), probe.position, dim - 1,
                          "horizontal position")
        elif isinstance(probe, SurgeFrontProbe) and probe.axis == "y" and dim == 2:
            errors.append(_err(("probes", i, "axis"), "is 'y', which a 2D case (x, z) has not",
                               probe.axis))
    errors.extend(motion_errors(case))
    names = [p.name for p in case.probes]
    for i, name in enumerate(names):
        if names.index(name) != i:
            errors.append(_err(("probes", i, "name"), f"duplicate probe name '{name}'", name))
    tfs = case.physics.shifting.free_surface
    if tfs is not None and tfs >= case.dimension:
        errors.append(_err(("physics", "shifting", "free_surface"), f"must be less than the "
                           f"dimension ({case.dimension}): div r is {case.dimension} inside the "
                           "fluid", tfs))
    lo, hi = case.guards.density_range
    if not (0 < lo < case.fluid.rho0 < hi):
        errors.append(_err(("guards", "density_range"),
                           f"must bracket rho0 = {case.fluid.rho0} with a positive lower bound",
                           [lo, hi]))
    errors.extend(zone_errors(case, _err))
    if shapes_ok and not errors:
        errors.extend(_placement_errors(case))
        errors.extend(zone_placement_errors(case, _err))
    return errors


def _placement_errors(case: Case) -> list[InitErrorDetails]:
    """Fluid inside the domain and the tanks, not buried in solids, not overlapping itself."""
    from engine.geometry import shape_polygon_2d  # shapely-backed helpers

    dim = case.dimension
    errors = []
    dlo, dhi = case.domain_bounds()
    tol = 1e-9 * max(abs(v) for v in dlo + dhi + [1.0])
    for i, shape in enumerate(case.geometry.fluid):
        lo, hi = shape_bounds(shape)
        if not _inside(lo, hi, dlo, dhi, tol):
            errors.append(_err(("geometry", "fluid", i), "lies (partly) outside the domain"))
    for i, (shape, (lo, hi)) in enumerate(zip(case.geometry.solids, case.solid_reaches)):
        if not _inside(lo, hi, dlo, dhi, tol):
            moving = " at some time of its motion" if shape.motion is not None else ""
            errors.append(_err(("geometry", "solids", i),
                               f"lies (partly) outside the domain{moving} (tank walls included: "
                               f"{case.boundary_layers} layers of {case.dp} m)"))
    tanks = [(k, s) for k, s in enumerate(case.geometry.solids) if isinstance(s, TankShape)]
    for i, shape in enumerate(case.geometry.fluid):
        lo, hi = shape_bounds(shape)
        for k, tank in tanks:
            overlaps = all(a < d and c < b for a, b, c, d in zip(lo, hi, tank.min, tank.max))
            if overlaps and not _inside(lo, hi, tank.min, tank.max, tol):
                errors.append(_err(("geometry", "fluid", i),
                                   f"extends into the walls of tank {k} "
                                   f"{tank.name!r}: keep fluid inside its interior"))
    if dim == 2:
        polys = [shape_polygon_2d(s) for s in case.geometry.fluid]
        solids = [shape_polygon_2d(s) for s in case.geometry.solids
                  if not isinstance(s, TankShape)]
        for i, p in enumerate(polys):
            for j in range(i):
                if p.intersection(polys[j]).area > 0:
                    errors.append(_err(("geometry", "fluid", i), f"overlaps fluid region {j}"))
            for s in solids:
                if p.difference(s).area <= 0:
                    errors.append(_err(("geometry", "fluid", i), "lies entirely inside a solid"))
                    break
    else:
        boxes = [shape_bounds(s) for s in case.geometry.fluid]
        for i, (lo, hi) in enumerate(boxes):
            for j in range(i):
                if all(a < d and c < b for a, b, c, d in zip(lo, hi, *boxes[j])):
                    errors.append(_err(("geometry", "fluid", i), f"overlaps fluid region {j}"))
            for s in case.geometry.solids:
                if not isinstance(s, (TankShape, MeshShape)) and _inside(lo, hi, s.min, s.max,
                                                                         tol):
                    errors.append(_err(("geometry", "fluid", i), "lies entirely inside a solid"))
    for i, probe in enumerate(case.probes):
        if isinstance(probe, (PressureProbe, WallPressureProbe)) and not _inside(
                probe.position, probe.position, dlo, dhi, tol):
            errors.append(_err(("probes", i, "position"), "lies outside the domain",
                               probe.position))
        if isinstance(probe, WaterHeightProbe) and not _inside(
                probe.position, probe.position, dlo[:-1], dhi[:-1], tol):
            errors.append(_err(("probes", i, "position"), "lies outside the domain",
                               probe.position))
    return errors




def _series_errors(loc, series, start: float, t_end: float) -> list[InitErrorDetails]:
    if series.file is not None:       # loading inlines files; a model built by hand may not
        return [_err(loc + ("file",), "was not read: load the case with load_case or "
                                      "case_from_dict, which inline series files")]
    if series.time is None or series.value is None:
        return [_err(loc, "needs time and value arrays (or a file)")]
    t, v = series.time, series.value
    if len(t) != len(v) or len(t) < 2:
        return [_err(loc, f"needs as many times as values, at least 2 (got {len(t)} times and "
                          f"{len(v)} values)")]
    bad = next((k for k in range(1, len(t)) if not t[k] > t[k - 1]), None)
    if bad is not None:
        return [_err(loc + ("time",), f"must increase: sample {bad} ({t[bad]:g} s) does not "
                                      f"follow {t[bad - 1]:g} s")]
    if t[0] > start:
        return [_err(loc + ("time",), f"begins at {t[0]:g} s, after the motion starts "
                                      f"({start:g} s)")]
    if t[-1] < t_end:
        return [_err(loc + ("time",), f"ends at {t[-1]:g} s, before time.end = {t_end:g} s: "
                                      "a series must cover the run (it is not held at its last "
                                      "value); extend it or shorten the run")]
    return []


def _motion_of(errors, loc, motion, dim: int, t_end: float):
    from engine.case.motion import RotationMotion
    loc = loc + ("motion",)
    given = [name for name in ("angle", "displacement", "sinusoid")
             if getattr(motion, name, None) is not None]
    kind = "angle" if isinstance(motion, RotationMotion) else "displacement"
    if len(given) != 1:
        errors.append(_err(loc, f"needs exactly one of {kind} (a series) or sinusoid, got "
                                f"{len(given)}"))
    elif given[0] != "sinusoid":
        errors.extend(_series_errors(loc + (kind,), getattr(motion, kind), motion.start, t_end))
    if isinstance(motion, RotationMotion):
        _check_vector(errors, loc + ("axis_point",), motion.axis_point, dim)
        if dim == 2 and motion.axis_direction is not None:
            errors.append(_err(loc + ("axis_direction",), "is for 3D; a 2D rotation turns in "
                                                          "the x-z plane"))
        elif dim == 3:
            _direction(errors, loc + ("axis_direction",), motion.axis_direction, dim)
    else:
        _direction(errors, loc + ("direction",), motion.direction, dim)


def _direction(errors, loc, vec, dim):
    if vec is None:
        errors.append(_err(loc, "is required in 3D"))
    elif _check_vector(errors, loc, vec, dim, "direction") and not any(vec):
        errors.append(_err(loc, "has zero length", vec))


def motion_errors(case: Case) -> list[InitErrorDetails]:
    """Fluid never moves; a solid's motion is well formed and covers the run."""
    errors: list[InitErrorDetails] = []
    for i, shape in enumerate(case.geometry.fluid):
        if getattr(shape, "motion", None) is not None:
            errors.append(_err(("geometry", "fluid", i, "motion"),
                               "only solids take a prescribed motion; fluid moves by itself"))
    for i, shape in enumerate(case.geometry.solids):
        if shape.motion is not None:
            _motion_of(errors, ("geometry", "solids", i), shape.motion, case.dimension,
                       case.time.end)
    return errors
