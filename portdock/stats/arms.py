"""Two arms compared: probability of improvement, the rank test, power, and a verdict sentence.

The comparing part of :mod:`portdock.stats` (see there for why the rank test is Mann-Whitney
with censored runs tied at the budget, which is Gehan's test for one common budget).

Introduced in chapter 8, *The improved learner on the marina*.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy import stats as sps

from .runs import Interval, censor, check_confidence, percentile_interval

__all__ = ["probability_of_improvement", "probability_of_improvement_ci", "rank_test", "RankTest",
           "min_p_value", "rank_test_power", "detectable_improvement", "compare", "Verdict",
           "reached_p_value"]


def _pair_score(x, y, higher_is_better: bool):
    """``P(X better than Y) + P(tie) / 2`` over all pairs, batched over leading axes."""
    x, y = np.asarray(x, dtype=float)[..., :, None], np.asarray(y, dtype=float)[..., None, :]
    better = (x > y) if higher_is_better else (x < y)
    return (better + 0.5 * (x == y)).mean(axis=(-2, -1))


def _two_arms(a, b, cap):
    x, y = np.asarray(a, dtype=float).ravel(), np.asarray(b, dtype=float).ravel()
    if x.size == 0 or y.size == 0:
        raise ValueError(f"each arm needs at least one run, got {x.size} and {y.size}")
    if np.isnan(x).any() or np.isnan(y).any():
        raise ValueError("runs must not be nan; a censored run is inf (see steps_to_threshold)")
    if cap is not None:
        x, y = censor(x, cap), censor(y, cap)
    return x, y


def probability_of_improvement(a, b, higher_is_better: bool = True, cap=None) -> float:
    """``P(A better than B)``: the chance that a random run of arm A beats one of arm B.

    Ties count one half (Agarwal et al., 2021; it is the Mann-Whitney ``U / (n_a n_b)``).
    For steps to near-optimal pass ``higher_is_better=False``; censored (``inf``) runs
    then lose to every run that got there and tie with each other. ``cap`` censors both
    arms at one common budget first. 0.5 means no difference.
    """
    x, y = _two_arms(a, b, cap)
    return float(_pair_score(x, y, higher_is_better))


def probability_of_improvement_ci(a, b, higher_is_better: bool = True, cap=None, confidence: float = 0.95,
                                  n_resamples: int = 2_000, seed: int = 0) -> Interval:
    """:func:`probability_of_improvement` with a bootstrap interval (each arm resampled on its own)."""
    check_confidence(confidence)
    x, y = _two_arms(a, b, cap)
    value = float(_pair_score(x, y, higher_is_better))
    if (x.size == 1 or np.all(x == x[0])) and (y.size == 1 or np.all(y == y[0])):
        return Interval(value, value, value)
    with np.errstate(invalid="ignore"):
        res = sps.bootstrap((x, y), lambda u, v, axis=-1: _pair_score(u, v, higher_is_better),
                            confidence_level=confidence, n_resamples=n_resamples, method="percentile",
                            vectorized=True, paired=False, rng=np.random.default_rng(seed))
    return Interval(value, *percentile_interval(res.bootstrap_distribution, confidence))


class RankTest(NamedTuple):
    """The result of :func:`rank_test`."""

    p_value: float
    """two-sided permutation p-value of the Mann-Whitney statistic"""
    prob_improvement: Interval
    """``P(A better than B)`` with its bootstrap interval (the effect size)"""
    n_a: int
    n_b: int
    censored_a: int
    """runs of A that never got there (``inf``), tied at the budget"""
    censored_b: int
    exact: bool
    """whether every relabelling was enumerated (else ``n_resamples`` random ones)"""


def rank_test(a, b, higher_is_better: bool = True, cap=None, n_resamples: int = 9_999, seed: int = 0,
              confidence: float = 0.95) -> RankTest:
    """Mann-Whitney test of arms A and B as a permutation test; censored runs tie at the budget.

    The statistic is ``P(A better than B) - 1/2`` (mid-ranks for ties); its p-value comes
    from relabelling the pooled runs, enumerated exactly when there are at most
    ``n_resamples`` relabellings (5 against 5 seeds: 252), else drawn at random. With one
    common budget this is Gehan's test for censored data (see the module docstring).
    """
    x, y = _two_arms(a, b, cap)
    effect = probability_of_improvement_ci(x, y, higher_is_better, confidence=confidence, seed=seed)
    pooled = np.concatenate([x, y])
    exact = math.comb(x.size + y.size, x.size) <= n_resamples or min(x.size, y.size) == 1
    if np.all(pooled == pooled[0]):
        p = 1.0  # every relabelling gives the same statistic
    elif exact:
        p = _exact_rank_p(x, y, higher_is_better)
    else:
        # inf (censored) runs tie with each other; to the comparison they are one common value
        finite_max = np.max(np.abs(pooled[np.isfinite(pooled)]), initial=0.0)
        xs, ys = (np.clip(v, -finite_max - 1, finite_max + 1) for v in (x, y))
        res = sps.permutation_test((xs, ys), lambda u, v, axis=-1: _pair_score(u, v, higher_is_better) - 0.5,
                                   permutation_type="independent", vectorized=True, n_resamples=n_resamples,
                                   alternative="two-sided", rng=np.random.default_rng(seed))
        p = float(min(1.0, res.pvalue))
    return RankTest(p, effect, int(x.size), int(y.size), int(np.isinf(x).sum()), int(np.isinf(y).sum()), exact)


def _exact_rank_p(x, y, higher_is_better: bool) -> float:
    """Two-sided p of the rank statistic over every split of the pooled runs into two arms.

    The share of splits whose ``|P(A better) - 1/2|`` is at least the observed one; the
    statistic of a split is ``sum_ij m_i W_ij (1 - m_j) / (n_a n_b)`` with ``W`` the pair
    scores of the pooled runs and ``m`` the split's membership of arm A.
    """
    import itertools

    z = np.concatenate([x, y])
    zi, zj = z[:, None], z[None, :]
    w = ((zi > zj) if higher_is_better else (zi < zj)) + 0.5 * (zi == zj)
    splits = np.array(list(itertools.combinations(range(z.size), x.size)))
    m = np.zeros((len(splits), z.size))
    np.put_along_axis(m, splits, 1.0, axis=1)
    t = np.abs(((m @ w) * (1 - m)).sum(axis=1) / (x.size * y.size) - 0.5)
    observed = abs(float(_pair_score(x, y, higher_is_better)) - 0.5)
    return float(np.mean(t >= observed - 1e-12))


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


# ---------------------------------------------------------------- what n seeds can detect

def _check_sizes(n_a, n_b, alpha):
    for n in (n_a, n_b):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"seeds per arm must be positive integers, got {n_a!r} and {n_b!r}")
    if not 0 < alpha < 1:
        raise ValueError(f"alpha must lie strictly between 0 and 1 (e.g. 0.05), got {alpha!r}")


def min_p_value(n_a: int, n_b: int) -> float:
    """The smallest two-sided p-value the rank test can give with ``n_a`` and ``n_b`` runs.

    It is reached when every run of one arm beats every run of the other:
    ``2 / C(n_a + n_b, n_a)`` (3 against 3 seeds: 0.1, so no result is significant at 0.05).
    """
    _check_sizes(n_a, n_b, 0.5)
    return min(1.0, 2.0 / math.comb(n_a + n_b, n_a))


def _shifted_samples(n_a, n_b, n_sim, seed):
    rng = np.random.default_rng(seed)
    return rng.standard_normal((n_sim, n_a)), rng.standard_normal((n_sim, n_b))


def _power(x0, y0, prob_improvement, alpha):
    if prob_improvement in (0.0, 1.0):  # complete separation: the most extreme outcome
        return 1.0 if min_p_value(x0.shape[1], y0.shape[1]) <= alpha else 0.0
    shift = math.sqrt(2) * sps.norm.ppf(prob_improvement)  # P(X > Y) = Phi(shift / sqrt 2)
    p = sps.mannwhitneyu(x0 + shift, y0, alternative="two-sided", method="exact", axis=1).pvalue
    return float(np.mean(p <= alpha))


def rank_test_power(n_a: int, n_b: int, prob_improvement: float, alpha: float = 0.05, n_sim: int = 2_000,
                    seed: int = 0) -> float:
    """Power of the two-sided rank test to detect ``P(A better than B) = prob_improvement``.

    Simulated: ``n_sim`` pairs of samples from two normal distributions shifted so that
    ``P(X_A > X_B) = prob_improvement`` (``shift = sqrt(2) Phi^-1(p)``), each tested with
    the exact Mann-Whitney test (the permutation test of :func:`rank_test` without ties).
    0 where even the most extreme outcome is not significant (:func:`min_p_value` above
    ``alpha``: 3 against 3 seeds at 0.05).
    """
    _check_sizes(n_a, n_b, alpha)
    if not 0 <= prob_improvement <= 1:
        raise ValueError(f"a probability of improvement lies in [0, 1], got {prob_improvement!r}")
    if min_p_value(n_a, n_b) > alpha:
        return 0.0
    return _power(*_shifted_samples(n_a, n_b, n_sim, seed), prob_improvement, alpha)


def detectable_improvement(n_a: int, n_b: int, alpha: float = 0.05, power: float = 0.8, n_sim: int = 2_000,
                           seed: int = 0) -> float:
    """The smallest ``P(A better than B)`` above 1/2 that ``n_a`` and ``n_b`` runs detect with ``power``.

    Inverts :func:`rank_test_power` by bisection (to 0.005, the same simulated samples
    throughout so the power rises with the effect); ``nan`` where no effect is detectable
    (:func:`min_p_value` above ``alpha``). By symmetry ``1 - value`` is the detectable
    effect in the other direction; 1.0 means only a complete separation is.
    """
    _check_sizes(n_a, n_b, alpha)
    if not 0 < power < 1:
        raise ValueError(f"power must lie strictly between 0 and 1 (e.g. 0.8), got {power!r}")
    if min_p_value(n_a, n_b) > alpha:
        return float("nan")
    x0, y0 = _shifted_samples(n_a, n_b, n_sim, seed)
    lo, hi = 0.5, 1.0
    while hi - lo > 0.005:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if _power(x0, y0, mid, alpha) >= power else (mid, hi)
    return float(hi)


class Verdict(NamedTuple):
    """The outcome of :func:`compare`: a sentence and the numbers behind it."""

    text: str
    """one sentence: which arm is better (or that they are not distinguishable), with
    ``P(A better)``, its interval, the p-value and the number of seeds"""
    distinguishable: bool
    """whether the rank test rejects "no difference" at ``alpha``"""
    better: str | None
    """the name of the better arm, or ``None`` where not distinguishable"""
    test: RankTest
    detectable: float
    """the smallest ``P(A better)`` these seeds detect with 80 % power (``nan``: none)"""


def compare(a, b, name_a: str, name_b: str, what: str = "", higher_is_better: bool = True, cap=None,
            alpha: float = 0.05, seed: int = 0, unit: str = "seed") -> Verdict:
    """A verdict on arms A and B from :func:`rank_test`, as a sentence with its effect size.

    ``what`` names the measure ("env steps to near-optimal"). Where the test rejects at
    ``alpha`` the sentence says which arm is better; otherwise it says the arms are "not
    distinguishable at n seeds" and which probability of improvement those seeds could
    have detected (with 80 % power). ``unit`` names one sample ("seed", "population").
    """
    t = rank_test(a, b, higher_is_better, cap=cap, seed=seed)
    pi = t.prob_improvement
    detect = detectable_improvement(t.n_a, t.n_b, alpha)
    plural = "s" if max(t.n_a, t.n_b) > 1 else ""
    seeds = f"{t.n_a} {unit}{plural}" if t.n_a == t.n_b else f"{t.n_a} and {t.n_b} {unit}s"
    measure = f" on {what}" if what else ""
    numbers = f"P({name_a} better) = {pi:.2f}, rank test p = {t.p_value:.3g}"
    if t.censored_a or t.censored_b:
        numbers += f"; not reached: {t.censored_a} and {t.censored_b}"
    if t.p_value <= alpha:
        better, worse = (name_a, name_b) if pi.value > 0.5 else (name_b, name_a)
        text = f"{better} is better than {worse}{measure} ({numbers}; {seeds})"
        return Verdict(text, True, better, t, detect)
    if math.isnan(detect):
        reach = f"no outcome of {seeds} is significant at {alpha:g}"
    elif detect >= 1.0:
        reach = "only a complete separation would be detected with 80 % power"
    else:
        reach = f"only P >= {detect:.2f} (or <= {1 - detect:.2f}) would be detected with 80 % power"
    text = f"{name_a} and {name_b} are not distinguishable at {seeds}{measure} ({numbers}; {reach})"
    return Verdict(text, False, None, t, detect)
