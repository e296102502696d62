"""Studies with real processes and the API's refusals in-process.

As deployed on several machines: redis-server (broker, the chord's result backend, event
streams), PostgreSQL, an S3 server (moto) for the job files, the API under uvicorn, and Celery
workers that share no disk with the API or each other (each its own ``SPH_DATA_DIR``): the
members fanned out by a chord and measured where they ran, a worker killed mid-study. On one
machine (Redis, SQLite, one folder): a diverging member. In-process: bad studies."""

from __future__ import annotations

import struct

import pytest

from server.objectstore import ObjectStore
from tests.service.harness import make_service, wait_until
from tests.service.helpers import A, wait_status, wait_study

def dam_break_study(dps, methods=("dbc", "mdbc"), t_end=0.1, **extra) -> dict:
    """A 2D dam break at a few coarse dp (seconds each on one thread), measured against
    Martin & Moyce."""
    return {"name": "dam break front", "backend": "cpu",
            "base": {"preset": "dam_break_2d", "overrides": {"time": {
                "end": t_end, "probe_interval": 0.004, "output_interval": 0.02}}},
            "sweep": {"fields": {"resolution.dp": list(dps), "physics.boundary": list(methods),
                                 **extra}},
            "metric": {"kind": "dam_break_front"}}


def png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


@pytest.fixture
def machines(tmp_path, redis_server, s3_server, postgres_url):
    """The API with Redis, PostgreSQL and the object store; ``svc.start_worker(env=
    machine(name))`` starts a worker with its own data folder, as on another machine."""
    svc = make_service(tmp_path, redis_server.url, postgres_url,
                       SPH_STORAGE_URL="s3://sph-results/studies",
                       SPH_S3_ENDPOINT_URL=s3_server.url, SPH_S3_ACCESS_KEY="test",
                       SPH_S3_SECRET_KEY="test")
    svc.machine = lambda name: {"SPH_DATA_DIR": str(tmp_path / f"machine-{name}")}
    svc.store = ObjectStore("s3://sph-results/studies", s3_server.url, "test", "test")
    svc.start_api()
    yield svc
    svc.stop()


def test_a_study_runs_each_member_once_on_three_machines_and_gives_its_table_and_plot(
        machines):
    svc = machines
    for name in "abc":
        svc.start_worker(env=svc.machine(name))
    with svc.client() as c:
        r = c.post("/studies", json=dam_break_study([A / 6, A / 8, A / 10]))
        assert r.status_code == 201, r.text
        study = wait_study(c, r.json()["id"])
        assert study["status"] == "completed", study
        rows = study["table"]["rows"]
        assert sorted(r["index"] for r in rows) == list(range(6))
        jobs = [c.get(f"/jobs/{r['job_id']}").json() for r in rows]
        assert all(j["status"] == "succeeded" and j["attempts"] == 1 for j in jobs)
        assert all(j["study_id"] == study["id"] for j in jobs)
        # Each member was measured from its own files: the front's error is an independent
        # reading of result.h5 per member, so finer runs are not copies of coarser ones.
        for r in rows:
            assert r["steps"] > 0 and r["run_time_s"] > 0 and r["particles"] > 0
            assert 0 <= r["errors"]["front_mean"] <= r["errors"]["front_max"] < 1
        assert len({r["errors"]["front_max"] for r in rows}) == 6
        assert any(r["pareto"] for r in rows)
        w, h = png_size(c.get(f"/studies/{study['id']}/plot.png").content)
        assert w > 300 and h > 200
        for r in rows:      # each member's files come through the API from the store
            result = c.get(f"/jobs/{r['job_id']}/files/result.h5")
            assert result.status_code == 200 and result.content[:8] == b"\x89HDF\r\n\x1a\n"
        assert not list((svc.folder / "data" / "jobs").rglob("result.h5"))  # no shared disk
        # The chord's callback (or the last member's worker) stored the final table.
        wait_until(lambda: c.get(f"/studies/{study['id']}").json()["finished_at"], 30,
                   what="the study's finish")
    # Every member went out as a chord task, ran once, and the workers shared them.
    done_by = [sum("sph.run_study_member[" in line and "succeeded in" in line
                   for line in (svc.folder / f"worker{n}.log").read_text().splitlines())
               for n in range(3)]
    assert sum(done_by) == 6 and sum(k > 0 for k in done_by) >= 2, done_by


def test_a_worker_killed_mid_study_loses_nothing_and_duplicates_nothing(machines):
    svc = machines
    first = svc.start_worker(env=svc.machine("a"))
    with svc.client() as c:
        study = c.post("/studies", json=dam_break_study([A / 10], ("dbc", "mdbc"),
                                                          t_end=1.0)).json()
        member = study["members"][0]["job_id"]
        wait_status(c, member, {"running"}, 120)
        # Killed once its first attempt's checkpoint is in the store (uploads run in the
        # background, so the run's progress alone does not say it is there).
        wait_until(lambda: svc.store.has_checkpoint(member, 1), 120,
                   what="the first attempt's checkpoint in the store")
        svc.kill_worker(first)
        svc.start_worker(env=svc.machine("b"))      # resumes from the stored checkpoint
        done = wait_study(c, study["id"])
        assert done["status"] == "completed", done
        rows = done["table"]["rows"]
        assert sorted(r["index"] for r in rows) == [0, 1]
        assert len({r["job_id"] for r in rows}) == 2
        killed = c.get(f"/jobs/{member}").json()
        assert killed["status"] == "succeeded" and killed["attempts"] == 2
        assert killed["timings"]["resumed_from_step"] > 0      # from its checkpoint
        all_jobs = c.get("/jobs", params={"limit": 200}).json()["data"]
        assert sum(j["study_id"] == study["id"] for j in all_jobs) == 2
        wait_until(lambda: c.get(f"/studies/{study['id']}").json()["finished_at"], 30,
                   what="the study's finish without its chord")


def test_a_diverging_member_makes_the_study_partial_with_its_verdict(redis_service, tmp_path,
                                                                    capsys):
    """Submitted and followed by ``sph study FILE --service URL --token T``."""
    import json

    from engine.cli import main
    svc = redis_service
    svc.start_worker()
    # A time-step floor of 0.5 h/c0 is crossed at the first step: the guard stops that run.
    body = dam_break_study([A / 8], ("mdbc",), **{"guards.dt_floor_factor": [0.01, 0.5]})
    (tmp_path / "study.json").write_text(json.dumps(body))
    out = tmp_path / "out"
    code = main(["study", str(tmp_path / "study.json"), "--service", svc.url, "--token",
                 svc.token, "--out", str(out), "--poll", "0.5"])
    assert code == 1                                   # not every member measured
    printed = capsys.readouterr().out
    assert "fell below its floor" in printed and "partial" in printed
    table = json.loads((out / "study.json").read_text())
    with svc.client() as c:
        done = c.get(f"/studies/{table['id']}").json()
    assert done["status"] == table["status"] == "partial"
    ok, bad = done["table"]["rows"]
    assert ok["status"] == "succeeded" and ok["errors"]["front_mean"] is not None
    assert bad["status"] == "failed" and bad["verdict"] == "diverged"
    assert "fell below its floor" in bad["message"] and bad["errors"] == {}
    assert done["counts"] == {"total": 2, "queued": 0, "running": 0, "succeeded": 1,
                              "failed": 1, "cancelled": 0}
    assert png_size((out / "study.png").read_bytes())[0] > 300


def test_on_the_embedded_default_the_chord_callback_ends_the_study(tmp_path):
    # SQLite broker and SQLite result backend: Celery's chord_unlock polls the members'
    # results and then calls sph.finish_study, which stores the table.
    svc = make_service(tmp_path, None)
    svc.start_api()
    svc.start_worker()
    try:
        with svc.client() as c:
            sid = c.post("/studies", json=dam_break_study([A / 6], ("dbc", "mdbc"))).json()["id"]
            assert wait_study(c, sid)["status"] == "completed"
            log = svc.folder / "worker0.log"
            wait_until(lambda: any("sph.finish_study[" in line and "succeeded" in line
                                   for line in log.read_text().splitlines()), 60,
                       what="the chord's callback")
            assert c.get(f"/studies/{sid}").json()["finished_at"]
    finally:
        svc.stop()


# The API's refusals, in-process: nothing is queued when any member cannot run -------------
def _jobs(api):
    return api.get("/api/v1/jobs", headers=api.alice).json()["count"]


@pytest.mark.parametrize("sweep, field, words", [
    ({"resolution.dpp": [0.01]}, "sweep.fields.resolution.dpp", "not a field"),
    ({}, "sweep.fields", "at least one field"),
    ({"resolution.dp": []}, "sweep.fields", "has no values"),
    ({"resolution.dp": [0.01, -0.01]}, "members[1].resolution.dp", "greater than 0"),
    ({"resolution.dp": [0.002, 0.0001]}, "members[1].resolution.dp", "more than the maximum"),
])
def test_a_bad_study_is_refused_naming_the_field_and_queues_nothing(api, sweep, field, words):
    body = dam_break_study([A / 8])
    body["sweep"] = {"fields": sweep}
    r = api.post("/api/v1/studies", json=body, headers=api.alice)
    assert r.status_code == 422, r.text
    errors = r.json()["detail"]
    assert any(e["field"].endswith(field) and words in e["message"] for e in errors), errors
    assert _jobs(api) == 0


def test_a_study_over_the_member_cap_is_refused_before_expanding(api):
    api.services.settings.max_study_members = 1000
    body = dam_break_study([A / 8] * 100, ["mdbc"] * 100)     # 10,000 combinations
    r = api.post("/api/v1/studies", json=body, headers=api.alice)
    assert r.status_code == 422
    assert "10,000 members; the limit is 1,000" in r.json()["detail"][0]["message"]
    assert _jobs(api) == 0


def test_zip_needs_equal_lengths_and_a_metric_kind_must_be_known(api):
    body = dam_break_study([A / 6, A / 8, A / 10])
    body["sweep"]["mode"] = "zip"
    r = api.post("/api/v1/studies", json=body, headers=api.alice)
    assert r.status_code == 422 and "same number of values" in r.text
    body = dam_break_study([A / 8])
    body["metric"] = {"kind": "beauty"}
    assert api.post("/api/v1/studies", json=body, headers=api.alice).status_code == 422


def test_studies_are_private_and_members_bypass_the_job_cap_not_the_quota(api):
    # alice's cap is 2 queued or running jobs; a 4-member study is bounded by the member cap.
    r = api.post("/api/v1/studies", json=dam_break_study([A / 8, A / 10]), headers=api.alice)
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    assert r.json()["counts"]["queued"] == 4
    assert api.get(f"/api/v1/studies/{sid}", headers=api.bob).status_code == 404
    assert api.get(f"/api/v1/studies/{sid}/plot.png", headers=api.bob).status_code == 404
    member = r.json()["members"][0]["job_id"]
    assert api.delete(f"/api/v1/jobs/{member}", headers=api.alice).status_code == 409
    assert api.delete(f"/api/v1/studies/{sid}", headers=api.alice).status_code == 409
    cancelled = api.post(f"/api/v1/studies/{sid}/cancel", headers=api.alice).json()
    assert cancelled["status"] == "cancelled" and cancelled["counts"]["cancelled"] == 4
    assert api.delete(f"/api/v1/studies/{sid}", headers=api.alice).status_code == 204
    assert _jobs(api) == 0


def test_the_fields_a_study_can_vary_come_from_the_schema_with_their_base_values(api):
    r = api.post("/api/v1/studies/fields", json={"preset": "still_water_wedge"},
                 headers=api.alice)
    assert r.status_code == 200
    fields = {f["path"]: f["value"] for f in r.json()["fields"]}
    assert fields["physics.boundary"] == "mdbc" and "physics.shifting.scheme" in fields
    bad = api.post("/api/v1/studies/fields", json={"case": {"dimension": 4}},
                   headers=api.alice)
    assert bad.status_code == 422
    assert any(e["field"] == "base.case.dimension" for e in bad.json()["detail"])
    assert api.post("/api/v1/studies/fields", json={"preset": "still_water_wedge"}
                    ).status_code == 401
