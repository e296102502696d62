"""/studies: many jobs from one base case, measured against reference data: error against
run time as a table and a plot."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body, Query, Response

from engine.case import CaseError
from engine.study import StudySpec, plot_png
from engine.study.members import field_paths
from engine.study.spec import Base
from server.deps import ServicesDep, UserDep
from server.jobs import ApiError
from server.schemas import ErrorResponse, StudiesPublic, StudyFields, StudyPublic
from server.studies import study_public

router = APIRouter(tags=["studies"])
ERRORS = {401: {"model": ErrorResponse}, 404: {"model": ErrorResponse},
          422: {"model": ErrorResponse}}
YAML_BODY = {"requestBody": {"content": {"application/yaml": {"schema": {
    "$ref": "#/components/schemas/StudySpec"}}}}}
EXAMPLE = {"name": "still water: error against run time",
           "base": {"preset": "still_water_wedge", "overrides": {"time": {"end": 1.0}}},
           "sweep": {"mode": "product", "fields": {"resolution.dp": [0.04, 0.02],
                                                    "physics.boundary": ["dbc", "mdbc"]}},
           "metric": {"kind": "still_water_wedge"}, "backend": "cpu"}


def _view(services, study) -> dict:
    return study_public(services.studies.view(study))


@router.post("/studies", status_code=201, response_model=StudyPublic, openapi_extra=YAML_BODY,
             responses={**ERRORS, 409: {"model": ErrorResponse}})
def submit_study(services: ServicesDep, user: UserDep, response: Response,
                 body: Annotated[StudySpec, Body(examples=[EXAMPLE])]):
    """A base case (``preset`` + ``overrides``, or a whole ``case``), a ``sweep`` (dotted case
    field paths, each with its values; ``product`` of all or ``zip``ped) and a ``metric``
    (``still_water_wedge``, ``dam_break_front``, ``spheric2``, ``spheric10_sensor1``,
    ``probe_reference`` with an uploaded series, ``convergence`` against the finest member).
    Every member's case is checked before any is queued; the members are ordinary jobs."""
    study = services.studies.submit(user, body)
    response.headers["Location"] = f"/api/v1/studies/{study.id}"
    return _view(services, study)


@router.post("/studies/fields", response_model=StudyFields, responses=ERRORS)
def study_fields(body: Base, services: ServicesDep, user: UserDep):
    """The fields a sweep over this base case can vary (``sweep.fields`` keys), each with its
    value in the base case: every setting of the case schema, defaults included, list elements
    by index. 422 naming the fields of an invalid base case."""
    try:
        fields = field_paths(body)
    except CaseError as exc:
        raise ApiError(422, exc.errors) from None
    return {"fields": [{"path": p, "value": v} for p, v in fields]}


@router.get("/studies", response_model=StudiesPublic, responses=ERRORS)
def list_studies(services: ServicesDep, user: UserDep,
                 limit: Annotated[int, Query(ge=1, le=100)] = 20,
                 offset: Annotated[int, Query(ge=0, le=10**9)] = 0):
    """The caller's studies, newest first."""
    rows, count = services.studies.list(user, limit, offset)
    return {"data": [_view(services, s) for s in rows], "count": count, "limit": limit,
            "offset": offset}


@router.get("/studies/{study_id}", response_model=StudyPublic, responses=ERRORS)
def get_study(study_id: str, services: ServicesDep, user: UserDep):
    """State and member counts, and the table as it stands: per member its swept values,
    particles, steps, device, wall and run time, each error, the Pareto front it is on."""
    return _view(services, services.studies.get(user, study_id))


@router.get("/studies/{study_id}/plot.png", responses={**ERRORS, 200: {
    "content": {"image/png": {}}, "description": "error against run time"}})
def study_plot(study_id: str, services: ServicesDep, user: UserDep):
    """Error against run time: log axes, a panel per error column, a line per group of
    members that differ only along ``resolution.dp`` (or the first swept field), points
    labelled, the Pareto front marked."""
    view = services.studies.view(services.studies.get(user, study_id))
    return Response(plot_png(view["table"]), media_type="image/png")


@router.post("/studies/{study_id}/cancel", response_model=StudyPublic, responses=ERRORS)
def cancel_study(study_id: str, services: ServicesDep, user: UserDep):
    """Cancel every queued or running member (finished members are kept)."""
    return _view(services, services.studies.cancel(user, study_id))


@router.delete("/studies/{study_id}", status_code=204,
               responses={**ERRORS, 409: {"model": ErrorResponse}})
def delete_study(study_id: str, services: ServicesDep, user: UserDep):
    """Remove a study whose members have all ended, with its members' jobs and files."""
    services.studies.delete(user, study_id)
    return Response(status_code=204)
