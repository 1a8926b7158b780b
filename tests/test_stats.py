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


# ---------------------------------------------------------------- late scores, profiles, families, populations

def _scored(worst, success=1.0, starts=2):
    """A history from each evaluation's worst-start score (the other starts score 1) and one success level."""
    n = len(worst)
    scores = [[w] + [1.0] * (starts - 1) for w in worst]
    return {"eval/step": [1000 * (i + 1) for i in range(n)], "eval/updates": [10 * (i + 1) for i in range(n)],
            "eval/seconds": [0.5 * (i + 1) for i in range(n)], "eval/score": scores,
            "eval/success": [[success] * starts for _ in range(n)],
            "eval/near_optimal": [bool(w >= 0.98 and success >= 0.99) for w in worst]}


def _one_line_error(excinfo):
    assert "\n" not in str(excinfo.value)


def test_late_score_is_the_mean_worst_start_score_of_the_last_evaluations():
    h = _history([False] * 5, scores=[[0.2, 0.9], [0.4, 0.3], [0.6, 0.7], [0.9, 0.8], [1.0, 1.0]])
    assert stats.worst_start_scores(h).tolist() == [0.2, 0.3, 0.6, 0.8, 1.0]
    assert stats.late_score(h, last=2) == pytest.approx(0.9)  # (0.8 + 1.0) / 2
    assert stats.late_score(h, last=5) == pytest.approx(0.58)  # (0.2 + 0.3 + 0.6 + 0.8 + 1.0) / 5
    with pytest.raises(ValueError, match="needs at least 6; the history has 5") as e:
        stats.late_score(h, last=6)
    _one_line_error(e)
    with pytest.raises(ValueError, match="last must be a positive integer"):
        stats.late_score(h, last=0)
    assert stats.final_range([h, _scored([0.5, 0.4])]) == pytest.approx(0.6)  # final worst starts 1.0 and 0.4
    assert stats.final_range(h) == 0.0


def test_performance_profile_is_the_share_of_runs_above_each_threshold():
    scores = [0.5, 0.9, 0.95, 1.0]
    # strictly above: 0.9 is not above 0.9, and nothing is above 1
    assert stats.performance_profile(scores, [0.0, 0.9, 0.97, 1.0]).tolist() == [1.0, 0.5, 0.25, 0.0]
    assert stats.performance_profile(scores, 0.92).tolist() == [0.5]
    runs_by_task = np.array([[0.1, 0.9], [0.6, 0.95]])  # (runs, tasks): 3 of the 4 entries above 0.5
    assert stats.performance_profile(runs_by_task, [0.5]).tolist() == [0.75]
    p = stats.performance_profile_ci(np.array([0.5, 0.9, 0.95, 1.0, 0.3, 0.99]), [0.0, 0.9, 0.97, 1.0])
    assert p.share == pytest.approx([1.0, 0.5, 1 / 3, 0.0])
    assert (p.low[0], p.high[0]) == (1.0, 1.0) and (p.low[-1], p.high[-1]) == (0.0, 0.0)  # nothing to resample
    assert np.all(p.low <= p.share) and np.all(p.share <= p.high)
    assert np.all(np.diff(p.low) <= 0) and np.all(np.diff(p.high) <= 0)  # one set of resamples for every tau
    again = stats.performance_profile_ci(np.array([0.5, 0.9, 0.95, 1.0, 0.3, 0.99]), [0.0, 0.9, 0.97, 1.0])
    assert np.array_equal(again.low, p.low) and np.array_equal(again.high, p.high)
    with pytest.raises(ValueError, match="nan") as e:
        stats.performance_profile([0.5, np.nan], [0.5])
    _one_line_error(e)
    with pytest.raises(ValueError, match="single number"):
        stats.performance_profile(0.5, [0.5])


def test_holm_adjusts_a_textbook_family():
    assert stats.holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert stats.holm([0.5, 0.6]).tolist() == [1.0, 1.0]  # capped at 1: 2 * 0.5, then max(1, 0.6)
    assert stats.holm([0.02]).tolist() == [0.02] and stats.holm([]).size == 0
    p = np.random.default_rng(3).uniform(size=12)
    adjusted = stats.holm(p)
    order = np.argsort(p)
    assert np.all(np.diff(adjusted[order]) >= 0) and np.all(adjusted >= p) and np.all(adjusted <= 1)
    with pytest.raises(ValueError, match=r"in \[0, 1\]") as e:
        stats.holm([0.2, 1.5])
    _one_line_error(e)


def test_corrected_verdicts_say_which_verdicts_survive_the_family():
    # exact 5 against 5: complete separation p = 2/252; one pair swapped (U = 23) p = 8/252
    a = stats.compare(np.arange(6.0, 11), np.arange(1.0, 6), "A", "B", "score")
    b = stats.compare([5.0, 6, 8, 9, 10], [1.0, 2, 3, 4, 7], "C", "D", "score")
    c = stats.compare([1.0, 2, 3, 4, 5], [1.5, 2.5, 3.5, 4.5, 5.5], "E", "F", "score")
    assert (a.test.p_value, b.test.p_value) == (pytest.approx(2 / 252), pytest.approx(8 / 252))
    assert a.distinguishable and b.distinguishable and not c.distinguishable
    ca, cb, cc = stats.corrected_verdicts([a, b, c], family="ablations")
    # Holm over 3: 3 * 2/252 = 6/252, then max(6/252, 2 * 8/252) = 16/252
    assert ca.adjusted_p == pytest.approx(6 / 252) and cb.adjusted_p == pytest.approx(16 / 252)
    assert cc.adjusted_p == pytest.approx(c.test.p_value)
    assert (ca.distinguishable, ca.better) == (True, "A") and (cb.distinguishable, cb.better) == (False, None)
    assert ca.family_size == 3 and ca.family == "ablations" and ca.verdict is a
    assert ca.correction == "Holm-corrected over a family of 3 comparisons (ablations)"
    assert "Holm-corrected over a family of 3 comparisons (ablations): p = 0.0238, still significant" in ca.text
    assert cb.text.startswith("not distinguishable once Holm-corrected") and b.text in cb.text
    by_name = stats.corrected_verdicts({"first": a, "third": c})
    assert list(by_name) == ["first", "third"] and by_name["first"].adjusted_p == pytest.approx(4 / 252)
    assert by_name["first"].correction == "Holm-corrected over a family of 2 comparisons"
    with pytest.raises(ValueError, match="another alpha") as e:
        stats.corrected_verdicts([b], alpha=0.01)  # b said distinguishable at 0.05
    _one_line_error(e)


def _sweep_arms():
    # A: both runs sit at 0.95 from the start (count at 3000 below 0.95, never above);
    # B and C: one run jumps to 0.99 at the 3rd evaluation (counts at 5000 at every threshold), one never
    a = [_scored([0.95] * 6), _scored([0.95] * 6)]
    b = [_scored([0.5, 0.5, 0.99, 0.99, 0.99, 0.99]), _scored([0.5] * 6)]
    return {"A": a, "B": b, "C": [dict(h) for h in b]}


def test_threshold_sweep_finds_a_ranking_that_flips_with_the_threshold():
    s = stats.threshold_sweep(_sweep_arms())
    assert s.score_thresholds == (0.90, 0.92, 0.94, 0.96, 0.98) and s.success_thresholds == (0.99,) * 5
    assert s.runs == {"A": 2, "B": 2, "C": 2}
    assert s.counted == {"A": (2, 2, 2, 0, 0), "B": (1, 1, 1, 1, 1), "C": (1, 1, 1, 1, 1)}
    assert s.median_steps["A"] == (3000.0, 3000.0, 3000.0, np.inf, np.inf)
    assert s.median_steps["B"] == (np.inf,) * 5  # (5000 + inf) / 2: half the runs never count
    assert s.ranking[0] == (("A",), ("B", "C")) and s.ranking[-1] == (("B", "C"), ("A",))
    assert s.ranking_text(-1) == "B = C > A"
    assert not s.same_ranking and s.flips == (("A", "B"), ("A", "C"))
    assert "A and B; A and C swap places" in s.summary()
    assert "score >= 0.98, success >= 0.99: A 0/2 (not reached), B 1/2 (not reached)" in str(s)
    import json
    record = json.loads(json.dumps(s.to_json()))
    assert record["counted"]["A"] == [2, 2, 2, 0, 0] and record["ranking"][0] == [["A"], ["B", "C"]]
    assert record["same_ranking"] is False and record["flips"] == [["A", "B"], ["A", "C"]]


def test_threshold_sweep_finds_a_ranking_that_holds_and_reproduces_the_recorded_flags():
    arms = _sweep_arms()
    s = stats.threshold_sweep(arms, (0.90, 0.92, 0.94))
    assert s.same_ranking and s.flips == () and s.counted["A"] == (2, 2, 2)
    assert s.summary() == "the ranking by runs that count is the same at score thresholds 0.9, 0.92, 0.94: A > B = C"
    # at 0.98 and 0.99 the recomputed flags are the recorded ones
    at = stats.threshold_sweep(arms, [0.98])
    for arm, hs in arms.items():
        steps, reached = stats.steps_to_threshold(hs)
        assert at.counted[arm] == (int(reached.sum()),) and at.median_steps[arm] == (stats.censored_median(steps),)
    # a common budget of 4000 steps censors B's run that counts at 5000
    assert stats.threshold_sweep(arms, [0.98], budget=4000).counted["B"] == (0,)


def test_threshold_sweep_matches_each_score_threshold_with_its_success_threshold():
    arms = {"docks": [_scored([0.99] * 4, success=1.0)], "drifts": [_scored([0.99] * 4, success=0.985)]}
    assert stats.threshold_sweep(arms, [0.98]).counted == {"docks": (1,), "drifts": (0,)}
    assert stats.threshold_sweep(arms, [0.98], 0.98).counted == {"docks": (1,), "drifts": (1,)}
    s = stats.threshold_sweep(arms, [0.90, 0.98], [0.98, 0.99])
    assert s.counted == {"docks": (1, 1), "drifts": (1, 0)} and s.same_ranking is False and s.flips == ()
    assert "changes only by ties" in s.summary()
    per_start = stats.threshold_sweep(arms, [0.98], [[0.99, 0.98]])  # the second start's threshold is 0.98
    assert per_start.counted["drifts"] == (0,)
    with pytest.raises(ValueError, match=r"one entry per score threshold \(2\), got 3") as e:
        stats.threshold_sweep(arms, [0.90, 0.98], [0.98, 0.99, 0.99])
    _one_line_error(e)
    with pytest.raises(ValueError, match="every arm needs at least one run"):
        stats.threshold_sweep({"docks": [], "drifts": arms["drifts"]})


def test_population_summary_picks_the_best_member_by_late_score_then_by_the_earlier_count():
    members = [_scored([0.5] * 10),  # late 0.5, never counts
               _scored([0.9] * 2 + [0.99] * 8),  # late 0.99, counts at the 5th evaluation (5000)
               _scored([0.99] * 10)]  # late 0.99 as well, counts at 3000: the tie goes to it
    s = stats.population_summary(members)
    assert (s.members, s.best, s.best_steps, s.first_steps) == (3, 2, 3000.0, 3000.0)
    assert s.best_score == pytest.approx(0.99) and s.median_score == pytest.approx(0.99)
    assert s.median_steps == 5000.0 and s.steps == (np.inf, 5000.0, 3000.0)
    assert s.worst_score == pytest.approx(0.5) and s.spread == pytest.approx(0.49)
    # a higher late score wins over an earlier count: this member counts only at 8000
    late = _scored([0.5] * 5 + [0.995] * 5)
    s = stats.population_summary(members + [late], last=4)
    assert s.best == 3 and s.best_score == pytest.approx(0.995) and s.best_steps == 8000.0
    assert s.first_steps == 3000.0
    with pytest.raises(ValueError, match="needs at least 8; the history has 4") as e:
        stats.population_summary([_scored([0.99] * 4)])
    _one_line_error(e)
    with pytest.raises(ValueError, match="non-empty list"):
        stats.population_summary(members[0])


def test_the_best_of_k_independent_seeds_groups_consecutive_seeds():
    assert stats.seed_groups(range(6), 2) == [[0, 1], [2, 3], [4, 5]]
    assert stats.best_of([1.0, 5.0, 2.0, 3.0, 3.0, 0.0], 3).tolist() == [5.0, 3.0]
    inf = np.inf
    assert stats.best_of([4000.0, inf, inf, inf], 2, higher_is_better=False).tolist() == [4000.0, inf]
    with pytest.raises(ValueError, match="5 seeds do not divide into groups of 3") as e:
        stats.best_of([1.0, 2.0, 3.0, 4.0, 5.0], 3)
    _one_line_error(e)
    with pytest.raises(ValueError, match="k must be a positive integer"):
        stats.seed_groups([1, 2], 0)
    seeds = [_scored([0.5] * 8), _scored([0.99] * 8), _scored([0.6] * 8), _scored([0.7] * 8)]
    groups = stats.seed_group_summaries(seeds, 2)
    assert [g.best for g in groups] == [1, 1] and [g.best_steps for g in groups] == [3000.0, inf]
    assert groups[0] == stats.population_summary(seeds[:2])
    assert [g.best_score for g in groups] == pytest.approx(
        stats.best_of([stats.late_score(h) for h in seeds], 2).tolist())
