"""Runs over seeds: when each counts as near-optimal, and aggregates with bootstrap intervals.

The censored part of :mod:`portdock.stats` (see there): steps to a threshold with ``inf``
for a run that never got there, the censored median, the IQM, stratified percentile
bootstrap intervals through :func:`scipy.stats.bootstrap`, a curve's median band, the
stability of a run after it counts, a run's late score, and the performance profile of
an arm's scores.

Introduced in chapter 8, *The improved learner on the marina*.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy import stats as sps

from ..exact.evaluation import CONSECUTIVE, first_near_optimal

__all__ = ["steps_to_threshold", "counted_fraction", "censor", "censored_median", "iqm",
           "bootstrap_ci", "stratified_bootstrap_ci", "median_ci", "iqm_ci", "median_band",
           "stability", "Stability", "Interval", "percentile_interval", "check_confidence",
           "worst_start_scores", "late_score", "final_range", "performance_profile", "performance_profile_ci",
           "Profile", "check_count"]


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


def _strata(samples) -> list[np.ndarray]:
    """The runs of each task: a ``(runs, tasks)`` array by columns, a 1-D array or list of numbers as
    one task, else one 1-D array per task."""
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
    return strata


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
    strata = _strata(samples)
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
    worst = worst_start_scores(history)
    if worst.size == 0:
        raise ValueError("a history without evaluations has no stability")
    hit = first_near_optimal(history, consecutive)
    after = flags[hit["index"] + 1:] if hit is not None else np.array([])
    kept = float(after.mean()) if after.size else float("nan")
    tail = worst[-max(1, int(np.ceil(last_fraction * worst.size))):]
    return Stability(kept, float(tail.std()), float(tail.mean()))


# ---------------------------------------------------------------- late and final scores

def check_count(name: str, value) -> None:
    """Refuse anything but a positive integer for ``name`` with one clear line."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")


def worst_start_scores(history: dict) -> np.ndarray:
    """A run's worst-start score at each evaluation: the minimum over starts of each ``eval/score`` entry."""
    return np.array([np.min(s) for s in history["eval/score"]], dtype=float)


def late_score(history: dict, last: int = 8) -> float:
    """A run's late score: the mean over its last ``last`` evaluations of the worst-start score.

    The worst-start score of an evaluation is the minimum over starts of its
    ``eval/score`` entry (:func:`worst_start_scores`). Averaging the last few evaluations
    rather than reading the final one keeps a run whose greedy policy flips in and out of
    near-optimal from being judged by one lucky or unlucky evaluation. A history with
    fewer than ``last`` evaluations raises :class:`ValueError`.
    """
    check_count("last", last)
    worst = worst_start_scores(history)
    if worst.size < last:
        raise ValueError(f"a late score over the last {last} evaluations needs at least {last}; "
                         f"the history has {worst.size}")
    return float(worst[-last:].mean())


def final_range(histories) -> float:
    """The spread across runs of the final evaluation's worst-start score: its maximum less its minimum.

    One number for a set of runs (an arm, or the members of a population); 0 for one
    run. Unlike :attr:`Stability.final_spread`, which is the spread *within* one run over
    its last evaluations, this is the spread *between* runs at their last evaluation.
    """
    if isinstance(histories, dict):
        histories = [histories]
    if len(histories) == 0 or any(len(h["eval/score"]) == 0 for h in histories):
        raise ValueError("the final range needs at least one run, each with at least one evaluation")
    final = np.array([np.min(h["eval/score"][-1]) for h in histories], dtype=float)
    return float(final.max() - final.min())


# ---------------------------------------------------------------- performance profiles

def _profile_scores(scores) -> np.ndarray:
    """All runs of ``scores`` pooled over tasks (see :func:`_strata`), refusing nan and empty input."""
    if np.isscalar(scores) or (isinstance(scores, np.ndarray) and scores.ndim == 0):
        raise ValueError(f"scores must be the runs' scores (1-D, or per task), got the single number {scores!r}")
    pooled = np.concatenate(_strata(scores))
    if np.isnan(pooled).any():
        raise ValueError("scores must not be nan")
    return pooled


def _profile_taus(taus) -> np.ndarray:
    """``taus`` as a non-empty 1-D float array (one number is one threshold)."""
    t = np.atleast_1d(np.asarray(taus, dtype=float))
    if t.ndim != 1 or t.size == 0 or np.isnan(t).any():
        raise ValueError(f"taus must be a non-empty 1-D sequence of thresholds, got {taus!r}")
    return t


def performance_profile(scores, taus) -> np.ndarray:
    """The share of runs whose score exceeds each threshold ``tau`` (a run-score distribution).

    The performance profile of Agarwal et al. (2021), *Deep RL at the edge of the
    statistical precipice*: ``share[i] = mean(scores > taus[i])``, a survival function of
    the runs' scores that shows the whole distribution where a mean or median shows one
    number. ``scores`` is one arm's runs (1-D, say each run's :func:`late_score`), a
    ``(runs, tasks)`` array or one 1-D array per task, as :func:`stratified_bootstrap_ci`
    takes them; the share is over all runs of all tasks pooled (with equally many runs per
    task, the mean of the tasks' shares). Returns one share per ``tau``.
    """
    x, t = _profile_scores(scores), _profile_taus(taus)
    return (x[None, :] > t[:, None]).mean(axis=1)


class Profile(NamedTuple):
    """A performance profile with its pointwise bootstrap band (see :func:`performance_profile_ci`)."""

    taus: np.ndarray
    """the score thresholds"""
    share: np.ndarray
    """the share of runs with a score above each ``tau``"""
    low: np.ndarray
    """the lower end of the pointwise bootstrap band at each ``tau``"""
    high: np.ndarray
    """the upper end of the band"""


def performance_profile_ci(scores, taus, confidence: float = 0.95, n_resamples: int = 2_000,
                           seed=0) -> Profile:
    """:func:`performance_profile` with a stratified percentile bootstrap band at each ``tau``.

    ``scores`` as :func:`performance_profile` takes them; runs are resampled *within* each
    task (the stratified bootstrap of Agarwal et al., 2021). Every ``tau`` uses the same
    resamples (one seed, drawn from ``seed`` first where it is a
    :class:`numpy.random.Generator`), so the band falls with ``tau`` as the profile does.
    """
    check_confidence(confidence)
    _profile_scores(scores)
    t = _profile_taus(taus)
    if isinstance(seed, np.random.Generator):
        seed = int(seed.integers(2**63))
    rows = [stratified_bootstrap_ci(scores, _share_above(tau), confidence, n_resamples, seed) for tau in t]
    share, low, high = (np.array(v, dtype=float) for v in zip(*rows))
    return Profile(t, share, low, high)


def _share_above(tau: float):
    """The statistic ``f(x, axis)``: the share of ``x`` above ``tau``."""
    return lambda x, axis=-1: np.mean(x > tau, axis=axis)
