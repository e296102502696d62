"""/healthz and Prometheus /metrics."""

from __future__ import annotations

from fastapi import APIRouter, Response
from prometheus_client import CONTENT_TYPE_LATEST, CollectorRegistry, generate_latest
from prometheus_client.core import GaugeMetricFamily, SummaryMetricFamily
from sqlalchemy import func, select

from server.db import STATES, Job
from server.deps import ServicesDep

router = APIRouter(tags=["health"])


def _check(fn) -> dict:
    try:
        fn()
        return {"ok": True}
    except Exception as exc:  # a health check reports any failure, it does not raise
        return {"ok": False, "error": f"{type(exc).__name__}: {exc}"}


@router.get("/healthz")
def healthz(services: ServicesDep, response: Response):
    """API, database, broker, event stream, and the workers seen lately (``WORKER_SEEN_S``)."""
    checks = {"api": {"ok": True}, "database": _check(services.db.ping),
              "broker": _check(services.broker.ping), "stream": _check(services.stream.ping)}
    workers = []
    if checks["database"]["ok"]:
        workers = [{"name": w.name, "queues": w.queues.split(","), "device": w.device,
                    "last_seen": w.last_seen} for w in services.jobs.live_workers()]
    checks["workers"] = {"ok": bool(workers), "seen": workers}
    ok = all(c["ok"] for k, c in checks.items() if k != "workers")
    response.status_code = 200 if ok else 503
    return {"ok": ok, **checks}


class _JobCollector:
    """Reads the job database at scrape time, so every API replica reports the same numbers."""

    def __init__(self, services):
        self.services = services

    def collect(self):
        s = self.services
        jobs = GaugeMetricFamily("sph_jobs", "Jobs by state", labels=["state"])
        with s.db.session() as session:
            counts = dict(session.execute(select(Job.status, func.count()).group_by(
                Job.status)).all())
            runs = session.execute(select(Job.timings).where(Job.status == "succeeded")).all()
        for state in STATES:
            jobs.add_metric([state], counts.get(state, 0))
        yield jobs
        queue = GaugeMetricFamily("sph_queue_length", "Messages waiting in the broker",
                                  labels=["queue"])
        for q in (s.settings.cpu_queue, s.settings.gpu_queue):
            try:
                queue.add_metric([q], s.broker.queue_length(q))
            except Exception:  # the broker may be down: the gauge is then absent
                pass
        yield queue
        times = [r[0].get("run_time_s", 0.0) for r in runs if r[0]]
        summary = SummaryMetricFamily("sph_job_run_seconds",
                                      "Engine run time of succeeded jobs")
        summary.add_metric([], count_value=len(times), sum_value=float(sum(times)))
        yield summary


@router.get("/metrics", response_class=Response)
def metrics(services: ServicesDep):
    """Prometheus text format: jobs by state, queue length, run times."""
    registry = CollectorRegistry()
    registry.register(_JobCollector(services))
    return Response(generate_latest(registry), media_type=CONTENT_TYPE_LATEST)
