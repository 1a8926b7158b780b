"""Edge expansion: layer indices, graded penalties, port complexity and the depth rule."""

import numpy as np
import pytest

from portdock.world import expansion
from portdock.world.expansion import choose_depth, complexity, expansion_layers, layer_penalties


def _one_rock(size=7):
    land = np.zeros((size, size), dtype=bool)
    land[size // 2, size // 2] = True
    return land


def test_layers_around_a_single_rock_depth_2():
    expected = np.array(
        [
            [0, 0, 0, 0, 0, 0, 0],
            [0, 2, 2, 2, 2, 2, 0],
            [0, 2, 1, 1, 1, 2, 0],
            [0, 2, 1, 0, 1, 2, 0],
            [0, 2, 1, 1, 1, 2, 0],
            [0, 2, 2, 2, 2, 2, 0],
            [0, 0, 0, 0, 0, 0, 0],
        ]
    )
    layers = expansion_layers(_one_rock(), 2)
    np.testing.assert_array_equal(layers, expected)
    assert (layers == 1).sum() == 8 and (layers == 2).sum() == 16


def test_layers_treat_the_chart_edge_as_open_sea():
    land = np.zeros((5, 5), dtype=bool)
    land[0, 0] = True
    expected = np.array(
        [
            [0, 1, 2, 0, 0],
            [1, 1, 2, 0, 0],
            [2, 2, 2, 0, 0],
            [0, 0, 0, 0, 0],
            [0, 0, 0, 0, 0],
        ]
    )
    np.testing.assert_array_equal(expansion_layers(land, 2), expected)
    # with no land at all there is no expansion, even along the edge
    np.testing.assert_array_equal(expansion_layers(np.zeros((4, 4), bool), 3), np.zeros((4, 4)))


def test_layers_around_a_wall_depth_3():
    land = np.zeros((3, 6), dtype=bool)
    land[:, 0] = True
    expected = np.tile([0, 1, 2, 3, 0, 0], (3, 1))
    np.testing.assert_array_equal(expansion_layers(land, 3), expected)


def test_depth_0_gives_zeros_and_bad_depths_raise():
    np.testing.assert_array_equal(expansion_layers(_one_rock(), 0), np.zeros((7, 7)))
    np.testing.assert_array_equal(layer_penalties(expansion_layers(_one_rock(), 0), 0), 0.0)
    for bad in (-1, 1.5):
        with pytest.raises(ValueError, match="whole number >= 0"):
            expansion_layers(_one_rock(), bad)


@pytest.mark.parametrize(
    "depth, innermost, expected",
    [
        (1, 0.5, {1: 0.5}),
        (2, 0.5, {1: 0.5, 2: 0.25}),
        (3, 0.5, {1: 0.5, 2: 1 / 3, 3: 1 / 6}),
        (4, 2.0, {1: 2.0, 2: 1.5, 3: 1.0, 4: 0.5}),
    ],
)
def test_penalties_are_innermost_times_d_minus_k_plus_1_over_d(depth, innermost, expected):
    layers = np.array([[0] + list(range(1, depth + 1))])
    pen = layer_penalties(layers, depth, innermost)
    assert pen[0, 0] == 0.0
    for k, value in expected.items():
        assert pen[0, k] == pytest.approx(value, abs=1e-15)


def test_penalties_on_the_rock_map():
    pen = layer_penalties(expansion_layers(_one_rock(), 2), 2, innermost=0.5)
    assert sorted(np.unique(pen)) == [0.0, 0.25, 0.5]
    assert pen[3, 3] == 0.0  # the rock itself: the collision penalty applies there
    assert pen[2, 3] == 0.5 and pen[1, 1] == 0.25 and pen[0, 0] == 0.0


# -- complexity ----------------------------------------------------------------------
def test_complexity_of_open_water_is_zero():
    assert complexity(np.zeros((10, 10), dtype=bool)) == 0.0


def test_complexity_of_a_cluttered_map_is_one():
    land = np.zeros((12, 12), dtype=bool)
    land[::3, ::3] = True  # a rock every third cell: no water cell is 2 cells clear
    assert complexity(land) == 1.0


def test_complexity_of_one_rock_in_open_sea():
    # 11 x 11 with a rock in the middle: the 5 x 5 block around it, 24 of 120 water cells
    assert complexity(_one_rock(11)) == pytest.approx(24 / 120, abs=1e-15)
    assert complexity(_one_rock(11), radius=1) == pytest.approx(8 / 120, abs=1e-15)


def test_complexity_of_no_water_raises():
    with pytest.raises(ValueError, match="no water"):
        complexity(np.ones((3, 3), dtype=bool))


# -- choosing the depth --------------------------------------------------------------
@pytest.mark.parametrize(
    "level, simple, complex_",
    [("none", 0, 1), ("low", 1, 2), ("medium", 2, 3), ("high", 3, 4), ("mixed", 3, 4)],
)
def test_choose_depth_table(level, simple, complex_):
    assert choose_depth(level, 0.0) == simple
    assert choose_depth(level, 0.2499) == simple
    assert choose_depth(level, expansion.COMPLEX_PORT) == complex_
    assert choose_depth(level, 1.0) == complex_


def test_choose_depth_rejects_unknown_levels_and_complexities():
    with pytest.raises(ValueError, match="unknown wind level 'storm'; choose one of none, low, medium, high, mixed"):
        choose_depth("storm", 0.1)
    with pytest.raises(ValueError, match=r"complexity must be in \[0, 1\]"):
        choose_depth("low", 1.5)


# -- bad input (cases found in review) --------------------------------------------------
def test_penalties_deeper_than_the_layers_are_refused():
    land = np.zeros((1, 9), bool)
    land[0, 0] = True
    with pytest.raises(ValueError, match="depth is 2"):
        layer_penalties(expansion_layers(land, 4), 2)  # would give negative costs
