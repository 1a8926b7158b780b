"""Tabular Q-learning: the update by hand, convergence to Q*, seeds, exploring starts, the config."""

import dataclasses

import numpy as np
import pytest

from conftest import make_env
from portdock import PortDockingEnv, PortMap, world, exact
from portdock.exact.evaluation import Scorer, greedy_policy
from portdock.learn.loop import HISTORY_KEYS
from portdock.learn.qlearner import train_q_learning
from portdock.learn.qlearning import QLearningConfig, td_update, steps_to_near_optimal
from portdock.learn.starts import exploring_start_states
from portdock.learn.schedules import ConstantSchedule, LinearSchedule

#: 4 x 5, no wind: a wall and a rock between the start and the berth.
WALLED = """
S....
.##..
...#.
.#..G
"""

#: off-policy, every pair: uniform actions from uniformly drawn starts
EXPLORE_ALL = dict(epsilon_start=1.0, epsilon_end=1.0, exploring_starts=True)


def _water_states(env):
    """States that a vessel can occupy and act from: water reaching the berth, not the berth."""
    return exploring_start_states(env.model)


# -- the update, by hand ---------------------------------------------------------------
def test_td_update_by_hand():
    q = np.zeros((3, 4))
    q[2] = [0.0, 2.0, 1.0, -1.0]  # max_a Q(2, a) = 2
    q[1, 0] = 1.0
    errors = td_update(
        q,
        states=np.array([0, 1]),
        actions=np.array([1, 0]),
        rewards=np.array([1.0, 5.0]),
        next_states=np.array([2, 2]),
        terminated=np.array([False, True]),
        alpha=0.5,
        gamma=0.5,
    )
    # y = 1 + 0.5 * 2 = 2, Q: 0 -> 1; terminated: y = 5 (no bootstrap), Q: 1 -> 3
    assert q[0, 1] == pytest.approx(1.0)
    assert q[1, 0] == pytest.approx(3.0)
    np.testing.assert_allclose(errors, [2.0, 4.0])
    assert q[2].tolist() == [0.0, 2.0, 1.0, -1.0] and q.sum() == pytest.approx(6.0)


def test_td_update_averages_duplicate_pairs_in_a_batch():
    # the same (s, a) twice with targets 1 and 3 moves once towards their mean 2
    q = np.zeros((2, 4))
    td_update(q, np.array([0, 0]), np.array([2, 2]), np.array([1.0, 3.0]), np.array([1, 1]),
              np.array([True, True]), alpha=0.5, gamma=0.9)
    assert q[0, 2] == pytest.approx(1.0)  # applied one after the other it would be 1.75
    # identical transitions (a deterministic env) give exactly the single-env update
    q1, qm = np.zeros((2, 4)), np.zeros((2, 4))
    td_update(q1, np.array([0]), np.array([3]), np.array([-0.1]), np.array([1]), np.array([False]), 0.5, 0.9)
    td_update(qm, np.zeros(5, int), np.full(5, 3), np.full(5, -0.1), np.ones(5, int), np.zeros(5, bool), 0.5, 0.9)
    np.testing.assert_array_equal(q1, qm)


def test_td_update_targets_use_the_table_before_the_batch():
    # (0,0) -> 1 and (1,0) -> terminal +10 in one batch: the first target reads Q(1, .)
    # as it was (0), not as the second update leaves it
    q = np.zeros((2, 4))
    td_update(q, np.array([0, 1]), np.array([0, 0]), np.array([0.0, 10.0]), np.array([1, 1]),
              np.array([False, True]), alpha=1.0, gamma=0.9)
    assert q[0, 0] == 0.0 and q[1, 0] == 10.0


def test_td_update_refuses_a_table_it_cannot_write_in_place():
    q = np.zeros((4, 3)).T  # (3, 4), not C-contiguous: reshape would copy
    with pytest.raises(ValueError, match="contiguous"):
        td_update(q, np.array([0]), np.array([0]), np.array([1.0]), np.array([1]), np.array([True]), 0.5, 0.9)


# -- convergence to Q* -----------------------------------------------------------------
def _corridor_q_star(gamma):
    """Q*(d, right) in the no-wind corridor, solved by hand: d cells from the berth."""
    v = {1: -0.1 + 10.0}  # the move onto the berth: step cost + berth reward, episode over
    for d in range(2, 6):
        v[d] = -0.1 + gamma * v[d - 1]
    return v


def test_truncation_bootstraps_a_time_limit_of_one_step_still_learns_the_corridor(corridor):
    # every episode is cut after one step; if truncation were (wrongly) treated as a
    # terminal, Q(s, right) would be -0.1 for every cell not next to the berth
    env = make_env(corridor)
    cfg = QLearningConfig(n_envs=8, total_steps=40_000, alpha=0.5, gamma=0.9, max_episode_steps=1,
                          eval_every=10**9, **EXPLORE_ALL)
    q, _ = train_q_learning(env, cfg, seed=0, progress=False)
    by_hand = _corridor_q_star(0.9)
    right = 3
    for col in range(5):  # states 0..4 of the 1 x 6 corridor, berth at 5
        assert q[col, right] == pytest.approx(by_hand[5 - col], abs=1e-6)
    np.testing.assert_allclose(q[:5], exact.q_value_iteration(env, 0.9)[:5], atol=1e-6)


def test_converges_to_value_iteration_on_a_walled_map():
    env = make_env(PortMap.from_ascii(WALLED))
    cfg = QLearningConfig(n_envs=16, total_steps=200_000, alpha=0.5, gamma=0.95, eval_every=10**9,
                          **EXPLORE_ALL)
    q, _ = train_q_learning(env, cfg, seed=1, progress=False)
    q_star = exact.q_value_iteration(env, 0.95)
    water = _water_states(env)
    np.testing.assert_allclose(q[water], q_star[water], atol=1e-6)
    # the greedy policy is optimal: its action attains V* in every water cell
    v_star = q_star.max(axis=1)
    greedy = greedy_policy(q)
    np.testing.assert_allclose(q_star[water, greedy[water]], v_star[water], atol=1e-9)


def test_epsilon_greedy_from_the_starts_finds_the_optimal_route():
    # on-policy exploration (no exploring starts, the default decaying epsilon)
    env = make_env(PortMap.from_ascii(WALLED))
    cfg = QLearningConfig(n_envs=8, total_steps=20_000, gamma=0.95, eval_every=5_000)
    q, hist = train_q_learning(env, cfg, seed=2, progress=False)
    scorer = Scorer(env)
    result = scorer(greedy_policy(q))
    # 7 steps by either route round the wall: 10 - 7 * 0.1
    np.testing.assert_allclose(result.returns, [9.3], atol=1e-9)
    assert result.near_optimal and hist["eval/near_optimal"][-1]


def test_windy_generated_port_reaches_near_optimal_in_a_short_run():
    port = world.generate(3, 20, 28)
    env = PortDockingEnv(port, wind="medium", wind_seed=3)  # expansion chosen from the wind: 3
    scorer = Scorer(env)
    cfg = QLearningConfig(n_envs=64, total_steps=600_000, eval_every=10_048,
                          epsilon_start=0.1, epsilon_end=0.1, stop_when_near_optimal=True)
    q, hist = train_q_learning(env, cfg, seed=0, progress=False, scorer=scorer)
    step = steps_to_near_optimal(hist)
    assert step is not None and step < 600_000
    assert hist["eval/step"][-1] == step  # stopped where the run counts: 3 near-optimal evaluations in a row
    assert all(hist["eval/near_optimal"][-3:])
    result = scorer(greedy_policy(q))
    assert result.near_optimal
    assert np.all(result.score >= 0.98) and np.all(result.success >= 0.99)
    assert np.all(result.returns >= scorer.g_star - 0.02 * (scorer.g_star - scorer.g_rand))


# -- exploring starts --------------------------------------------------------------------
def test_exploring_start_states_are_water_reaching_the_berth():
    # a pond at (0, 4) is water cut off from the berth; it must never be a start
    port = PortMap.from_ascii("S..#.\n...##\n....G")
    pool = exploring_start_states(make_env(port).model)
    w = port.shape[1]
    expected = {r * w + c for r in range(3) for c in range(5)
                if not port.land[r, c] and (r, c) not in {(0, 4), port.goal}}
    assert set(pool.tolist()) == expected


def test_exploring_starts_visit_the_whole_port_the_map_starts_do_not(corridor):
    env = make_env(corridor)
    base = QLearningConfig(n_envs=4, total_steps=400, max_episode_steps=1, q_init=123.0,
                           epsilon_start=1.0, epsilon_end=1.0, eval_every=10**9)
    q_starts, _ = train_q_learning(env, base, seed=0, progress=False)
    q_expl, _ = train_q_learning(env, dataclasses.replace(base, exploring_starts=True), seed=0, progress=False)
    updated = lambda q: set(np.flatnonzero((q != 123.0).any(axis=1)).tolist())
    assert updated(q_starts) == {0}  # one-step episodes from the only start
    assert updated(q_expl) == {0, 1, 2, 3, 4}  # every water cell but the berth (5)


# -- bookkeeping -------------------------------------------------------------------------
def test_same_seed_gives_the_same_history_and_another_seed_does_not(small_port):
    env = PortDockingEnv(small_port, wind="high", wind_seed=1)
    cfg = QLearningConfig(n_envs=5, total_steps=3_000, eval_every=500, max_episode_steps=50,
                          exploring_starts=True)
    runs = [train_q_learning(env, cfg, seed=s, progress=False) for s in (7, 7, 8)]
    (qa, ha), (qb, hb), (qc, hc) = runs
    np.testing.assert_array_equal(qa, qb)
    assert set(ha) == set(hb)
    for key in ha:
        if key not in ("charts/SPS", "eval/seconds"):  # wall-clock
            np.testing.assert_array_equal(ha[key], hb[key], err_msg=key)
    assert not np.array_equal(qa, qc)
    assert len(ha["charts/episodic_return"]) > 50


def test_history_is_the_shared_format_with_consistent_shapes(small_port):
    env = PortDockingEnv(small_port, wind="low")
    cfg = QLearningConfig(n_envs=4, total_steps=1_000, eval_every=200, max_episode_steps=30)
    q, h = train_q_learning(env, cfg, seed=0, progress=False)
    assert q.shape == (env.model.n_states, 4)
    assert tuple(h) == HISTORY_KEYS  # DQN's format: the same keys, lists of numbers
    assert all(isinstance(v, list) for v in h.values())
    n_eval = len(h["eval/step"])
    assert h["eval/step"] == [200, 400, 600, 800, 1_000]  # every eval_every env steps, and the end
    assert h["eval/updates"] == [s // 4 for s in h["eval/step"]]  # one table update per step of the 4 envs
    assert np.shape(h["eval/score"]) == np.shape(h["eval/success"]) == np.shape(h["eval/q_start"]) == (n_eval, 2)
    assert len(h["charts/epsilon"]) == len(h["charts/SPS"]) == len(h["losses/td_loss"]) == n_eval
    # the default schedule: 1 -> 0.05 over half the run, then flat
    assert h["charts/epsilon"][0] == pytest.approx(1 - 0.95 * 200 / 500) and h["charts/epsilon"][-1] == 0.05
    assert h["charts/learning_rate"] == [0.5] * n_eval
    # the table's values at the starts, as the history records them
    assert h["eval/q_start"][-1] == q[env.model.start_states()].max(axis=1).tolist()
    assert all(loss > 0 for loss in h["losses/td_loss"])
    assert len(h["charts/episodic_return"]) == len(h["charts/episode_step"]) > 0
    assert np.all(np.diff(h["charts/episode_step"]) >= 0) and max(h["charts/episode_step"]) <= 1_000


def test_schedules_are_named_by_numbers_as_in_the_dqn_config():
    cfg = QLearningConfig(total_steps=1_000, alpha=0.5, alpha_end=0.1, epsilon_start=0.2, epsilon_end=0.2)
    assert isinstance(cfg.epsilon_schedule(), ConstantSchedule) and cfg.epsilon_schedule()(500) == 0.2
    assert isinstance(cfg.alpha_schedule(), LinearSchedule)
    assert cfg.alpha_schedule()(500) == pytest.approx(0.3) and cfg.alpha_schedule()(2_000) == pytest.approx(0.1)
    fall = QLearningConfig(total_steps=1_000, epsilon_fraction=0.4).epsilon_schedule()
    assert fall(0) == 1.0 and fall(200) == pytest.approx(0.525) and fall(400) == fall(900) == pytest.approx(0.05)
    assert QLearningConfig(epsilon="paper").epsilon_schedule()(0) == pytest.approx(1.0)
    assert QLearningConfig.from_json(cfg.to_json()) == cfg


def test_a_saved_q_learner_continues_exactly(tmp_path, small_port):
    from portdock.learn.qlearner import QLearner

    env = PortDockingEnv(small_port, wind="high", wind_seed=2)
    cfg = QLearningConfig(n_envs=3, total_steps=1_500, eval_every=300, max_episode_steps=40, exploring_starts=True)
    straight = QLearner(env, cfg, seed=4)
    straight.run(progress=False)
    first = QLearner(env, cfg, seed=4)
    first.run(until=600, progress=False, checkpoint_path=tmp_path / "q.pt", checkpoint_every=300)
    resumed = QLearner.load(tmp_path / "q.pt", env)
    assert resumed.step == 600
    resumed.run(progress=False)
    np.testing.assert_array_equal(resumed.q, straight.q)
    strip = lambda h: {k: v for k, v in h.items() if k not in ("eval/seconds", "charts/SPS")}
    assert strip(resumed.histories[0]) == strip(straight.histories[0])


def test_progress_bar_can_be_turned_off(capsys, corridor):
    cfg = QLearningConfig(n_envs=2, total_steps=200, eval_every=100)
    train_q_learning(make_env(corridor), cfg, progress=False)
    assert capsys.readouterr().err == ""
    train_q_learning(make_env(corridor), cfg, progress=True)
    assert "Q-learning" in capsys.readouterr().err


def test_bad_config_is_refused_when_made():
    for changes, message in [({"alpha": 0.0}, r"alpha must be in \(0, 1\], got 0.0"),
                             ({"n_envs": 0}, "n_envs must be an integer >= 1, got 0"),
                             ({"eval_every": 2.5}, "eval_every must be an integer >= 1"),
                             ({"gamma": float("nan")}, "gamma must be a finite number"),
                             ({"epsilon": "cosine"}, "epsilon must be one of 'linear', 'exponential', 'paper'"),
                             ({"epsilon": ConstantSchedule(0.1)}, "epsilon names the schedule"),
                             ({"alpha": ConstantSchedule(0.5)}, "alpha is given by numbers"),
                             ({"epsilon_end": 0.5, "epsilon_start": 0.2}, "epsilon_end must be in"),
                             ({"exploring_starts": 1}, "exploring_starts must be True or False")]:
        with pytest.raises(ValueError, match=message):
            QLearningConfig(**changes)


# -- the discount factor ----------------------------------------------------------------
def test_paper_discount_never_docks_on_the_bundled_port():
    # QLearningConfig.gamma's docstring: with Table II's gamma = 0.9 the optimal policy
    # loiters (value -0.1 / (1 - 0.9) = -1 from both starts); 0.99 is near-optimal
    env = PortDockingEnv(wind="medium")
    scorer = Scorer(env)
    values, policy = exact.value_iteration(env, 0.9)
    np.testing.assert_allclose(values[env.model.start_states()], -1.0, atol=1e-6)
    assert np.all(scorer(policy).success == 0.0)
    assert scorer(exact.value_iteration(env, 0.99)[1]).near_optimal


def test_steps_to_near_optimal_counts_three_evaluations_in_a_row():
    history = {"eval/step": np.arange(7) * 100,
               "eval/near_optimal": np.array([False, True, True, False, True, True, True])}
    assert steps_to_near_optimal(history) == 600  # the third of the first three in a row
    assert steps_to_near_optimal(history, consecutive=2) == 200
    assert steps_to_near_optimal({**history, "eval/near_optimal": history["eval/near_optimal"] & False}) is None
