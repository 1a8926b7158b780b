"""A population as the unit: its best member, and the best of ``k`` independent seeds to set against it.

The members of a Population Based Training population are not independent runs: the
bottom of the ranking copies the weights of the top (:mod:`portdock.learn.pbt`), so after
a copy a member's history goes on from its donor's weights. Members are therefore never
pooled as runs; a population is one sample, summarised by :func:`population_summary`
(its best member by late score, its median member, the spread between members).

A population of ``k`` members trains ``k`` learners for the budget, as ``k`` independent
seeds do, so at equal total env steps a population's best member is set against the best
of ``k`` independent seeds: :func:`seed_groups` cuts the seeds into consecutive groups of
``k``, :func:`best_of` gives the best value of each group and
:func:`seed_group_summaries` summarises each group exactly as a population is (the same
rule picks its best run), so the two arms have one sample per ``k`` learners each.

Introduced in chapter 8, *The improved learner on the marina*.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..exact.evaluation import CONSECUTIVE
from .runs import censored_median, check_count, late_score, steps_to_threshold

__all__ = ["PopulationSummary", "population_summary", "seed_groups", "best_of", "seed_group_summaries"]


class PopulationSummary(NamedTuple):
    """The result of :func:`population_summary`: one population (or one group of seeds) as one sample."""

    members: int
    """the number of members (or seeds in the group)"""
    best: int
    """the index of the best member: the highest late score, ties to the one that counted first"""
    best_score: float
    """the best member's late score (:func:`portdock.stats.late_score`)"""
    best_steps: float
    """the env steps at which the best member first counts as near-optimal (``inf``: never)"""
    first_steps: float
    """the env steps at which any member first counts as near-optimal (``inf``: none does)"""
    median_score: float
    """the median of the members' late scores"""
    median_steps: float
    """the censored median of the members' steps to near-optimal"""
    worst_score: float
    """the lowest late score of a member"""
    spread: float
    """the highest late score less the lowest"""
    late_scores: tuple
    """every member's late score, in the members' order"""
    steps: tuple
    """every member's steps to near-optimal, in the members' order (``inf``: never)"""


def _best_member(scores: np.ndarray, steps: np.ndarray) -> int:
    """The highest score; among equal scores the fewest steps; then the lowest index."""
    return int(np.lexsort((np.arange(scores.size), steps, -scores))[0])


def population_summary(member_histories, last: int = 8, consecutive: int = CONSECUTIVE,
                       budget=None) -> PopulationSummary:
    """One population summarised as one sample: its best member, its median member, its spread.

    ``member_histories`` are the members' histories (``PBT.histories``, one per member).
    Each member's late score is the mean worst-start score of its last ``last``
    evaluations (:func:`portdock.stats.late_score`) and its steps are when it first counts
    as near-optimal (:func:`portdock.stats.steps_to_threshold` with ``consecutive`` and
    ``budget``). The best member is the one with the highest late score, ties broken by
    the one that counted first (then by index); the spread is the highest late score less
    the lowest. Members are never treated as independent runs.
    """
    if isinstance(member_histories, dict) or len(member_histories) == 0:
        raise ValueError("member_histories must be a non-empty list of the members' histories")
    scores = np.array([late_score(h, last) for h in member_histories], dtype=float)
    steps, _ = steps_to_threshold(list(member_histories), "step", consecutive, budget)
    best = _best_member(scores, steps)
    return PopulationSummary(int(scores.size), best, float(scores[best]), float(steps[best]), float(steps.min()),
                             float(np.median(scores)), censored_median(steps), float(scores.min()),
                             float(scores.max() - scores.min()), tuple(scores.tolist()), tuple(steps.tolist()))


def seed_groups(items, k: int) -> list[list]:
    """Independent seeds cut into consecutive groups of ``k``: ``items[0:k], items[k:2k], ...``.

    The grouping is fixed, with no resampling: the first ``k`` seeds in the order given
    make the first group, and so on. ``k`` is the size of the population the groups are
    set against, so a group trains as many learners for as many env steps as a
    population. The seeds must divide into groups of ``k`` exactly; else
    :class:`ValueError`.
    """
    check_count("k", k)
    items = list(items)
    if not items or len(items) % k:
        raise ValueError(f"{len(items)} seeds do not divide into groups of {k}; run a multiple of {k} seeds")
    return [items[i:i + k] for i in range(0, len(items), k)]


def best_of(values, k: int, higher_is_better: bool = True) -> np.ndarray:
    """The best value of each consecutive group of ``k`` independent seeds (:func:`seed_groups`).

    ``values`` holds one number per seed (a late score, or steps to near-optimal with
    ``higher_is_better=False``, where a censored ``inf`` loses to every finished run). The
    result has one entry per group: "the best of ``k`` independent seeds", to set against
    populations of ``k`` members at equal total env steps. Set like against like: a
    population's best score (:attr:`PopulationSummary.best_score`) against the best of the
    seeds' late scores, its first steps (:attr:`PopulationSummary.first_steps`) against the
    fewest of the seeds' steps.
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or np.isnan(v).any():
        raise ValueError("values must be one number per seed, none of them nan (a censored run is inf)")
    groups = np.array(seed_groups(v, k), dtype=float)
    return groups.max(axis=1) if higher_is_better else groups.min(axis=1)


def seed_group_summaries(histories, k: int, last: int = 8, consecutive: int = CONSECUTIVE,
                         budget=None) -> list[PopulationSummary]:
    """Each consecutive group of ``k`` independent seeds summarised as if it were a population.

    :func:`population_summary` of every group of :func:`seed_groups`: the same rule picks
    each group's best run (highest late score, ties to the one that counted first) as picks
    a population's best member, so its ``best_score`` and ``best_steps`` compare with a
    population's at equal total env steps.
    """
    return [population_summary(group, last, consecutive, budget) for group in seed_groups(histories, k)]
