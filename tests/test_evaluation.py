"""The exact score: optimum scores 1, the uniform-random policy 0, thresholds as documented."""

import numpy as np
import pytest

from portdock import PortDockingEnv, PortMap, world, exact
from portdock.learn.config import DQNConfig
from portdock.exact.evaluation import Scorer, greedy_policy


def test_optimum_scores_one_and_random_scores_zero():
    env = PortDockingEnv(world.training_harbour(), wind="medium")
    scorer = Scorer(env)
    best = scorer(scorer.optimal_policy)
    np.testing.assert_allclose(best.score, 1.0, atol=1e-12)
    assert best.near_optimal
    rand = scorer(exact.uniform_policy(env))
    np.testing.assert_allclose(rand.score, 0.0, atol=1e-12)
    assert not rand.near_optimal


def test_score_is_the_documented_ratio_for_a_hand_made_policy():
    pm = PortMap.from_ascii("S...G")
    env = PortDockingEnv(pm, wind="none", expansion_depth=0)
    scorer = Scorer(env, horizon=10)
    # always right: 4 steps, return 3 * -0.1 + 9.9 = 9.6; always left: bumps for 10 steps = -1.0
    left = np.full(5, 2)
    g_rand = exact.evaluate_policy(env, exact.uniform_policy(env), 1.0, horizon=10)[0]
    s = scorer(left)
    assert s.returns[0] == pytest.approx(-1.0)
    assert s.score[0] == pytest.approx((-1.0 - g_rand) / (9.6 - g_rand))
    assert scorer.g_star[0] == pytest.approx(9.6)


def test_success_threshold_follows_an_optimum_that_cannot_always_dock():
    env = PortDockingEnv(world.generate(2, 20, 28), wind="medium", wind_seed=2)
    scorer = Scorer(env)
    stats = exact.policy_statistics(env, scorer.optimal_policy)
    assert stats.success.max() < 0.99  # the optimum itself docks less often than 0.99
    np.testing.assert_allclose(scorer.success_threshold, stats.success - 0.01)
    assert scorer(scorer.optimal_policy).near_optimal


def test_greedy_policy_takes_the_first_of_tied_actions():
    q = np.array([[0.0, 1.0, 1.0, -1.0], [2.0, 2.0, 0.0, 0.0]])
    np.testing.assert_array_equal(greedy_policy(q), [1, 0])


def test_paper_epsilon_needs_a_positive_floor():
    with pytest.raises(ValueError, match="0 < epsilon_end < epsilon_start"):
        DQNConfig(epsilon="paper", epsilon_end=0.0)


def test_many_scores_equal_one_by_one_scores_to_the_bit():
    from portdock import PortDockingEnv, world
    from portdock.exact.evaluation import Scorer

    env = PortDockingEnv(world.training_harbour(), wind="medium")
    scorer = Scorer(env, horizon=400)
    policies = np.random.default_rng(4).integers(0, 4, (3, env.model.n_states))
    policies[0] = scorer.optimal_policy
    for batch in (policies[:1], policies):  # one policy takes the single path, three the batched one
        for got, p in zip(scorer.many(batch), batch):
            want = scorer(p)
            np.testing.assert_array_equal(got.score, want.score)
            np.testing.assert_array_equal(got.success, want.success)
            assert got.near_optimal == want.near_optimal
    assert scorer.many(policies[:1])[0].near_optimal  # the optimum counts


@pytest.mark.parametrize("scale", [0.1, 10.0])
def test_scaling_every_reward_leaves_every_exact_score_as_it_was(scale):
    """(G_pi - G_rand) / (G_star - G_rand) is unchanged when every return is multiplied by one
    positive number: the reward-scale rows of benchmarks/reward_alone.py rely on it."""
    import dataclasses

    env = PortDockingEnv(world.training_harbour(), wind="medium")
    r = env.model.rewards
    scaled = PortDockingEnv(world.training_harbour(), wind=env.wind, expansion_depth=env.expansion_depth,
                            rewards=dataclasses.replace(r, goal=scale * r.goal, step=scale * r.step,
                                                        collision=scale * r.collision,
                                                        layer_penalty=scale * r.layer_penalty))
    a, b = Scorer(env), Scorer(scaled)
    np.testing.assert_array_equal(a.optimal_policy, b.optimal_policy)
    rng = np.random.default_rng(0)
    for policy in [rng.integers(0, 4, env.model.n_states) for _ in range(3)] + [a.optimal_policy]:
        sa, sb = a(policy), b(policy)
        np.testing.assert_allclose(sb.returns, scale * sa.returns, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(sb.score, sa.score, rtol=0, atol=1e-9)
        np.testing.assert_allclose(sb.success, sa.success, rtol=0, atol=1e-12)
        assert sb.near_optimal == sa.near_optimal
