"""Statistics of learning runs over seeds: steps to a threshold, IQM, intervals, comparisons.

A run that never reaches near-optimal within its budget is *censored*: all we know is that
it would need more than the budget. The figures here keep that information instead of
dropping such runs or pretending they stopped at the budget. A censored run is ``inf``
throughout; ranks and medians then treat it as slower than every run that finished, and
two censored runs of one budget as tied.

- :func:`steps_to_threshold` gives, per run, the env steps (or updates, or seconds) at
  which it first *counts* as near-optimal (:func:`portdock.exact.evaluation.first_near_optimal`,
  3 evaluations in a row), ``inf`` where it never does; :func:`counted_fraction` the share
  of runs that count by each evaluation; :func:`censor` cuts runs of different budgets at
  one common budget.
- :func:`censored_median` and :func:`iqm` (the interquartile mean of Agarwal et al., 2021,
  *Deep RL at the edge of the statistical precipice*: the mean of the middle 50 %);
  :func:`median_ci`, :func:`iqm_ci` and :func:`stratified_bootstrap_ci` give them with a
  percentile bootstrap interval that resamples runs *within* each task (the paper's
  stratified bootstrap, through :func:`scipy.stats.bootstrap`); :func:`bootstrap_ci` is
  the one-sample form and :func:`median_band` a curve's median over seeds with its band.
- :func:`probability_of_improvement` ``P(A better than B)`` and its interval;
  :func:`rank_test` the Mann-Whitney rank test done as an exact permutation test, with
  censored runs as ties at the common budget; :func:`reached_p_value` Fisher's exact test
  of how often two arms get there.
- :func:`min_p_value`, :func:`rank_test_power` and :func:`detectable_improvement` say
  what ``n`` seeds can detect, and :func:`compare` turns all of it into one verdict sentence with effect size,
  interval and p-value ("not distinguishable at n seeds" where the test cannot tell).
- :func:`stability` measures what happens *after* a run first counts.

**Why Mann-Whitney with censored runs tied at the budget.** All runs of a comparison share
one budget, so every censoring happens at one time, after every observed one. Gehan's
generalized Wilcoxon test for censored data then scores a pair exactly as Mann-Whitney
scores it with the censored runs tied at the budget (a finished run beats a censored one,
two censored runs tie), so the two tests coincide; the log-rank test would instead weight
every finishing time alike and assumes proportional hazards, which runs that all finish
late do not follow. The p-value comes from permuting the arms' labels (exact when the
permutations are few, as for 5 against 5 seeds), so it stays valid with many ties, where
the normal approximation does not.

The module is a package: :mod:`portdock.stats.runs` (runs over seeds, censoring, intervals) and
:mod:`portdock.stats.arms` (two arms, power, verdicts); every name is importable from here.

Introduced in chapter 8, *The improved learner on the marina*; used by every learner's chapter
and the benchmarks.
"""

from .arms import (RankTest, Verdict, compare, detectable_improvement, min_p_value, probability_of_improvement,
                      probability_of_improvement_ci, rank_test, rank_test_power, reached_p_value)
from .runs import (Interval, Stability, bootstrap_ci, censor, censored_median, counted_fraction, iqm, iqm_ci,
                   median_band, median_ci, stability, steps_to_threshold, stratified_bootstrap_ci)

__all__ = ["steps_to_threshold", "counted_fraction", "censor", "censored_median", "iqm",
           "bootstrap_ci", "stratified_bootstrap_ci", "median_ci", "iqm_ci", "median_band",
           "stability", "Stability", "Interval", "probability_of_improvement",
           "probability_of_improvement_ci", "rank_test", "RankTest", "min_p_value",
           "rank_test_power", "detectable_improvement", "compare", "Verdict", "reached_p_value"]
