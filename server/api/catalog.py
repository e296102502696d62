"""Presets, reference datasets, case checks and comparisons."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query
from fastapi.responses import JSONResponse

from engine.case import CaseError, case_from_dict
from engine.presets import preset_dict, preset_names
from engine.refdata import REFERENCES, references
from server.api.jobs import _probe_series
from server.compare import UnitsMismatch, check_units, compare_series, to_reference_units
from server.deps import ServicesDep, UserDep
from server.jobs import ApiError, case_errors, resolve_case, validate_case
from server.schemas import CaseCheck, CaseScene, ErrorResponse, JobCreate

router = APIRouter(tags=["catalog"])


@router.get("/presets")
def list_presets():
    """The shipped cases: name and description."""
    return [{"name": n, "description": d.get("description", "").strip(),
             "dimension": d["dimension"]} for n in preset_names() for d in [preset_dict(n)]]


@router.get("/presets/{name}", responses={404: {"model": ErrorResponse}})
def get_preset(name: str):
    """A preset's case, as JSON in the engine's schema."""
    try:
        return preset_dict(name)
    except KeyError:
        raise ApiError(404, f"no preset {name!r}") from None


@router.get("/references")
def list_references():
    """Measured datasets shipped for comparisons, with their series and units."""
    return references()


@router.post("/cases/check", response_model=CaseCheck, responses={401: {"model": ErrorResponse}})
def check_case(body: JobCreate, services: ServicesDep, user: UserDep):
    """Validate a case as a submission would, without queueing it: every bad field, the
    particle counts, a memory estimate and a run-time estimate per worker kind (the web form
    calls this as the user types)."""
    from engine.cli import _memory_estimate
    try:
        data, _ = resolve_case(body)
        case, counts = validate_case(data, services.settings.max_particles)
    except ApiError as exc:
        if exc.status != 422:
            raise
        return {"valid": False, "errors": exc.detail}
    from engine.guards import case_warnings
    return {"valid": True, "errors": [], "particles": counts,
            "memory_bytes": _memory_estimate(case, counts),
            "estimate": services.jobs.estimate(case, counts), "warnings": case_warnings(case)}


@router.post("/cases/scene", response_model=CaseScene,
             responses={401: {"model": ErrorResponse}, 422: {"model": ErrorResponse}})
def case_scene(body: JobCreate, services: ServicesDep, user: UserDep):
    """A case's geometry for a viewer, in metres: per fluid and solid shape a triangle soup (3D;
    a tank as its wall slabs, a mesh as placed) or outlines (2D), the domain and the probes.
    The web form's 3D preview calls this as the user edits; a bad case is 422 naming its
    fields. Particles are not counted here (POST /cases/check does that)."""
    from engine.scene import case_scene as scene_of
    data, _ = resolve_case(body)
    try:
        scene = scene_of(case_from_dict(data))
    except CaseError as exc:
        raise ApiError(422, case_errors(exc, "case")) from None
    except RecursionError:
        raise ApiError(422, [{"field": "case", "message": "is nested too deeply"}]) from None
    return JSONResponse(scene)     # large meshes: skip re-validating every vertex


@router.get("/compare", responses={401: {"model": ErrorResponse}, 404: {"model": ErrorResponse},
                                   422: {"model": ErrorResponse}})
def compare(services: ServicesDep, user: UserDep,
            probe: Annotated[str, Query(min_length=1, max_length=64)],
            job: Annotated[list[str], Query(max_length=10)] = [],
            reference: Annotated[str | None, Query(max_length=80)] = None):
    """One probe's series from several jobs (and a reference dataset) on a common time base,
    with RMS, peak-value and peak-time differences against the reference, or the first job.
    Series in different units are refused (422); a dimensionless reference (Martin & Moyce:
    Z = x/a, T = t sqrt(2g/a)) gets the jobs' series in its own units."""
    if not job:
        raise ApiError(422, [{"field": "job", "message": "give at least one job id"}])
    ref, series = None, []
    if reference is not None:
        ref = REFERENCES.get(reference)
        if ref is None:
            raise ApiError(404, f"no reference {reference!r}; see GET /api/v1/references")
        if probe not in ref.series:
            raise ApiError(422, [{"field": "probe", "message":
                                  f"reference {reference!r} has no series {probe!r} (it has "
                                  f"{', '.join(ref.series)})"}])
        t, v = ref.load(probe)
        series.append({"label": f"{reference}:{probe}", "time": t, "value": v,
                       "units": ref.series[probe][1]})
    for job_id in job:
        j = services.jobs.get(user, job_id)
        s = _probe_series(services, j).get(probe)
        if s is None:
            raise ApiError(422, [{"field": "probe", "message":
                                  f"job {job_id} has no probe {probe!r}"}])
        if ref is not None and s["type"] != ref.series[probe][2]:
            raise ApiError(422, [{"field": "probe", "message":
                                  f"cannot compare: job {job_id}'s probe {probe!r} is a "
                                  f"{s['type']} probe, reference {reference!r} measures "
                                  f"{ref.series[probe][2]}"}])
        series.append({"label": f"{j.name}:{j.id[:8]}", "job": j.id, "time": s["time"],
                       "value": s["value"], "units": s["units"], "changes": j.changes or {}})
    try:
        if ref is not None and ref.scaling is not None:
            series[1:] = [to_reference_units(s, ref.scaling) for s in series[1:]]
        check_units(series)
    except UnitsMismatch as exc:
        raise ApiError(422, [{"field": "probe", "message": f"cannot compare: {exc}"}]) from None
    result = compare_series(series)
    result["probe"] = probe
    scaling = ref.scaling if ref is not None else None
    result["time_units"] = scaling.time_label if scaling else "s"
    result["value_units"] = scaling.value_label if scaling else series[0]["units"]
    return result
