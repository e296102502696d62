"""mDBC: ghost geometry from the case, the ghost-node system (Eqs. 9-12) and its fall-backs."""

import numpy as np
import pytest

from engine.backends.features import Features
from engine.case import case_from_dict
from engine.geometry import (BOUNDARY, FLUID, Facets, ParticleSet, interface_points,
                             wetted_facets)
from engine.mdbc import boundary_density, solve_ghost_system_2d, solve_ghost_system_3d
from engine.run import make_backend
from tests.engine.cases import free_block


def _backend_with(case, fluid, boundary, normals):
    """A CPU backend over hand-placed particles: ``boundary`` with their ``normals`` first."""
    dim = case.dimension
    pos = np.concatenate([boundary, fluid])
    kind = np.concatenate([np.full(len(boundary), BOUNDARY, np.uint8),
                           np.full(len(fluid), FLUID, np.uint8)])
    facets = Facets(dim, *(np.zeros((0, dim)) for _ in range(3)), np.zeros(0, int))
    p = ParticleSet(dim, case.dp, pos, kind, np.full(len(pos), case.fluid.rho0),
                    np.where(kind == BOUNDARY, 0, -1).astype(np.int16), facets,
                    normal=np.asarray(normals, float))
    return make_backend("cpu", case, p, Features.from_case(case))


def _jittered_block(dim, dp, size, rng, jitter=0.25):
    n = int(round(size / dp))
    axes = [(np.arange(n) + 0.5) * dp for _ in range(dim)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, dim)
    return pts + rng.uniform(-jitter * dp, jitter * dp, pts.shape)


def _linear(points, a, grad):
    return a + points @ grad


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("where", ["inside", "near the edge"])
def test_linear_density_is_reproduced_exactly_at_ghost_nodes(dim, where):
    rng = np.random.default_rng(11 + dim)
    dp = 0.02
    size = 0.3 if dim == 2 else 0.2
    case = free_block(dim=dim, dp=dp, size=size, boundary="mdbc",
                      mdbc_condition_max=1e6)
    fluid = _jittered_block(dim, dp, size, rng)
    centre = np.full(dim, size / 2)
    # Ghosts deep in the block (full support) or one smoothing length inside its edge (the
    # support crosses the edge, as a ghost near a free surface does).
    ghosts = centre + rng.uniform(-0.05, 0.05, (6, dim))
    if where == "near the edge":
        ghosts[:, 0] = size - case.h
    normals = rng.normal(size=(6, dim)) * dp
    boundary = ghosts - 2 * normals
    b = _backend_with(case, fluid, boundary, normals)
    grad = rng.uniform(-30, 30, dim)
    sl = slice(b.nb, b.nb + b.nfa)
    b.rho[sl] = _linear(b.pos[:, sl].T, 1050.0, grad)
    b.wall_from_fluid()
    exact = _linear(b.pos[:, :b.nb].T, 1050.0, grad)
    # First-order consistency: a linear field is recovered to round-off (1e-10 relative) at the
    # ghost and extrapolated exactly to the particle, whatever the jittered layout. (The
    # particles here have rho > rho0 so the rho0 floor does not act.)
    assert np.all(exact > 1000.0)
    np.testing.assert_allclose(b.rho[:b.nb], exact, rtol=1e-10)
    np.testing.assert_allclose(b.rho_wall, _linear((b.pos[:, :b.nb] + b.normal).T, 1050.0,
                                                   grad), rtol=1e-10)


def test_system_solvers_match_numpy_on_random_matrices():
    rng = np.random.default_rng(5)
    for _ in range(20):
        a3, b3 = rng.normal(size=(3, 3)) + 3 * np.eye(3), rng.normal(size=3)
        x = solve_ghost_system_2d(*a3.ravel(), *b3)
        np.testing.assert_allclose(x[:3], np.linalg.solve(a3, b3), rtol=1e-12, atol=1e-12)
        assert x[3] == pytest.approx(np.linalg.cond(a3, np.inf), rel=1e-10)
        a4, b4 = rng.normal(size=(4, 4)) + 3 * np.eye(4), rng.normal(size=4)
        y = solve_ghost_system_3d(*a4.ravel(), *b4)
        np.testing.assert_allclose(y[:4], np.linalg.solve(a4, b4), rtol=1e-12, atol=1e-12)
        assert y[4] == pytest.approx(np.linalg.cond(a4, np.inf), rel=1e-10)


@pytest.mark.parametrize("dim", [2, 3])
def test_few_neighbours_fall_back_to_shepard_and_none_leaves_the_wall_at_rest(dim):
    dp = 0.02
    case = free_block(dim=dim, dp=dp, size=0.1, boundary="mdbc")
    origin = np.full(dim, 0.5)
    # Two fluid particles around the first ghost; the second ghost has none within 2h.
    fluid = np.array([origin + 0.3 * dp, origin - 0.5 * dp])
    ghosts = np.array([origin, origin + 10 * case.h])
    normals = np.zeros((2, dim))
    normals[:, -1] = dp
    b = _backend_with(case, fluid, ghosts - 2 * normals, normals)
    sl = slice(b.nb, b.nb + b.nfa)
    b.rho[sl] = [1010.0, 1004.0]
    b.rho[:b.nb] = [1001.0, 1234.5]
    b.wall_from_fluid()
    # Two neighbours leave the 3x3 (4x4) system singular: the Shepard mean of the two is used,
    # bounded by the neighbours' densities; the dry one returns to rest (rho0), whatever it
    # had, and its wetness (the kernel sum at its ghost) is 0.
    assert 1004.0 <= b.rho[0] <= 1010.0
    assert b.rho[1] == case.fluid.rho0 and b.wall_sum[1] == 0.0 < b.wall_sum[0]


def test_boundary_density_rules():
    # kernel sum, Shepard sum, rho_g, slope . offset, lift, condition number, its limit, floor
    assert boundary_density(0.0, 0.0, 0.0, 0.0, 3.0, np.inf, 100.0, 1000.0, 1000.0) == 1000.0
    assert boundary_density(0.5, 505.0, 0.0, 0.0, 0.0, 1e9, 100.0, 1000.0, 1000.0) == 1010.0
    assert boundary_density(1.0, 0.0, 1003.0, 2.0, 0.0, 10.0, 100.0, 1000.0, 1000.0) == 1005.0
    assert boundary_density(1.0, 0.0, 990.0, 2.0, 0.0, 10.0, 100.0, 1000.0, 1000.0) == 1000.0
    assert boundary_density(1.0, 0.0, 990.0, 2.0, 0.0, 10.0, 100.0, 1000.0, 0.0) == 992.0
    # pressure cloning's lift counts in both branches, the dry wall stays at rest
    assert boundary_density(0.5, 505.0, 0.0, 0.0, 3.0, 1e9, 100.0, 1000.0, 1000.0) == 1013.0
    assert boundary_density(1.0, 0.0, 1003.0, 0.0, 3.0, 10.0, 100.0, 1000.0, 1000.0) == 1006.0


def _ghost_of(case, point):
    """The ghost node (mirror through the interface point) of a boundary particle at ``point``,
    by the engine's interface rule on the case's wetted surface."""
    point = np.asarray(point, float)[None]
    iface, _ = interface_points(wetted_facets(case), point, case.dp)
    return (2 * iface - point)[0]


WEDGE = {"name": "w", "dimension": 2, "resolution": {"dp": 0.02, "h_over_dp": 2.0},
         "geometry": {"fluid": [{"type": "box", "min": [0, 0], "max": [2.4, 0.5]}],
                      "solids": [{"type": "tank", "min": [0, 0], "max": [2.4, 1.2]},
                                 {"type": "polygon",
                                  "vertices": [[0.95, 0], [1.2, 0.24], [1.45, 0]]}]},
         "physics": {"boundary": "mdbc"},
         "time": {"end": 1, "output_interval": 1, "probe_interval": 1}}


def test_ghost_positions_match_hand_computed_mirrors():
    case = case_from_dict(WEDGE)
    # Flat bed: mirror across z = 0.
    np.testing.assert_allclose(_ghost_of(case, [0.51, -0.05]), [0.51, 0.05], atol=1e-12)
    # Flat side wall: mirror across x = 0.
    np.testing.assert_allclose(_ghost_of(case, [-0.03, 0.31]), [0.03, 0.31], atol=1e-12)
    # Tank corner (concave seen from the fluid): mirror through the corner point (0, 0), Fig. 1c.
    np.testing.assert_allclose(_ghost_of(case, [-0.03, -0.05]), [0.03, 0.05], atol=1e-12)
    # Wedge face, off the bisector: mirrored across the nearer face, the line from the apex
    # (1.2, 0.24) to (1.45, 0).
    d = np.array([0.25, -0.24]) / np.hypot(0.25, 0.24)
    point = np.array([1.21, 0.21])
    foot = np.array([1.2, 0.24]) + ((point - [1.2, 0.24]) @ d) * d
    np.testing.assert_allclose(_ghost_of(case, point), 2 * foot - point, atol=1e-12)


def test_ghost_mirrors_through_a_convex_apex_on_its_bisector():
    data = dict(WEDGE, resolution={"dp": 0.02, "h_over_dp": 2.0})
    data["geometry"] = dict(WEDGE["geometry"])
    # Apex at x = 1.21, on the lattice column: the particle below it is equidistant to both faces.
    data["geometry"]["solids"] = [WEDGE["geometry"]["solids"][0],
                                  {"type": "polygon",
                                   "vertices": [[0.96, 0], [1.21, 0.24], [1.46, 0]]}]
    case = case_from_dict(data)
    np.testing.assert_allclose(_ghost_of(case, [1.21, 0.21]), [1.21, 0.27], atol=1e-12)


def test_concave_corner_between_bed_and_wedge_mirrors_through_the_junction():
    case = case_from_dict(WEDGE)
    # Below the junction (0.95, 0) of bed and wedge face, inside the bed, outside both faces'
    # projections: the interface point is the junction.
    np.testing.assert_allclose(_ghost_of(case, [0.97, -0.05]), [0.93, 0.05], atol=1e-12)


def test_3d_box_edges_and_vertices_mirror_through_the_corner():
    data = {"name": "b3", "dimension": 3, "resolution": {"dp": 0.02, "h_over_dp": 1.3},
            "geometry": {"fluid": [{"type": "box", "min": [0, 0, 0], "max": [0.6, 0.6, 0.3]}],
                         "solids": [{"type": "tank", "min": [0, 0, 0], "max": [0.6, 0.6, 0.6]},
                                    {"type": "box", "min": [0.2, 0.2, 0.0],
                                     "max": [0.4, 0.4, 0.1]}]},
            "physics": {"boundary": "mdbc"},
            "time": {"end": 1, "output_interval": 1, "probe_interval": 1}}
    case = case_from_dict(data)
    # Tank floor corner block (x < 0, y < 0, z < 0): through the vertex (0, 0, 0).
    np.testing.assert_allclose(_ghost_of(case, [-0.01, -0.03, -0.01]), [0.01, 0.03, 0.01],
                               atol=1e-12)
    # Obstacle top edge (convex), particle on its bisector: through the edge line.
    np.testing.assert_allclose(_ghost_of(case, [0.39, 0.31, 0.09]), [0.41, 0.31, 0.11],
                               atol=1e-12)
    # Obstacle top vertex, equidistant to three faces: through the vertex (0.4, 0.4, 0.1).
    np.testing.assert_allclose(_ghost_of(case, [0.39, 0.39, 0.09]), [0.41, 0.41, 0.11],
                               atol=1e-12)
    # Floor beside the obstacle (concave edge at x = 0.2, z = 0): through the edge line.
    np.testing.assert_allclose(_ghost_of(case, [0.21, 0.31, -0.01]), [0.19, 0.31, 0.01],
                               atol=1e-12)
