"""Job files in an object store (moto's S3 server), with workers that share no disk with the
API or each other (each its own ``SPH_DATA_DIR``, as on separate machines): the API lists,
streams and reads the results from the store, a job resumes on another machine from the
checkpoint its first worker uploaded, and a bad ``SPH_STORAGE_URL`` is refused by name."""

from __future__ import annotations

import io
import json
import zipfile

import boto3
import h5py
import numpy as np
import pytest
from pydantic import ValidationError

from server.settings import Settings
from tests.service.harness import make_service, wait_until
from tests.service.helpers import read_events, small_job, wait_status
from tests.service.test_resilience import _samples_match_the_result

BUCKET, PREFIX = "sph-results", "test"


def _service(tmp_path, redis_server, s3_server):
    svc = make_service(tmp_path, redis_server.url, SPH_STORAGE_URL=f"s3://{BUCKET}/{PREFIX}",
                       SPH_S3_ENDPOINT_URL=s3_server.url, SPH_S3_ACCESS_KEY="test",
                       SPH_S3_SECRET_KEY="test")
    svc.start_api()
    return svc


def _machine(tmp_path, name) -> dict:
    """The environment of a worker on machine ``name``: its own data folder."""
    return {"SPH_DATA_DIR": str(tmp_path / f"machine-{name}")}


def _s3(s3_server):
    return boto3.client("s3", endpoint_url=s3_server.url, aws_access_key_id="test",
                        aws_secret_access_key="test", region_name="us-east-1")


def _objects(s3_server, job_id) -> dict[str, int]:
    """``{key below the job: size}`` straight from the S3 server (none before the first
    upload made the bucket)."""
    s3 = _s3(s3_server)
    start = f"{PREFIX}/jobs/{job_id}/"
    pages = s3.get_paginator("list_objects_v2").paginate(Bucket=BUCKET, Prefix=start)
    try:
        return {o["Key"][len(start):]: o["Size"] for p in pages for o in p.get("Contents", [])}
    except s3.exceptions.NoSuchBucket:
        return {}


def _files_under(folder):
    return sorted(p for p in folder.rglob("*") if p.is_file()) if folder.exists() else []


def test_a_job_on_another_machine_is_served_from_the_store(tmp_path, redis_server, s3_server):
    svc = _service(tmp_path, redis_server, s3_server)
    try:
        svc.start_worker(env=_machine(tmp_path, "b"))
        with svc.client() as c:
            job = wait_status(c, c.post("/jobs", json=small_job(t_end=0.1)).json()["id"],
                              {"succeeded", "failed", "cancelled"}, 120)
            assert job["status"] == "succeeded", job
            stored = _objects(s3_server, job["id"])
            assert {"attempt-1/result.h5", "attempt-1/report.json",
                    "attempt-1/checkpoint/host.json"} <= set(stored)
            assert not any(k.startswith("attempt-1/frames/") for k in stored)  # in result.h5
            # No shared disk: the worker's folder is gone, the API's job folders were never used.
            assert not (tmp_path / "machine-b" / "jobs" / job["id"]).exists()
            assert _files_under(svc.folder / "data" / "jobs") == []

            listed = {f["name"]: f for f in c.get(f"/jobs/{job['id']}/files").json()}
            assert set(listed) == {"result.h5", "report.json", "probes.csv", "case.json",
                                   "vtk.zip"}
            assert listed["result.h5"]["size"] == stored["attempt-1/result.h5"]
            r = c.get(f"/jobs/{job['id']}/files/result.h5")
            assert r.status_code == 200 and r.headers["content-type"] == "application/x-hdf5"
            assert r.headers["content-disposition"] == \
                f'attachment; filename="{job["name"]}-{job["id"][:8]}-result.h5"'
            assert int(r.headers["content-length"]) == len(r.content) == listed["result.h5"][
                "size"]
            probes = c.get(f"/jobs/{job['id']}/probes").json()
            with h5py.File(io.BytesIO(r.content), "r") as f:
                assert set(f["probes"]) == set(probes) and len(f["frames"]) >= 5
                for name, series in probes.items():
                    assert np.array_equal(f[f"probes/{name}/time"][...], series["time"]), name
            report = c.get(f"/jobs/{job['id']}/files/report.json")
            assert report.headers["content-type"] == "application/json"
            assert json.loads(report.content)["verdict"] == "completed"
            assert c.get(f"/jobs/{job['id']}/files/probes.csv").headers["content-type"] \
                .startswith("text/csv")

            frames = c.get(f"/jobs/{job['id']}/frames").json()
            assert [f["index"] for f in frames] == list(range(len(frames)))
            frame = c.get(f"/jobs/{job['id']}/frames/{len(frames) - 1}").json()
            assert frame["time"] == pytest.approx(0.1, abs=0.02) and len(frame["x"]) > 0
            with zipfile.ZipFile(io.BytesIO(c.get(f"/jobs/{job['id']}/files/vtk.zip")
                                            .content)) as z:
                assert any(n.endswith(".pvd") for n in z.namelist())
            assert job["storage_bytes"] > 0

            # A continuation reads the parent's checkpoint through the store, on any machine.
            child = wait_status(c, c.post(f"/jobs/{job['id']}/extend", json={"t_end": 0.14})
                                .json()["id"], {"succeeded", "failed", "cancelled"}, 120)
            assert child["status"] == "succeeded", child
            assert child["timings"]["resumed_from_step"] == job["timings"]["steps"]

            assert c.delete(f"/jobs/{job['id']}").status_code == 204
            assert _objects(s3_server, job["id"]) == {}
            assert not (svc.folder / "data" / "cache" / "jobs" / job["id"]).exists()
    finally:
        svc.stop()


def test_a_job_resumes_on_another_machine_from_the_stored_checkpoint(
        tmp_path, redis_server, s3_server):
    svc = _service(tmp_path, redis_server, s3_server)
    try:
        first = svc.start_worker(env=_machine(tmp_path, "a"))
        with svc.client() as c:
            job = c.post("/jobs", json=small_job(t_end=1.0)).json()
            wait_until(lambda: "attempt-1/checkpoint/host.json" in _objects(s3_server, job["id"]),
                       120, what="the first checkpoint in the store")
            svc.kill_worker(first)        # SIGKILL: machine a is gone, with its disk
            wait_until(lambda: c.get(f"/jobs/{job['id']}").json()["status"] == "queued", 60,
                       what="the lapsed lease's re-queue")
            stored = json.loads(_s3(s3_server).get_object(
                Bucket=BUCKET, Key=f"{PREFIX}/jobs/{job['id']}/attempt-1/checkpoint/host.json")
                ["Body"].read())
            svc.start_worker(env=_machine(tmp_path, "b"))
            done = wait_status(c, job["id"], {"succeeded", "failed", "cancelled"}, 300)
            assert done["status"] == "succeeded" and done["attempts"] == 2, done
            assert done["timings"]["resumed_from_step"] == stored["step"] > 0
            assert done["progress"]["time"] == pytest.approx(1.0, abs=0.01)
            assert {k.split("/")[0] for k in _objects(s3_server, job["id"])} == {"attempt-2"}
            events = read_events(c, job["id"])
            statuses = [(d["status"], d.get("attempt")) for _, k, d in events if k == "status"]
            assert ("running", 1) in statuses and ("running", 2) in statuses
            _samples_match_the_result(c, job["id"], events)
            with h5py.File(io.BytesIO(c.get(f"/jobs/{job['id']}/files/result.h5").content),
                           "r") as f:
                frames = sorted(int(k) for k in f["frames"])
                assert frames == list(range(len(frames))) and len(frames) > stored["frame_index"]
                times = [f["frames"][f"{k:06d}"].attrs["time"] for k in frames]
                assert np.all(np.diff(times) > 0)
    finally:
        svc.stop()


@pytest.mark.parametrize("url", ["minio://bucket", "s3://", "s3://Upper-Case", "/srv/results"])
def test_a_bad_storage_url_is_refused_naming_the_variable(monkeypatch, url):
    monkeypatch.setenv("SPH_STORAGE_URL", url)
    with pytest.raises(ValidationError, match="SPH_STORAGE_URL must be s3://bucket"):
        Settings()
    monkeypatch.setenv("SPH_STORAGE_URL", "s3://sph-results/prefix")
    monkeypatch.setenv("SPH_S3_ENDPOINT_URL", "minio:9000")
    with pytest.raises(ValidationError, match="SPH_S3_ENDPOINT_URL must start with http"):
        Settings()
