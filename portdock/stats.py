"""Statistics of learning runs over seeds: steps to a threshold, medians, IQM and bootstrap bands.

A run that never reaches near-optimal within its budget is *censored*: all we know is that
it would need more than the budget. The figures here keep that information instead of
dropping such runs or pretending they stopped at the budget:

- :func:`steps_to_threshold` gives, per run, the env steps (or seconds) at which it first
  *counts* as near-optimal (:func:`portdock.evaluation.first_near_optimal`, 3 evaluations in
  a row) and whether it got there at all;
- :func:`censored_median` treats a censored run as slower than every run that finished,
  so the median is "not reached" (``inf``) when it falls on such a run;
- :func:`iqm` is the interquartile mean (the mean of the middle 50 %, Agarwal et al. 2021),
  robust to a few outliers and less noisy than the median over a handful of seeds;
- :func:`bootstrap_ci` wraps :func:`scipy.stats.bootstrap` (percentile intervals over
  resampled seeds) for any of these, and :func:`median_band` gives a curve's median over
  seeds with its 95 % band at every evaluation;
- :func:`stability` measures what happens *after* a run first counts: the share of later
  evaluations that stay near-optimal, and the spread of its worst-start score over the
  last fifth of training.

Introduced in chapter 8, *The improved learner on the marina*.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy import stats as sps

from .evaluation import CONSECUTIVE, first_near_optimal

__all__ = ["steps_to_threshold", "censored_median", "iqm", "bootstrap_ci", "median_band", "stability",
           "Stability", "Interval", "reached_p_value"]


class Interval(NamedTuple):
    """A statistic with its bootstrap confidence interval."""

    value: float
    low: float
    high: float


def steps_to_threshold(histories, key: str = "step", consecutive: int = CONSECUTIVE):
    """``(values, reached)`` over runs: when each first counts as near-optimal.

    ``key`` is ``"step"`` (env steps per learner), ``"updates"`` or ``"seconds"`` (training
    wall clock, ``history["eval/seconds"]``). A run that never counts gets ``inf`` and
    ``reached = False``.
    """
    values, reached = [], []
    for h in histories:
        hit = first_near_optimal(h, consecutive)
        reached.append(hit is not None)
        values.append(float(hit[key]) if hit is not None and hit[key] is not None else np.inf)
    return np.array(values, dtype=float), np.array(reached, dtype=bool)


def censored_median(values) -> float:
    """The median of ``values`` where a censored run is ``inf`` (slower than every finished one).

    ``inf`` when the median falls on a censored run, i.e. half the runs or more did not
    get there. For an even count the two middle values are averaged, as usual.
    """
    v = np.sort(np.asarray(values, dtype=float))
    if v.size == 0:
        raise ValueError("the median of no runs is undefined")
    mid = v.size // 2
    return float(v[mid]) if v.size % 2 else float(0.5 * (v[mid - 1] + v[mid]))


def iqm(values, axis=None) -> float | np.ndarray:
    """Interquartile mean: the mean of the middle 50 % of ``values`` (25 % cut at each end).

    With censored runs as ``inf`` the IQM is ``inf`` once more than a quarter of the runs
    did not get there.
    """
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        raise ValueError("the IQM of no runs is undefined")
    with np.errstate(invalid="ignore"):
        return sps.trim_mean(v, 0.25, axis=axis)


def _median(x, axis=-1):
    return np.median(x, axis=axis)


def bootstrap_ci(values, statistic=None, confidence: float = 0.95, n_resamples: int = 2_000,
                 seed: int = 0) -> Interval:
    """``statistic`` of ``values`` with a percentile bootstrap interval over resampled runs.

    ``statistic`` is a function ``f(x, axis)`` (default the median; :func:`iqm` works too).
    Censored runs may be ``inf``; an interval bound then reads ``inf`` ("not reached" in
    that share of resamples). One run gives the degenerate interval ``[x, x]``.
    """
    statistic = _median if statistic is None else statistic
    v = np.asarray(values, dtype=float).ravel()
    if v.size == 0:
        raise ValueError("bootstrap of no runs")
    value = float(statistic(v, axis=-1))
    if v.size == 1 or np.all(v == v[0]):
        return Interval(value, value, value)
    with np.errstate(invalid="ignore"):  # medians of censored (inf) runs: inf - inf inside numpy
        res = sps.bootstrap((v,), statistic, confidence_level=confidence, n_resamples=n_resamples,
                            method="percentile", vectorized=True, random_state=np.random.default_rng(seed))
    return Interval(value, float(res.confidence_interval.low), float(res.confidence_interval.high))


def median_band(curves, confidence: float = 0.95, n_resamples: int = 1_000, seed: int = 0):
    """``(median, low, high)`` of ``curves`` ``(runs, T)`` at each of the ``T`` points.

    The band is the percentile bootstrap interval of the median over resampled runs at
    each point (one batched resampling for all points).
    """
    c = np.asarray(curves, dtype=float)
    if c.ndim != 2 or c.shape[0] == 0:
        raise ValueError(f"curves must be a (runs, points) array, got shape {c.shape}")
    med = np.median(c, axis=0)
    if c.shape[0] == 1:
        return med, med.copy(), med.copy()
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, c.shape[0], size=(n_resamples, c.shape[0]))
    boot = np.median(c[idx], axis=1)  # (n_resamples, T)
    a = (1 - confidence) / 2
    low, high = np.quantile(boot, [a, 1 - a], axis=0)
    return med, low, high


class Stability(NamedTuple):
    """How a run behaves once it counts as near-optimal."""

    kept: float
    """share of the evaluations after the one at which it first counts that are near-optimal
    (``nan`` if it never counts or that was its last evaluation)"""
    final_spread: float
    """standard deviation of the worst-start score over the last fifth of the evaluations"""
    final_score: float
    """mean worst-start score over the last fifth of the evaluations"""


def stability(history: dict, consecutive: int = CONSECUTIVE, last_fraction: float = 0.2) -> Stability:
    """:class:`Stability` of one run's history (``eval/near_optimal`` and ``eval/score``)."""
    flags = np.asarray(history["eval/near_optimal"], dtype=bool)
    worst = np.array([np.min(s) for s in history["eval/score"]], dtype=float)
    if worst.size == 0:
        raise ValueError("a history without evaluations has no stability")
    hit = first_near_optimal(history, consecutive)
    after = flags[hit["index"] + 1:] if hit is not None else np.array([])
    kept = float(after.mean()) if after.size else float("nan")
    tail = worst[-max(1, int(np.ceil(last_fraction * worst.size))):]
    return Stability(kept, float(tail.std()), float(tail.mean()))


def reached_p_value(reached_a: int, runs_a: int, reached_b: int, runs_b: int) -> float:
    """Two-sided p-value of Fisher's exact test that two arms reach near-optimal equally often.

    For censored runs a median can be "not reached" in both arms while one arm clearly gets
    there more often (13 of 20 runs against 0 of 10, say); this compares the shares of
    runs that counted within the same budget.
    """
    for r, n in ((reached_a, runs_a), (reached_b, runs_b)):
        if not 0 <= r <= n or n < 1:
            raise ValueError(f"need 0 <= reached <= runs and runs >= 1, got {r} of {n}")
    table = [[reached_a, runs_a - reached_a], [reached_b, runs_b - reached_b]]
    return float(sps.fisher_exact(table, alternative="two-sided")[1])
