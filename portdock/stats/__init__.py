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
- :func:`stability` measures what happens *after* a run first counts; :func:`late_score`
  is a run's mean worst-start score over its last evaluations (:func:`worst_start_scores`),
  :func:`final_range` the spread between runs at their final evaluation, and
  :func:`performance_profile` (with :func:`performance_profile_ci`) the share of runs
  scoring above each threshold, Agarwal et al.'s run-score distribution.
- :func:`holm` adjusts a family of p-values (Holm, 1979) and :func:`corrected_verdicts`
  restates :func:`compare`'s verdicts after it ("Holm-corrected over a family of 5
  comparisons"); :func:`threshold_sweep` redraws the near-optimal threshold and says
  whether the arms' ranking survives it.
- A population is one sample, never its members pooled: :func:`population_summary` (its
  best member by late score, median, spread), and at equal total env steps the best of
  ``k`` independent seeds (:func:`seed_groups`, :func:`best_of`, :func:`seed_group_summaries`).

**Why Mann-Whitney with censored runs tied at the budget.** All runs of a comparison share
one budget, so every censoring happens at one time, after every observed one. Gehan's
generalized Wilcoxon test for censored data then scores a pair exactly as Mann-Whitney
scores it with the censored runs tied at the budget (a finished run beats a censored one,
two censored runs tie), so the two tests coincide; the log-rank test would instead weight
every finishing time alike and assumes proportional hazards, which runs that all finish
late do not follow. The p-value comes from permuting the arms' labels (exact when the
permutations are few, as for 5 against 5 seeds), so it stays valid with many ties, where
the normal approximation does not.

The module is a package: :mod:`portdock.stats.runs` (runs over seeds, censoring, intervals,
late scores, profiles), :mod:`portdock.stats.arms` (arms compared, power, verdicts, Holm's
correction, the threshold sweep) and :mod:`portdock.stats.population` (a population as the
unit); every name is importable from here.

Introduced in chapter 8, *The improved learner on the marina*; used by every learner's chapter
and the benchmarks.
"""

from .arms import (CorrectedVerdict, RankTest, ThresholdSweep, Verdict, compare, corrected_verdicts,
                   detectable_improvement, holm, min_p_value, probability_of_improvement,
                   probability_of_improvement_ci, rank_test, rank_test_power, reached_p_value, threshold_sweep)
from .population import PopulationSummary, best_of, population_summary, seed_group_summaries, seed_groups
from .runs import (Interval, Profile, Stability, bootstrap_ci, censor, censored_median, counted_fraction,
                   final_range, iqm, iqm_ci, late_score, median_band, median_ci, performance_profile,
                   performance_profile_ci, stability, steps_to_threshold, stratified_bootstrap_ci,
                   worst_start_scores)

__all__ = ["steps_to_threshold", "counted_fraction", "censor", "censored_median", "iqm",
           "bootstrap_ci", "stratified_bootstrap_ci", "median_ci", "iqm_ci", "median_band",
           "stability", "Stability", "Interval", "probability_of_improvement",
           "probability_of_improvement_ci", "rank_test", "RankTest", "min_p_value",
           "rank_test_power", "detectable_improvement", "compare", "Verdict", "reached_p_value",
           "worst_start_scores", "late_score", "final_range", "performance_profile",
           "performance_profile_ci", "Profile", "holm", "corrected_verdicts", "CorrectedVerdict",
           "threshold_sweep", "ThresholdSweep", "population_summary", "PopulationSummary",
           "seed_groups", "best_of", "seed_group_summaries"]
