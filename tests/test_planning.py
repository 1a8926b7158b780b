"""Planners and exact solvers against hand-solved and independently computed answers."""

import gymnasium as gym
import numpy as np
import pytest

import portdock
from conftest import SMALL_PORT, bfs_distances, make_env
from portdock import NoWaterRouteError, PortDockingEnv, PortMap, PortMapError, world
from portdock.world.model import ACTION_NAMES
from portdock.exact.paths import astar, cost_map, dijkstra_costs, nominal_path, path_cost, rollout
from portdock.exact.values import (evaluate_policy, policy_statistics, policy_statistics_many, policy_values,
    q_value_iteration, uniform_policy, value_iteration)
from conftest import CORRIDOR_MAP as CORRIDOR
from portdock import exact

STEP, GOAL, COLLISION = -0.1, 10.0, -10.0


def _assert_valid_path(pm, path, start, goal):
    assert path[0] == tuple(start) and path[-1] == tuple(goal)
    for (r0, c0), (r1, c1) in zip(path, path[1:]):
        assert abs(r0 - r1) + abs(c0 - c1) == 1, "consecutive cells must be 4-neighbours"
    assert not any(pm.land[c] for c in path), "the path crosses land"


# -- shortest paths ------------------------------------------------------------------
def test_astar_length_equals_bfs_distance_on_100_generated_maps():
    for seed in range(100):
        pm = world.generate(seed, 20, 28) if seed % 2 else world.generate(seed)
        dist = bfs_distances(pm.land, pm.goal)
        for start in pm.starts:
            path = astar(pm, start)
            _assert_valid_path(pm, path, start, pm.goal)
            assert len(path) - 1 == dist[start], (seed, start)


def test_astar_cost_equals_dijkstra_with_expansion_on_50_generated_maps():
    for seed in range(50):
        pm = world.generate(1000 + seed, 20, 28)
        depth = 1 + seed % 3
        cost = cost_map(pm, depth)
        for start in pm.starts:
            path = astar(pm, start, expansion_depth=depth)
            _assert_valid_path(pm, path, start, pm.goal)
            reference = dijkstra_costs(pm, start, cost)[pm.goal]
            assert path_cost(path, cost) == pytest.approx(reference, rel=1e-12)
            # the expansion never shortens the route
            assert len(path) - 1 >= bfs_distances(pm.land, pm.goal)[start]


def test_astar_detours_around_the_expansion_when_it_pays():
    pm = PortMap.from_ascii(
        """
        S.........G
        .#########.
        ...........
        ...........
        """
    )
    # layer 1 (rows 0-2) costs 1 + 2 = 3 per cell, row 3 and the berth 1
    cost = cost_map(pm, 1, layer_penalty=2.0)
    np.testing.assert_allclose(cost[0], [3] * 10 + [1])
    np.testing.assert_allclose(cost[3], 1.0)
    assert np.isinf(cost[1, 1:10]).all()
    # hugging the pier: 10 steps, 9 layer cells and the berth: 9 * 3 + 1 = 28
    short = astar(pm)
    assert len(short) - 1 == 10 and path_cost(short, cost) == 28
    # round by row 3: down 2 layer cells, 11 clear ones, up 2 layer cells, the berth:
    # 6 + 11 + 6 + 1 = 24, in 16 steps
    detour = astar(pm, cost=cost)
    _assert_valid_path(pm, detour, (0, 0), (0, 10))
    assert path_cost(detour, cost) == 24 and len(detour) - 1 == 16
    assert astar(pm, expansion_depth=1, layer_penalty=2.0) == detour
    assert dijkstra_costs(pm, cost=cost)[pm.goal] == 24


def test_dijkstra_costs_on_a_bare_map_is_bfs():
    pm = PortMap.from_ascii(SMALL_PORT)
    np.testing.assert_array_equal(dijkstra_costs(pm), bfs_distances(pm.land, pm.starts[0]))


def test_astar_errors():
    pm = PortMap.from_ascii("S.#.\n..#.\n..##\n...G")
    with pytest.raises(NoWaterRouteError, match=r"no water route from \(0, 3\) to \(3, 3\)"):
        astar(pm, start=(0, 3))
    with pytest.raises(PortMapError, match="on land"):
        astar(pm, start=(0, 2))
    with pytest.raises(ValueError, match=r"cost has shape \(2, 2\), the map \(4, 4\)"):
        astar(pm, cost=np.ones((2, 2)))
    with pytest.raises(ValueError, match="non-negative"):
        astar(pm, cost=-np.ones((4, 4)))


# -- value iteration on a hand-solved corridor ---------------------------------------
def _corridor_value(k, gamma=0.9):
    """Optimal value of the cell k steps from the berth: k - 1 plain steps, then a docking
    step worth step + goal, all discounted: sum_{i<k-1} g^i step + g^(k-1) (step + goal)."""
    return sum(gamma**i * STEP for i in range(k - 1)) + gamma ** (k - 1) * (STEP + GOAL)


def test_value_iteration_on_the_corridor(corridor):
    env = make_env(corridor)  # no wind, expansion_depth=0
    values, policy = value_iteration(env, gamma=0.9)
    assert values.shape == (6,) and policy.shape == (6,)
    for col in range(5):
        k = 5 - col
        assert values[col] == pytest.approx(_corridor_value(k), abs=1e-9), col
    # the numbers themselves, cols 0..4
    np.testing.assert_allclose(values[:5], [6.15149, 6.9461, 7.829, 8.81, 9.9],
                               atol=1e-9)
    np.testing.assert_array_equal(policy[:5], 3)  # right, towards the berth
    q = q_value_iteration(env, gamma=0.9)
    # at col 0 'left' bumps the edge and stays: step + gamma V(col 0)
    assert q[0, 2] == pytest.approx(STEP + 0.9 * values[0], abs=1e-9)


def test_value_iteration_undiscounted_corridor(corridor):
    values, policy = value_iteration(make_env(corridor), gamma=1.0)
    for col in range(5):
        assert values[col] == pytest.approx((5 - col - 1) * STEP + STEP + GOAL, abs=1e-9)
    np.testing.assert_array_equal(policy[:5], 3)


def test_value_iteration_with_wind_prefers_the_safe_side():
    # a channel between two walls, wind blowing south: the optimal route sails the
    # north side of the channel, away from the south wall it could be blown onto
    pm = PortMap.from_ascii(
        """
        #########
        S.......G
        .........
        #########
        """
    )
    env = PortDockingEnv(pm, wind=portdock.WindField.uniform(pm.shape, "high", "S"), expansion_depth=0)
    values, _ = value_iteration(env, gamma=0.95)
    v = values.reshape(pm.shape)
    assert (v[1, :8] > v[2, :8]).all()
    # in the south lane every move risks the wall: drift >= 1 cell (p = 0.4) hits it
    q = q_value_iteration(env, gamma=0.95).reshape(4, 9, 4)
    assert q[2, 3, 3] == pytest.approx(0.6 * (STEP + 0.95 * v[2, 4]) + 0.4 * (STEP + COLLISION), abs=1e-9)


# -- exact policy evaluation ---------------------------------------------------------
def test_evaluate_optimal_policy_equals_value_iteration_windy():
    pm = world.generate(2, 20, 28)
    env = PortDockingEnv(pm, wind="mixed", wind_seed=3)
    values, policy = value_iteration(env, gamma=0.9)
    starts = env.model.start_states()
    np.testing.assert_allclose(evaluate_policy(env, policy, gamma=0.9, horizon=400), values[starts],
                               rtol=0, atol=1e-6)
    np.testing.assert_allclose(policy_values(env, policy, gamma=0.9, horizon=400), values, rtol=0, atol=1e-6)


def test_evaluate_always_right_on_the_corridor_undiscounted(corridor):
    env = make_env(corridor)
    right = np.full(6, 3)
    k = 5  # steps from S to G
    assert evaluate_policy(env, right, gamma=1.0)[0] == pytest.approx((k - 1) * STEP + (GOAL + STEP), abs=1e-12)
    assert evaluate_policy(env, right, horizon=k)[0] == pytest.approx(9.5, abs=1e-12)
    assert evaluate_policy(env, right, horizon=k - 1)[0] == pytest.approx((k - 1) * STEP, abs=1e-12)
    stats = policy_statistics(env, right, horizon=50)
    assert stats.success[0] == 1.0 and stats.collision[0] == 0.0 and stats.steps[0] == k


@pytest.mark.parametrize("horizon", [1, 7, 50])
def test_policy_that_never_docks_earns_horizon_steps(corridor, horizon):
    env = make_env(corridor)
    left = np.full(6, 2)  # bumps the west edge forever
    assert evaluate_policy(env, left, gamma=1.0, horizon=horizon)[0] == pytest.approx(horizon * STEP, abs=1e-12)
    stats = policy_statistics(env, left, horizon=horizon)
    assert stats.success[0] == 0.0 and stats.collision[0] == 0.0 and stats.steps[0] == horizon


def test_horizon_is_read_from_the_time_limit(corridor):
    env = gym.make(portdock.ENV_ID, port_map=corridor, wind="none", expansion_depth=0, max_episode_steps=3)
    left = np.full(6, 2)
    assert evaluate_policy(env, left)[0] == pytest.approx(3 * STEP, abs=1e-12)
    assert evaluate_policy(env.unwrapped, left)[0] == pytest.approx(400 * STEP, abs=1e-9)


def test_uniform_policy_exact_return_matches_monte_carlo():
    pm = PortMap.from_ascii(SMALL_PORT)
    horizon, n = 30, 6000
    env = PortDockingEnv(pm, wind="medium", wind_seed=1)
    stats = policy_statistics(env, uniform_policy(env), gamma=1.0, horizon=horizon)
    rng = np.random.default_rng(42)
    env.reset(seed=42)
    for i, start in enumerate(pm.starts):
        returns, docked = np.zeros(n), np.zeros(n)
        for e in range(n):
            env.reset(options={"start": i})
            for _ in range(horizon):
                _, r, terminated, _, info = env.step(int(rng.integers(4)))
                returns[e] += r
                if terminated:
                    docked[e] = info["event"] == "docked"
                    break
        se = returns.std(ddof=1) / np.sqrt(n)
        assert abs(returns.mean() - stats.returns[i]) < 4 * se, (start, returns.mean(), stats.returns[i], se)
        se_p = np.sqrt(stats.success[i] * (1 - stats.success[i]) / n)
        assert abs(docked.mean() - stats.success[i]) < 4 * se_p + 1e-12
    assert (stats.success > 0.01).all()  # the random walk docks sometimes: a real check


def test_policy_statistics_on_a_corridor_between_quays_by_hand():
    # S . . . G between two quays, high wind blowing south, always sail east. Each of the
    # first three moves ends in water and is then pushed 1 or 2 cells south (into the quay,
    # a collision) with probability 0.3 + 0.1; the fourth move docks before any drift. So
    # P(dock) = 0.6^3, E[steps] = 1(.4) + 2(.6)(.4) + 3(.6^2)(.4) + 4(.6^3), and every step
    # costs 0.1, docking earns 10 and a collision costs 10.
    env = PortDockingEnv(PortMap.from_ascii("#####\nS...G\n#####"), wind="high", wind_direction="S",
                         expansion_depth=0)
    east = np.full(env.model.n_states, ACTION_NAMES.index("right"))
    stats = policy_statistics(env, east)
    p_dock = 0.6 ** 3
    steps = 0.4 + 2 * 0.6 * 0.4 + 3 * 0.36 * 0.4 + 4 * p_dock
    np.testing.assert_allclose(stats.success, [p_dock], atol=1e-12)
    np.testing.assert_allclose(stats.collision, [1 - p_dock], atol=1e-12)
    np.testing.assert_allclose(stats.steps, [steps], atol=1e-12)
    np.testing.assert_allclose(stats.returns, [-0.1 * steps + 10 * p_dock - 10 * (1 - p_dock)], atol=1e-12)
    np.testing.assert_allclose(evaluate_policy(env, east), stats.returns, atol=1e-12)


def test_policy_statistics_probabilities_are_consistent():
    pm = world.generate(8, 20, 28)
    env = PortDockingEnv(pm, wind="high", wind_seed=5)
    for policy in (uniform_policy(env), value_iteration(env, gamma=0.95)[1]):
        stats = policy_statistics(env, policy, horizon=200)
        assert ((stats.success >= 0) & (stats.collision >= 0)).all()
        assert (stats.success + stats.collision <= 1 + 1e-12).all()
        assert ((stats.steps >= 1) & (stats.steps <= 200)).all()


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_optimal_policy_on_a_windless_map_docks_by_the_shortest_route(seed):
    pm = world.generate(seed, 20, 28)
    env = make_env(pm)
    _, policy = value_iteration(env, gamma=0.99)
    stats = policy_statistics(env, policy)
    dist = bfs_distances(pm.land, pm.goal)
    expected_steps = np.array([dist[s] for s in pm.starts])
    np.testing.assert_allclose(stats.success, 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(stats.collision, 0.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(stats.steps, expected_steps, rtol=0, atol=1e-9)
    np.testing.assert_allclose(stats.returns, (expected_steps - 1) * STEP + STEP + GOAL, atol=1e-9)
    # with no wind, the sailed path is the nominal one and as long as A*'s
    for start in pm.starts:
        cells, total, event = rollout(env, policy, start=start, seed=0)
        assert event == "docked" and cells == nominal_path(env, policy, start=start)
        assert len(cells) == len(astar(pm, start))
        assert total == pytest.approx((len(cells) - 2) * STEP + STEP + GOAL, abs=1e-9)


def test_nominal_path_stops_when_the_policy_loops(corridor):
    env = make_env(corridor)
    assert nominal_path(env, np.full(6, 2)) == [(0, 0), (0, 0)]
    assert nominal_path(env, np.full(6, 3), start=(0, 2)) == [(0, 2), (0, 3), (0, 4), (0, 5)]


# -- bad input -----------------------------------------------------------------------
S_SMALL = 48  # states of SMALL_PORT (6 x 8)


@pytest.mark.parametrize(
    "policy",
    [
        pytest.param(np.zeros(S_SMALL + 1, dtype=int), id="wrong-shape"),
        pytest.param(np.full(S_SMALL, 7), id="action-7"),
        pytest.param(np.full(S_SMALL, -1), id="negative-action"),
        pytest.param(np.zeros(S_SMALL), id="float-actions"),
        pytest.param(np.full((S_SMALL, 4), 0.2), id="not-summing-to-1"),
        pytest.param(np.tile([1.5, -0.5, 0.0, 0.0], (S_SMALL, 1)), id="negative-probability"),
        pytest.param(np.full((S_SMALL, 3), 1 / 3), id="three-actions"),
    ],
)
def test_bad_policies_raise(small_port, policy):
    env = make_env(small_port)
    assert env.model.n_states == S_SMALL
    with pytest.raises(ValueError, match="policy"):
        evaluate_policy(env, policy)
    with pytest.raises(ValueError, match="policy"):
        policy_statistics(env, policy)


def test_map_shaped_policies_mean_the_same(small_port):
    env = make_env(small_port, wind="low")
    acts = np.random.default_rng(0).integers(0, 4, S_SMALL)
    np.testing.assert_allclose(evaluate_policy(env, acts.reshape(6, 8)), evaluate_policy(env, acts))
    np.testing.assert_allclose(evaluate_policy(env, np.eye(4)[acts].reshape(6, 8, 4)),
                               evaluate_policy(env, acts))


@pytest.mark.parametrize("gamma", [-0.1, 1.01, 2.0])
def test_gamma_out_of_range_raises(small_port, gamma):
    env = make_env(small_port)
    with pytest.raises(ValueError, match=r"gamma must be in \[0, 1\]"):
        evaluate_policy(env, uniform_policy(env), gamma=gamma)
    with pytest.raises(ValueError, match=r"gamma must be in \[0, 1\]"):
        value_iteration(env, gamma=gamma)


def test_bad_horizon_and_env_raise(small_port):
    env = make_env(small_port)
    for horizon in (0, 2.5, -3):
        with pytest.raises(ValueError, match="horizon must be a positive whole number"):
            evaluate_policy(env, uniform_policy(env), horizon=horizon)
    with pytest.raises(TypeError, match="expected a PortDockingEnv or PortModel"):
        uniform_policy(small_port)
    with pytest.raises(ValueError, match="deterministic policy"):
        nominal_path(env, uniform_policy(env))


@pytest.mark.parametrize("group_states", [1, 1200, 10**6])  # 560 states each: one by one, in pairs, all four
def test_many_policies_evaluated_together_equal_each_alone_to_the_bit(group_states, monkeypatch):
    monkeypatch.setattr(portdock.exact, "GROUP_STATES", group_states)
    pm = world.generate(8, 20, 28)
    env = PortDockingEnv(pm, wind="high", wind_seed=5)
    rng = np.random.default_rng(0)
    # policies that converge after very different numbers of backups: the optimum, a
    # random deterministic one (which loops until the time limit) and the uniform one
    policies = [value_iteration(env, gamma=0.95)[1], rng.integers(0, 4, env.model.n_states),
                uniform_policy(env), value_iteration(env, gamma=0.99)[1]]
    together = policy_statistics_many(env, policies, horizon=200)
    for policy, stats in zip(policies, together):
        alone = policy_statistics(env, policy, horizon=200)
        for a, b in zip(alone, stats):
            np.testing.assert_array_equal(a, b)
    from portdock.exact.evaluation import Scorer

    scorer = Scorer(env)
    deterministic = [policies[0], policies[1], policies[3]]
    assert [s.score.tolist() for s in scorer.many(np.stack(deterministic))] == \
        [scorer(p).score.tolist() for p in deterministic]


# -- bad input (cases found in review) --------------------------------------------------
def test_dijkstra_source_is_validated():
    with pytest.raises(ValueError, match="off the grid"):
        exact.dijkstra_costs(CORRIDOR, source=(9, 9))


def test_paths_need_a_deterministic_policy_and_take_a_start_index():
    env = PortDockingEnv(CORRIDOR, wind="none", expansion_depth=0)
    with pytest.raises(ValueError, match="deterministic policy"):
        exact.rollout(env, exact.uniform_policy(env), seed=0)  # (S, 4) probabilities
    east = np.full(env.model.n_states, 3)
    assert exact.nominal_path(env, east, start=0) == exact.nominal_path(env, east, start=CORRIDOR.starts[0])
    assert exact.nominal_path(env, east.reshape(CORRIDOR.shape)) == exact.nominal_path(env, east)
    with pytest.raises(ValueError, match="max_steps must be a positive"):
        exact.nominal_path(env, east, max_steps=0)
    with pytest.raises(ValueError, match=r"actions must be 0..3"):
        exact.nominal_path(env, np.full(env.model.n_states, 4))
