"""Known answers for portdock.route: circle curvature, headings, turning points, exact
clearance, the corner-cutting spline (Nav2 #2230) and routes on generated ports."""

from __future__ import annotations

import numpy as np
import pytest

from portdock import PortMap, world
from portdock.exact.paths import astar
from portdock.route.clearance import RouteError, clearance, clearance_profile, collides
from portdock.route.repair import plan_route
from portdock.route.turns import simplify_turns, turning_points
from portdock.route.spline import smooth
from conftest import CORRIDOR_MAP as CORRIDOR


def circle(radius, n=40, clockwise=False):
    """``n`` points on a circle, as [row, col]; counter-clockwise on the north-up chart."""
    theta = np.linspace(0.0, 1.75 * np.pi, n)
    x, y = radius * np.cos(theta), radius * np.sin(theta)  # chart frame: x east, y north
    pts = np.c_[-y, x]  # row = -y, col = x
    return pts[::-1] if clockwise else pts


def brute_clearance(points, land, per_cell=400):
    """Independent reference: densely sampled polyline vs every land square."""
    pts = np.asarray(points, float)
    q = np.concatenate([np.linspace(a, b, max(2, int(np.hypot(*(b - a)) * per_cell)))
                        for a, b in zip(pts[:-1], pts[1:])])
    sq = np.argwhere(land).astype(float)
    gap = np.maximum(np.abs(q[:, None, :] - sq[None]) - 0.5, 0.0)
    return np.hypot(gap[..., 0], gap[..., 1]).min()


# -- curvature and heading -----------------------------------------------------------
@pytest.mark.parametrize("radius", [5.0, 20.0])
def test_circle_curvature_is_one_over_radius(radius):
    # PythonRobotics' bspline_path.py uses the power 2/3, not 3/2: ~100x off at R = 5
    route = smooth(circle(radius), degree=3, smoothing=0.0)
    n = len(route.curvature)
    inner = route.curvature[n // 10: -n // 10]
    np.testing.assert_allclose(inner, 1.0 / radius, rtol=0.02)
    assert route.length == pytest.approx(1.75 * np.pi * radius, rel=1e-3)
    cw = smooth(circle(radius, clockwise=True)).curvature
    np.testing.assert_allclose(cw[n // 10: -n // 10], -1.0 / radius, rtol=0.02)


def test_straight_routes_have_zero_curvature_and_the_documented_heading():
    east = smooth([(5, 0), (5, 1), (5, 2), (5, 5), (5, 10)])
    np.testing.assert_allclose(east.heading, 0.0, atol=1e-12)
    np.testing.assert_allclose(east.curvature, 0.0, atol=1e-12)
    north = smooth([(10, 3), (9, 3), (7, 3), (0, 3)])  # decreasing row
    np.testing.assert_allclose(north.heading, np.pi / 2, atol=1e-12)
    np.testing.assert_allclose(north.curvature, 0.0, atol=1e-12)
    south_west = smooth([(0, 4), (4, 0)])  # two points: a straight line
    np.testing.assert_allclose(south_west.heading, -3 * np.pi / 4, atol=1e-12)
    assert south_west.length == pytest.approx(np.hypot(4, 4))
    np.testing.assert_allclose(smooth([(2, 9), (2, 1)]).heading, np.pi)  # west: pi, not -pi
    np.testing.assert_allclose(smooth([(2, 9), (2, 5), (2, 1)]).heading, np.pi)


@pytest.mark.parametrize("smoothing", [0.0, 5.0])
def test_spline_keeps_its_endpoints_exactly(smoothing):
    pts = [(12.0, 1.0), (12.0, 6.0), (8.0, 7.0), (7.0, 7.0), (7.0, 7.0), (3.0, 14.0)]
    route = smooth(pts, smoothing=smoothing)
    assert tuple(route.points[0]) == pts[0]
    assert tuple(route.points[-1]) == pts[-1]
    assert np.all(np.diff(route.arc_length) > 0)  # the duplicate point did no harm


def test_spline_needs_two_distinct_points():
    with pytest.raises(ValueError, match="two distinct"):
        smooth([(1, 1), (1, 1)])


# -- turning points -------------------------------------------------------------------
def test_turning_points_of_an_l_and_a_staircase():
    l_path = [(0, 0), (0, 1), (0, 2), (0, 3), (1, 3), (2, 3), (3, 3)]
    assert turning_points(l_path) == [(0, 0), (0, 3), (3, 3)]
    stairs = [(0, 0), (0, 1), (1, 1), (1, 2), (2, 2), (2, 3), (3, 3)]
    assert turning_points(stairs) == stairs  # it turns at every cell
    assert turning_points([(4, 4), (4, 5)]) == [(4, 4), (4, 5)]
    with pytest.raises(ValueError, match="4-connected"):
        turning_points([(0, 0), (1, 1)])


def test_simplify_turns_straightens_a_staircase_in_open_water_but_not_past_land():
    stairs = [(0, 0), (0, 1), (1, 1), (1, 2), (2, 2), (2, 3), (3, 3)]
    water = np.zeros((6, 6), bool)
    assert simplify_turns(stairs, water) == [(0, 0), (3, 3)]
    l_path = [(0, 0), (0, 3), (3, 3)]
    land = water.copy()
    land[1:3, 0:3] = True  # the block inside the L
    assert simplify_turns(l_path, land) == l_path


# -- clearance ------------------------------------------------------------------------
def test_clearance_of_a_straight_route_past_one_land_cell():
    land = np.zeros((10, 12), bool)
    land[4, 5] = True  # the square rows 3.5..4.5
    route = [(2.0, 0.0), (2.0, 11.0)]
    c = clearance(route, land)
    assert c.cells == pytest.approx(1.5) and c.metres is None
    assert clearance(route, land, cell_size=5.0).metres == pytest.approx(7.5)
    assert not collides(route, land)
    touching = [(3.5, 0.0), (3.5, 11.0)]
    assert clearance(touching, land).cells <= 0 and collides(touching, land)
    crossing = [(4.0, 0.0), (4.0, 11.0)]
    assert clearance(crossing, land).cells == pytest.approx(-0.5)  # depth at the centre
    assert collides(crossing, land)
    assert collides([(2.0, 0.0), (2.0, 12.0)], land)  # leaves the grid
    pm = PortMap.from_array(land, [(0, 0)], (9, 11), cell_size=2.0)
    assert clearance(route, pm).metres == pytest.approx(3.0)


def test_clearance_profile_gives_each_sample_its_distance_to_land():
    land = np.zeros((10, 12), bool)
    land[4, 5] = True  # the square rows 3.5..4.5, cols 4.5..5.5
    pts = [(2.0, 5.0), (2.0, 2.5), (3.5, 5.0), (4.0, 5.2), (0.5, 9.5)]
    expected = [1.5, np.hypot(1.5, 2.0), 0.0, -0.3, np.hypot(3.0, 4.0)]  # -0.3: 0.3 inside the edge
    assert clearance_profile(pts, land) == pytest.approx(expected)
    route = smooth([(1.0, 0.0), (2.0, 6.0), (1.0, 11.0)])
    assert clearance_profile(route.points, land).min() >= clearance(route.points, land).cells - 1e-9


def test_clearance_catches_a_corner_clipped_between_samples():
    land = np.zeros((6, 6), bool)
    land[0, 1] = True  # square rows -0.5..0.5, cols 0.5..1.5; corner at (0.5, 0.5)
    assert clearance([(0.0, 0.0), (1.0, 1.0)], land).cells == 0.0
    assert collides([(0.0, 0.0), (1.0, 1.0)], land)
    assert clearance([(0.0, 0.0), (1.0, 0.8)], land).cells > 0  # misses it
    assert clearance([(0.0, 0.0), (1.0, 1.2)], land).cells < 0  # cuts it


def test_clearance_is_exact_against_brute_force():
    rng = np.random.default_rng(0)
    land = rng.random((25, 25)) < 0.15
    for _ in range(20):
        pts = rng.uniform(0, 24, size=(4, 2))
        ref = brute_clearance(pts, land)
        got = clearance(pts, land).cells
        if ref > 0:
            assert got <= ref + 1e-12 and got == pytest.approx(ref, abs=2e-3)
        else:
            assert got <= 0 and collides(pts, land)


# -- the pipeline ---------------------------------------------------------------------
PIER = """
..........#.......
..........#.......
..........#.......
..........#.......
..........#.......
..........#.......
..........#.......
S.........#.......
..........#......G
..................
..................
"""


def test_bad_smoothing_cuts_a_pier_corner_and_plan_route_repairs_it():
    """Nav2 #2230: a smoothed path that cuts through an obstacle."""
    pm = PortMap.from_ascii(PIER)
    path = [(7, c) for c in range(0, 10)] + [(8, 9), (9, 9), (9, 10), (9, 11), (8, 11)] \
        + [(8, c) for c in range(12, 18)]  # round the pier's tip, hugging it
    assert path[0] == pm.starts[0] and path[-1] == pm.goal
    naive = smooth(turning_points(path), smoothing=30.0)
    assert collides(naive.points, pm.land)  # the tip of the pier is cut
    route, report = plan_route(path, pm, min_clearance=0.5, smoothing=30.0, simplify=False)
    assert report.repairs > 0 and report.level > 0
    for simplify in (False, True):
        route, report = plan_route(path, pm, min_clearance=0.5, smoothing=30.0,
                                   simplify=simplify)
        assert not collides(route.points, pm.land)
        assert clearance(route.points, pm.land).cells >= 0.5 - 1e-9
        assert report.clearance >= 0.5 - 1e-9
        assert tuple(route.points[0]) == path[0] and tuple(route.points[-1]) == path[-1]


def test_plan_route_on_generated_ports_never_touches_land():
    levels = []
    for seed in range(100):
        pm = world.generate(seed)
        for start in pm.starts:
            route, report = plan_route(astar(pm, start), pm.land)
            assert not collides(route.points, pm.land), (seed, start)
            assert clearance(route.points, pm.land).cells >= 0.5 - 1e-9, (seed, start)
            assert report.clearance >= 0.5 - 1e-9
            assert tuple(route.points[0]) == start and tuple(route.points[-1]) == pm.goal
            levels.append(report.level)
            if seed < 4:  # and, independently of the package's geometry, by brute force
                exact, brute = clearance(route.points, pm.land).cells, brute_clearance(route.points, pm.land, 100)
                assert exact - 1e-9 <= brute <= exact + 0.02, (seed, start, exact, brute)
    assert levels.count(4) < len(levels) // 10  # the bare polyline is a rare last resort


def test_an_impossible_clearance_raises_a_helpful_error():
    channel = PortMap.from_ascii("""
    #######
    S.....#
    #####.#
    #####G#
    """)
    path = astar(channel)
    route, report = plan_route(path, channel, min_clearance=0.5)
    assert report.clearance == pytest.approx(0.5)
    with pytest.raises(RouteError, match=r"within 0\.5 cells.*min_clearance.*expansion"):
        plan_route(path, channel, min_clearance=0.8)


def test_plan_route_rejects_a_path_over_land():
    land = np.zeros((3, 3), bool)
    land[1, 1] = True
    with pytest.raises(ValueError, match="over land"):
        plan_route([(1, 0), (1, 1), (1, 2)], land)


# -- bad input (cases found in review) --------------------------------------------------
def test_routes_refuse_empty_and_impossible_requests():
    from portdock import route as routing

    with pytest.raises(ValueError, match="non-empty"):
        routing.clearance([], CORRIDOR.land)
    with pytest.raises(ValueError, match="non-empty"):
        routing.collides(np.zeros((0, 2)), CORRIDOR.land)
    with pytest.raises(ValueError, match="non-empty"):
        routing.simplify_turns([], CORRIDOR.land)
    pts = [(0, 0), (0, 5), (5, 5), (5, 9)]
    for kwargs, message in [({"samples_per_cell": 0}, "samples_per_cell"), ({"degree": 7}, "degree"),
                            ({"smoothing": -1}, "smoothing")]:
        with pytest.raises(ValueError, match=message):
            routing.smooth(pts, **kwargs)
