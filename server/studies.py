"""Study operations behind the REST API: submit (members fanned out as a Celery chord), state,
table, plot, cancel, delete.

A study's state and table are always computed from the database: its members are ordinary
jobs (``Job.study_id``) and each member's measurement is written with the member's outcome by
the worker that ran it. So a worker lost mid-study loses nothing: its member is re-queued and
resumed like any job, and the study completes when that member does. The chord's callback,
and failing that the worker that ends the last member, stores the final table and
``finished_at``; reading a study never waits for either.

Every check runs before anything is queued: the study file's schema, the member count against
``SPH_MAX_STUDY_MEMBERS``, each member's case and particle count, the user's storage quota.
A study's members do not count against the per-user cap of queued and running jobs (they
would always exceed it); the member cap bounds them instead.
"""

from __future__ import annotations

import json
import logging

from sqlalchemy import func, select, update

from engine.case import CaseError
from engine.study import StudySpec, build_table, expand, member_row, validate_members
from engine.study.table import study_status
from engine.study.members import combinations
from server.db import QUEUED, RUNNING, STATES, SUCCEEDED, TERMINAL, Job, Study, now
from server.jobs import ApiError, changes_from_preset

ACTIVE = (QUEUED, RUNNING)
log = logging.getLogger("sph.server")


class StudyService:
    def __init__(self, settings, db, jobs, broker):
        self.settings, self.db, self.jobs, self.broker = settings, db, jobs, broker

    # Submission -----------------------------------------------------------------------------
    def _members(self, spec: StudySpec):
        if spec.sweep.size > self.settings.max_study_members:
            raise ApiError(422, [{"field": "sweep.fields", "message": f"makes "
                                  f"{spec.sweep.size:,} members; the limit is "
                                  f"{self.settings.max_study_members:,} "
                                  "(SPH_MAX_STUDY_MEMBERS)"}])
        try:
            members = expand(spec)
            return members, validate_members(members, self.settings.max_particles)
        except CaseError as exc:
            raise ApiError(422, exc.errors) from None

    def submit(self, user, spec: StudySpec) -> Study:
        members, checked = self._members(spec)
        self.jobs.check_quota(user)
        queue = self.jobs.queue_for(spec.backend)
        study = Study(user_id=user.id, name=spec.name, spec_json=spec.model_dump_json(),
                      backend=spec.backend, n_members=len(members))
        preset = spec.base.preset
        with self.db.session() as s, s.begin():
            s.add(study)
            s.flush()
            jobs = [Job(user_id=user.id, status=QUEUED, name=f"{spec.name} #{m.index}",
                        case_json=case.model_dump_json(), preset=preset,
                        backend=spec.backend, queue=queue, n_particles=counts["total"],
                        t_end=case.time.end, enqueued_at=now(), study_id=study.id,
                        study_index=m.index, changes=changes_from_preset(case, preset),
                        estimate=self.jobs.estimate(case, counts))
                    for m, (case, counts) in zip(members, checked)]
            s.add_all(jobs)
        try:
            self.broker.send_study(study.id, [(j.id, j.queue) for j in jobs])
        except Exception as exc:   # queued in the database: the reaper re-sends each member
            # whose Redis marker is missing, as for a single job
            log.warning("study %s queued while the broker is unreachable (%s)", study.id, exc)
        return self.get(user, study.id)

    # Look-ups -------------------------------------------------------------------------------
    def get(self, user, study_id: str) -> Study:
        with self.db.session() as s:
            study = s.get(Study, study_id) if len(study_id) <= 36 else None
        if study is None or study.user_id != user.id:
            raise ApiError(404, "no such study")
        return study

    def list(self, user, limit: int, offset: int):
        with self.db.session() as s:
            q = select(Study).where(Study.user_id == user.id)
            count = s.scalar(select(func.count()).select_from(q.subquery()))
            rows = s.scalars(q.order_by(Study.created_at.desc(), Study.id).limit(limit)
                             .offset(offset)).all()
        return rows, count

    def member_jobs(self, study_id: str) -> list[Job]:
        with self.db.session() as s:
            return s.scalars(select(Job).where(Job.study_id == study_id)
                             .order_by(Job.study_index)).all()

    @staticmethod
    def state(study: Study, counts: dict[str, int], table: dict) -> str:
        """queued | running | completed | partial | failed | cancelled, from the members'
        ``counts`` by job state."""
        if counts[QUEUED] + counts[RUNNING]:
            return RUNNING if counts[QUEUED] < sum(counts.values()) else QUEUED
        if study.cancel_requested:
            return "cancelled"
        return study_status(table["rows"])

    def table(self, study: Study, jobs: list[Job]) -> dict:
        spec = StudySpec.model_validate_json(study.spec_json)
        values = combinations(spec)
        rows = [self._row(j, values[j.study_index]) for j in jobs]
        return build_table(spec, rows)

    @staticmethod
    def _row(job: Job, values: dict) -> dict:
        m = job.metrics or {}
        if job.status == SUCCEEDED and job.metrics is None:
            m = {"metric_error": "not measured: its worker recorded no measurement"}
        figures = m.get("figures") or {"particles": job.n_particles, "steps": job.steps,
                                       "device": (job.timings or {}).get("device")}
        return member_row(job.study_index, values, job.status, job.verdict, job.message,
                          figures=figures, measured=m.get("measured"),
                          metric_error=m.get("metric_error"), job_id=job.id)

    def view(self, study: Study) -> dict:
        """The study as the API shows it: state, member counts, the table."""
        jobs = self.member_jobs(study.id)
        table = self.table(study, jobs)
        counts = {k: sum(j.status == k for j in jobs) for k in STATES}
        return {"study": study, "jobs": jobs, "table": table, "counts": counts,
                "status": self.state(study, counts, table)}

    # Changes --------------------------------------------------------------------------------
    def cancel(self, user, study_id: str) -> Study:
        study = self.get(user, study_id)
        with self.db.session() as s, s.begin():
            s.execute(update(Study).where(Study.id == study.id).values(cancel_requested=True))
        for job in self.member_jobs(study.id):
            if job.status in ACTIVE:
                try:
                    self.jobs.cancel(user, job.id)
                except ApiError:   # it ended meanwhile
                    pass
        self.finish(study.id)
        return self.get(user, study_id)

    def delete(self, user, study_id: str) -> None:
        study = self.get(user, study_id)
        jobs = self.member_jobs(study.id)
        if any(j.status in ACTIVE for j in jobs):
            raise ApiError(409, "the study has queued or running members: cancel it first")
        for job in jobs:
            self.jobs.delete(user, job.id, with_study=True)
        with self.db.session() as s, s.begin():
            s.delete(s.get(Study, study.id))

    def finish(self, study_id: str) -> bool:
        """Store the final table once every member has ended (idempotent; False before)."""
        with self.db.session() as s:
            study = s.get(Study, study_id)
        if study is None or study.finished_at is not None:
            return False
        jobs = self.member_jobs(study_id)
        if any(j.status not in TERMINAL for j in jobs):
            return False
        table = self.table(study, jobs)
        with self.db.session() as s, s.begin():
            s.execute(update(Study).where(Study.id == study_id, Study.finished_at.is_(None))
                      .values(finished_at=now(), table=json.loads(json.dumps(
                          table, default=str))))
        return True


def study_public(view: dict, base: str = "/api/v1") -> dict:
    study = view["study"]
    me = f"{base}/studies/{study.id}"
    return {"id": study.id, "name": study.name, "status": view["status"],
            "backend": study.backend, "created_at": study.created_at,
            "finished_at": study.finished_at,
            "counts": {"total": len(view["jobs"]), **view["counts"]},
            "spec": json.loads(study.spec_json), "table": view["table"],
            "members": [{"index": j.study_index, "job_id": j.id, "status": j.status,
                         "link": f"{base}/jobs/{j.id}"} for j in view["jobs"]],
            "links": {"self": me, "plot": f"{me}/plot.png", "cancel": f"{me}/cancel"}}
