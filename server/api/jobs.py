"""/jobs: submit, list, inspect, cancel, delete; live events; probes, files and frames."""

from __future__ import annotations

import io
import json
import re
from pathlib import Path
from typing import Annotated, Literal
from urllib.parse import quote

import anyio
import numpy as np
from fastapi import APIRouter, Header, Query, Request, Response
from fastapi.responses import FileResponse, StreamingResponse
from sse_starlette.sse import EventSourceResponse
from starlette.background import BackgroundTask

from engine.io_hdf5 import read_probes
from engine.probes import write_probes_csv
from server import files, storage
from server.db import TERMINAL
from server.deps import ServicesDep, UserDep
from server.jobs import ApiError, job_public
from server.schemas import (ErrorResponse, ExtendBody, FileInfo, JobCreate, JobPublic,
                            JobsPublic, Tag, TagsBody)

router = APIRouter(tags=["jobs"])
ERRORS = {401: {"model": ErrorResponse}, 404: {"model": ErrorResponse},
          422: {"model": ErrorResponse}}
SUBMIT_ERRORS = {**ERRORS, 409: {"model": ErrorResponse}, 429: {"model": ErrorResponse}}
EVENT_ID = re.compile(r"^\d{1,20}(-\d{1,20})?$")
YAML_BODY = {"requestBody": {"content": {"application/yaml": {"schema": {
    "$ref": "#/components/schemas/JobCreate"}}}}}


def _public(services, job) -> dict:
    return job_public(job, queue_position=services.jobs.queue_position(job))


@router.post("/jobs", status_code=201, response_model=JobPublic, openapi_extra=YAML_BODY,
             responses={**SUBMIT_ERRORS, 200: {"model": JobPublic}})
def submit_job(body: JobCreate, services: ServicesDep, user: UserDep, response: Response,
               idempotency_key: Annotated[str | None, Header(max_length=200)] = None):
    """Queue a case (the engine's schema) or a preset with overrides, as JSON or YAML
    (``Content-Type: application/yaml``). The answer carries a run-time estimate and the
    job's place in its queue. With an ``Idempotency-Key`` a retried submission returns the job
    the first one made (status 200)."""
    job, created = services.jobs.submit(user, body, idempotency_key)
    if not created:
        response.status_code = 200
    response.headers["Location"] = f"/api/v1/jobs/{job.id}"
    return _public(services, job)


@router.get("/jobs", response_model=JobsPublic, responses=ERRORS)
def list_jobs(services: ServicesDep, user: UserDep,
              status: Literal["queued", "running", "succeeded", "failed", "cancelled"] | None
              = None, tag: Tag | None = None, limit: Annotated[int, Query(ge=1, le=200)] = 50,
              offset: Annotated[int, Query(ge=0, le=10**9)] = 0):
    """The caller's jobs, newest first; ``status`` and ``tag`` filter them."""
    rows, count = services.jobs.list(user, status, limit, offset, tag)
    return {"data": [job_public(j) for j in rows], "count": count, "limit": limit,
            "offset": offset}


@router.get("/jobs/{job_id}", response_model=JobPublic, responses=ERRORS)
def get_job(job_id: str, services: ServicesDep, user: UserDep):
    """Status, progress (simulated time / end time, steps, particles, ETA), verdict, timings,
    the parameters that differ from its preset, tags, its estimate and place in the queue."""
    return _public(services, services.jobs.get(user, job_id))


@router.patch("/jobs/{job_id}", response_model=JobPublic, responses=ERRORS)
def tag_job(job_id: str, body: TagsBody, services: ServicesDep, user: UserDep):
    """Replace the job's tags."""
    return _public(services, services.jobs.set_tags(user, job_id, body.tags))


@router.post("/jobs/{job_id}/extend", status_code=201, response_model=JobPublic,
             responses=SUBMIT_ERRORS)
def extend_job(job_id: str, body: ExtendBody, services: ServicesDep, user: UserDep):
    """A new job that continues this finished one from its last checkpoint to a later end time
    (``parent_id`` links them; probes and frames continue without a gap or a repeat)."""
    return _public(services, services.jobs.continue_job(user, job_id, "extend", body.t_end))


@router.post("/jobs/{job_id}/restart", status_code=201, response_model=JobPublic,
             responses=SUBMIT_ERRORS)
def restart_job(job_id: str, services: ServicesDep, user: UserDep):
    """A new job that continues this cancelled or failed one from its last checkpoint to its
    end time."""
    return _public(services, services.jobs.continue_job(user, job_id, "restart"))


@router.post("/jobs/{job_id}/cancel", response_model=JobPublic,
             responses={**ERRORS, 409: {"model": ErrorResponse}})
def cancel_job(job_id: str, services: ServicesDep, user: UserDep):
    """Cancel: a queued job at once, a running one at its next step (partial results kept)."""
    return job_public(services.jobs.cancel(user, job_id))


@router.delete("/jobs/{job_id}", status_code=204,
               responses={**ERRORS, 409: {"model": ErrorResponse}})
def delete_job(job_id: str, services: ServicesDep, user: UserDep):
    """Remove a finished job, its files and its events."""
    services.jobs.delete(user, job_id)
    return Response(status_code=204)


@router.get("/jobs/{job_id}/events", responses=ERRORS,
            response_description="text/event-stream of status, progress, probe, frame events")
async def job_events(job_id: str, request: Request, services: ServicesDep, user: UserDep,
                     last_event_id: Annotated[str | None, Header()] = None,
                     after: Annotated[str | None, Query(max_length=41)] = None):
    """Server-Sent Events: everything the job has published so far (or after
    ``Last-Event-ID``), then each new event as it comes; the stream ends after the final
    status. Event types: ``status``, ``progress``, ``probe`` (``{probe, index, t, value}``),
    ``frame``."""
    await anyio.to_thread.run_sync(services.jobs.get, user, job_id)
    cursor = last_event_id or after
    if cursor is not None and not EVENT_ID.match(cursor):
        raise ApiError(422, [{"field": "Last-Event-ID", "message": "is not an event id"}])

    async def stream():
        nonlocal cursor
        while not await request.is_disconnected():
            try:
                batch = await anyio.to_thread.run_sync(services.stream.read, job_id, cursor, 1.0)
            except Exception:   # the stream is away (Redis restarting): keep the client waiting
                await anyio.sleep(1.0)
                continue
            for eid, kind, data in batch:
                cursor = eid
                yield {"id": eid, "event": kind, "data": json.dumps(data)}
                if kind == "status" and data.get("status") in TERMINAL:
                    return

    return EventSourceResponse(stream(), ping=10)


def _folder(services, job) -> Path:
    return services.jobs.folder(job)


def _nulls(values) -> list:
    """A missing sample (NaN in result.h5 and checkpoints) is null, as in the live stream."""
    return [None if x != x else x for x in values]


def _probe_series(services, job) -> dict:
    """Probe series: from result.h5 once written, else the current attempt's checkpoint
    (earlier attempts, or the parent of a continuation) and what the stream has published."""
    folder = _folder(services, job)
    result = folder / "result.h5"
    if job.status in TERMINAL and result.exists():
        return {k: {"type": v["type"], "units": v["units"], "time": v["time"].tolist(),
                    "value": _nulls(v["value"].tolist())}
                for k, v in read_probes(result).items()}
    from engine.case import case_from_dict
    from engine.probes import probe_units
    case = case_from_dict(job.case)
    saved = json.loads((folder / storage.CHECKPOINT).read_text())["series"] \
        if storage.has_checkpoint(folder) else {}
    out = {p.name: {"type": p.type, "units": probe_units(p, case.dimension),
                    "time": list(saved.get(p.name, [[], []])[0]),
                    "value": _nulls(saved.get(p.name, [[], []])[1])} for p in case.probes}
    after = None
    while batch := services.stream.read(job.id, after):
        for eid, kind, data in batch:
            if kind == "probe" and data["probe"] in out and \
                    data["index"] == len(out[data["probe"]]["time"]):
                out[data["probe"]]["time"].append(data["t"])
                out[data["probe"]]["value"].append(data["value"])
        after = batch[-1][0]
    return out


@router.get("/jobs/{job_id}/probes", responses=ERRORS)
def job_probes(job_id: str, services: ServicesDep, user: UserDep,
               format: Literal["json", "csv"] = "json"):
    """Every probe's series (time [s], value in its units), as JSON or CSV."""
    job = services.jobs.get(user, job_id)
    series = _probe_series(services, job)
    if format == "json":
        return series
    buf = io.StringIO()
    write_probes_csv(buf, [{"name": name, **s} for name, s in series.items()])
    return Response(buf.getvalue(), media_type="text/csv", headers={
        "Content-Disposition": f'attachment; filename="{job.id}-probes.csv"'})


def _stored_sizes(services, job) -> dict[str, int]:
    """``{name: bytes}`` of the current attempt's files, from the object store or the folder."""
    if services.jobs.store is not None:
        return services.jobs.store.sizes(job.id, job.attempts)
    folder = _folder(services, job)
    return {n: (folder / n).stat().st_size for n in files.STORED if (folder / n).is_file()}


def _attachment(filename: str) -> str:
    """``Content-Disposition`` as Starlette's FileResponse writes it."""
    quoted = quote(filename)
    if quoted != filename:
        return f"attachment; filename*=utf-8''{quoted}"
    return f'attachment; filename="{filename}"'


@router.get("/jobs/{job_id}/files", response_model=list[FileInfo], responses=ERRORS)
def job_files(job_id: str, services: ServicesDep, user: UserDep):
    """The job's downloads: result.h5, report.json, probes.csv, case.json, vtk.zip."""
    job = services.jobs.get(user, job_id)
    sizes = _stored_sizes(services, job)
    return [{"name": name, "size": None if name in files.BUILT else sizes[name],
             "content_type": files.FILES[name], "url": f"/api/v1/jobs/{job.id}/files/{name}"}
            for name in files.available(sizes)]


@router.get("/jobs/{job_id}/files/{name}", responses=ERRORS)
def job_file(job_id: str, name: str, services: ServicesDep, user: UserDep):
    """Download one file (``Content-Disposition: attachment``)."""
    job = services.jobs.get(user, job_id)
    sizes = _stored_sizes(services, job)
    if name not in files.available(sizes):
        raise ApiError(404, f"no file {name!r} for this job")
    filename = f"{job.name or 'job'}-{job.id[:8]}-{name}"
    if name in files.BUILT:
        path = storage.build_vtk_zip(_folder(services, job))
        return FileResponse(path, media_type=files.FILES[name], filename=filename,
                            background=BackgroundTask(path.unlink))
    if services.jobs.store is not None:   # streamed from the store, never whole in memory
        try:
            chunks, size = services.jobs.store.stream(job.id, job.attempts, name)
        except FileNotFoundError:          # removed since the listing (the job was deleted)
            raise ApiError(404, f"no file {name!r} for this job") from None
        return StreamingResponse(chunks, media_type=files.FILES[name], headers={
            "Content-Disposition": _attachment(filename), "Content-Length": str(size)})
    return FileResponse(_folder(services, job) / name, media_type=files.FILES[name],
                        filename=filename)


@router.get("/jobs/{job_id}/frames", responses=ERRORS)
def job_frames(job_id: str, services: ServicesDep, user: UserDep):
    """Frames written so far: ``[{index, time}]``."""
    return storage.frame_list(_folder(services, services.jobs.get(user, job_id)))


@router.get("/jobs/{job_id}/frames/{index}", responses=ERRORS)
def job_frame(job_id: str, index: int, services: ServicesDep, user: UserDep,
              field: Literal["pressure", "density", "speed"] = "pressure",
              max_points: Annotated[int, Query(ge=100, le=200_000)] = 30_000):
    """One frame's particles for plotting: positions (x, z, and y in 3D), kind and a field,
    thinned evenly to at most ``max_points``."""
    job = services.jobs.get(user, job_id)
    with storage.open_frame(_folder(services, job), index) as g:
        if g is None:
            raise ApiError(404, f"no frame {index}")
        t = float(g.attrs["time"])
        pos, kind = g["position"][...], g["kind"][...]
        if field == "speed":
            values = np.linalg.norm(g["velocity"][...], axis=1) if "velocity" in g else None
        else:
            values = g[field][...] if field in g else None
    if values is None:
        raise ApiError(404, f"frame {index} has no {field} field")
    stride = max(1, int(np.ceil(len(pos) / max_points)))
    sel = slice(None, None, stride)
    out = {"index": index, "time": t, "field": field, "dimension": pos.shape[1],
           "x": np.round(pos[sel, 0], 6).tolist(), "z": np.round(pos[sel, -1], 6).tolist(),
           "kind": kind[sel].tolist(), "value": np.round(values[sel], 4).tolist(),
           "stride": stride, "dp": job.case["resolution"]["dp"]}
    if pos.shape[1] == 3:
        out["y"] = np.round(pos[sel, 1], 6).tolist()
    return out
