"""Bad, hostile and unauthorised requests answer 4xx with a clear message, never 5xx."""

from __future__ import annotations

import json
import uuid

import pytest

from tests.service.helpers import small_job


def _job(api):
    r = api.post("/api/v1/jobs", json=small_job(), headers=api.alice)
    assert r.status_code == 201, r.text
    return r.json()


def _fields(r):
    return {e["field"] for e in r.json()["detail"]}


BIG_INT = "1" + "0" * 400

HOSTILE = [
    # (method, path, kwargs, status, words in the response)
    ("post", "/jobs", {"content": b"{not json", "headers": {"content-type":
                                                             "application/json"}}, 422, "JSON"),
    ("post", "/jobs", {"json": [1, 2, 3]}, 422, "valid dictionary"),
    ("post", "/jobs", {"json": {}}, 422, "exactly one of"),
    ("post", "/jobs", {"json": {"preset": "dam_break_2d", "case": {}}}, 422, "exactly one of"),
    ("post", "/jobs", {"json": {"preset": "no_such_case"}}, 422, "unknown preset"),
    ("post", "/jobs", {"json": {"preset": "dam_break_2d", "colour": "red"}}, 422,
     "unknown field"),
    ("post", "/jobs", {"json": {"preset": "dam_break_2d", "backend": "quantum"}}, 422,
     "backend"),
    ("post", "/jobs", {"json": {"preset": "dam_break_2d",
                                "overrides": {"resolution": {"dp": "small"}}}}, 422,
     "case.resolution.dp"),
    ("post", "/jobs", {"content": b'{"preset": "dam_break_2d", "overrides": {"resolution": '
                                  b'{"dp": NaN}}}', "headers": {"content-type":
                                                                "application/json"}}, 422,
     "finite"),
    ("post", "/jobs", {"content": b'{"preset": "dam_break_2d", "overrides": {"resolution": '
                                  b'{"dp": 1e400}}}', "headers": {"content-type":
                                                                  "application/json"}}, 422,
     "finite"),
    ("post", "/jobs", {"content": ('{"preset": "dam_break_2d", "overrides": {"time": {"end": '
                                   + BIG_INT + '}}}').encode(),
                       "headers": {"content-type": "application/json"}}, 422, "time.end"),
    ("post", "/jobs", {"content": b"[" * 5000 + b"]" * 5000,
                       "headers": {"content-type": "application/json"}}, 400, "nested deeper"),
    ("post", "/jobs", {"content": b'{"preset": "' + b"x" * 300_000 + b'"}',
                       "headers": {"content-type": "application/json"}}, 413, "larger than"),
    ("post", "/jobs", {"json": {"preset": "dam_break_2d",
                                "overrides": {"resolution": {"dp": 0.0001}}}}, 422,
     "more than the maximum"),
    ("post", "/jobs", {"json": {"case": {"dimension": 2}}}, 422, "case.resolution"),
    ("post", "/jobs", {"json": small_job(), "headers": {"Idempotency-Key": "k" * 500}}, 422,
     "idempotency-key"),
    ("post", "/jobs", {"content": b"preset=dam_break_2d",
                       "headers": {"content-type": "text/plain"}}, 422, "body"),
    ("get", "/jobs", {"params": {"limit": 100000}}, 422, "limit"),
    ("get", "/jobs", {"params": {"status": "exploded"}}, 422, "status"),
    ("get", "/jobs", {"params": {"offset": -1}}, 422, "offset"),
    ("get", f"/jobs/{uuid.uuid4()}", {}, 404, "no such job"),
    ("get", "/jobs/" + "a" * 5000, {}, 404, "no such job"),
    ("get", "/presets/..%2F..%2Fetc%2Fpasswd", {}, 404, "not found"),
    ("get", "/compare", {"params": {"probe": "P2"}}, 422, "at least one job"),
    ("get", "/compare", {"params": {"probe": "P2", "job": "x", "reference": "nowhere"}}, 404,
     "no reference"),
    ("post", "/cases/check", {"json": {"preset": "dam_break_2d", "overrides": {
        "resolution": {"dp": -1}}}}, 200, "greater than 0"),
    ("post", "/cases/scene", {"json": {"preset": "dam_break_2d", "overrides": {
        "resolution": {"dp": -1}}}}, 422, "greater than 0"),
    ("post", "/cases/scene", {"json": {"case": {"dimension": 3}}}, 422, "case.resolution"),
    ("post", "/jobs", {"json": {"preset": "open_channel_2d", "overrides": {"open_boundaries": {
        "zones": [{"name": "in", "type": "inlet", "points": [[0.0, 0.0], [0.0, 0.1]],
                   "normal": [-1.0, 0.0], "velocity": 0.1}]}}}}, 422,
     "case.open_boundaries.zones[0].normal"),
    ("post", "/jobs", {"json": {"preset": "open_channel_2d", "overrides": {"geometry": {
        "solids": [{"type": "box", "name": "bed", "min": [-0.1, -0.04], "max": [1.1, 0.0]},
                   {"type": "box", "name": "post", "min": [-0.06, 0.0],
                    "max": [-0.02, 0.2]}]}}}}, 422, "cuts a solid"),
]


@pytest.mark.parametrize("method,path,kwargs,status,words", HOSTILE,
                         ids=[f"{m} {p[:30]} {s}" for m, p, _, s, _ in HOSTILE])
def test_hostile_request_answers_4xx_with_a_clear_message(api, method, path, kwargs, status,
                                                          words):
    kwargs = dict(kwargs)
    headers = {**api.alice, **kwargs.pop("headers", {})}
    r = getattr(api, method)("/api/v1" + path, headers=headers, **kwargs)
    assert r.status_code == status, r.text
    assert words.lower() in r.text.lower(), r.text
    assert "Traceback" not in r.text


def test_there_are_at_least_twenty_hostile_requests():
    assert len(HOSTILE) >= 20


def test_no_token_or_a_wrong_one_is_401(api):
    assert api.get("/api/v1/jobs").status_code == 401
    r = api.get("/api/v1/jobs", headers={"Authorization": "Bearer sph_forged"})
    assert r.status_code == 401 and "token" in r.json()["detail"]
    assert api.get("/api/v1/jobs", headers={"Authorization": "Basic eDp5"}).status_code == 401


def test_validation_errors_name_each_field_and_nothing_is_queued(api):
    bad = {"preset": "dam_break_2d", "overrides": {
        "resolution": {"dp": -0.1, "h_over_dp": 9}, "physics": {"boundary": "wall"}}}
    r = api.post("/api/v1/jobs", json=bad, headers=api.alice)
    assert r.status_code == 422
    assert _fields(r) == {"case.resolution.dp", "case.resolution.h_over_dp",
                          "case.physics.boundary"}
    assert api.get("/api/v1/jobs", headers=api.alice).json()["count"] == 0


def test_idempotency_key_returns_the_same_job(api):
    h = {**api.alice, "Idempotency-Key": "retry-1"}
    a = api.post("/api/v1/jobs", json=small_job(), headers=h)
    b = api.post("/api/v1/jobs", json=small_job(), headers=h)
    assert (a.status_code, b.status_code) == (201, 200)
    assert a.json()["id"] == b.json()["id"]
    assert api.get("/api/v1/jobs", headers=api.alice).json()["count"] == 1


def test_per_user_cap_answers_429_with_the_reason(api):
    _job(api)
    _job(api)
    r = api.post("/api/v1/jobs", json=small_job(), headers=api.alice)
    assert r.status_code == 429 and "limit is 2" in r.json()["detail"]
    # Another user is not affected by alice's jobs.
    assert api.post("/api/v1/jobs", json=small_job(), headers=api.bob).status_code == 201


def test_another_users_job_and_files_are_404(api):
    job = _job(api)
    me = f"/api/v1/jobs/{job['id']}"
    for path in ("", "/files", "/files/result.h5", "/probes", "/events", "/frames"):
        r = api.get(me + path, headers=api.bob)
        assert r.status_code == 404, path
    assert api.post(me + "/cancel", headers=api.bob).status_code == 404
    assert api.delete(me, headers=api.bob).status_code == 404
    assert api.get(me, headers=api.alice).status_code == 200


@pytest.mark.parametrize("name", ["../jobs.db", "..%2F..%2Fjobs.db", "%2e%2e%2fcase.json",
                                  "result.h5/../../jobs.db", "/etc/passwd", "vtk", "frames"])
def test_file_names_never_escape_the_job_folder(api, name):
    job = _job(api)
    r = api.get(f"/api/v1/jobs/{job['id']}/files/{name}", headers=api.alice)
    assert r.status_code == 404
    assert "jobs.db" not in r.headers.get("content-disposition", "")


def test_cancel_and_delete_rules(api):
    job = _job(api)
    me = f"/api/v1/jobs/{job['id']}"
    assert api.delete(me, headers=api.alice).status_code == 409     # still queued
    r = api.post(me + "/cancel", headers=api.alice)
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    assert api.post(me + "/cancel", headers=api.alice).status_code == 409
    assert api.delete(me, headers=api.alice).status_code == 204
    assert api.get(me, headers=api.alice).status_code == 404


def test_listing_is_newest_first_paginated_and_filtered(api):
    ids = [_job(api)["id"]]
    api.post(f"/api/v1/jobs/{ids[0]}/cancel", headers=api.alice)
    ids.append(_job(api)["id"])
    page = api.get("/api/v1/jobs", params={"limit": 1}, headers=api.alice).json()
    assert page["count"] == 2 and [j["id"] for j in page["data"]] == [ids[1]]
    page2 = api.get("/api/v1/jobs", params={"limit": 1, "offset": 1}, headers=api.alice).json()
    assert [j["id"] for j in page2["data"]] == [ids[0]]
    cancelled = api.get("/api/v1/jobs", params={"status": "cancelled"}, headers=api.alice)
    assert [j["id"] for j in cancelled.json()["data"]] == [ids[0]]


def test_presets_references_health_and_metrics(api):
    names = {p["name"] for p in api.get("/api/v1/presets").json()}
    assert "still_water_wedge" in names
    case = api.get("/api/v1/presets/still_water_wedge").json()
    assert case["dimension"] == 2
    refs = {r["name"]: r for r in api.get("/api/v1/references").json()}
    assert "P2" in refs["spheric_test2"]["series"]
    health = api.get("/api/v1/healthz").json()
    assert health["database"]["ok"] and health["api"]["ok"]
    _job(api)
    text = api.get("/api/v1/metrics").text
    assert 'sph_jobs{state="queued"} 1.0' in text
    assert "sph_job_run_seconds_count" in text


def test_case_check_reports_counts_and_memory(api):
    r = api.post("/api/v1/cases/check", json={"preset": "still_water_wedge"},
                 headers=api.alice)
    body = r.json()
    assert body["valid"] and body["particles"]["total"] > 1000 and body["memory_bytes"] > 0
    bad = api.post("/api/v1/cases/check", json={"preset": "still_water_wedge", "overrides": {
        "resolution": {"dp": 0}}}, headers=api.alice).json()
    assert not bad["valid"] and bad["errors"][0]["field"] == "case.resolution.dp"


def test_openapi_is_served_with_the_job_routes(api):
    spec = api.get("/openapi.json").json()
    assert "/api/v1/jobs" in spec["paths"] and "/api/v1/compare" in spec["paths"]
    assert api.get("/docs").status_code == 200
    json.dumps(spec)
