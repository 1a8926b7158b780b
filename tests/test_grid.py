"""portdock.route.grid: the grid path of a policy, without the cells a bump repeats."""

import numpy as np

from portdock import PortMap
from portdock.world.model import ACTION_NAMES
from portdock.route import drop_repeats, grid_path

from conftest import make_env

RIGHT, UP = ACTION_NAMES.index("right"), ACTION_NAMES.index("up")


def test_drop_repeats_keeps_every_move_and_drops_only_repeats():
    assert drop_repeats([(0, 0), (0, 0), (0, 1), (0, 1), (0, 1), (1, 1), (0, 1)]) == [(0, 0), (0, 1), (1, 1), (0, 1)]
    assert drop_repeats([(2, 3)]) == [(2, 3)]
    assert drop_repeats(np.array([[1, 1], [1, 1]])) == [(1, 1)]  # arrays of cells too, as int tuples


def test_grid_path_on_a_corridor_sails_to_the_berth():
    corridor = PortMap.from_ascii("S....G", name="corridor")
    env = make_env(corridor)
    east = np.full(env.model.n_states, RIGHT)
    assert grid_path(env, east) == [(0, c) for c in range(6)]


def test_a_bump_against_the_edge_is_not_a_move():
    corridor = PortMap.from_ascii("S....G", name="corridor")
    env = make_env(corridor)
    north = np.full(env.model.n_states, UP)  # row 0: up is off the chart, the vessel stays
    from portdock import exact

    assert exact.nominal_path(env, north) == [(0, 0), (0, 0)]  # the nominal path repeats the cell
    assert grid_path(env, north) == [(0, 0)]
