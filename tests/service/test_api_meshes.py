"""Meshes over the API: a case with an STL runs as a job; a broken, hostile or misdeclared mesh
answers 4xx naming the field (or a warning for what can run), never a 5xx."""

from __future__ import annotations

import base64

import numpy as np
import pytest
import trimesh

from tests.service.helpers import mesh_case


def _with_block(mesh: trimesh.Trimesh | None = None, raw: bytes | None = None, **fields):
    case = mesh_case()
    block = case["geometry"]["solids"][1]
    if mesh is not None:
        raw = mesh.export(file_type="stl")
    if raw is not None:
        block["data"] = base64.b64encode(raw).decode()
    block.update(fields)
    return {"case": case}


def _block_mm() -> trimesh.Trimesh:
    m = trimesh.creation.box(extents=(80, 100, 80))
    m.apply_translation((340, 200, 40))
    return m


def test_a_case_with_an_stl_solid_is_checked_with_the_mesh_counted_and_queued(api):
    body = {"case": mesh_case()}
    r = api.post("/api/v1/cases/check", json=body, headers=api.alice)
    assert r.status_code == 200 and r.json()["valid"], r.text
    assert r.json()["particles"]["solids"][1] > 0 and r.json()["warnings"] == []
    r = api.post("/api/v1/jobs", json=body, headers=api.alice)
    assert r.status_code == 201, r.text


def _errors(api, body, status=422):
    r = api.post("/api/v1/jobs", json=body, headers=api.alice)
    assert r.status_code == status, r.text
    assert "Traceback" not in r.text
    return {e["field"]: e["message"] for e in r.json()["detail"]}


def test_a_mesh_with_a_hole_is_refused_naming_the_solid_and_the_open_edges(api):
    m = _block_mm()
    m.update_faces(np.arange(len(m.faces)) != 3)
    errors = _errors(api, _with_block(m))
    assert "not watertight: 3 open edges" in errors["case.geometry.solids[1]"]
    assert api.get("/api/v1/jobs", headers=api.alice).json()["count"] == 0


@pytest.mark.parametrize("raw, field, words", [
    (b"", "case.geometry.solids[1].data", "empty file"),
    (bytes(range(256)) * 4, "case.geometry.solids[1].data", "is not a binary STL file"),
    (b"\0" * 80 + np.array([10_000_000], "<u4").tobytes(), "case.geometry.solids[1].data",
     "is not a binary STL file"),
])
def test_empty_garbage_and_truncated_files_are_refused(api, raw, field, words):
    assert words in _errors(api, _with_block(raw=raw))[field]


def test_data_that_is_not_base64_and_a_server_path_are_refused(api):
    assert "not base64" in _errors(api, _with_block(data="%%%"))["case.geometry.solids[1].data"]
    body = _with_block()
    del body["case"]["geometry"]["solids"][1]["data"]
    body["case"]["geometry"]["solids"][1]["file"] = "/etc/passwd"
    errors = _errors(api, body)
    assert "only in a case file loaded from disk" in errors["case.geometry.solids[1].file"]


def test_a_mesh_without_units_is_refused(api):
    body = _with_block()
    del body["case"]["geometry"]["solids"][1]["units"]
    assert "case.geometry.solids[1].units" in _errors(api, body)


def test_an_inside_out_mesh_and_one_of_suspect_units_are_checked_with_warnings(api):
    m = _block_mm()
    m.invert()
    r = api.post("/api/v1/cases/check", json=_with_block(m), headers=api.alice)
    assert r.json()["valid"] and any("inside out" in w for w in r.json()["warnings"]), r.text
    small = _block_mm()
    small.apply_scale(1e-3)                   # metres, declared as millimetres: 0.1 mm
    small.apply_translation((0.2, 0.2, 0.0))
    body = _with_block(small)
    r = api.post("/api/v1/cases/check", json=body, headers=api.alice)
    # too small to hold the wall layers: refused, and the message asks about the units
    assert not r.json()["valid"] and "read in units 'mm': are its units right?" in r.text


def test_a_mesh_larger_than_the_body_limit_is_a_413_and_the_service_stays_up(api):
    big = trimesh.creation.icosphere(subdivisions=5)           # 20,480 triangles, 1 MB
    r = api.post("/api/v1/jobs", json=_with_block(big), headers=api.alice)
    assert r.status_code == 413
    assert api.post("/api/v1/cases/check", json={"case": mesh_case()},
                    headers=api.alice).status_code == 200


def test_a_2d_polygon_naming_a_polyline_file_is_refused_over_the_api(api):
    body = {"preset": "dam_break_2d", "overrides": {"geometry": {"solids": [
        {"type": "polygon", "file": "/etc/hosts", "units": "m"}]}}}
    r = api.post("/api/v1/cases/check", json=body, headers=api.alice)
    assert r.status_code == 200 and not r.json()["valid"], r.text
    assert "only in a case file loaded from disk" in r.text
