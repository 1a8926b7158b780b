"""The wind-and-expansion lab (portdock.plotting.lab): its settings, its data against the
exact planner, and the HTML element that carries it."""

import json
import re

import numpy as np
import pytest

from portdock import voyages
from portdock.plotting import lab
from portdock.world import WindField, bundled
from portdock.world.expansion import expansion_layers
from portdock.world.model import Rewards

GREAT = Rewards(collision=-50.0)
SOME = [("none", None, 0), ("none", None, 2), ("high", "E", 4), ("medium", "N", 3), ("low", "W", 0)]


@pytest.fixture(scope="module")
def data():
    return lab.lab_data(bundled(), GREAT, SOME)


def test_the_lab_has_sixty_five_settings_thirteen_winds_five_depths():
    every = lab.settings()
    assert len(every) == 65 and len(set(every)) == 65
    assert {(lv, d) for lv, d, _ in every} == set(lab.WINDS) and len(lab.WINDS) == 13
    assert {k for *_, k in every} == {0, 1, 2, 3, 4}
    assert ("none", None, 4) in every and ("high", "W", 0) in every
    assert not any(lv == "none" and d is not None for lv, d, _ in every)


def test_routes_and_numbers_are_the_exact_plans(data):
    port = bundled()
    for level, direction, depth in SOME:
        plan = voyages.exact_plan(port, level, direction, depth, GREAT)
        entry = data["settings"][lab.setting_key(level, direction, depth)]
        routes = [lab.decode_route(s, m) for s, m in zip(data["starts"], entry["routes"])]
        assert routes == [list(p) for p in plan.paths]
        assert entry["moves"] == [len(p) - 1 for p in plan.paths]
        np.testing.assert_allclose(entry["dock"], plan.outcome.success, atol=1e-6)
        np.testing.assert_allclose(entry["collide"], plan.outcome.collision, atol=1e-6)
        np.testing.assert_allclose(entry["steps"], plan.outcome.steps, atol=1e-3)
    # the known answer of the calm chart: both starts dock surely, without a collision
    calm = data["settings"]["none - 0"]
    assert calm["dock"] == [1.0, 1.0] and calm["collide"] == [0.0, 0.0]


def test_depth_zero_has_no_layers_and_deeper_ones_are_the_expansion(data):
    port = bundled()
    assert data["layers"]["0"] is None
    for depth in ("2", "3", "4"):
        grid = lab.decode_grid(data["layers"][depth], data["shape"])
        np.testing.assert_array_equal(grid, expansion_layers(port.land, int(depth)))
        assert grid.max() == int(depth)
    np.testing.assert_array_equal(lab.decode_grid(data["land"], data["shape"]), port.land)


def test_no_wind_has_no_zones_and_a_uniform_wind_one(data):
    assert data["winds"]["none -"] is None
    high = data["winds"]["high E"]
    assert high["levels"] == ["high"] and high["directions"] == ["E"]
    assert set(data["zone_grids"][high["grid"]]) == {"0"}
    assert len(data["zone_grids"]) == 1  # the three winds share their one zone
    assert data["levels"] == ["none", "low", "medium", "high"] and data["directions"] == ["N", "E", "W"]


def test_the_data_is_the_same_from_build_to_build():
    """exact_plan draws Voronoi zones without a seed; the lab's data must not change."""
    which = [("medium", "S", 1)]
    assert lab.lab_data(bundled(), GREAT, which) == lab.lab_data(bundled(), GREAT, which)


def test_effective_zones_merge_zones_that_blow_alike():
    field = WindField(np.array([[0, 1], [2, 3]]), ("low", "low", "high", "low"), ("E", "E", "E", "N"))
    zones, levels, directions = lab.effective_zones(field)
    np.testing.assert_array_equal(zones, [[0, 0], [1, 2]])
    assert levels == ["low", "high", "low"] and directions == ["E", "E", "N"]


def test_grids_and_routes_round_trip_and_refuse_what_they_cannot_hold():
    grid = np.array([[0, 3, 9], [1, 0, 2]])
    assert lab.encode_grid(grid) == "039102"
    np.testing.assert_array_equal(lab.decode_grid("039102", (2, 3)), grid)
    with pytest.raises(ValueError, match="cannot fill a 2 x 2 grid"):
        lab.decode_grid("039", (2, 2))
    with pytest.raises(ValueError, match="from 0 to 9"):
        lab.encode_grid([[10]])
    path = [(5, 5), (4, 5), (4, 6), (5, 6), (5, 5), (5, 5)]
    assert lab.encode_route(path) == "URDL."
    assert lab.decode_route((5, 5), "URDL.") == path
    with pytest.raises(ValueError, match="jumps from"):
        lab.encode_route([(0, 0), (2, 0)])
    with pytest.raises(ValueError, match="unknown move 'X'"):
        lab.decode_route((0, 0), "UX")


def test_the_html_carries_the_data_labelled_controls_and_no_outside_file(data):
    html = lab.lab_html(data, initial="high E 4", note="a note")
    payload = re.search(r'<script type="application/json" class="pd-lab-data">(.*?)</script>',
                        html, re.S).group(1)
    shipped = json.loads(payload)
    assert shipped["initial"] == "high E 4" and shipped["calm"] == "none - 0"
    assert {k: shipped[k] for k in data} == json.loads(json.dumps(data))
    for label in ("wind level <select", "wind blowing <select", "expansion depth <input type=\"range\"",
                  "show the calm route"):
        assert label in html
    assert 'min="0" max="4"' in html and "a note" in html
    assert not re.search(r"\b(src|href)=", html), "the lab must load no file"
    assert html.count("<script") == 2
    # a setting outside the data falls back to the first one; an unknown calm route is refused
    assert json.loads(re.search(r'class="pd-lab-data">(.*?)</script>', lab.lab_html(data, "x"), re.S)
                      .group(1))["initial"] == "none - 0"
    with pytest.raises(ValueError, match="calm setting 'none - 9' is not in"):
        lab.lab_html(data, calm="none - 9")
