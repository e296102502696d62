"""The Celery task and the worker's heartbeat (so the API knows which queues have workers)."""

from __future__ import annotations

import functools
import logging
import os
import threading

from celery.signals import worker_ready, worker_shutdown

from server.db import WorkerRecord, now
from server.services import build_services
from server.settings import get_settings
from worker.app import TASK_NAME, celery_app
from worker.runner import JobRunner, worker_name

log = logging.getLogger("sph.worker")


@functools.lru_cache(maxsize=1)
def _services():
    return build_services(get_settings(), celery_app)


@celery_app.task(name=TASK_NAME, bind=True, acks_late=True, reject_on_worker_lost=True)
def run_job(self, job_id: str):
    s = _services()
    runner = JobRunner(job_id, s.settings, s.db, s.stream, on_claimed=s.broker.clear)
    return runner.run()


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
