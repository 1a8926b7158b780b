"""Wind fields: levels, directions, drift distributions and seeded zones."""

import numpy as np
import pytest

from portdock.world.wind import DIRECTIONS, DRIFT, LEVELS, WindField


def test_drift_table_rows_are_distributions_with_the_documented_means():
    means = {"none": 0.0, "low": 0.1, "medium": 0.2, "high": 0.5}
    for level in LEVELS:
        p = np.array(DRIFT[level])
        assert p.min() >= 0 and p.sum() == pytest.approx(1.0, abs=1e-15)
        assert p @ [0, 1, 2] == pytest.approx(means[level], abs=1e-15)
    assert DRIFT["high"] == (0.6, 0.3, 0.1)


def test_directions_point_downwind_with_row_0_at_the_top():
    assert DIRECTIONS == {"E": (0, 1), "S": (1, 0), "W": (0, -1), "N": (-1, 0)}


@pytest.mark.parametrize("level", LEVELS)
@pytest.mark.parametrize("direction", list(DIRECTIONS))
def test_uniform_field(level, direction):
    field = WindField.uniform((3, 4), level, direction)
    assert field.shape == (3, 4)
    probs = field.drift_probabilities()
    assert probs.shape == (3, 4, 3)
    np.testing.assert_array_equal(probs, np.broadcast_to(DRIFT[level], (3, 4, 3)))
    np.testing.assert_array_equal(field.drift_vectors(), np.broadcast_to(DIRECTIONS[direction], (3, 4, 2)))
    np.testing.assert_array_equal(field.level_grid(), LEVELS.index(level))
    assert field.strongest() == level


def test_random_field_is_seeded_and_deterministic():
    a = WindField.random((20, 30), "mixed", seed=5, n_zones=6)
    b = WindField.random((20, 30), "mixed", seed=5, n_zones=6)
    np.testing.assert_array_equal(a.zones, b.zones)
    assert a.levels == b.levels and a.directions == b.directions
    c = WindField.random((20, 30), "mixed", seed=6, n_zones=6)
    assert not np.array_equal(a.zones, c.zones)
    assert set(np.unique(a.zones)) <= set(range(6))


def test_random_field_gives_each_cell_its_zones_drift_distribution():
    field = WindField.random((15, 15), "mixed", seed=3, n_zones=5)
    p = field.drift_probabilities()
    for (r, c), zone in np.ndenumerate(field.zones):
        assert tuple(p[r, c]) == DRIFT[field.levels[zone]], (r, c)  # exactly the table's row
    assert len(set(field.levels)) > 1  # mixed: the zones really differ


def test_mixed_levels_come_from_low_medium_high():
    seen = set()
    for seed in range(50):
        field = WindField.random((10, 10), "mixed", seed=seed, n_zones=4)
        assert set(field.levels) <= {"low", "medium", "high"}
        seen |= set(field.levels)
    assert seen == {"low", "medium", "high"}


def test_random_field_with_a_fixed_level_and_direction():
    field = WindField.random((10, 12), "medium", seed=1, n_zones=3, direction="S")
    assert field.levels == ("medium",) * 3 and field.directions == ("S",) * 3
    np.testing.assert_array_equal(field.drift_vectors(), np.broadcast_to((1, 0), (10, 12, 2)))
    # with direction=None every zone draws its own; over many seeds all four appear
    dirs = set()
    for seed in range(20):
        dirs |= set(WindField.random((10, 12), "low", seed=seed, n_zones=4).directions)
    assert dirs == set("ESWN")


def test_one_zone_random_field_is_uniform():
    field = WindField.random((8, 8), "high", seed=0, n_zones=1, direction="W")
    np.testing.assert_array_equal(field.zones, 0)
    np.testing.assert_array_equal(field.drift_probabilities(), np.broadcast_to(DRIFT["high"], (8, 8, 3)))


def test_zone_levels_and_strongest():
    zones = np.array([[0, 0, 1], [2, 2, 1]])
    field = WindField(zones, ("low", "high", "medium"), ("E", "N", "W"))
    np.testing.assert_array_equal(field.level_grid(), [[1, 1, 3], [2, 2, 3]])
    np.testing.assert_array_equal(field.drift_vectors()[1, 0], (0, -1))
    np.testing.assert_array_equal(field.drift_probabilities()[0, 2], DRIFT["high"])
    assert field.strongest() == "high"


def test_unknown_level_or_direction_raise():
    with pytest.raises(ValueError, match="unknown wind level 'gale'; choose one of none, low, medium, high"):
        WindField.uniform((3, 3), "gale")
    with pytest.raises(ValueError, match="unknown wind level 'mixed'"):
        WindField.uniform((3, 3), "mixed")  # one zone has one level
    with pytest.raises(ValueError, match="unknown wind level 'gale'"):
        WindField.random((3, 3), "gale")
    with pytest.raises(ValueError, match="unknown wind direction 'NE'; choose one of E, S, W, N"):
        WindField.uniform((3, 3), "low", "NE")
    with pytest.raises(ValueError, match="unknown wind direction 'up'"):
        WindField.random((3, 3), "low", direction="up")
    with pytest.raises(ValueError, match="n_zones must be at least 1"):
        WindField.random((3, 3), "low", n_zones=0)


def test_bad_zone_tables_raise():
    with pytest.raises(ValueError, match="2 levels but 1 directions"):
        WindField(np.zeros((2, 2)), ("low", "high"), ("E",))
    with pytest.raises(ValueError, match=r"zone indices must lie in 0\.\.1"):
        WindField(np.array([[0, 2]]), ("low", "high"), ("E", "S"))
    with pytest.raises(ValueError, match="2-D array"):
        WindField(np.zeros(3), ("low",), ("E",))


# -- bad input (cases found in review) --------------------------------------------------
def test_zone_indices_must_be_whole():
    with pytest.raises(ValueError, match="whole zone indices"):
        WindField(np.array([[0.9, 1.7]]), ("low", "low"), ("E", "E"))
