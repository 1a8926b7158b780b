"""Voyages and exact re-plans (portdock.voyages), and their drawing (portdock.plotting.voyages), on known answers."""

from collections import deque

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from portdock import plotting, world, voyages  # noqa: E402
from portdock.exact.values import policy_statistics  # noqa: E402
from portdock.world.env import PortDockingEnv  # noqa: E402
from portdock.world.model import Rewards  # noqa: E402


def _water_distance(port_map, start):
    """Moves from ``start`` to the berth along 4-connected water (breadth-first search)."""
    seen, queue = {tuple(start): 0}, deque([tuple(start)])
    while queue:
        r, c = queue.popleft()
        if (r, c) == tuple(port_map.goal):
            return seen[r, c]
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            n = (r + dr, c + dc)
            if 0 <= n[0] < port_map.shape[0] and 0 <= n[1] < port_map.shape[1] and not port_map.land[n] \
                    and n not in seen:
                seen[n] = seen[r, c] + 1
                queue.append(n)
    raise AssertionError("the berth is unreachable")


def test_a_calm_plan_sails_the_shortest_water_path_and_always_docks():
    port = world.training_harbour()
    plan = voyages.exact_plan(port, "none")
    assert plan.outcome.success.tolist() == [1.0, 1.0] and plan.outcome.collision.tolist() == [0.0, 0.0]
    for start, path in zip(port.starts, plan.paths):
        assert path[0] == tuple(start) and path[-1] == tuple(port.goal)
        assert len(path) - 1 == _water_distance(port, start)  # the step cost makes the optimum shortest
    trips = voyages.voyages(plan.policy, plan.env, port.starts[0], 3)
    assert all(event == "docked" and list(cells) == plan.paths[0] for cells, event in trips)  # no wind, no push


def test_voyages_are_reproducible_and_a_windless_policy_crashes_in_the_wind():
    port = world.training_harbour()
    calm = voyages.exact_plan(port, "none")
    windy = voyages.exact_plan(port, "high", "E", rewards=Rewards(collision=-50.0))
    sail = windy.env
    a = voyages.voyages(calm.policy, sail, port.starts[0], 20, seed=3)
    assert a == voyages.voyages(calm.policy, sail, port.starts[0], 20, seed=3)
    # the share of sampled crashes estimates the exact collision probability of the same policy
    # (about 0.44 from the first start in a high wind blowing east)
    calm_in_wind = policy_statistics(PortDockingEnv(port, wind="high", wind_direction="E"), calm.policy)
    assert 0.2 < calm_in_wind.collision[0] < 0.8
    many = voyages.voyages(calm.policy, sail, port.starts[0], 200, seed=0)
    p = calm_in_wind.collision[0]
    assert abs(voyages.collision_share(many) - p) <= 4 * np.sqrt(p * (1 - p) / 200) + 1e-9
    assert windy.outcome.collision.max() < 0.01  # the wind-aware optimum keeps clear
    with pytest.raises(ValueError, match="positive number"):
        voyages.voyages(calm.policy, sail, port.starts[0], 0)


def test_collision_share_and_the_drawing_count_the_crashes():
    trips = [([(0, 0), (0, 1)], "collided"), ([(0, 0), (1, 0), (2, 0)], "docked"), ([(0, 0)], "timeout"),
             ([(1, 1), (1, 2)], "collided")]
    assert voyages.collision_share(trips) == 0.5
    with pytest.raises(ValueError):
        voyages.collision_share([])
    fig, ax = plt.subplots()
    plotting.draw_voyages(ax, trips, "tab:blue")
    crosses = [line for line in ax.lines if line.get_marker() == "x"]
    assert len(ax.lines) == len(trips) + 2 and len(crosses) == 2
    assert sorted(tuple(c.get_xydata()[0]) for c in crosses) == [(1.0, 0.0), (2.0, 1.0)]  # (col, row) of the ends
    plt.close(fig)


def test_draw_plan_titles_the_exact_outcome():
    port = world.training_harbour()
    plan = voyages.exact_plan(port, "medium", "N", depth=2, rewards=Rewards(collision=-50.0))
    fig, ax = plt.subplots()
    plotting.draw_plan(ax, plan, reference=voyages.exact_plan(port, "none").paths)
    title = ax.get_title()
    assert "medium wind blowing N, depth 2" in title and f"P(dock) {plan.outcome.success.min():.3f}" in title
    plt.close(fig)


def test_draw_chart_draws_one_arrow_per_water_cell_of_the_sampling_grid():
    port = world.training_harbour()
    env = voyages.PortDockingEnv(port, wind="medium", wind_direction="N")
    fig, ax = plt.subplots()
    plotting.draw_chart(ax, env)
    (quiver,) = [c for c in ax.collections if isinstance(c, matplotlib.quiver.Quiver)]
    rr, cc = np.mgrid[2:port.shape[0]:5, 2:port.shape[1]:5]
    assert len(quiver.U) == int((~port.land[rr, cc]).sum())
    assert np.allclose(quiver.U, 0) and np.all(np.asarray(quiver.V) < 0)  # north: up the chart, row - 1
    plt.close(fig)


def test_optimal_voyage_counts_the_moves_of_a_hand_solved_corridor():
    from portdock import PortMap
    from portdock.voyages import optimal_voyage
    from portdock.world.env import PortDockingEnv

    # S at the west end, the berth three cells east, no wind: 3 moves either way
    env = PortDockingEnv(PortMap.from_ascii("S..G\n####"), wind="none")
    v = optimal_voyage(env)
    np.testing.assert_allclose(v.expected, [3.0])
    np.testing.assert_allclose(v.nominal, [3.0])
    assert v.text() == "3 moves from S1"
    # a wind blowing west pushes back: the expected voyage is longer than the nominal path
    windy = optimal_voyage(PortDockingEnv(PortMap.from_ascii("S....G\n......"), wind="high", wind_direction="W"))
    assert windy.nominal[0] == 5.0 and windy.expected[0] > 5.0
    import pytest
    with pytest.raises(ValueError, match="expected"):
        v.text("metres")
