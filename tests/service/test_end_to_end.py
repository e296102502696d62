"""End to end over HTTP with real processes: Redis + Celery worker, and the embedded default."""

from __future__ import annotations

import io
import zipfile

import h5py
import numpy as np
import pytest

from tests.service.harness import wait_until
from tests.service.helpers import probe_events, read_events, small_job, wait_status


def _submit(client, body, **headers):
    r = client.post("/jobs", json=body, headers=headers)
    assert r.status_code in (200, 201), r.text
    return r


def _flow(svc):
    """Submit, follow the stream to the end, check it against every downloaded file."""
    svc.start_worker()
    with svc.client() as c:
        r = _submit(c, small_job())
        assert r.status_code == 201
        job = r.json()
        assert job["status"] == "queued" and job["links"]["events"].endswith("/events")
        events = read_events(c, job["id"])
        statuses = [d["status"] for _, k, d in events if k == "status"]
        assert statuses[0] == "queued" and statuses[-1] == "succeeded", statuses
        assert "running" in statuses
        assert any(k == "progress" for _, k, _ in events)
        done = c.get(f"/jobs/{job['id']}").json()
        assert done["status"] == "succeeded" and done["verdict"] == "completed"
        assert done["progress"]["fraction"] == pytest.approx(1.0, abs=1e-3)
        assert done["timings"]["steps"] > 0 and done["attempts"] == 1

        streamed = probe_events(events)
        result = c.get(f"/jobs/{job['id']}/files/result.h5")
        assert result.status_code == 200
        assert result.headers["content-type"] == "application/x-hdf5"
        assert "attachment" in result.headers["content-disposition"]
        with h5py.File(io.BytesIO(result.content), "r") as f:
            for name, samples in streamed.items():
                idx, t, v = zip(*samples)
                assert list(idx) == list(range(len(idx)))           # none missing, none twice
                assert np.array_equal(f[f"probes/{name}/time"][...], np.array(t))
                assert np.array_equal(f[f"probes/{name}/value"][...], np.array(v), equal_nan=True)
            assert set(f["probes"]) == set(streamed)

        files = {f["name"]: f for f in c.get(f"/jobs/{job['id']}/files").json()}
        assert set(files) == {"result.h5", "report.json", "probes.csv", "case.json", "vtk.zip"}
        for name, info in files.items():
            r = c.get(info["url"].removeprefix("/api/v1"))
            assert r.status_code == 200 and r.headers["content-type"].startswith(
                info["content_type"]), name
            assert f"{name}" in r.headers["content-disposition"]
        z = zipfile.ZipFile(io.BytesIO(c.get(f"/jobs/{job['id']}/files/vtk.zip").content))
        assert "vtk/particles.pvd" in z.namelist()
        assert any(n.endswith(".vtp") for n in z.namelist())
        assert c.get(f"/jobs/{job['id']}/files/report.json").json()["verdict"] == "completed"
        csv_text = c.get(f"/jobs/{job['id']}/probes", params={"format": "csv"}).text
        assert csv_text.splitlines()[0].startswith("time_s,")

        # The worker is seen, the finished run is counted, and comparing a job with itself
        # finds no difference.
        health = c.get("/healthz").json()
        assert health["ok"] and any("cpu" in w["queues"] for w in health["workers"]["seen"])
        assert 'sph_jobs{state="succeeded"} 1.0' in c.get("/metrics").text
        probe = next(iter(streamed))
        cmp = c.get("/compare", params={"job": [job["id"], job["id"]], "probe": probe}).json()
        assert cmp["series"][1]["rms_difference"] == 0.0
        assert len(cmp["time"]) == len(streamed[probe])

        # A client that connects late replays the whole stream, or the rest after an id.
        again = read_events(c, job["id"])
        assert [e[0] for e in again] == [e[0] for e in events]
        middle = events[len(events) // 2][0]
        rest = read_events(c, job["id"], last_event_id=middle)
        assert [e[0] for e in rest] == [e[0] for e in events[len(events) // 2 + 1:]]
    return job


def test_end_to_end_with_redis_and_a_celery_worker(redis_service):
    _flow(redis_service)


def test_end_to_end_as_deployed_with_redis_and_postgresql(deployed_service):
    _flow(deployed_service)


def test_end_to_end_on_the_embedded_default(embedded_service):
    _flow(embedded_service)


def test_cancel_a_running_job_keeps_partial_results(redis_service):
    svc = redis_service
    svc.start_worker()
    with svc.client() as c:
        job = _submit(c, small_job(t_end=5.0)).json()
        wait_status(c, job["id"], {"running"})
        read_events(c, job["id"], stop_after=8)     # wait for samples to flow
        r = c.post(f"/jobs/{job['id']}/cancel")
        assert r.status_code == 200
        import time
        t0 = time.monotonic()
        done = wait_status(c, job["id"], {"cancelled", "succeeded", "failed"}, timeout=30)
        assert done["status"] == "cancelled", done
        assert time.monotonic() - t0 < 4.0          # stops at its next step, within 2 s + polls
        assert done["progress"]["time"] < 5.0
        names = {f["name"] for f in c.get(f"/jobs/{job['id']}/files").json()}
        assert {"result.h5", "report.json", "probes.csv"} <= names
        # A queued job is cancelled at once.
        assert c.post(f"/jobs/{job['id']}/cancel").status_code == 409


def test_worker_killed_mid_run_resumes_elsewhere_without_lost_or_repeated_samples(
        redis_service):
    svc = redis_service
    first = svc.start_worker()
    with svc.client() as c:
        # About 15 s of work on one thread: the kill lands well before the end.
        job = _submit(c, small_job(t_end=3.0)).json()
        wait_status(c, job["id"], {"running"})
        # Kill the worker once it has written a checkpoint (every 1 s of wall time here).
        checkpoint = svc.folder / "data" / "jobs" / job["id"] / "attempt-1" / "checkpoint" / "host.json"
        wait_until(checkpoint.exists, 120, what="the first checkpoint")
        svc.kill_worker(first)
        assert c.get(f"/jobs/{job['id']}").json()["status"] == "running"
        svc.start_worker()
        done = wait_status(c, job["id"], {"succeeded", "failed", "cancelled"}, timeout=300)
        assert done["status"] == "succeeded", done
        assert done["attempts"] == 2
        assert done["timings"]["resumed_from_step"] > 0
        events = read_events(c, job["id"])
        streamed = probe_events(events)
        assert any(d.get("message", "").startswith("worker") for _, k, d in events
                   if k == "status")
        result = c.get(f"/jobs/{job['id']}/files/result.h5").content
        with h5py.File(io.BytesIO(result), "r") as f:
            for name, samples in streamed.items():
                idx, t, v = zip(*samples)
                assert list(idx) == list(range(len(idx))), name
                assert np.array_equal(f[f"probes/{name}/value"][...], np.array(v), equal_nan=True)


def test_redis_restart_with_jobs_queued_loses_none(redis_service, redis_server):
    svc = redis_service
    with svc.client() as c:
        ids = [_submit(c, small_job(t_end=0.04)).json()["id"] for _ in range(3)]
        redis_server.stop()          # the broker loses its queue (it keeps nothing on disk)
        redis_server.start()
        svc.start_worker()
        for job_id in ids:
            done = wait_status(c, job_id, {"succeeded", "failed", "cancelled"}, timeout=300)
            assert done["status"] == "succeeded", done


def test_an_api_restart_loses_no_job_and_no_result(redis_service):
    svc = redis_service
    svc.start_worker()
    with svc.client() as c:
        done_id = _submit(c, small_job(t_end=0.04)).json()["id"]
        wait_status(c, done_id, {"succeeded"}, timeout=300)
        running_id = _submit(c, small_job(t_end=0.6)).json()["id"]
        wait_status(c, running_id, {"running"}, timeout=120)
    svc.api.terminate()
    svc.api.wait(20)
    svc.start_api()
    with svc.client() as c:
        assert c.get(f"/jobs/{done_id}").json()["status"] == "succeeded"
        assert c.get(f"/jobs/{done_id}/files/result.h5").status_code == 200
        # The job that ran through the restart finishes, its stream complete.
        assert wait_status(c, running_id, {"succeeded", "failed"}, 300)["status"] == "succeeded"
        samples = probe_events(read_events(c, running_id))
        for name, s in samples.items():
            assert [i for i, _, _ in s] == list(range(len(s))), name
