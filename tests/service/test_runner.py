"""The job runner on its own (no Celery): claims, the run-time limit, and idempotent claims."""

from __future__ import annotations

from server.db import FAILED, QUEUED, Database, Job, User
from server.settings import Settings
from server.streams import SqlEventStream
from tests.engine.cases import preset
from tests.service.helpers import small_job
from worker.runner import JobRunner


def _setup(tmp_path, **settings):
    s = Settings(data_dir=tmp_path / "data", **settings)
    s.jobs_dir.mkdir(parents=True)
    db = Database(s.db_url)
    body = small_job(t_end=5.0)
    case = preset(body["preset"], **body["overrides"])
    with db.session() as session, session.begin():
        user = User(name="alice")
        session.add(user)
        session.flush()
        job = Job(user_id=user.id, status=QUEUED, name=case.name,
                  case_json=case.model_dump_json(), t_end=case.time.end, backend="cpu")
        session.add(job)
    return s, db, SqlEventStream(db), job.id


def test_a_job_longer_than_the_server_limit_is_stopped_and_keeps_its_results(tmp_path):
    s, db, stream, job_id = _setup(tmp_path, max_job_seconds=3.0, cpu_threads=1)
    assert JobRunner(job_id, s, db, stream).run() == FAILED
    with db.session() as session:
        job = session.get(Job, job_id)
    assert "SPH_MAX_JOB_SECONDS" in job.message and job.sim_time < 5.0
    assert (s.jobs_dir / job_id / "attempt-1" / "result.h5").exists()


def test_a_job_is_claimed_once(tmp_path):
    s, db, stream, job_id = _setup(tmp_path)
    first = JobRunner(job_id, s, db, stream)
    assert first.claim() is True
    assert JobRunner(job_id, s, db, stream).run() is None     # already running elsewhere
