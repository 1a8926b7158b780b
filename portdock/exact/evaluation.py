"""The exact score of a learned policy against the optimum.

For a policy ``pi`` and each start,

    score = (G_pi - G_rand) / (G_star - G_rand),

where ``G`` is the exact expected *undiscounted* episode return of the environment's own
reward within the time limit (:func:`portdock.exact.values.policy_statistics` with
``gamma=1``), ``G_star`` the optimal policy's and ``G_rand`` the uniform-random policy's.
A score of 1 is optimal, 0 is no better than chance. A policy is *near-optimal* when its
score is at least 0.98 from every start and it docks with probability at least 0.99 (or,
on a port where even the optimal policy docks less often, at least as often as the
optimum less 0.01).

Introduced in chapter 1, *The port as a grid world*; used by every learner's chapter.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .values import (PolicyStats, evaluate_policy, policy_statistics, policy_statistics_many,

    uniform_policy, value_iteration)
__all__ = ["Scorer", "Score", "greedy_policy", "first_near_optimal", "NEAR_OPTIMAL_SCORE", "NEAR_OPTIMAL_SUCCESS",
           "CONSECUTIVE"]

#: Score from every start above which a policy counts as near-optimal.
NEAR_OPTIMAL_SCORE = 0.98
#: Docking probability from every start above which a policy counts as near-optimal.
NEAR_OPTIMAL_SUCCESS = 0.99
#: Evaluations in a row a greedy policy must be near-optimal for a run to *count* as near-optimal.
CONSECUTIVE = 3


class Score(NamedTuple):
    """A policy's exact score; arrays ordered like ``port_map.starts``."""

    score: np.ndarray
    """(G_pi - G_rand) / (G_star - G_rand) per start"""
    returns: np.ndarray
    """exact expected undiscounted return per start"""
    success: np.ndarray
    """probability of docking within the time limit per start"""
    near_optimal: bool
    """score >= 0.98 and success >= 0.99 from every start (or, from a start where even the
    optimum docks with probability under 1, success within 0.01 of the optimum's)"""


def greedy_policy(q_values: np.ndarray) -> np.ndarray:
    """The greedy policy of action values ``(S, 4)``: one action per state (ties: lowest)."""
    return np.asarray(q_values).argmax(axis=-1)


class Scorer:
    """Scores policies on one environment; computes ``G_star`` and ``G_rand`` once.

    ``G_star`` comes from value iteration with ``gamma = optimum_gamma`` (default 1: the
    undiscounted optimum), evaluated exactly under the time limit.
    """

    def __init__(self, env, horizon: int | None = None, optimum_gamma: float = 1.0):
        self.env = env
        self.horizon = horizon
        self.optimal_values, self.optimal_policy = value_iteration(env, optimum_gamma)
        self.g_star = evaluate_policy(env, self.optimal_policy, 1.0, horizon)
        self.g_rand = evaluate_policy(env, uniform_policy(env), 1.0, horizon)
        optimum = policy_statistics(env, self.optimal_policy, 1.0, horizon)
        self.success_threshold = np.minimum(NEAR_OPTIMAL_SUCCESS, optimum.success - 0.01)
        if np.any(self.g_star - self.g_rand <= 0):
            raise ValueError("the optimal policy is no better than random here; the score is undefined")

    def __call__(self, policy) -> Score:
        """Exact score of a deterministic ``(S,)`` or stochastic ``(S, 4)`` policy."""
        return self._score(policy_statistics(self.env, policy, 1.0, self.horizon))

    def many(self, policies) -> list[Score]:
        """The scores of several policies (``(M, S)``, say one per learner), in one evaluation.

        Equal, to the bit, to ``[self(p) for p in policies]``
        (:func:`portdock.exact.values.policy_statistics_many`), and several times faster for
        the small ports of the book.
        """
        if len(policies) == 1:  # one policy: the single evaluation, faster on small ports
            return [self(policies[0])]
        return [self._score(s) for s in policy_statistics_many(self.env, policies, 1.0, self.horizon)]

    def _score(self, stats: PolicyStats) -> Score:
        score = (stats.returns - self.g_rand) / (self.g_star - self.g_rand)
        near = bool(np.all(score >= NEAR_OPTIMAL_SCORE) and np.all(stats.success >= self.success_threshold))
        return Score(score, stats.returns, stats.success, near)

    def __repr__(self) -> str:
        return f"Scorer(G_star={np.round(self.g_star, 3)}, G_rand={np.round(self.g_rand, 3)})"


def first_near_optimal(history: dict, consecutive: int = CONSECUTIVE):
    """The evaluation at which a run *counts* as near-optimal, or ``None``.

    Greedy policies flip in and out of near-optimal, so a run counts only once it has been
    near-optimal for ``consecutive`` evaluations in a row; the returned dict describes the
    last of them: ``{"step", "updates", "seconds", "index"}`` (``None`` where the history
    does not record updates or seconds, as tabular Q-learning's).
    """
    if isinstance(consecutive, bool) or not isinstance(consecutive, (int, np.integer)) or consecutive < 1:
        raise ValueError(f"consecutive must be a positive integer (evaluations in a row), got {consecutive!r}")
    run = 0
    for i, ok in enumerate(history["eval/near_optimal"]):
        run = run + 1 if ok else 0
        if run >= consecutive:
            return {"step": history["eval/step"][i], "index": i,
                    "updates": history["eval/updates"][i] if "eval/updates" in history else None,
                    "seconds": history["eval/seconds"][i] if "eval/seconds" in history else None}
    return None
