"""What a user sends and gets back, in-process: YAML bodies and parse errors with line and
column, strict types, tags and the parameters that differ from the preset, estimates and the
queue position, continuations refused with a reason, tokens and the admin role, quotas, the
offline API docs, and comparisons refused across quantities."""

from __future__ import annotations

import datetime as dt

import pytest
import yaml
from sqlalchemy import update

from server.db import Job, now
from tests.service.helpers import small_job

JOBS = "/api/v1/jobs"


def _post_yaml(api, body: str, headers):
    return api.post(JOBS, content=body.encode(), headers={**headers,
                                                          "Content-Type": "application/yaml"})


def test_a_yaml_body_is_a_submission_like_its_json(api):
    r = _post_yaml(api, yaml.safe_dump(small_job(), sort_keys=False), api.alice)
    assert r.status_code == 201, r.text
    assert r.json()["changes"]["resolution.dp"] == small_job()["overrides"]["resolution"]["dp"]


@pytest.mark.parametrize("ctype,body,where", [
    ("application/json", '{\n  "preset": "dam_break_2d",\n  "backend" "cpu"\n}', "line 3, column 13"),
    ("application/yaml", "preset: dam_break_2d\noverrides:\n  time: {end: 0.1\n", "line 4, column 1"),
    ("application/yaml", "a: &x [1]\nb: *x\n", "line 2, column 4"),
])
def test_a_malformed_body_names_its_line_and_column(api, ctype, body, where):
    r = api.post(JOBS, content=body.encode(), headers={**api.alice, "Content-Type": ctype})
    assert r.status_code == 422, r.text
    [error] = r.json()["detail"]
    assert error["field"] == "body" and where in error["message"], error


@pytest.mark.parametrize("overrides,field", [
    ({"resolution": {"dp": "0.002"}}, "case.resolution.dp"),
    ({"time": {"end": "1"}}, "case.time.end"),
    ({"physics": {"cfl": True}}, "case.physics.cfl"),
])
def test_numbers_written_as_strings_are_refused_not_converted(api, overrides, field):
    r = api.post(JOBS, json={"preset": "dam_break_2d", "overrides": overrides},
                 headers=api.alice)
    assert r.status_code == 422 and field in {e["field"] for e in r.json()["detail"]}, r.text
    assert api.get(JOBS, headers=api.alice).json()["count"] == 0


def test_request_fields_are_strict_too(api):
    r = api.post(JOBS, json={**small_job(), "tags": "one"}, headers=api.alice)
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "tags"
    r = api.post(f"{JOBS}/x/extend", json={"t_end": "2"}, headers=api.alice)
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "t_end"


def test_jobs_show_what_differs_from_their_preset_and_filter_by_tag(api):
    a = api.post(JOBS, json={**small_job(t_end=0.2), "tags": ["series-a", "coarse"]},
                 headers=api.alice).json()
    b = api.post(JOBS, json={"preset": "dam_break_2d", "backend": "cpu"}, headers=api.alice)
    assert a["changes"] == {"resolution.dp": small_job()["overrides"]["resolution"]["dp"],
                            "time.end": 0.2, "time.probe_interval": 0.004,
                            "time.output_interval": 0.02}
    assert a["tags"] == ["coarse", "series-a"] and b.json()["changes"] == {}
    listed = api.get(JOBS, params={"tag": "series-a"}, headers=api.alice).json()
    assert [j["id"] for j in listed["data"]] == [a["id"]]
    r = api.patch(f"{JOBS}/{a['id']}", json={"tags": ["final"]}, headers=api.alice)
    assert r.json()["tags"] == ["final"]
    assert api.get(JOBS, params={"tag": "series-a"}, headers=api.alice).json()["count"] == 0
    # A full case keeping a preset's name is compared with that preset.
    case = api.get("/api/v1/presets/dam_break_2d").json()
    case["physics"]["boundary"] = "dbc"
    api.post(f"{JOBS}/{a['id']}/cancel", headers=api.alice)
    c = api.post(JOBS, json={"case": case}, headers=api.alice).json()
    assert c["preset"] == "dam_break_2d" and c["changes"] == {"physics.boundary": "dbc"}


def test_a_submission_answers_with_its_estimate_and_place_in_the_queue(api):
    first = api.post(JOBS, json=small_job(), headers=api.alice).json()
    second = api.post(JOBS, json=small_job(), headers=api.bob).json()
    assert (first["queue_position"], second["queue_position"]) == (1, 2)
    est = first["estimate"]
    assert est["steps"] > 100 and est["particles"] == first["progress"]["particles"]
    cpu, gpu = est["workers"]["cpu"], est["workers"]["gpu"]
    # Run time = steps x particles x cost, the cost from the benchmark before any job finished.
    assert cpu["run_s"] == pytest.approx(est["particle_steps"] * cpu["us_per_particle_step"] * 1e-6)
    assert "benchmark" in cpu["source"] and gpu["run_s"] is None
    check = api.post("/api/v1/cases/check", json=small_job(), headers=api.alice).json()
    assert check["estimate"]["steps"] == est["steps"]


def test_a_continuation_needs_a_finished_job_with_a_checkpoint(api):
    job = api.post(JOBS, json=small_job(), headers=api.alice).json()
    r = api.post(f"{JOBS}/{job['id']}/restart", headers=api.alice)
    assert r.status_code == 409 and "queued" in r.json()["detail"]
    api.post(f"{JOBS}/{job['id']}/cancel", headers=api.alice)
    r = api.post(f"{JOBS}/{job['id']}/extend", json={"t_end": 1.0}, headers=api.alice)
    assert r.status_code == 409 and "no checkpoint" in r.json()["detail"]
    assert api.post(f"{JOBS}/{job['id']}/restart", headers=api.bob).status_code == 404


def test_users_manage_their_own_tokens_and_the_admin_everyones(api):
    me = api.get("/api/v1/me", headers=api.alice).json()
    assert me["name"] == "alice" and not me["is_admin"] and me["used_bytes"] == 0
    made = api.post("/api/v1/tokens", json={"label": "laptop"}, headers=api.alice).json()
    laptop = {"Authorization": f"Bearer {made['token']}"}
    assert api.get("/api/v1/me", headers=laptop).json()["name"] == "alice"
    mine = api.get("/api/v1/tokens", headers=api.alice).json()
    assert {t["label"] for t in mine} == {"", "laptop"} and all("token" not in t for t in mine)
    assert next(t for t in mine if t["label"] == "")["last_used_at"] is not None
    # Others' tokens: invisible and out of reach for a user, not for the admin.
    assert api.delete(f"/api/v1/tokens/{made['id']}", headers=api.bob).status_code == 404
    assert api.get("/api/v1/tokens", params={"all": True}, headers=api.bob).status_code == 403
    everyone = api.get("/api/v1/tokens", params={"all": True}, headers=api.root).json()
    assert {"alice", "bob", "root"} <= {t["user"] for t in everyone}
    assert api.post("/api/v1/tokens", json={"user": "carol"}, headers=api.bob).status_code == 403
    carol = api.post("/api/v1/tokens", json={"user": "carol"}, headers=api.root).json()
    assert api.get("/api/v1/me", headers={"Authorization": f"Bearer {carol['token']}"}) \
        .json()["name"] == "carol"
    assert api.delete(f"/api/v1/tokens/{made['id']}", headers=api.alice).status_code == 204
    assert api.get("/api/v1/me", headers=laptop).status_code == 401


def test_a_user_over_the_storage_quota_cannot_submit(api):
    job = api.post(JOBS, json=small_job(), headers=api.alice).json()
    assert api.patch("/api/v1/users/alice", json={"quota_bytes": 1000},
                     headers=api.alice).status_code == 403
    assert api.patch("/api/v1/users/alice", json={"quota_bytes": 1000},
                     headers=api.root).json()["quota_bytes"] == 1000
    with api.services.db.session() as s, s.begin():
        s.execute(update(Job).where(Job.id == job["id"]).values(storage_bytes=4096))
    r = api.post(JOBS, json=small_job(), headers=api.alice)
    assert r.status_code == 409 and "quota" in r.json()["detail"] and "4,096" in r.json()["detail"]
    assert api.post(JOBS, json=small_job(), headers=api.bob).status_code == 201


def test_the_api_docs_load_nothing_from_the_internet(api):
    html = api.get("/docs").text
    assert "/docs-assets/swagger-ui-bundle.js" in html and "/openapi.json" in html
    assert "cdn." not in html and "https://" not in html.replace("https://fastapi.tiangolo.com", "")
    js = api.get("/docs-assets/swagger-ui-bundle.js")
    assert js.status_code == 200 and len(js.content) > 100_000


def test_a_comparison_across_quantities_is_refused_with_the_reason(api):
    body = {"preset": "dam_break_2d", "overrides": {"probes": [
        {"type": "water_height", "name": "front", "position": [0.3]}]}}
    job = api.post(JOBS, json=body, headers=api.alice).json()
    r = api.get("/api/v1/compare", params={"job": job["id"], "probe": "front",
                                           "reference": "martin_moyce_1952"}, headers=api.alice)
    assert r.status_code == 422, r.text
    assert "water_height" in r.text and "surge_front" in r.text


def test_finished_jobs_past_the_retention_time_are_deleted_with_their_files(api):
    old = api.post(JOBS, json=small_job(), headers=api.alice).json()
    new = api.post(JOBS, json=small_job(), headers=api.alice).json()
    for job in (old, new):
        api.post(f"{JOBS}/{job['id']}/cancel", headers=api.alice)
    folder = api.services.settings.jobs_dir / old["id"] / "attempt-1"
    folder.mkdir(parents=True)
    (folder / "result.h5").write_bytes(b"x")
    with api.services.db.session() as s, s.begin():
        s.execute(update(Job).where(Job.id == old["id"]).values(
            finished_at=now() - dt.timedelta(days=3)))
    assert api.services.jobs.reap() == []             # no retention setting: kept
    api.services.settings.retention_days = 2.0
    assert api.services.jobs.reap() == [f"expired {old['id']}"]
    assert api.get(f"{JOBS}/{old['id']}", headers=api.alice).status_code == 404
    assert not folder.parent.exists()
    assert api.get(f"{JOBS}/{new['id']}", headers=api.alice).status_code == 200
