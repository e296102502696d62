"""Job operations behind the REST API: submit, look up, cancel, delete, and the lease reaper.

Every check that can refuse a submission runs before anything is queued: the case is validated by
the engine's schema, its particles are counted against the server-wide limit, and the user's
queued+running jobs against their cap.
"""

from __future__ import annotations

import datetime as dt
import logging
import shutil

from sqlalchemy import func, select, update

from engine.case import CaseError, apply_overrides, case_from_dict
from engine.geometry import count_particles
from engine.presets import preset_dict
from server.db import (CANCELLED, QUEUED, RUNNING, TERMINAL, Database, Job, User,
                       WorkerRecord, now)
from server.schemas import JobCreate

log = logging.getLogger("sph.server")
WORKER_SEEN_S = 30     # a worker that reported within this many seconds counts as live


class ApiError(Exception):
    def __init__(self, status: int, detail):
        super().__init__(str(detail))
        self.status, self.detail = status, detail


def case_errors(exc: CaseError, prefix: str = "case") -> list[dict]:
    return [{"field": f"{prefix}.{e['field']}" if e["field"] != "case" else prefix,
             "message": e["message"]} for e in exc.errors]


def resolve_case(body: JobCreate) -> tuple[dict, str | None]:
    """The case mapping a submission describes, and its preset name if any."""
    if body.preset is not None:
        try:
            preset = preset_dict(body.preset)
        except KeyError:
            raise ApiError(422, [{"field": "preset", "message":
                                  f"unknown preset {body.preset!r}; see GET /api/v1/presets"}]
                           ) from None
        return apply_overrides(preset, body.overrides), body.preset
    return body.case, None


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


class JobService:
    def __init__(self, settings, db: Database, stream, broker):
        self.settings, self.db, self.stream, self.broker = settings, db, stream, broker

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
        with self.db.session() as s, s.begin():
            active = s.scalar(select(func.count()).select_from(Job).where(
                Job.user_id == user.id, Job.status.in_((QUEUED, RUNNING))))
            if active >= self.settings.max_active_jobs_per_user:
                raise ApiError(429, f"you have {active} queued or running jobs, the limit is "
                                    f"{self.settings.max_active_jobs_per_user}: wait for one to "
                                    "finish or cancel one")
            queue = self.queue_for(body.backend)
            job = Job(user_id=user.id, status=QUEUED, name=case.name,
                      case_json=case.model_dump_json(), preset=preset, backend=body.backend,
                      queue=queue, n_particles=counts["total"], t_end=case.time.end,
                      idempotency_key=idempotency_key, enqueued_at=now())
            s.add(job)
        self.stream.append(job.id, "status", {"status": QUEUED})
        self.broker.send(job.id, queue)
        return job, True

    # Look-ups -------------------------------------------------------------------------------
    def get(self, user: User, job_id: str) -> Job:
        with self.db.session() as s:
            job = s.get(Job, job_id) if len(job_id) <= 36 else None
        if job is None or job.user_id != user.id:
            raise ApiError(404, "no such job")
        return job

    def list(self, user: User, status: str | None, limit: int, offset: int):
        with self.db.session() as s:
            q = select(Job).where(Job.user_id == user.id)
            if status:
                q = q.where(Job.status == status)
            count = s.scalar(select(func.count()).select_from(q.subquery()))
            rows = s.scalars(q.order_by(Job.created_at.desc(), Job.id).limit(limit)
                             .offset(offset)).all()
        return rows, count

    # Changes --------------------------------------------------------------------------------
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

    def delete(self, user: User, job_id: str) -> None:
        job = self.get(user, job_id)
        if job.status not in TERMINAL:
            raise ApiError(409, f"the job is {job.status}: cancel it first")
        shutil.rmtree(self.settings.jobs_dir / job_id, ignore_errors=True)
        self.stream.delete(job_id)
        with self.db.session() as s, s.begin():
            s.delete(s.get(Job, job_id))

    # The reaper -----------------------------------------------------------------------------
    def reap(self) -> list[str]:
        """Re-queue running jobs whose lease lapsed and queued jobs whose message was lost."""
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
        return actions


def job_public(job: Job, base: str = "/api/v1") -> dict:
    frac = min(job.sim_time / job.t_end, 1.0) if job.t_end else 0.0
    me = f"{base}/jobs/{job.id}"
    return {"id": job.id, "status": job.status, "name": job.name, "preset": job.preset,
            "backend": job.backend, "queue": job.queue, "created_at": job.created_at,
            "started_at": job.started_at, "finished_at": job.finished_at,
            "progress": {"time": job.sim_time, "t_end": job.t_end, "fraction": frac,
                         "steps": job.steps, "particles": job.n_particles, "eta_s": job.eta_s},
            "verdict": job.verdict, "message": job.message, "timings": job.timings or {},
            "attempts": job.attempts,
            "links": {"self": me, "events": f"{me}/events", "files": f"{me}/files",
                      "probes": f"{me}/probes", "cancel": f"{me}/cancel"}}
