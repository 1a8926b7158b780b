"""portdock.bench: the benchmarks' shared report helpers, on known answers."""

import math

import numpy as np
import pytest

from portdock import bench, world, PortDockingEnv
from portdock.exact.evaluation import Scorer


def test_best_of_calls_once_more_for_the_warm_up_and_keeps_the_fastest():
    calls = []
    wall, cpu = bench.best_of(lambda: calls.append(1), repeats=4)
    assert len(calls) == 5 and 0 <= wall < 1 and 0 <= cpu < 1
    calls.clear()
    bench.best_of(lambda: calls.append(1), repeats=2, warmup=False)
    assert len(calls) == 2
    with pytest.raises(ValueError, match="repeats"):
        bench.best_of(lambda: None, 0)


def test_censored_median_counts_runs_that_never_got_there_as_longest():
    assert bench.censored_median([3, None, 1]) == 3.0  # sorted 1, 3, never: the middle one
    assert bench.censored_median([4, 2, None, None]) == math.inf  # the median falls on a censored run
    assert bench.censored_median([4, 2, 10, None]) == 7.0  # average of the two middle ones


def test_table_aligns_numbers_right_and_text_left():
    text = bench.table([("DQN", 1234.5, None), ("Double DQN", 7.0, math.inf)], ["learner", "steps", "s"],
                       [None, ",.0f", ".1f"])
    assert text.splitlines() == ["learner     steps      s",
                                 "----------  -----  -----",
                                 "DQN         1,234      -",
                                 "Double DQN      7  never"]


def test_timed_scorer_scores_like_the_scorer_and_marks_each_policy():
    env = PortDockingEnv(world.training_harbour(), wind="low")
    scorer = Scorer(env)
    timed = bench.TimedScorer(scorer)
    policies = np.zeros((3, env.model.n_states), dtype=np.int64)
    policies[1] = 3
    got, want = timed.many(policies), scorer.many(policies)
    for g, w in zip(got, want):
        np.testing.assert_array_equal(g.score, w.score)
    assert len(timed.marks) == 3 and timed.marks[0] == timed.marks[2]  # one call, one mark per policy
    np.testing.assert_array_equal(timed(policies[1]).score, want[1].score)
    assert len(timed.marks) == 4 and timed.marks[3][2] >= timed.marks[0][2]  # scoring time only grows
    assert timed.g_star is scorer.g_star  # the wrapped scorer's attributes
