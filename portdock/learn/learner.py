"""The learner protocol: what tabular Q-learning, DQN and a PBT population have in common.

:class:`Learner` is the base of :class:`portdock.learn.qlearner.QLearner`,
:class:`portdock.learn.dqn.DQN` and :class:`portdock.learn.pbt.PBT`. Each learner writes its
own :meth:`~Learner.collect` (one step of every learner's episodes) and
:meth:`~Learner.learn` (eq. (1) on that batch, DQN's gradient steps, or those and a PBT
round); the base gives all of them the same

- :meth:`~Learner.run`, the shared training loop (:func:`portdock.learn.loop.run`);
- :meth:`~Learner.evaluate`, the exact score of every greedy policy, appended to
  :attr:`~Learner.histories` (:func:`portdock.learn.loop.evaluate`);
- :meth:`~Learner.greedy_policies` and :meth:`~Learner.score_policies`.

A learner has ``config`` (with ``total_steps``, ``eval_every`` and ``n_envs``),
``members``, ``step``, ``updates``, ``seconds``, ``histories`` (one per member, in the
format of :data:`portdock.learn.loop.HISTORY_KEYS`), ``label`` and ``save(path)``; the base
:meth:`~Learner.evaluate` also reads ``model``, ``potential``, ``epsilon`` (a schedule),
``scorer`` and the methods ``action_values``, ``learning_rates`` and ``take_losses``.

Introduced in chapter 2, *Tabular Q-learning*, and used from chapter 3, *DQN*, on.
"""

from __future__ import annotations

import numpy as np

from . import loop

__all__ = ["Learner"]


class Learner:
    """The base of every learner: the shared loop, evaluation and scoring over its own ``collect``/``learn``."""

    #: the progress bar's label
    label = "learner"

    def collect(self) -> None:
        """Step every member's episodes once (and store or keep what :meth:`learn` needs)."""
        raise NotImplementedError

    def learn(self) -> None:
        """Learn from what :meth:`collect` gathered."""
        raise NotImplementedError

    def action_values(self) -> np.ndarray:
        """``(M, S, A)``: every member's action values at every state."""
        raise NotImplementedError

    def greedy_policies(self) -> np.ndarray:
        """``(M, S)``: every member's greedy action in every state (ties: the lowest)."""
        return self.action_values().argmax(axis=-1)

    def score_policies(self, policies) -> list:
        """The exact :class:`portdock.exact.evaluation.Score` of each policy (``(M, S)``, one per member).

        All in one evaluation (``scorer.many``); a ``scorer`` that is a plain function of
        one policy is called once per policy.
        """
        many = getattr(self.scorer, "many", None)
        return many(policies) if many is not None else [self.scorer(p) for p in policies]

    def evaluate(self, sps: float) -> None:
        """Score every member's greedy policy exactly and append to its history (:func:`portdock.learn.loop.evaluate`)."""
        loop.evaluate(self, sps)

    def run(self, until: int | None = None, progress: bool = True, **kwargs) -> list[dict]:
        """Train until ``until`` env steps per member; returns :attr:`histories` (see :func:`portdock.learn.loop.run`)."""
        return loop.run(self, until, progress, **kwargs)
