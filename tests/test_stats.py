"""Statistics over seeds: censored medians, IQM, bootstrap intervals and stability, on known answers."""

import numpy as np
import pytest

from portdock import stats


def _history(flags, scores=None):
    n = len(flags)
    scores = scores if scores is not None else [[1.0, 1.0] if f else [0.5, 0.5] for f in flags]
    return {"eval/step": [1000 * (i + 1) for i in range(n)], "eval/updates": [10 * (i + 1) for i in range(n)],
            "eval/seconds": [0.5 * (i + 1) for i in range(n)], "eval/near_optimal": list(flags),
            "eval/score": scores}


def test_censored_median_treats_a_run_that_did_not_get_there_as_slowest():
    inf = np.inf
    assert stats.censored_median([3.0, 1.0, 2.0]) == 2.0
    assert stats.censored_median([1.0, 2.0, 3.0, 4.0]) == 2.5
    assert stats.censored_median([1.0, 2.0, inf]) == 2.0  # one of three censored: still a median
    assert stats.censored_median([1.0, inf, inf]) == inf  # the median falls on a censored run
    with pytest.raises(ValueError):
        stats.censored_median([])


def test_iqm_is_the_mean_of_the_middle_half():
    assert stats.iqm(np.arange(1, 9)) == pytest.approx(4.5)  # (3 + 4 + 5 + 6) / 4
    assert stats.iqm([1.0, 2.0, 3.0, 4.0, 1e9, -1e9, 2.5, 2.5]) == pytest.approx(2.5)  # outliers cut
    assert stats.iqm([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, np.inf]) == pytest.approx(4.5)  # a quarter: cut
    assert stats.iqm([1.0, 2.0, 3.0, 4.0, 5.0, np.inf, np.inf, np.inf]) == np.inf  # over a quarter censored


def test_steps_to_threshold_needs_three_evaluations_in_a_row():
    h1 = _history([False, True, True, True, False])  # counts at the 4th evaluation
    h2 = _history([True, True, False, True, True])  # never 3 in a row
    steps, reached = stats.steps_to_threshold([h1, h2])
    assert steps.tolist() == [4000.0, np.inf] and reached.tolist() == [True, False]
    secs, _ = stats.steps_to_threshold([h1], "seconds")
    assert secs.tolist() == [2.0]


def test_bootstrap_interval_of_a_constant_is_the_constant_and_of_a_normal_sample_has_the_known_width():
    assert tuple(stats.bootstrap_ci([5.0, 5.0, 5.0])) == (5.0, 5.0, 5.0)
    assert tuple(stats.bootstrap_ci([7.0])) == (7.0, 7.0, 7.0)
    x = np.random.default_rng(0).normal(size=400)
    ci = stats.bootstrap_ci(x)
    # the median's standard error is sqrt(pi / 2) / sqrt(n) = 0.0627: a 95 % interval about 0.25 wide
    assert ci.low < 0 < ci.high and 0.15 < ci.high - ci.low < 0.35
    m = stats.bootstrap_ci(x, stats.iqm)
    assert m.low < m.value < m.high


def test_median_band_of_identical_runs_is_the_run_and_brackets_the_median():
    c = np.tile(np.linspace(0, 1, 5), (4, 1))
    med, lo, hi = stats.median_band(c)
    assert np.allclose(med, c[0]) and np.allclose(lo, c[0]) and np.allclose(hi, c[0])
    rng = np.random.default_rng(1)
    c = rng.normal(size=(30, 6))
    med, lo, hi = stats.median_band(c)
    assert np.all(lo <= med) and np.all(med <= hi) and np.allclose(med, np.median(c, axis=0))


def test_stability_counts_what_stays_near_optimal_after_a_run_counts():
    h = _history([False, True, True, True, False, True, True],
                 scores=[[0.5, 0.5], [1, 1], [1, 1], [1, 1], [0.2, 0.9], [0.99, 1.0], [1.0, 0.97]])
    s = stats.stability(h, last_fraction=0.3)
    assert s.kept == pytest.approx(2 / 3)  # after the 4th: F, T, T
    tail = np.array([0.2, 0.99, 0.97])  # worst start of the last ceil(0.3 * 7) = 3 evaluations
    assert s.final_spread == pytest.approx(tail.std()) and s.final_score == pytest.approx(tail.mean())
    assert np.isnan(stats.stability(_history([True, False, True])).kept)  # never counts


def test_reached_p_value_is_fishers_exact_test():
    # 5 of 5 against 0 of 5: of the C(10, 5) = 252 tables with these margins, the two most
    # extreme ones (5-0 and 0-5) each have probability 1 / 252
    assert stats.reached_p_value(5, 5, 0, 5) == pytest.approx(2 / 252)
    assert stats.reached_p_value(3, 6, 3, 6) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        stats.reached_p_value(4, 3, 0, 3)
