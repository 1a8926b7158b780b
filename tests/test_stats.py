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


def test_steps_to_threshold_censors_at_a_common_budget_and_counts_the_share_by_each_evaluation():
    h1 = _history([False, True, True, True, False])  # counts at 4000
    h2 = _history([True, True, True, True, True])  # counts at 3000
    h3 = _history([True, True, False, True, True])  # never
    steps, reached = stats.steps_to_threshold([h1, h2, h3], budget=3500)
    assert steps.tolist() == [np.inf, 3000.0, np.inf] and reached.tolist() == [False, True, False]
    assert stats.steps_to_threshold(h2)[0].tolist() == [3000.0]  # one history is a list of one
    at, share = stats.counted_fraction([h1, h2, h3])
    assert at.tolist() == [1000, 2000, 3000, 4000, 5000]
    assert np.allclose(share, [0, 0, 1 / 3, 2 / 3, 2 / 3])
    assert stats.censor([1.0, 5.0, np.inf], 4.0).tolist() == [1.0, np.inf, np.inf]
    with pytest.raises(ValueError, match="key"):
        stats.steps_to_threshold([h1], "steps")


def test_a_95_percent_interval_covers_the_true_mean_and_iqm_95_percent_of_the_time():
    # 400 samples of 30 normal runs: the true mean and (by symmetry) the true IQM are 0; the
    # count of intervals that cover 0 is binomial(400, ~0.95), sd 4.4; the percentile
    # bootstrap is known to run slightly short at n = 30 (about 0.93-0.94)
    rng = np.random.default_rng(2)
    trials = 400
    hits_mean = hits_iqm = 0
    for i in range(trials):
        x = rng.normal(size=30)
        m = stats.bootstrap_ci(x, lambda v, axis: np.mean(v, axis=axis), n_resamples=1000, seed=i)
        q = stats.iqm_ci(x, n_resamples=1000, seed=i)
        hits_mean += m.low <= 0 <= m.high
        hits_iqm += q.low <= 0 <= q.high
    for hits in (hits_mean, hits_iqm):
        assert 0.90 * trials <= hits <= 0.98 * trials, hits


def test_the_stratified_bootstrap_resamples_within_each_task():
    # task A's runs lie in [0, 0.01], task B's in [1, 1.01]: resampled within each task the
    # pooled mean stays in [0.5, 0.51]; resampled across tasks it would swing by +-0.2
    a = np.linspace(0.0, 0.01, 10)
    b = np.linspace(1.0, 1.01, 10)
    mean = lambda v, axis: np.mean(v, axis=axis)  # noqa: E731
    ci = stats.stratified_bootstrap_ci([a, b], mean)
    assert 0.5 <= ci.low <= ci.value <= ci.high <= 0.51
    assert ci == stats.stratified_bootstrap_ci(np.stack([a, b], axis=1), mean)  # (runs, tasks) array
    pooled = stats.bootstrap_ci(np.concatenate([a, b]), mean)
    assert pooled.high - pooled.low > 0.2
    assert stats.iqm_ci([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]).value == pytest.approx(4.5)
    assert stats.median_ci([1.0, 2.0, 3.0, np.inf, np.inf, np.inf]).high == np.inf  # censored, no nan
    assert f"{stats.Interval(0.5, 0.25, 0.75):.2f}" == "0.50 [0.25, 0.75]"


def test_probability_of_improvement_counts_ties_half_and_censored_runs_as_ties_at_the_budget():
    assert stats.probability_of_improvement([3.0, 4.0], [1.0, 2.0]) == 1.0
    # 1 < 2 twice (lose), 2 = 2 twice (half), 3 > 2 twice (win): (2 + 1) / 6
    assert stats.probability_of_improvement([1.0, 2.0, 3.0], [2.0, 2.0]) == pytest.approx(0.5)
    # fewer steps is better: 1 beats both censored runs, the two inf tie with them: (2 + 1) / 4
    inf = np.inf
    assert stats.probability_of_improvement([1.0, inf], [inf, inf], higher_is_better=False) == 0.75
    # cap 4 censors the 5: it then loses to both 3s; the 1 beats them
    assert stats.probability_of_improvement([1.0, 5.0], [3.0, 3.0], False, cap=4.0) == 0.5
    # i + 3 against j for i, j in 0..9: 72 wins and 7 ties of 100 pairs
    ci = stats.probability_of_improvement_ci(np.arange(10.0) + 3, np.arange(10.0))
    assert ci.value == pytest.approx(0.755) and ci.low < ci.value < ci.high
    with pytest.raises(ValueError, match="nan"):
        stats.probability_of_improvement([np.nan], [1.0])


def test_rank_test_is_the_exact_permutation_test_with_ties():
    import itertools
    t = stats.rank_test([6.0, 7.0, 8.0, 9.0, 10.0], [1.0, 2.0, 3.0, 4.0, 5.0])
    assert t.exact and t.p_value == pytest.approx(2 / 252) and t.prob_improvement.value == 1.0
    inf = np.inf
    a, b = [1.0, 2.0, inf, inf, inf], [4.0, inf, inf, inf, inf]
    t = stats.rank_test(a, b, higher_is_better=False)
    assert (t.censored_a, t.censored_b) == (3, 4)
    # by hand: every split of the 10 pooled runs into two arms of 5, the share as extreme
    pooled = np.array(a + b)
    observed = abs(stats.probability_of_improvement(a, b, False) - 0.5)
    extreme = 0
    splits = list(itertools.combinations(range(10), 5))
    for idx in splits:
        rest = [i for i in range(10) if i not in idx]
        extreme += abs(stats.probability_of_improvement(pooled[list(idx)], pooled[rest], False) - 0.5) >= observed - 1e-12
    assert t.p_value == pytest.approx(extreme / len(splits))
    assert stats.rank_test([inf, inf], [inf, inf]).p_value == 1.0  # all censored: no evidence


def test_what_n_seeds_can_detect():
    assert stats.min_p_value(3, 3) == pytest.approx(0.1)  # 2 / C(6, 3)
    assert stats.min_p_value(5, 5) == pytest.approx(2 / 252)
    assert stats.rank_test_power(3, 3, 1.0) == 0.0  # nothing is significant at 0.05
    assert np.isnan(stats.detectable_improvement(3, 3))
    assert stats.rank_test_power(5, 5, 1.0) == 1.0
    # no effect: the exact test rejects at most alpha of the time (2000 draws: sd 0.005)
    assert 0.02 <= stats.rank_test_power(10, 10, 0.5) <= 0.06
    # Lehmann's normal approximation of U / n^2 under a normal shift with P(X > Y) = p: null
    # sd sqrt((2n + 1) / (12 n^2)), alternative variance (p(1 - p) + 2(n - 1)(p2 - p^2)) / n^2
    # with p2 = P(X > Y1, X > Y2), a bivariate normal orthant of correlation 1/2
    from scipy import stats as sps
    for n, p in ((20, 0.75), (40, 0.65)):
        d = np.sqrt(2) * sps.norm.ppf(p)
        p2 = sps.multivariate_normal([0, 0], [[2, 1], [1, 2]]).cdf([d, d])
        sd1 = np.sqrt((p * (1 - p) + 2 * (n - 1) * (p2 - p * p)) / n**2)
        sd0 = np.sqrt((2 * n + 1) / (12 * n**2))
        approx = sps.norm.cdf((p - 0.5 - sps.norm.ppf(0.975) * sd0) / sd1)  # 0.81 and 0.64
        assert stats.rank_test_power(n, n, p) == pytest.approx(approx, abs=0.03)
    p = stats.detectable_improvement(10, 10)
    assert stats.rank_test_power(10, 10, p) >= 0.8 > stats.rank_test_power(10, 10, p - 0.01)
    assert stats.detectable_improvement(40, 40) < p < stats.detectable_improvement(5, 5) <= 1.0
    with pytest.raises(ValueError, match="positive integers"):
        stats.rank_test_power(0, 5, 0.7)


def test_compare_states_the_verdict_with_its_effect_size():
    v = stats.compare(np.arange(10.0) + 8, np.arange(10.0), "A", "B", "score")
    assert v.distinguishable and v.better == "A" and v.text.startswith("A is better than B on score")
    assert "P(A better) = 0.98" in v.text
    inf = np.inf
    v = stats.compare([1.0, 2.0, 3.0, inf, inf], [inf] * 5, "A", "B", "steps", higher_is_better=False)
    assert not v.distinguishable and v.better is None
    assert "not distinguishable at 5 seeds" in v.text and "not reached: 2 and 5" in v.text
    v = stats.compare([1.0, 2.0, 3.0], [4.0, 5.0, 6.0], "A", "B")
    assert "no outcome of 3 seeds is significant" in v.text


def test_rank_test_of_one_run_per_arm_cannot_reject():
    t = stats.rank_test([1.0], [2.0])
    assert t.exact and t.p_value == 1.0 and t.prob_improvement.value == 0.0
    assert "no outcome of 1 seed is significant" in stats.compare([1.0], [2.0], "A", "B").text
    assert "at 3 populations" in stats.compare([1.0, 2, 3], [2.0, 3, 4], "A", "B", unit="population").text
