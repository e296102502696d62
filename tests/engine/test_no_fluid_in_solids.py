"""No fluid inside solids: the geometry-stress dam break (V-notch, plate, slope, open wall top),
checked against the shapes themselves, and walls too thin to hold their layers refused."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
import shapely

from engine.case import CaseError, TankShape
from engine.geometry import FLUID, build_particles
from engine.geometry.regions import shape_polygon_2d
from engine.run import Simulation
from tests.engine.cases import geometry_stress


def _solid_polygons(case):
    """Every solid as shapely polygons: a tank's walls as the band around its interior."""
    t = case.boundary_layers * case.dp
    out = []
    for s in case.geometry.solids:
        if isinstance(s, TankShape):
            inner = shape_polygon_2d(s)
            outer = shapely.box(s.min[0] - t, s.min[1] - t, s.max[0] + t, s.max[1])
            out.append(outer.difference(inner))
        else:
            out.append(shape_polygon_2d(s))
    return out


def _depth_inside(polygons, pts):
    """How far each point lies inside any solid (0 outside)."""
    depth = np.zeros(len(pts))
    for poly in polygons:
        inside = shapely.contains_xy(poly, pts[:, 0], pts[:, 1])
        d = shapely.distance(poly.boundary, shapely.points(pts))
        depth = np.maximum(depth, np.where(inside, d, 0.0))
    return depth


@pytest.mark.parametrize("boundary", ["mdbc", "dbc"])
def test_no_fluid_gets_inside_the_notch_the_plate_the_slope_or_a_wall(tmp_path, boundary):
    # dp = 0.01 m, 1 s (the column crosses the notch, overtops the plate, runs up the slope
    # and splashes against the right wall): about 30 s per method here. The check is against
    # the shapes, not the engine's own count: no fluid particle centre deeper than dp/2 inside
    # any solid in any of the 100 frames, and none crossing the plate below its top.
    case = geometry_stress(boundary)
    report = Simulation(case, tmp_path).run()
    assert report.verdict == "completed", report.message
    assert report.inside_solid_max == 0
    polygons = _solid_polygons(case)
    plate = case.geometry.solids[2]
    side_before = low_before = None
    with h5py.File(tmp_path / "result.h5") as f:
        names = sorted(f["frames"])
        assert len(names) > 90
        reached_slope = False
        for name in names:
            g = f["frames"][name]
            fluid = g["kind"][...] == FLUID
            pos, ids = g["position"][...][fluid], g["id"][...][fluid]
            order = np.argsort(ids)
            pos = pos[order]
            deep = _depth_inside(polygons, pos) > 0.5 * case.dp
            assert not deep.any(), f"{deep.sum()} fluid particles inside solids at {name}"
            low = pos[:, 1] < plate.max[1]
            side = np.where(pos[:, 0] < plate.min[0], -1, np.where(pos[:, 0] > plate.max[0], 1, 0))
            if side_before is not None:
                crossed = low & low_before & (side * side_before < 0)
                assert not crossed.any(), f"{crossed.sum()} particles passed the plate at {name}"
            side_before, low_before = side, low
            reached_slope |= bool(np.any(pos[:, 0] > 1.3))
        assert reached_slope


def test_a_plate_thinner_than_the_wall_layers_is_refused_naming_it():
    with pytest.raises(CaseError) as err:
        build_particles(geometry_stress(plate=0.02))
    [e] = err.value.errors
    assert e["field"] == "geometry.solids[2]"
    assert "'plate' holds only 2 of the 4 wall layers" in e["message"]
    assert "0.04 m thick" in e["message"]
