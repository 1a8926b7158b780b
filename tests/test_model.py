"""PortModel: the scalar simulator and the vectorized tables are the same dynamics."""

import numpy as np
import pytest

from portdock import PortMap, PortModel, Rewards, world
from portdock.world.model import COLLIDED, DOCKED, MOVED
from portdock.world.wind import DRIFT, WindField


def _u_for(cdf, k):
    """A uniform draw that selects drift ``k``: the middle of ``[cdf[k-1], cdf[k])``."""
    lo = 0.0 if k == 0 else cdf[k - 1]
    return 0.5 * (lo + cdf[k])


def _models():
    """Small ports under every kind of wind, as ``pytest.param``s."""
    small = world.generate(4, 20, 28)
    other = world.generate(9, 20, 28)
    rock = PortMap.from_ascii("S..#.\n....G\n.....")
    return [
        pytest.param(PortModel(small, WindField.random(small.shape, "medium", seed=0), 2, Rewards()),
                     id="generated-medium"),
        pytest.param(PortModel(small, WindField.random(small.shape, "high", seed=2, n_zones=6), 3, Rewards()),
                     id="generated-high"),
        pytest.param(PortModel(other, WindField.random(other.shape, "mixed", seed=1, n_zones=8), 4, Rewards()),
                     id="generated-mixed-zones"),
        pytest.param(PortModel(rock, WindField.uniform(rock.shape, "high", "E"), 1,
                               Rewards(goal=5.0, step=-0.3, collision=-4.0, layer_penalty=1.0)),
                     id="rock-high-east"),
    ]


@pytest.mark.parametrize("model", _models())
def test_simulate_agrees_with_the_tables(model):
    land = model.port_map.land
    checked, drift_events = 0, set()
    for s in range(model.n_states):
        cell = model.cell(s)
        if land[cell]:
            continue
        for a in range(4):
            for k in range(3):
                if model.prob[s, a, k] == 0:
                    continue
                for u in {_u_for(model.cdf[s, a], k), 0.0 if k == 0 else model.cdf[s, a, k - 1]}:
                    nxt, reward, terminal, event = model.simulate(cell, a, u)
                    assert nxt == model.cell(model.next_state[s, a, k]), (cell, a, k)
                    assert reward == model.reward[s, a, k], (cell, a, k)
                    assert terminal == model.terminal[s, a, k], (cell, a, k)
                    assert event == model.event[s, a, k], (cell, a, k)
                checked += 1
                if k > 0:
                    drift_events.add(int(event))
    assert checked > 4 * (~land).sum()  # drifts of 1 and 2 cells were checked too
    assert drift_events == {MOVED, DOCKED, COLLIDED}  # the wind docks and wrecks vessels too


@pytest.mark.parametrize("model", _models())
def test_table_probabilities_are_distributions(model):
    np.testing.assert_allclose(model.prob.sum(axis=-1), 1.0, rtol=0, atol=1e-12)
    assert model.prob.min() >= 0
    np.testing.assert_allclose(model.cdf[..., -1], 1.0, rtol=0, atol=1e-12)
    # a terminal outcome is a collision or a docking, and the reward says which
    rw = model.rewards
    water = ~model.port_map.land.ravel()
    ev, rew = model.event[water], model.reward[water]
    np.testing.assert_array_equal(model.terminal[water], ev != MOVED)
    np.testing.assert_allclose(rew[ev == COLLIDED], rw.step + rw.collision)
    np.testing.assert_allclose(rew[ev == DOCKED], rw.step + rw.goal)


def test_hand_built_drift_into_land_and_onto_the_berth():
    #   S..#.      row 0: a rock at (0, 3)
    #   ....G      row 1: the berth at (1, 4)
    #   .....
    pm = PortMap.from_ascii("S..#.\n....G\n.....")
    m = PortModel(pm, WindField.uniform(pm.shape, "high", "E"), 0, Rewards())
    s = m.state
    # (0, 1) right -> (0, 2); drifting 1 or 2 cells east hits the rock: stay on (0, 2)
    sa = (s((0, 1)), 3)
    np.testing.assert_array_equal(m.prob[sa], DRIFT["high"])
    np.testing.assert_array_equal(m.next_state[sa], [s((0, 2))] * 3)
    np.testing.assert_array_equal(m.event[sa], [MOVED, COLLIDED, COLLIDED])
    np.testing.assert_allclose(m.reward[sa], [-0.1, -10.1, -10.1])
    assert m.expected_reward()[sa] == pytest.approx(0.6 * -0.1 + 0.4 * -10.1, abs=1e-12)
    # (1, 2) right -> (1, 3); one cell of drift docks, and a second cell is not taken
    sa = (s((1, 2)), 3)
    np.testing.assert_array_equal(m.next_state[sa], [s((1, 3)), s((1, 4)), s((1, 4))])
    np.testing.assert_array_equal(m.event[sa], [MOVED, DOCKED, DOCKED])
    np.testing.assert_allclose(m.reward[sa], [-0.1, 9.9, 9.9])
    # (0, 4) down onto the berth: a moored vessel does not drift
    sa = (s((0, 4)), 1)
    np.testing.assert_array_equal(m.prob[sa], [1.0, 0.0, 0.0])
    assert m.event[sa][0] == DOCKED and m.reward[sa][0] == pytest.approx(9.9)
    # (2, 2) right -> (2, 3); drift east stops at the chart's edge after one cell
    sa = (s((2, 2)), 3)
    np.testing.assert_array_equal(m.next_state[sa], [s((2, 3)), s((2, 4)), s((2, 4))])
    np.testing.assert_array_equal(m.event[sa], [MOVED, MOVED, MOVED])
    # (2, 3) up -> (1, 3); one cell of drift east docks
    sa = (s((2, 3)), 0)
    np.testing.assert_array_equal(m.next_state[sa], [s((1, 3)), s((1, 4)), s((1, 4))])
    assert m.event[sa][1] == DOCKED
    # land cells are absorbing dummies with no reward
    rock = s((0, 3))
    np.testing.assert_array_equal(m.next_state[rock], rock)
    np.testing.assert_array_equal(m.reward[rock], 0.0)
    assert m.terminal[rock].all()


def test_drift_is_drawn_in_the_zone_the_move_ends_in():
    pm = PortMap.from_ascii("S...\n...G")
    zones = np.array([[0, 0, 1, 1], [0, 0, 1, 1]])
    wind = WindField(zones, ("low", "high"), ("S", "N"))
    m = PortModel(pm, wind, 0, Rewards())
    sa = (m.state((1, 1)), 3)  # from the low zone into the high zone at (1, 2)
    np.testing.assert_array_equal(m.prob[sa], DRIFT["high"])
    np.testing.assert_array_equal(m.next_state[sa], [m.state((1, 2)), m.state((0, 2)), m.state((0, 2))])
    sa = (m.state((0, 2)), 2)  # from the high zone into the low zone at (0, 1): drift south
    np.testing.assert_array_equal(m.prob[sa], DRIFT["low"])
    np.testing.assert_array_equal(m.next_state[sa][:2], [m.state((0, 1)), m.state((1, 1))])
    assert m.simulate((0, 2), 2, 0.95) == ((1, 1), -0.1, False, MOVED)
    assert m.simulate((0, 2), 2, 0.85) == ((0, 1), -0.1, False, MOVED)


def test_drift_steps_counts_two_cells_not_a_bool_or():
    # bug class: (u >= cdf[0]) + (u >= cdf[1]) on numpy bools is a logical OR, so a
    # two-cell drift silently became one cell (fixed in dcf053c)
    pm = PortMap.from_ascii("S..\n..G")
    m = PortModel(pm, WindField.uniform(pm.shape, "high"), 0, Rewards())
    cdf = m.drift_cdf[0, 0]
    assert [m.drift_steps((0, 0), u) for u in (0.0, np.nextafter(cdf[0], 0), cdf[0], 0.85, cdf[1], 0.999)] == [
        0, 0, 1, 1, 2, 2
    ]


def test_penalty_table_and_state_numbering():
    pm = PortMap.from_ascii("S....\n..#..\n....G")
    m = PortModel(pm, WindField.uniform(pm.shape, "none"), 2, Rewards(layer_penalty=0.5))
    assert m.state((2, 3)) == 13 and m.cell(13) == (2, 3)
    np.testing.assert_array_equal(m.start_states(), [0])
    expected = np.array(
        [
            [0.25, 0.5, 0.5, 0.5, 0.25],
            [0.25, 0.5, 0.0, 0.5, 0.25],
            [0.25, 0.5, 0.5, 0.5, 0.0],  # the berth has no penalty
        ]
    )
    np.testing.assert_allclose(m.penalty, expected)
    with pytest.raises(ValueError, match=r"wind field of shape \(2, 2\) does not cover a \(3, 5\) map"):
        PortModel(pm, WindField.uniform((2, 2), "none"), 0, Rewards())
