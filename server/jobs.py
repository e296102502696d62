"""Job operations behind the REST API: submit, continue, look up, tag, cancel, delete, the reaper.

Every check that can refuse a submission runs before anything is queued: the case is validated by
the engine's schema, its particles are counted against the server-wide limit, the user's
queued+running jobs against their cap and their stored bytes against their quota.
"""

from __future__ import annotations

import datetime as dt
import json
import logging
import shutil
import time
from pathlib import Path

from sqlalchemy import func, select, update

from engine.case import CaseError, apply_overrides, case_from_dict
from engine.geometry import count_particles
from engine.presets import preset_dict, preset_names
from server import objectstore, storage
from server.db import (CANCELLED, QUEUED, RUNNING, SUCCEEDED, TERMINAL, Database, Job,
                       JobTag, User, WorkerRecord, now)
from server.estimates import estimate
from server.schemas import JobCreate

log = logging.getLogger("sph.server")
WORKER_SEEN_S = 30     # a worker that reported within this many seconds counts as live
RETENTION_EVERY_S = 60.0


class ApiError(Exception):
    def __init__(self, status: int, detail):
        super().__init__(str(detail))
        self.status, self.detail = status, detail


def case_errors(exc: CaseError, prefix: str = "case") -> list[dict]:
    return [{"field": f"{prefix}.{e['field']}" if e["field"] != "case" else prefix,
             "message": e["message"]} for e in exc.errors]


def resolve_case(body: JobCreate) -> tuple[dict, str | None]:
    """The case mapping a submission describes, and the preset it derives from: the one named,
    or for a full case the preset whose name it keeps (the page starts cases from presets)."""
    if body.preset is not None:
        try:
            preset = preset_dict(body.preset)
        except KeyError:
            raise ApiError(422, [{"field": "preset", "message":
                                  f"unknown preset {body.preset!r}; see GET /api/v1/presets"}]
                           ) from None
        return apply_overrides(preset, body.overrides), body.preset
    name = body.case.get("name")
    return body.case, name if name in preset_names() else None


def validate_case(data: dict, max_particles: int, prefix: str = "case"):
    """(Case, counts) or ApiError 422 naming every bad field."""
    try:
        case = case_from_dict(data)
        counts = count_particles(case, max_particles)
    except CaseError as exc:
        raise ApiError(422, case_errors(exc, prefix)) from None
    except RecursionError:
        raise ApiError(422, [{"field": prefix, "message": "is nested too deeply"}]) from None
    return case, counts


def _flatten(value, path="") -> dict:
    if isinstance(value, dict):
        return {k: v for key, sub in value.items()
                for k, v in _flatten(sub, f"{path}.{key}" if path else key).items()}
    return {path: value}


def changes_from_preset(case, preset: str | None) -> dict:
    """The fields of the resolved case that differ from the resolved preset: ``{path: value}``
    (lists such as probes or geometry compare whole)."""
    if preset is None:
        return {}
    base = _flatten(json.loads(case_from_dict(preset_dict(preset)).model_dump_json()))
    mine = _flatten(json.loads(case.model_dump_json()))
    return {k: v for k, v in mine.items()
            if k != "description" and base.get(k, object()) != v}


class JobService:
    def __init__(self, settings, db: Database, stream, broker):
        self.settings, self.db, self.stream, self.broker = settings, db, stream, broker
        self._retention_at = 0.0
        self.store = objectstore.from_settings(settings)
        self.cache = objectstore.ReadCache(self.store, settings.data_dir / "cache" / "jobs") \
            if self.store else None

    # Submission -----------------------------------------------------------------------------
    def live_workers(self) -> list[WorkerRecord]:
        """Workers that reported in the last ``WORKER_SEEN_S`` seconds."""
        cutoff = now() - dt.timedelta(seconds=WORKER_SEEN_S)
        with self.db.session() as s:
            return s.scalars(select(WorkerRecord).where(WorkerRecord.last_seen >= cutoff)).all()

    def gpu_worker_seen(self) -> bool:
        return any(self.settings.gpu_queue in r.queues.split(",") for r in self.live_workers())

    def queue_for(self, backend: str) -> str:
        if backend == "cuda" or (backend == "auto" and self.gpu_worker_seen()):
            return self.settings.gpu_queue
        return self.settings.cpu_queue

    def estimate(self, case, counts, t_from: float = 0.0) -> dict:
        return estimate(case, counts["total"], self.settings, self.db, t_from)

    def usage(self, user: User) -> dict:
        with self.db.session() as s:
            used = s.scalar(select(func.coalesce(func.sum(Job.storage_bytes), 0)).where(
                Job.user_id == user.id))
        return {"used_bytes": int(used), "quota_bytes": user.quota_bytes or
                self.settings.quota_bytes}

    def _admit(self, s, user: User) -> None:
        """429 over the active-job cap (a study's members are bounded by the study's own
        member cap instead), 409 over the storage quota."""
        active = s.scalar(select(func.count()).select_from(Job).where(
            Job.user_id == user.id, Job.status.in_((QUEUED, RUNNING)), Job.study_id.is_(None)))
        if active >= self.settings.max_active_jobs_per_user:
            raise ApiError(429, f"you have {active} queued or running jobs, the limit is "
                                f"{self.settings.max_active_jobs_per_user}: wait for one to "
                                "finish or cancel one")
        self.check_quota(user)

    def check_quota(self, user: User) -> None:
        use = self.usage(user)
        if use["used_bytes"] >= use["quota_bytes"]:
            raise ApiError(409, f"storage quota reached: your jobs keep {use['used_bytes']:,} "
                                f"bytes of your {use['quota_bytes']:,}; delete finished jobs "
                                "(DELETE /api/v1/jobs/{id}) to submit more")

    def _enqueue(self, user: User, job: Job, tags: list[str]) -> Job:
        with self.db.session() as s, s.begin():
            self._admit(s, user)
            s.add(job)
            s.flush()
            s.add_all([JobTag(job_id=job.id, tag=t) for t in dict.fromkeys(tags)])
        try:
            self.stream.append(job.id, "status", {"status": QUEUED})
            self.broker.send(job.id, job.queue)
        except Exception as exc:   # Redis away: the job is queued in the database, the source
            # of truth, and the reaper sends it once the broker is back (no marker: lost).
            log.warning("job %s queued while the broker or stream is unreachable (%s)", job.id,
                        exc)
        return self.get(user, job.id)

    def submit(self, user: User, body: JobCreate, idempotency_key: str | None):
        """Returns (job, created)."""
        if idempotency_key is not None:
            with self.db.session() as s:
                old = s.scalar(select(Job).where(Job.user_id == user.id,
                                                 Job.idempotency_key == idempotency_key))
            if old is not None:
                return old, False
        data, preset = resolve_case(body)
        case, counts = validate_case(data, self.settings.max_particles)
        job = Job(user_id=user.id, status=QUEUED, name=case.name,
                  case_json=case.model_dump_json(), preset=preset, backend=body.backend,
                  queue=self.queue_for(body.backend), n_particles=counts["total"],
                  t_end=case.time.end, idempotency_key=idempotency_key, enqueued_at=now(),
                  changes=changes_from_preset(case, preset), estimate=self.estimate(case, counts))
        return self._enqueue(user, job, body.tags), True

    def continue_job(self, user: User, job_id: str, kind: str, t_end: float | None = None):
        """A new job that continues ``job_id`` from its checkpoint: ``extend`` to a later end
        time, or ``restart`` a cancelled or failed job to its own end time."""
        parent = self.get(user, job_id)
        if parent.status not in TERMINAL:
            raise ApiError(409, f"the job is {parent.status}: only a finished job is continued")
        if kind == "restart" and parent.status == SUCCEEDED:
            raise ApiError(409, "the job succeeded: extend it to a later end time instead")
        folder = self.folder(parent)
        if not storage.has_checkpoint(folder):
            raise ApiError(409, "the job has no checkpoint to continue from (it stopped before "
                                "its first one)")
        t_from = json.loads((folder / storage.CHECKPOINT).read_text())["t"]
        data = parent.case
        if kind == "extend":
            if t_end is None or t_end <= t_from:
                raise ApiError(422, [{"field": "t_end", "message": f"must be later than the "
                                      f"checkpoint's time {t_from:.6g} s"}])
            data["time"]["end"] = t_end
        case, counts = validate_case(data, self.settings.max_particles)
        changes = dict(parent.changes or {})
        if case.time.end != parent.t_end:
            changes["time.end"] = case.time.end
        job = Job(user_id=user.id, status=QUEUED, name=parent.name,
                  case_json=case.model_dump_json(), preset=parent.preset,
                  backend=parent.backend, queue=parent.queue, n_particles=parent.n_particles,
                  t_end=case.time.end, enqueued_at=now(), parent_id=parent.id,
                  continuation=kind, changes=changes,
                  estimate=self.estimate(case, counts, t_from))
        return self._enqueue(user, job, parent.tags)

    # Look-ups -------------------------------------------------------------------------------
    def folder(self, job: Job) -> Path:
        """The folder to read the job's current attempt from: its job folder, or with an
        object store this host's synced copy of it."""
        if self.cache is None:
            return storage.current_folder(self.settings.jobs_dir, job)
        return self.cache.folder(job)

    def get(self, user: User, job_id: str) -> Job:
        with self.db.session() as s:
            job = s.get(Job, job_id) if len(job_id) <= 36 else None
        if job is None or job.user_id != user.id:
            raise ApiError(404, "no such job")
        return job

    def list(self, user: User, status: str | None, limit: int, offset: int,
             tag: str | None = None):
        with self.db.session() as s:
            q = select(Job).where(Job.user_id == user.id)
            if status:
                q = q.where(Job.status == status)
            if tag:
                q = q.where(Job.id.in_(select(JobTag.job_id).where(JobTag.tag == tag)))
            count = s.scalar(select(func.count()).select_from(q.subquery()))
            rows = s.scalars(q.order_by(Job.created_at.desc(), Job.id).limit(limit)
                             .offset(offset)).all()
        return rows, count

    def queue_position(self, job: Job) -> int | None:
        """1 for the next job a worker of its queue takes, None unless queued."""
        if job.status != QUEUED:
            return None
        with self.db.session() as s:
            ahead = s.scalar(select(func.count()).select_from(Job).where(
                Job.queue == job.queue, Job.status == QUEUED, Job.enqueued_at < job.enqueued_at))
        return ahead + 1

    # Changes --------------------------------------------------------------------------------
    def set_tags(self, user: User, job_id: str, tags: list[str]) -> Job:
        job = self.get(user, job_id)
        with self.db.session() as s, s.begin():
            s.query(JobTag).filter(JobTag.job_id == job.id).delete()
            s.add_all([JobTag(job_id=job.id, tag=t) for t in dict.fromkeys(tags)])
        return self.get(user, job_id)

    def cancel(self, user: User, job_id: str) -> Job:
        job = self.get(user, job_id)
        if job.status in TERMINAL:
            raise ApiError(409, f"the job is already {job.status}")
        with self.db.session() as s, s.begin():
            s.execute(update(Job).where(Job.id == job_id).values(cancel_requested=True))
            res = s.execute(update(Job).where(Job.id == job_id, Job.status == QUEUED).values(
                status=CANCELLED, verdict="cancelled", message="cancelled before it started",
                finished_at=now()))
        if res.rowcount:
            self.stream.append(job_id, "status", {"status": CANCELLED, "verdict": "cancelled",
                                                  "message": "cancelled before it started"})
        return self.get(user, job_id)

    def delete(self, user: User, job_id: str, with_study: bool = False) -> None:
        job = self.get(user, job_id)
        if job.study_id is not None and not with_study:
            raise ApiError(409, f"the job is a member of study {job.study_id}: delete the "
                                "study (DELETE /api/v1/studies/{id}) to delete its members")
        if job.status not in TERMINAL:
            raise ApiError(409, f"the job is {job.status}: cancel it first")
        self._remove(job_id)

    def _remove(self, job_id: str) -> None:
        shutil.rmtree(storage.job_root(self.settings.jobs_dir, job_id), ignore_errors=True)
        if self.store is not None:
            self.cache.drop(job_id)
            self.store.delete(job_id)
        self.stream.delete(job_id)
        with self.db.session() as s, s.begin():
            job = s.get(Job, job_id)
            if job is not None:
                s.delete(job)

    # The reaper -----------------------------------------------------------------------------
    def reap(self) -> list[str]:
        """Re-queue running jobs whose lease lapsed and queued jobs whose message was lost;
        delete finished jobs past the retention time."""
        actions = []
        t = now()
        with self.db.session() as s:
            stale = s.scalars(select(Job).where(Job.status == RUNNING,
                                                Job.lease_until < t)).all()
            cutoff = t - dt.timedelta(seconds=self.settings.requeue_after_s)
            waiting = s.scalars(select(Job).where(Job.status == QUEUED,
                                                  Job.enqueued_at < cutoff)).all()
        for job in stale:
            with self.db.session() as s, s.begin():
                res = s.execute(update(Job).where(Job.id == job.id, Job.status == RUNNING,
                                                  Job.attempts == job.attempts,
                                                  Job.lease_until < t).values(
                    status=QUEUED, worker=None, lease_until=None, enqueued_at=now()))
            if res.rowcount:
                msg = f"worker {job.worker} lost; re-queued after attempt {job.attempts}"
                log.warning("job %s: %s", job.id, msg)
                self.stream.append(job.id, "status", {"status": QUEUED, "message": msg})
                self.broker.send(job.id, job.queue)
                actions.append(f"requeued {job.id}")
        for job in waiting:
            if self.broker.message_lost(job.id):
                log.warning("job %s: broker lost its message; sent again", job.id)
                with self.db.session() as s, s.begin():
                    s.execute(update(Job).where(Job.id == job.id).values(enqueued_at=now()))
                self.broker.send(job.id, job.queue)
                actions.append(f"resent {job.id}")
        return actions + self._expire()

    def _expire(self) -> list[str]:
        """Delete finished jobs older than ``retention_days`` (checked once a minute)."""
        days = self.settings.retention_days
        if days is None or time.monotonic() - self._retention_at < RETENTION_EVERY_S:
            return []
        self._retention_at = time.monotonic()
        cutoff = now() - dt.timedelta(days=days)
        with self.db.session() as s:
            old = s.scalars(select(Job.id).where(Job.status.in_(TERMINAL),
                                                 Job.finished_at < cutoff)).all()
        for job_id in old:
            log.info("job %s: finished more than %g days ago; deleted (SPH_RETENTION_DAYS)",
                     job_id, days)
            self._remove(job_id)
        return [f"expired {j}" for j in old]


def job_public(job: Job, base: str = "/api/v1", queue_position: int | None = None) -> dict:
    frac = min(job.sim_time / job.t_end, 1.0) if job.t_end else 0.0
    me = f"{base}/jobs/{job.id}"
    return {"id": job.id, "status": job.status, "name": job.name, "preset": job.preset,
            "backend": job.backend, "queue": job.queue, "created_at": job.created_at,
            "started_at": job.started_at, "finished_at": job.finished_at,
            "progress": {"time": job.sim_time, "t_end": job.t_end, "fraction": frac,
                         "steps": job.steps, "particles": job.n_particles, "eta_s": job.eta_s},
            "verdict": job.verdict, "message": job.message, "timings": job.timings or {},
            "attempts": job.attempts, "tags": job.tags, "changes": job.changes or {},
            "parent_id": job.parent_id, "continuation": job.continuation,
            "estimate": job.estimate or None, "queue_position": queue_position,
            "storage_bytes": job.storage_bytes or 0, "study_id": job.study_id,
            "links": {"self": me, "events": f"{me}/events", "files": f"{me}/files",
                      "probes": f"{me}/probes", "cancel": f"{me}/cancel",
                      "extend": f"{me}/extend", "restart": f"{me}/restart",
                      "parent": f"{base}/jobs/{job.parent_id}" if job.parent_id else None}}
