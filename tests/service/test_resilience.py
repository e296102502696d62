"""The worker against lost services and lost leases, with real processes: Redis restarted
mid-run (SHUTDOWN and SIGKILL), a worker stopped past its lease (SIGSTOP) and resumed after
another finished the job (SIGCONT)."""

from __future__ import annotations

import hashlib
import io
import signal
import time

import h5py
import numpy as np

from tests.service.harness import wait_until
from tests.service.helpers import probe_events, read_events, small_job, wait_status

OUTAGE_S = 4.0     # longer than the worker's first retries, short enough for the suite


def _samples_match_the_result(c, job_id, events):
    """Every probe sample exactly once (indices 0..n-1), equal to result.h5's series."""
    streamed = probe_events(events)
    result = c.get(f"/jobs/{job_id}/files/result.h5").content
    with h5py.File(io.BytesIO(result), "r") as f:
        assert set(streamed) == set(f["probes"])
        for name, samples in streamed.items():
            idx, t, v = zip(*samples)
            assert list(idx) == list(range(len(idx))), name
            assert np.array_equal(f[f"probes/{name}/time"][...], np.array(t)), name
            assert np.array_equal(f[f"probes/{name}/value"][...], np.array(v), equal_nan=True), name


def test_redis_shut_down_and_killed_mid_run_loses_no_sample_and_repeats_none(
        redis_service, redis_server):
    svc = redis_service
    svc.start_worker()
    with svc.client() as c:
        job = c.post("/jobs", json=small_job(t_end=5.0)).json()
        wait_status(c, job["id"], {"running"}, 120)
        read_events(c, job["id"], stop_after=10)
        log = svc.folder / "worker0.log"
        for n, stop in enumerate((redis_server.shutdown, redis_server.stop), 1):
            now = c.get(f"/jobs/{job['id']}").json()
            assert now["status"] == "running"     # the outage is mid-run
            before = now["progress"]["time"]
            stop()                                # SHUTDOWN, then SIGKILL
            time.sleep(OUTAGE_S)
            # The job database goes on recording progress while Redis is away.
            assert c.get(f"/jobs/{job['id']}").json()["progress"]["time"] > before
            redis_server.start()
            wait_until(lambda: log.read_text().count("event stream back") == n, 30,
                       what="the worker to publish again")
        done = wait_status(c, job["id"], {"succeeded", "failed", "cancelled"}, 300)
        assert done["status"] == "succeeded", done
        assert done["attempts"] == 1
        events = read_events(c, job["id"])
        assert [d["status"] for _, k, d in events if k == "status"][-1] == "succeeded"
        _samples_match_the_result(c, job["id"], events)
    assert log.read_text().count("event stream unreachable") == 2


def test_a_worker_stopped_past_its_lease_writes_nothing_when_it_resumes(redis_service):
    svc = redis_service
    first = svc.start_worker()
    with svc.client() as c:
        job = c.post("/jobs", json=small_job(t_end=5.0)).json()
        root = svc.folder / "data" / "jobs" / job["id"]
        wait_until((root / "attempt-1" / "checkpoint" / "host.json").exists, 120,
                   what="the first checkpoint")
        first.send_signal(signal.SIGSTOP)
        try:
            wait_until(lambda: c.get(f"/jobs/{job['id']}").json()["status"] == "queued", 60,
                       what="the lapsed lease's re-queue")
            svc.start_worker()
            done = wait_status(c, job["id"], {"succeeded", "failed", "cancelled"}, 300)
            assert done["status"] == "succeeded" and done["attempts"] == 2, done
            result = root / "attempt-2" / "result.h5"
            digest = hashlib.sha256(result.read_bytes()).hexdigest()
            files = sorted(p.relative_to(root) for p in root.rglob("*"))
            events_before = read_events(c, job["id"])
        finally:
            first.send_signal(signal.SIGCONT)
        # Within one renewal period (lease/4 = 0.75 s) the first worker notices and stops.
        wait_until(lambda: "abandoning the run" in (svc.folder / "worker0.log").read_text(), 30,
                   what="the first worker to give the job up")
        time.sleep(2.0)
        after = c.get(f"/jobs/{job['id']}").json()
        assert (after["status"], after["attempts"], after["timings"]) == \
            (done["status"], done["attempts"], done["timings"])
        assert hashlib.sha256(result.read_bytes()).hexdigest() == digest
        assert sorted(p.relative_to(root) for p in root.rglob("*")) == files
        assert not (root / "attempt-1").exists()
        events = read_events(c, job["id"])
        assert [e[0] for e in events] == [e[0] for e in events_before]
        assert [d["status"] for _, k, d in events if k == "status"].count("succeeded") == 1
        _samples_match_the_result(c, job["id"], events)


def test_a_job_submitted_while_redis_is_down_is_queued_and_runs_when_it_is_back(
        redis_service, redis_server):
    svc = redis_service
    redis_server.stop()
    with svc.client() as c:
        r = c.post("/jobs", json=small_job(t_end=0.04))
        assert r.status_code == 201 and r.json()["status"] == "queued", r.text
        redis_server.start()
        svc.start_worker()
        assert wait_status(c, r.json()["id"], {"succeeded", "failed"}, 120)["status"] == \
            "succeeded"
