"""POST /cases/scene: the geometry the web page's 3D preview draws, and its errors."""

from __future__ import annotations

import numpy as np

from tests.service.helpers import mesh_case


def _scene(api, body):
    return api.post("/api/v1/cases/scene", json=body, headers=api.alice)


def test_a_3d_case_gives_triangles_for_each_shape_the_domain_and_the_probes(api):
    r = _scene(api, {"case": mesh_case()})
    assert r.status_code == 200, r.text
    s = r.json()
    assert s["dimension"] == 3 and s["units"] == "m"
    shapes = {x["name"]: x for x in s["shapes"]}
    assert [(shapes[n]["kind"], shapes[n]["type"]) for n in ("water", "tank", "block")] == [
        ("fluid", "box"), ("solid", "tank"), ("solid", "mesh")]
    assert len(shapes["water"]["faces"]) == 12
    # The tank is its five wall slabs (open top), each a 12-triangle box, ceil(2h/dp) dp thick.
    tank = np.array(shapes["tank"]["vertices"])
    assert len(shapes["tank"]["faces"]) == 5 * 12
    t = 4 * 0.02                                     # ceil(2h/dp) = 4 layers at h/dp = 2
    assert np.allclose(tank.min(axis=0), [-t, -t, -t]) and np.allclose(tank.max(axis=0),
                                                                         [0.5 + t, 0.4 + t, 0.3])
    # The mesh arrives in metres, placed: the STL was in millimetres.
    block = np.array(shapes["block"]["vertices"])
    assert np.allclose(block.min(axis=0), [0.3, 0.15, 0.0])
    assert np.allclose(block.max(axis=0), [0.38, 0.25, 0.08])
    faces = np.array(shapes["block"]["faces"])
    assert faces.shape == (12, 3) and faces.max() < len(block)
    assert "decimated" not in shapes["block"]
    lo, hi = np.array(s["domain"]["min"]), np.array(s["domain"]["max"])
    assert np.all(lo <= tank.min(axis=0) + 1e-12) and np.all(hi >= tank.max(axis=0) - 1e-12)
    probes = {p["name"]: p for p in s["probes"]}
    assert probes["p_wall"]["position"] == [0.49, 0.2, 0.02]
    bottom, top = probes["h_mid"]["line"]
    assert bottom[:2] == top[:2] == [0.25, 0.2] and bottom[2] == lo[2] and top[2] == hi[2]


def test_a_2d_preset_gives_outlines(api):
    s = _scene(api, {"preset": "dam_break_2d"}).json()
    assert s["dimension"] == 2
    tank = next(x for x in s["shapes"] if x["type"] == "tank")
    assert len(tank["outlines"]) == 3 and "faces" not in tank       # open top: three walls
    assert not any("vertices" in x for x in s["shapes"])


def test_a_bad_case_or_mesh_is_422_naming_the_field_and_no_token_is_401(api):
    bad = mesh_case()
    bad["geometry"]["solids"][1]["data"] = "bm90IGEgbWVzaA=="             # "not a mesh"
    r = _scene(api, {"case": bad})
    assert r.status_code == 422, r.text
    fields = [e["field"] for e in r.json()["detail"]]
    assert fields == ["case.geometry.solids[1].data"], fields
    r = _scene(api, {"preset": "dam_break_2d", "overrides": {"resolution": {"dp": -1}}})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "case.resolution.dp"
    assert _scene(api, {"preset": "nothing_of_that_name"}).status_code == 422
    assert api.post("/api/v1/cases/scene", json={"case": mesh_case()}).status_code == 401


def test_a_mesh_above_the_preview_cap_is_decimated_and_says_so(api, monkeypatch):
    import base64

    import trimesh

    import engine.scene
    monkeypatch.setattr(engine.scene, "MAX_PREVIEW_TRIANGLES", 300)
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.05)      # 1280 triangles
    ball.apply_translation([0.35, 0.2, 0.1])
    case = mesh_case()
    case["geometry"]["solids"][1].update(units="m", data=base64.b64encode(
        ball.export(file_type="stl")).decode())
    s = _scene(api, {"case": case}).json()
    mesh = next(x for x in s["shapes"] if x["type"] == "mesh")
    assert mesh["decimated"]["triangles"] == 1280
    assert 0 < mesh["decimated"]["sent"] == len(mesh["faces"]) <= 300
    v = np.array(mesh["vertices"])                      # still the same ball, roughly
    assert np.allclose(v.mean(axis=0), [0.35, 0.2, 0.1], atol=0.01)
    assert np.all(np.linalg.norm(v - [0.35, 0.2, 0.1], axis=1) < 0.051)
