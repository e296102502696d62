"""The Celery application: settings for long simulation jobs.

- one task at a time per worker process (``worker_prefetch_multiplier = 1``, concurrency 1 per
  GPU), acknowledged only when it ends (``task_acks_late``), handed back if the worker process is
  lost (``task_reject_on_worker_lost``);
- a visibility timeout longer than the longest allowed job, so Redis never hands a running job
  out twice; the database lease (``worker.runner``) additionally makes every run claim its job;
- results are ignored (the job database holds the outcome) except a study member's: a study's
  chord counts its members' completions in the result backend (Redis in a deployment, SQLite
  in the embedded default) to call its callback once, when the last one ends.

Start a worker with ``celery -A worker.app worker -Q cpu`` (or ``-Q gpu`` with
``CUDA_VISIBLE_DEVICES`` set per GPU); CUDA is initialised only inside the task, in the process
that runs the job.
"""

from __future__ import annotations

from celery import Celery

from server.settings import Settings, get_settings
from worker import sqlite_transport

sqlite_transport.register()

TASK_NAME = "sph.run_job"
MEMBER_TASK = "sph.run_study_member"
FINISH_TASK = "sph.finish_study"


def make_celery(settings: Settings) -> Celery:
    app = Celery("sph", broker=settings.celery_broker, include=["worker.tasks"])
    transport = {"visibility_timeout": int(2 * settings.max_job_seconds) + 3600}
    if settings.celery_broker.startswith(sqlite_transport.SCHEME + "+"):
        transport["polling_interval"] = 0.2
    app.conf.update(
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        worker_prefetch_multiplier=1,
        task_ignore_result=True,
        result_backend=settings.celery_results,
        result_expires=7 * 24 * 3600,
        broker_transport_options=transport,
        broker_connection_retry_on_startup=True,
        broker_connection_max_retries=None,
        task_default_queue=settings.cpu_queue,
        worker_hijack_root_logger=False,
        worker_send_task_events=False,
        task_send_sent_event=False,
    )
    return app


celery_app = make_celery(get_settings())
