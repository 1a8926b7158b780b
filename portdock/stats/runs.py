"""Runs over seeds: when each counts as near-optimal, and aggregates with bootstrap intervals.

The censored part of :mod:`portdock.stats` (see there): steps to a threshold with ``inf``
for a run that never got there, the censored median, the IQM, stratified percentile
bootstrap intervals through :func:`scipy.stats.bootstrap`, a curve's median band, and the
stability of a run after it counts.

Introduced in chapter 8, *The improved learner on the marina*.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy import stats as sps

from ..exact.evaluation import CONSECUTIVE, first_near_optimal

__all__ = ["steps_to_threshold", "counted_fraction", "censor", "censored_median", "iqm",
           "bootstrap_ci", "stratified_bootstrap_ci", "median_ci", "iqm_ci", "median_band",
           "stability", "Stability", "Interval", "percentile_interval", "check_confidence"]


class Interval(NamedTuple):
    """A statistic with its bootstrap confidence interval."""

    value: float
    low: float
    high: float

    def __format__(self, spec: str) -> str:
        """``"0.82 [0.61, 0.96]"``: the value and its interval in one format (e.g. ``".2f"``)."""
        spec = spec or "g"
        return f"{self.value:{spec}} [{self.low:{spec}}, {self.high:{spec}}]"


# ---------------------------------------------------------------- steps to near-optimal

def steps_to_threshold(histories, key: str = "step", consecutive: int = CONSECUTIVE, budget=None):
    """``(values, reached)`` over runs: when each first counts as near-optimal.

    ``histories`` is a list of run histories (one dict is taken as a list of one). ``key``
    is ``"step"`` (env steps per learner), ``"updates"`` or ``"seconds"`` (training wall
    clock, ``history["eval/seconds"]``). A run that never counts gets ``inf`` and
    ``reached = False``; so does one that counts only after ``budget`` (in units of
    ``key``), which puts runs of different lengths on one common budget. A history that
    does not record ``key`` (one stored before every learner recorded updates and seconds)
    gives ``inf``.
    """
    if isinstance(histories, dict):
        histories = [histories]
    if key not in ("step", "updates", "seconds"):
        raise ValueError(f"key must be 'step', 'updates' or 'seconds', got {key!r}")
    values, reached = [], []
    for h in histories:
        hit = first_near_optimal(h, consecutive)
        # a history without eval/updates or eval/seconds (an old format): inf, yet reached
        v = float(hit[key]) if hit is not None and hit[key] is not None else np.inf
        late = budget is not None and v > budget
        reached.append(hit is not None and not late)
        values.append(np.inf if late else v)
    return np.array(values, dtype=float), np.array(reached, dtype=bool)


def counted_fraction(histories, consecutive: int = CONSECUTIVE):
    """``(steps, fraction)``: the share of runs that count as near-optimal by each evaluation.

    ``steps`` are the evaluation steps of the first history (all runs of an arm are
    evaluated at the same steps); ``fraction[i]`` is the share of runs whose
    :func:`steps_to_threshold` is at most ``steps[i]`` (an empirical CDF, censored runs
    never counted).
    """
    if isinstance(histories, dict):
        histories = [histories]
    if len(histories) == 0:
        raise ValueError("the counted fraction of no runs is undefined")
    steps = np.asarray(histories[0]["eval/step"], dtype=float)
    values, _ = steps_to_threshold(histories, "step", consecutive)
    return steps, (values[None, :] <= steps[:, None]).mean(axis=1)


def censor(values, budget: float) -> np.ndarray:
    """``values`` with every value above ``budget`` made ``inf`` (not reached within it)."""
    v = np.array(values, dtype=float)
    v[v > budget] = np.inf
    return v


# ---------------------------------------------------------------- aggregates and intervals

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
    with np.errstate(invalid="ignore"):
        return np.median(x, axis=axis)


def percentile_interval(distribution, confidence: float) -> tuple[float, float]:
    """``(low, high)``: the percentile interval of a bootstrap distribution that may hold ``inf``."""
    d = np.asarray(distribution, dtype=float)
    a = (1 - confidence) / 2
    with np.errstate(invalid="ignore"):
        q = np.quantile(d, [a, 1 - a])
    nearest = np.quantile(d, [a, 1 - a], method="nearest")  # inf - inf between two inf draws
    q = np.where(np.isnan(q), nearest, q)
    return float(q[0]), float(q[1])


def check_confidence(confidence: float) -> None:
    """Refuse a confidence level outside ``(0, 1)`` with one clear line."""
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must lie strictly between 0 and 1 (e.g. 0.95), got {confidence!r}")


def stratified_bootstrap_ci(samples, statistic=None, confidence: float = 0.95, n_resamples: int = 2_000,
                            seed: int = 0) -> Interval:
    """``statistic`` of the pooled runs with a stratified percentile bootstrap interval.

    ``samples`` is a ``(runs, tasks)`` array or a sequence of 1-D arrays, one per task
    (a port, a start, a wind level): each bootstrap draw resamples runs *within* every task
    and applies ``statistic(x, axis)`` (default :func:`iqm`) to all of them pooled, as
    Agarwal et al. (2021) do for scores over several tasks. One task is the ordinary
    bootstrap over runs. ``inf`` (censored) runs are allowed; a bound is then ``inf`` where
    that share of draws did not get there.
    """
    check_confidence(confidence)
    statistic = iqm if statistic is None else statistic
    if isinstance(samples, np.ndarray) and samples.ndim == 2:
        strata = [np.asarray(samples[:, j], dtype=float) for j in range(samples.shape[1])]
    elif isinstance(samples, np.ndarray) and samples.ndim == 1:
        strata = [samples.astype(float)]
    else:
        strata = [np.asarray(s, dtype=float).ravel() for s in samples]
        if strata and all(s.size == 1 for s in strata) and np.ndim(samples) == 1:
            strata = [np.concatenate(strata)]  # a plain list of numbers is one task
    if not strata or any(s.size == 0 for s in strata):
        raise ValueError("every task needs at least one run")
    pooled = np.concatenate(strata)
    value = float(statistic(pooled, axis=-1))
    if all(s.size == 1 or np.all(s == s[0]) for s in strata):
        return Interval(value, value, value)  # nothing to resample: every draw is the sample
    with np.errstate(invalid="ignore"):  # scipy's standard error of draws holding inf
        res = sps.bootstrap(tuple(strata), lambda *xs, axis=-1: statistic(np.concatenate(xs, axis=-1), axis=-1),
                            confidence_level=confidence, n_resamples=n_resamples, method="percentile",
                            vectorized=True, paired=False, rng=np.random.default_rng(seed))
    return Interval(value, *percentile_interval(res.bootstrap_distribution, confidence))


def bootstrap_ci(values, statistic=None, confidence: float = 0.95, n_resamples: int = 2_000,
                 seed: int = 0) -> Interval:
    """``statistic`` of ``values`` with a percentile bootstrap interval over resampled runs.

    ``statistic`` is a function ``f(x, axis)`` (default the median; :func:`iqm` works too).
    Censored runs may be ``inf``; an interval bound then reads ``inf`` ("not reached" in
    that share of resamples). One run gives the degenerate interval ``[x, x]``.
    """
    v = np.asarray(values, dtype=float).ravel()
    if v.size == 0:
        raise ValueError("bootstrap of no runs")
    return stratified_bootstrap_ci([v], _median if statistic is None else statistic, confidence,
                                   n_resamples, seed)


def median_ci(values, confidence: float = 0.95, n_resamples: int = 2_000, seed: int = 0) -> Interval:
    """The median of ``values`` (runs, or ``(runs, tasks)``) with its stratified bootstrap interval."""
    return stratified_bootstrap_ci(values, _median, confidence, n_resamples, seed)


def iqm_ci(values, confidence: float = 0.95, n_resamples: int = 2_000, seed: int = 0) -> Interval:
    """The IQM of ``values`` (runs, or ``(runs, tasks)``) with its stratified bootstrap interval."""
    return stratified_bootstrap_ci(values, iqm, confidence, n_resamples, seed)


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


# ---------------------------------------------------------------- after a run counts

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
