"""Extend and restart through the real API and worker: a continuation is a job of its own,
linked to its parent, whose probes and frames carry on from the parent's checkpoint without a
gap or a repeat. The same finished dam break checks the surge-front probe against Martin &
Moyce in their dimensionless units, and the run-time estimate against the run."""

from __future__ import annotations

import io

import h5py
import numpy as np
import pytest

from engine.refdata import MM_A, MM_G, REFERENCES
from tests.service.helpers import probe_events, read_events, small_job, wait_status

PROBE_DT = 0.004     # small_job's probe interval [s]


def _result(c, job_id):
    return h5py.File(io.BytesIO(c.get(f"/jobs/{job_id}/files/result.h5").content), "r")


def _done(c, job_id):
    job = wait_status(c, job_id, {"succeeded", "failed", "cancelled"}, 300)
    assert job["status"] == "succeeded", job
    return job


def test_extend_a_finished_job_and_restart_a_cancelled_one(redis_service):
    svc = redis_service
    svc.start_worker()
    with svc.client() as c:
        parent = _done(c, c.post("/jobs", json=small_job(t_end=0.3)).json()["id"])

        # The estimate made at submission against the run: the step count within 15 % (the
        # time-step rule with the fall speed sqrt(2 g H), against the engine's own steps).
        assert parent["estimate"]["steps"] == pytest.approx(parent["timings"]["steps"], rel=0.15)

        # The surge front in Martin & Moyce's units Z = x/a, T = t sqrt(2g/a).
        cmp = c.get("/compare", params={"job": parent["id"], "probe": "front",
                                        "reference": "martin_moyce_1952"}).json()
        assert cmp["time_units"].startswith("T =") and cmp["value_units"].startswith("Z = x/a")
        with _result(c, parent["id"]) as f:
            t, x = f["probes/front/time"][...], f["probes/front/value"][...]
        ref_t, _ = REFERENCES["martin_moyce_1952"].load("front")
        on_ref = np.interp(cmp["time"], t * np.sqrt(2 * MM_G / MM_A), x / MM_A)
        assert np.allclose(cmp["series"][1]["values"], on_ref, rtol=1e-12)
        assert cmp["time"] == [v for v in ref_t.tolist() if v <= t[-1] * np.sqrt(2 * MM_G / MM_A)]
        # dp = a/10 is coarse: the front within 20 % RMS of Z (the engine's own validation
        # holds 15 % at a/25, tests/engine/test_validation_2d.py).
        z = np.array(cmp["series"][0]["values"])
        assert cmp["series"][1]["rms_difference"] / np.sqrt(np.mean(z ** 2)) < 0.2

        # Extend to 0.5 s: a new job, linked, continuing from the checkpoint at 0.3 s.
        r = c.post(f"/jobs/{parent['id']}/extend", json={"t_end": 0.5})
        assert r.status_code == 201, r.text
        child = r.json()
        assert (child["parent_id"], child["continuation"]) == (parent["id"], "extend")
        assert child["changes"]["time.end"] == 0.5 and child["links"]["parent"].endswith(
            parent["id"])
        child = _done(c, child["id"])
        assert child["timings"]["resumed_from_step"] == parent["timings"]["steps"]
        events = read_events(c, child["id"])
        statuses = [d["status"] for _, k, d in events if k == "status"]
        assert statuses[0] == "queued" and statuses[-1] == "succeeded"
        with _result(c, parent["id"]) as fp, _result(c, child["id"]) as fc:
            n_parent = len(fp["probes/front/time"])
            for name in fp["probes"]:
                tp, tc = fp[f"probes/{name}/time"][...], fc[f"probes/{name}/time"][...]
                assert np.array_equal(tc[:len(tp)], tp), name        # the parent's part as is
                assert np.all(np.diff(tc) > 0.5 * PROBE_DT), name    # nothing twice
            for name in ("front", "kinetic_energy"):    # sampled always (a pressure probe
                tc = fc[f"probes/{name}/time"][...]     # skips the times it is dry)
                assert np.all(np.diff(tc) < 1.5 * PROBE_DT), name    # no gap
                assert tc[-1] == pytest.approx(0.5, abs=PROBE_DT)
            frames = sorted(int(k) for k in fc["frames"])
            assert frames == list(range(len(frames))) and len(frames) > len(fp["frames"])
            times = [fc["frames"][f"{k:06d}"].attrs["time"] for k in frames]
            assert np.all(np.diff(times) > 0)
        # The child's own stream carries on where the parent's stopped.
        streamed = probe_events(events)["front"]
        assert [i for i, _, _ in streamed] == list(range(n_parent, n_parent + len(streamed)))
        assert c.get(f"/jobs/{child['id']}/files/vtk.zip").status_code == 200

        # Restart a cancelled job: it runs on from its checkpoint to its own end time.
        job = c.post("/jobs", json=small_job(t_end=1.0)).json()
        wait_status(c, job["id"], {"running"}, 120)
        read_events(c, job["id"], stop_after=20)
        c.post(f"/jobs/{job['id']}/cancel")
        cancelled = wait_status(c, job["id"], {"cancelled"}, 60)
        assert c.post(f"/jobs/{job['id']}/extend", json={"t_end": 0.001}).status_code == 422
        again = _done(c, c.post(f"/jobs/{job['id']}/restart").json()["id"])
        assert again["continuation"] == "restart" and again["progress"]["time"] >= 1.0 - 1e-9
        with _result(c, again["id"]) as f:
            tc = f["probes/front/time"][...]
            assert np.all(np.diff(tc) > 0.5 * PROBE_DT) and np.all(np.diff(tc) < 1.5 * PROBE_DT)
        assert again["timings"]["resumed_from_step"] == cancelled["timings"]["steps"]
