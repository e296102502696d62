"""The Celery tasks (a job, a study member, a study's chord callback) and the worker's
heartbeat (so the API knows which queues have workers)."""

from __future__ import annotations

import functools
import logging
import os
import threading

from celery.signals import worker_ready, worker_shutdown

from server.db import Job, WorkerRecord, now
from server.services import build_services
from server.settings import get_settings
from worker.app import FINISH_TASK, MEMBER_TASK, TASK_NAME, celery_app
from worker.runner import JobRunner, worker_name

log = logging.getLogger("sph.worker")


@functools.lru_cache(maxsize=1)
def _services():
    return build_services(get_settings(), celery_app)


def _run(job_id: str) -> str | None:
    s = _services()
    status = JobRunner(job_id, s.settings, s.db, s.stream, on_claimed=s.broker.clear).run()
    with s.db.session() as session:
        job = session.get(Job, job_id)
    if job is not None and job.study_id is not None:
        # A member re-sent after a lost worker is outside its study's chord: whoever ends a
        # study's last member stores its table (idempotent with the chord's callback).
        s.studies.finish(job.study_id)
    return status


@celery_app.task(name=TASK_NAME, bind=True, acks_late=True, reject_on_worker_lost=True)
def run_job(self, job_id: str):
    return _run(job_id)


@celery_app.task(name=MEMBER_TASK, bind=True, acks_late=True, reject_on_worker_lost=True,
                 ignore_result=False)
def run_study_member(self, job_id: str):
    """A study member: the same run, its return value counted by the study's chord."""
    return _run(job_id)


@celery_app.task(name=FINISH_TASK, ignore_result=True)
def finish_study(results, study_id: str):
    """The chord's callback: every member task has returned."""
    _services().studies.finish(study_id)


def _heartbeat(stop: threading.Event, queues: str, device: str):
    s = _services()
    while True:
        with s.db.session() as session, session.begin():
            session.merge(WorkerRecord(name=worker_name(), queues=queues, device=device,
                                       last_seen=now()))
        if stop.wait(5.0):
            return


_stop = threading.Event()


@worker_ready.connect
def _start_heartbeat(sender=None, **kwargs):
    queues = ",".join(sorted(q.name for q in sender.app.amqp.queues.consume_from.values())) \
        if sender is not None else ""
    device = "gpu" if os.environ.get("CUDA_VISIBLE_DEVICES") not in (None, "", "-1") else "cpu"
    threading.Thread(target=_heartbeat, args=(_stop, queues, device), daemon=True).start()


@worker_shutdown.connect
def _stop_heartbeat(**kwargs):
    _stop.set()
