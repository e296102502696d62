"""Mesh shapes (STL/OBJ): particle counts against volumes, a mesh box against the analytic box,
shells, and the checks that refuse or warn about bad meshes (CLI side; the API's are in
tests/service/test_api_inputs.py)."""

from __future__ import annotations

import base64
import copy
import math

import numpy as np
import pytest
import trimesh
import yaml

from engine.case import CaseError, case_from_dict, load_case
from engine.cli import main
from engine.geometry import build_particles
from engine.geometry.density import FLUID
from engine.presets import preset_dict


def _data(mesh: trimesh.Trimesh, fmt: str = "stl") -> str:
    return base64.b64encode(mesh.export(file_type=fmt)).decode()


def _mesh(mesh, units="m", **extra) -> dict:
    return {"type": "mesh", "name": "part", "data": _data(mesh), "format": "stl",
            "units": units, **extra}


def _case(fluid: list, solids: list, dp=0.1, size=2.0) -> dict:
    return {"name": "mesh", "dimension": 3, "resolution": {"dp": dp, "h_over_dp": 1.3},
            "domain": {"min": [-0.5] * 3, "max": [size + 0.5] * 3},
            "geometry": {"fluid": fluid, "solids": solids},
            "time": {"end": 0.1, "output_interval": 0.1, "probe_interval": 0.1}}


TANK = {"type": "tank", "min": [0.0, 0.0, 0.0], "max": [2.0, 2.0, 2.0]}


def _fluid_count(case) -> int:
    return int(np.count_nonzero(build_particles(case).kind == FLUID))


def test_a_lattice_aligned_cube_mesh_holds_exactly_its_volume_in_particles():
    # cube [0.2, 1.2]^3 on the tank's lattice (origin 0, dp 0.1): 10^3 cells, no rounding
    cube = trimesh.creation.box(extents=(1, 1, 1))
    cube.apply_translation((0.7, 0.7, 0.7))
    case = case_from_dict(_case([_mesh(cube)], [TANK]))
    assert _fluid_count(case) == 1000


def test_a_sphere_mesh_holds_its_volume_over_dp_cubed_within_two_percent():
    # tolerance: the lattice's staircase error at the surface; at r = 10 dp it is under 1 %
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=0.5)
    sphere.apply_translation((1.0, 1.0, 1.0))
    case = case_from_dict(_case([_mesh(sphere)], [TANK], dp=0.05))
    expected = 4.0 / 3.0 * math.pi * 0.5 ** 3 / 0.05 ** 3
    assert abs(_fluid_count(case) / expected - 1.0) < 0.02


def test_the_spheric2_obstacle_as_an_stl_in_mm_gives_the_analytic_box_particles():
    data = preset_dict("spheric_test2_dam_break_3d")
    data["resolution"]["dp"] = 0.04
    box = build_particles(case_from_dict(data))
    mesh_data = copy.deepcopy(data)
    mesh_data["geometry"]["solids"][1] = {"type": "mesh", "name": "obstacle", "units": "mm",
                                          "file": "refdata:meshes/spheric2_obstacle_mm.stl"}
    mesh = build_particles(case_from_dict(mesh_data))
    assert mesh.counts == box.counts
    np.testing.assert_allclose(mesh.position, box.position, rtol=0, atol=1e-9)
    np.testing.assert_allclose(mesh.normal, box.normal, rtol=0, atol=1e-9)   # ghosts: r + 2n
    assert np.array_equal(mesh.layer, box.layer) and np.array_equal(mesh.kind, box.kind)
    np.testing.assert_allclose(mesh.density, box.density, rtol=1e-12)


def test_a_cylinder_mesh_gets_wall_layers_and_interfaces_on_its_curved_surface():
    cyl = trimesh.creation.cylinder(radius=0.4, height=1.5, sections=96)
    cyl.apply_translation((1.0, 1.0, 0.75))
    case = case_from_dict({**_case([{"type": "box", "min": [0, 0, 0], "max": [0.4, 2, 1]}],
                                   [TANK, _mesh(cyl)], dp=0.05)})
    p = build_particles(case, with_normals=True)
    nb = p.n_boundary
    own = p.solid[:nb] == 1
    pos, iface = p.position[:nb][own], p.position[:nb][own] + p.normal[own]
    side = (pos[:, 2] > 0.2) & (pos[:, 2] < 1.3)            # away from the caps
    r = np.hypot(*(pos[side, :2] - 1.0).T)
    ri = np.hypot(*(iface[side, :2] - 1.0).T)
    chord = 0.4 * math.cos(math.pi / 96)                      # the facets' nearest radius
    # every interface point on the faceted surface, every particle within the wall layers
    assert np.all((ri > chord - 1e-9) & (ri < 0.4 + 1e-9))
    assert np.all((r < 0.4) & (r > 0.4 - case.boundary_layers * case.dp - 1e-9))
    assert np.allclose(np.linalg.norm(p.normal[own][side], axis=1), 0.4 - r, atol=0.4 - chord)


def test_a_shell_floor_gets_its_layers_behind_the_surface_facing_the_water():
    plate = trimesh.Trimesh(vertices=[[0, 0, 0.5], [2, 0, 0.5], [2, 2, 0.5], [0, 2, 0.5]],
                            faces=[[0, 1, 2], [0, 2, 3]])        # normal +z: water above
    case = case_from_dict(_case([{"type": "box", "min": [0.5, 0.5, 0.5], "max": [1.5, 1.5, 1]}],
                                [TANK, _mesh(plate, body="shell")]))
    p = build_particles(case)
    nb = p.n_boundary
    z = p.position[:nb][p.solid[:nb] == 1, 2]
    layers = case.boundary_layers
    assert sorted(set(np.round(z, 9))) == [round(0.5 - (k + 0.5) * 0.1, 9)
                                           for k in reversed(range(layers))]
    fluid = p.position[p.kind == FLUID]
    assert fluid[:, 2].min() == pytest.approx(0.55)           # dp/2 above the shell


def _refusal(tmp_path, solid: dict, capsys) -> str:
    case = _case([{"type": "box", "min": [0.1, 0.1, 0.1], "max": [0.5, 0.5, 0.5]}],
                 [TANK, solid])
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump(case))
    code = main(["check", str(path)])
    out = capsys.readouterr()
    return code, out.out + out.err


def _placed_box(extents=(0.4, 0.4, 0.4), at=(1.2, 1.2, 0.2)):
    box = trimesh.creation.box(extents=extents)
    box.apply_translation(at)
    return box


def test_a_mesh_with_a_hole_is_refused_with_its_open_edge_count(tmp_path, capsys):
    box = _placed_box()
    box.update_faces(np.arange(len(box.faces)) != 0)
    code, out = _refusal(tmp_path, _mesh(box), capsys)
    assert code == 2 and "geometry.solids[1]" in out and "not watertight: 3 open edges" in out


def test_an_inside_out_mesh_is_turned_and_warned_about(tmp_path, capsys):
    box = _placed_box()
    box.invert()
    code, out = _refusal(tmp_path, _mesh(box), capsys)
    assert code == 0 and "inside out" in out and "geometry.solids[1]" in out


def test_a_mesh_in_millimetres_declared_as_metres_is_named_in_the_refusal(tmp_path, capsys):
    box = _placed_box()
    box.apply_scale(1000.0)                          # 400 m across beside a 2 m tank
    case = _case([{"type": "box", "min": [0.1, 0.1, 0.1], "max": [0.5, 0.5, 0.5]}],
                 [TANK, _mesh(box)])
    case["domain"] = {"min": [-1] * 3, "max": [1500] * 3}
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump(case))
    assert main(["check", str(path)]) == 2
    out = capsys.readouterr().err
    assert "resolution.dp: would make about" in out
    assert "geometry.solids[1] (mesh 'part'): it is 400 m across, against 2 m" in out
    assert "are its units ('m') right?" in out


def test_a_mesh_outside_the_domain_is_refused(tmp_path, capsys):
    case = _case([{"type": "box", "min": [0.1, 0.1, 0.1], "max": [0.5, 0.5, 0.5]}],
                 [TANK, _mesh(_placed_box(at=(2.6, 1.2, 0.2)))])      # x up to 2.8 > 2.5
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump(case))
    assert main(["check", str(path)]) == 2
    assert "geometry.solids[1]: lies (partly) outside the domain" in capsys.readouterr().err


@pytest.mark.parametrize("payload, message", [
    (b"", "empty file"),
    (b"\x00\x13garbage" * 40, "is not a binary STL file: 360 bytes where"),
    (b"v 0 0 0\nv 1 0 0\n", "holds no triangles"),
    (b"solid x\nfacet normal 0 0 what\n", "holds no triangles"),
])
def test_empty_and_garbage_files_are_refused_naming_the_field(tmp_path, capsys, payload, message):
    solid = {"type": "mesh", "name": "bad", "units": "m",
             "format": "obj" if payload.startswith(b"v ") else "stl",
             "data": base64.b64encode(payload).decode()}
    code, out = _refusal(tmp_path, solid, capsys)
    assert code == 2 and "geometry.solids[1]" in out
    assert message in out


def test_a_mesh_over_the_triangle_limit_is_refused_before_it_is_parsed(tmp_path, capsys,
                                                                        monkeypatch):
    import engine.geometry.meshes as meshes
    monkeypatch.setattr(meshes, "MAX_TRIANGLES", 11)          # the box has 12
    fresh = _placed_box(extents=(0.3, 0.3, 0.3))              # not parsed before (cache)
    code, out = _refusal(tmp_path, _mesh(fresh), capsys)
    assert code == 2 and "has more than 11 triangles (12)" in out


def test_a_self_intersecting_mesh_is_refused(tmp_path, capsys):
    both = trimesh.util.concatenate([_placed_box(), _placed_box(at=(1.4, 1.2, 0.2))])
    code, out = _refusal(tmp_path, _mesh(both), capsys)
    assert code == 2 and "intersects itself" in out


def test_a_mesh_file_beside_the_case_file_is_inlined_with_its_format(tmp_path):
    _placed_box().export(tmp_path / "part.obj")
    case = _case([{"type": "box", "min": [0.1, 0.1, 0.1], "max": [0.5, 0.5, 0.5]}],
                 [TANK, {"type": "mesh", "file": "part.obj", "units": "m"}])
    (tmp_path / "case.yaml").write_text(yaml.safe_dump(case))
    shape = load_case(tmp_path / "case.yaml").geometry.solids[1]
    assert shape.format == "obj" and shape.file is None and shape.name == "part"
    assert build_particles(load_case(tmp_path / "case.yaml")).counts["solids"][1] > 0


def test_a_mesh_in_a_2d_case_or_a_shell_of_fluid_is_refused():
    with pytest.raises(CaseError, match=r"geometry.solids\[0\].type: meshes are 3D only"):
        case_from_dict({"name": "m", "dimension": 2, "resolution": {"dp": 0.1},
                        "geometry": {"fluid": [{"type": "box", "min": [0, 0], "max": [1, 1]}],
                                     "solids": [_mesh(_placed_box())]},
                        "time": {"end": 0.1, "output_interval": 0.1, "probe_interval": 0.1}})
    with pytest.raises(CaseError, match=r"geometry.fluid\[0\].body: a fluid volume must be"):
        case_from_dict(_case([_mesh(_placed_box(), body="shell")], [TANK]))


def test_a_mesh_thinner_than_the_wall_layers_is_refused_naming_it(tmp_path, capsys):
    plate = _placed_box(extents=(0.1, 1.0, 0.6), at=(1.2, 1.0, 0.3))   # 1 dp thick
    code, out = _refusal(tmp_path, _mesh(plate), capsys)
    assert code == 2 and "mesh 'part' holds only" in out


def _dam_2d(solid: dict) -> dict:
    return {"name": "ramp", "dimension": 2, "resolution": {"dp": 0.02},
            "geometry": {"fluid": [{"type": "box", "min": [0, 0], "max": [0.4, 0.3]}],
                         "solids": [{"type": "tank", "min": [0, 0], "max": [1.2, 0.6]}, solid]},
            "time": {"end": 0.1, "output_interval": 0.1, "probe_interval": 0.1}}


RAMP_M = [[0.7, 0.0], [1.2, 0.0], [1.2, 0.25]]


def test_a_2d_polyline_file_in_mm_gives_the_polygon_it_describes(tmp_path):
    (tmp_path / "ramp.csv").write_text("x_mm, z_mm\n700, 0\n1200 0   # toe\n1200,250\n700,0\n")
    (tmp_path / "case.yaml").write_text(yaml.safe_dump(_dam_2d(
        {"type": "polygon", "file": "ramp.csv", "units": "mm"})))
    shape = load_case(tmp_path / "case.yaml").geometry.solids[1]
    np.testing.assert_allclose(shape.vertices, RAMP_M, rtol=0, atol=1e-12)
    assert shape.file is None and shape.units is None and shape.name == "ramp"
    inline = build_particles(case_from_dict(_dam_2d({"type": "polygon", "name": "ramp",
                                                     "vertices": RAMP_M})))
    from_file = build_particles(load_case(tmp_path / "case.yaml"))
    np.testing.assert_allclose(from_file.position, inline.position, rtol=0, atol=1e-9)


@pytest.mark.parametrize("text, units, message", [
    ("0 0\n1 0\n1 1\n", None, "units: is required with a polyline file"),
    ("0 0\n1 0\n", "m", "holds 2 vertices; a polygon needs at least 3"),
    ("0 0\n1 0 5\n1 1\n", "m", "line 2 holds 3 numbers"),
    ("0 0\n1 zero\n1 1\n", "m", "line 2 is not two numbers"),
])
def test_bad_polyline_files_are_refused_naming_the_field(tmp_path, text, units, message):
    (tmp_path / "ramp.txt").write_text(text)
    solid = {"type": "polygon", "file": "ramp.txt", **({"units": units} if units else {})}
    (tmp_path / "case.yaml").write_text(yaml.safe_dump(_dam_2d(solid)))
    with pytest.raises(CaseError, match=r"geometry.solids\[1\]") as err:
        load_case(tmp_path / "case.yaml")
    assert message in str(err.value)


def test_a_moving_mesh_solid_moves_as_the_same_moving_box(tmp_path):
    # the mesh box gives the box's particles; its motion must then give the same run, bit for bit
    from engine.run import Simulation
    data = preset_dict("spheric_test2_dam_break_3d")
    data["resolution"]["dp"], data["probes"] = 0.06, []
    motion = {"type": "translation", "direction": [0, 1, 0],
              "sinusoid": {"amplitude": 0.02, "period": 0.5}}
    data["geometry"]["solids"][1]["motion"] = motion
    mesh = copy.deepcopy(data)
    mesh["geometry"]["solids"][1] = {"type": "mesh", "units": "mm", "motion": motion,
                                     "file": "refdata:meshes/spheric2_obstacle_mm.stl"}
    states = []
    for k, case in enumerate((data, mesh)):
        sim = Simulation(case_from_dict(case), tmp_path / str(k))
        sim.run(max_steps=10)
        states.append(sim.backend.host_arrays())
    assert all(np.array_equal(states[0][k], states[1][k]) for k in states[0])


def test_a_water_height_gauge_over_a_mesh_starts_on_the_mesh_top():
    # the cylinder's cap is a fan of triangles (not a rectangle): a dry gauge over it reads the
    # cap's height, not the tank floor's
    from engine.probes import bed_elevation
    cyl = trimesh.creation.cylinder(radius=0.4, height=1.5, sections=32)
    cyl.apply_translation((1.0, 1.0, 0.75))
    case = case_from_dict(_case([{"type": "box", "min": [0, 0, 0], "max": [0.4, 2, 1]}],
                                [TANK, _mesh(cyl)], dp=0.1))
    facets = build_particles(case).facets
    assert bed_elevation(facets, [1.1, 0.95], -9.0) == pytest.approx(1.5, abs=1e-12)
    assert bed_elevation(facets, [0.2, 0.2], -9.0) == pytest.approx(0.0, abs=1e-12)


def test_the_floor_around_a_mesh_standing_on_it_stays_a_wetted_surface():
    # the floor outside the cylinder's footprint faces water: its wall particles' interface
    # points lie straight above them on the floor, also in the corners of the bounding square
    cyl = trimesh.creation.cylinder(radius=0.3, height=1.0, sections=64)
    cyl.apply_translation((1.0, 1.0, 0.5))
    case = case_from_dict(_case([{"type": "box", "min": [0, 0, 0], "max": [0.4, 2, 1]}],
                                [TANK, _mesh(cyl)], dp=0.05))
    p = build_particles(case, with_normals=True)
    nb = p.n_boundary
    pos, iface = p.position[:nb], p.position[:nb] + p.normal
    r = np.hypot(pos[:, 0] - 1.0, pos[:, 1] - 1.0)
    floor = (p.solid[:nb] == 0) & (pos[:, 2] < 0) & (r > 0.3 + case.dp) & (r < 0.3 * 2 ** 0.5)
    assert floor.sum() > 50                      # the corners of the bounding square
    np.testing.assert_allclose(iface[floor, 2], 0.0, atol=1e-9)
    np.testing.assert_allclose(iface[floor, :2], pos[floor, :2], atol=1e-9)
