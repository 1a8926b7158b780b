"""Arms compared: probability of improvement, the rank test, power, verdicts, Holm's correction.

The comparing part of :mod:`portdock.stats` (see there for why the rank test is Mann-Whitney
with censored runs tied at the budget, which is Gehan's test for one common budget), with
the Holm-Bonferroni correction of a family of verdicts and a sweep of the near-optimal
threshold that says whether the arms' ranking depends on it.

Introduced in chapter 8, *The improved learner on the marina*.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np
from scipy import stats as sps

from ..exact.evaluation import CONSECUTIVE, NEAR_OPTIMAL_SUCCESS
from .runs import Interval, censor, censored_median, check_confidence, percentile_interval, steps_to_threshold

__all__ = ["probability_of_improvement", "probability_of_improvement_ci", "rank_test", "RankTest",
           "min_p_value", "rank_test_power", "detectable_improvement", "compare", "Verdict",
           "reached_p_value", "holm", "corrected_verdicts", "CorrectedVerdict", "threshold_sweep",
           "ThresholdSweep"]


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


# ---------------------------------------------------------------- a family of comparisons

def holm(p_values) -> np.ndarray:
    """Holm-Bonferroni adjusted p-values, in the order given.

    Holm (1979), *A simple sequentially rejective multiple test procedure*: with the ``m``
    p-values sorted, ``p_(1) <= ... <= p_(m)``, the ``i``-th adjusted one is
    ``max_{j <= i} min(1, (m - j + 1) p_(j))``; rejecting where it is at most ``alpha``
    keeps the chance of any false rejection in the family at most ``alpha``, whatever
    the dependence between the tests. The adjusted values are monotone in the raw ones and
    capped at 1. ``[0.01, 0.04, 0.03, 0.005]`` gives ``[0.03, 0.06, 0.06, 0.02]``.
    """
    p = np.asarray(p_values, dtype=float)
    if p.ndim != 1 or np.isnan(p).any() or np.any((p < 0) | (p > 1)):
        raise ValueError(f"p-values must be a 1-D sequence of numbers in [0, 1], got {p_values!r}")
    order = np.argsort(p, kind="stable")
    steps = np.maximum.accumulate((p.size - np.arange(p.size)) * p[order])
    adjusted = np.empty_like(p)
    adjusted[order] = np.minimum(steps, 1.0)
    return adjusted


class CorrectedVerdict(NamedTuple):
    """A :class:`Verdict` of :func:`compare` after :func:`corrected_verdicts` (Holm's correction)."""

    text: str
    """the verdict's sentence with the correction: "..., Holm-corrected over a family of 5
    comparisons (ablations): p = 0.04, still significant at 0.05", or, where the correction
    undoes it, that the arms are not distinguishable after it"""
    distinguishable: bool
    """whether the Holm-adjusted p-value is at most ``alpha``"""
    better: str | None
    """the better arm where still distinguishable, else ``None``"""
    p_value: float
    """the rank test's own p-value"""
    adjusted_p: float
    """the Holm-adjusted p-value over the family"""
    alpha: float
    """the significance level the family is tested at"""
    family: str
    """the family's name ("ablations on the marina")"""
    family_size: int
    """the number of comparisons in the family"""
    verdict: Verdict
    """the uncorrected verdict"""

    @property
    def correction(self) -> str:
        """``"Holm-corrected over a family of 5 comparisons (ablations)"``."""
        plural = "s" if self.family_size != 1 else ""
        name = f" ({self.family})" if self.family else ""
        return f"Holm-corrected over a family of {self.family_size} comparison{plural}{name}"


def _corrected(v: Verdict, adjusted: float, alpha: float, family: str, size: int) -> CorrectedVerdict:
    """One verdict with its adjusted p-value and the sentence that says so."""
    holds = adjusted <= alpha
    c = CorrectedVerdict("", holds, v.better if holds else None, v.test.p_value, float(adjusted), alpha, family,
                         size, v)
    if holds or not v.distinguishable:
        state = "still significant" if holds else "not significant"
        text = f"{v.text}, {c.correction}: p = {adjusted:.3g}, {state} at {alpha:g}"
    else:
        text = (f"not distinguishable once {c.correction} (p = {adjusted:.3g} > {alpha:g}); "
                f"uncorrected: {v.text}")
    return c._replace(text=text)


def corrected_verdicts(verdicts, alpha: float = 0.05, family: str = ""):
    """The verdicts of :func:`compare` corrected together by Holm's method (:func:`holm`).

    ``verdicts`` is a sequence of :class:`Verdict` (or a mapping name -> verdict, kept as a
    mapping): the family of comparisons a chapter draws conclusions from, named ``family``.
    Each comes back as a :class:`CorrectedVerdict` with its Holm-adjusted p-value, whether it
    still holds at ``alpha`` and the family's name and size, in the order given. Every
    verdict must have been decided at this ``alpha`` (its rank test p-value at most
    ``alpha`` exactly when it says distinguishable); else :class:`ValueError`.
    """
    if not 0 < alpha < 1:
        raise ValueError(f"alpha must lie strictly between 0 and 1 (e.g. 0.05), got {alpha!r}")
    names = list(verdicts) if isinstance(verdicts, Mapping) else None
    items = [verdicts[n] for n in names] if names is not None else list(verdicts)
    for v in items:
        if not isinstance(v, Verdict):
            raise ValueError(f"corrected_verdicts takes the Verdicts of compare, got {type(v).__name__}")
        if (v.test.p_value <= alpha) != v.distinguishable:
            raise ValueError(f"a verdict with p = {v.test.p_value:.3g} was decided at another alpha than {alpha:g}")
    adjusted = holm([v.test.p_value for v in items])
    out = [_corrected(v, float(a), alpha, family, len(items)) for v, a in zip(items, adjusted)]
    return dict(zip(names, out)) if names is not None else out


# ---------------------------------------------------------------- the threshold's say in a ranking

class ThresholdSweep(NamedTuple):
    """The result of :func:`threshold_sweep`: per threshold and arm, the runs that count and their steps."""

    score_thresholds: tuple
    """the score thresholds swept, in order"""
    success_thresholds: tuple
    """the success threshold matched with each score threshold (a number, or one per start)"""
    consecutive: int
    """the evaluations in a row a run must be near-optimal at to count"""
    budget: float | None
    """the env-step budget a run that never counts is censored at (None: none)"""
    runs: dict
    """arm -> its number of runs"""
    counted: dict
    """arm -> the runs that count at each threshold"""
    median_steps: dict
    """arm -> the censored median env steps to count at each threshold (``inf``: half or more never do)"""
    ranking: tuple
    """at each threshold the arms by the share of their runs that count, best first, as groups of
    tied arms: ``(("improved",), ("ddqn", "dqn"))``"""
    same_ranking: bool
    """whether the ranking (ties included) is the same at every threshold"""
    flips: tuple
    """pairs of arms ``(a, b)`` that one threshold ranks ``a`` above ``b`` and another ``b`` above ``a``"""

    def ranking_text(self, i: int) -> str:
        """The ranking at the ``i``-th threshold: ``"improved > ddqn = dqn"``."""
        return " > ".join(" = ".join(group) for group in self.ranking[i])

    def summary(self) -> str:
        """One sentence: whether the ranking holds at every threshold, or which arms swap places."""
        span = (f"score threshold {self.score_thresholds[0]:g}" if len(self.score_thresholds) == 1 else
                f"score thresholds {', '.join(f'{t:g}' for t in self.score_thresholds)}")
        if self.same_ranking:
            return f"the ranking by runs that count is the same at {span}: {self.ranking_text(0)}"
        if not self.flips:
            return f"the ranking by runs that count changes only by ties at {span}"
        pairs = "; ".join(f"{a} and {b}" for a, b in self.flips)
        return f"the ranking by runs that count depends on the threshold ({span}): {pairs} swap places"

    def __str__(self) -> str:
        """A table: one line per threshold, each arm's counted runs and median steps, and the ranking."""
        lines = []
        for i, (score, success) in enumerate(zip(self.score_thresholds, self.success_thresholds)):
            cells = ", ".join(f"{a} {self.counted[a][i]}/{self.runs[a]} ({_steps_text(self.median_steps[a][i])})"
                              for a in self.runs)
            lines.append(f"score >= {score:g}, success >= {_success_text(success)}: {cells}; {self.ranking_text(i)}")
        return "\n".join(lines + [self.summary()])

    def to_json(self) -> dict:
        """The sweep as plain lists and dicts (``json.dumps`` writes ``inf`` steps as ``Infinity``)."""
        return {"score_thresholds": list(self.score_thresholds),
                "success_thresholds": [s if np.ndim(s) == 0 else list(s) for s in self.success_thresholds],
                "consecutive": self.consecutive, "budget": self.budget, "runs": dict(self.runs),
                "counted": {a: list(v) for a, v in self.counted.items()},
                "median_steps": {a: list(v) for a, v in self.median_steps.items()},
                "ranking": [[list(g) for g in r] for r in self.ranking], "same_ranking": self.same_ranking,
                "flips": [list(f) for f in self.flips], "summary": self.summary()}


def _steps_text(v: float) -> str:
    return "not reached" if not np.isfinite(v) else f"median {v:g} steps"


def _success_text(s) -> str:
    return f"{s:g}" if np.ndim(s) == 0 else "[" + ", ".join(f"{x:g}" for x in s) + "]"


def _success_thresholds(success_thresholds, n: int) -> tuple:
    """One success threshold per score threshold: ``None`` is 0.99 throughout, a number is that throughout."""
    if success_thresholds is None:
        return (float(NEAR_OPTIMAL_SUCCESS),) * n
    if np.ndim(success_thresholds) == 0:
        return (float(success_thresholds),) * n
    out = tuple(float(s) if np.ndim(s) == 0 else tuple(float(x) for x in s) for s in success_thresholds)
    if len(out) != n:
        raise ValueError(f"success_thresholds needs one entry per score threshold ({n}), got {len(out)}")
    return out


def _flags_at(history: dict, score: float, success) -> list[bool]:
    """At each evaluation: whether every start scored at least ``score`` and docked at least ``success``."""
    if "eval/score" not in history or "eval/success" not in history:
        raise ValueError("a threshold sweep needs histories with eval/score and eval/success")
    return [bool(np.all(np.asarray(sc) >= score) and np.all(np.asarray(su) >= np.asarray(success)))
            for sc, su in zip(history["eval/score"], history["eval/success"])]


def _weak_order(shares: dict) -> tuple:
    """The arms by share, best first, as groups of equal shares (each group in the arms' order)."""
    levels = sorted(set(shares.values()), reverse=True)
    return tuple(tuple(a for a in shares if shares[a] == level) for level in levels)


def _flips(shares_by_threshold: list[dict]) -> tuple:
    """Pairs of arms whose strict order reverses between two thresholds."""
    arms = list(shares_by_threshold[0])
    out = []
    for i, a in enumerate(arms):
        for b in arms[i + 1:]:
            above = any(s[a] > s[b] for s in shares_by_threshold)
            below = any(s[a] < s[b] for s in shares_by_threshold)
            if above and below:
                out.append((a, b))
    return tuple(out)


def threshold_sweep(histories_by_arm, score_thresholds=(0.90, 0.92, 0.94, 0.96, 0.98), success_thresholds=None,
                    consecutive: int = CONSECUTIVE, budget=None) -> ThresholdSweep:
    """Does the arms' ranking depend on where "near-optimal" is drawn? The verdict at each threshold.

    ``histories_by_arm`` maps each arm's name to its runs' histories. At every score
    threshold an evaluation is near-optimal when every start's ``eval/score`` is at least
    the threshold and every start's ``eval/success`` at least the matching success
    threshold; a run *counts* once it is near-optimal at ``consecutive`` evaluations in a
    row (:func:`portdock.exact.evaluation.first_near_optimal`). Per arm the sweep records
    how many runs count and their censored median env steps (:func:`steps_to_threshold`
    and :func:`censored_median`; ``budget`` cuts every run at one common budget), ranks the
    arms by the share of their runs that count (the count itself when the arms have
    equally many runs; equal shares tie) and says whether that ranking is the same at
    every threshold and which pairs of arms swap places.

    ``success_thresholds`` is ``None`` (0.99 at every score threshold), one number for all,
    or one entry per score threshold, each a number or one per start. The flags are
    recomputed from the scores, not read from ``eval/near_optimal``: on a port where even
    the optimum docks less often than 0.99 from some start, the recorded flag used the
    optimum's docking probability less 0.01 there, which the history does not hold, so pass
    those per-start thresholds to reproduce it.
    """
    if not isinstance(histories_by_arm, Mapping) or not histories_by_arm:
        raise ValueError("histories_by_arm must map each arm's name to its runs' histories")
    scores = tuple(float(t) for t in np.atleast_1d(np.asarray(score_thresholds, dtype=float)))
    if not scores or any(np.isnan(scores)):
        raise ValueError(f"score_thresholds must be a non-empty sequence of numbers, got {score_thresholds!r}")
    successes = _success_thresholds(success_thresholds, len(scores))
    runs = {arm: len(hs) for arm, hs in histories_by_arm.items()}
    if any(n == 0 for n in runs.values()):
        raise ValueError(f"every arm needs at least one run, got {runs}")
    counted = {arm: [] for arm in runs}
    medians = {arm: [] for arm in runs}
    shares = []
    for score, success in zip(scores, successes):
        for arm, hs in histories_by_arm.items():
            relabelled = [{**h, "eval/near_optimal": _flags_at(h, score, success)} for h in hs]
            steps, reached = steps_to_threshold(relabelled, "step", consecutive, budget)
            counted[arm].append(int(reached.sum()))
            medians[arm].append(censored_median(steps))
        shares.append({arm: counted[arm][-1] / runs[arm] for arm in runs})
    ranking = tuple(_weak_order(s) for s in shares)
    return ThresholdSweep(scores, successes, consecutive, budget, runs,
                          {a: tuple(v) for a, v in counted.items()}, {a: tuple(v) for a, v in medians.items()},
                          ranking, all(r == ranking[0] for r in ranking), _flips(shares))
