"""Learning to dock: replay, networks, schedules, tabular Q-learning, DQN and its family, PBT.

The book's chapters 2 to 8. Modules are imported on first use, so that
``import portdock.learn.config`` (the DQN's hyperparameters) needs no torch:

- :mod:`~portdock.learn.qlearning` and :mod:`~portdock.learn.qlearner` (chapter 2),
  :mod:`~portdock.learn.loop` (the training loop every learner shares), :mod:`~portdock.learn.replay`
  (chapter 5), :mod:`~portdock.learn.networks`, :mod:`~portdock.learn.schedules`
  (chapter 6), :mod:`~portdock.learn.dqn` (chapters 3-5), :mod:`~portdock.learn.pbt`
  (chapter 7), :mod:`~portdock.learn.improved` (chapter 8),
  :mod:`~portdock.learn.checkpoint`.

:func:`q_table` gives a learned agent's action values of every state.
"""

from __future__ import annotations

import importlib

__all__ = ["q_table"]

_LAZY = {"q_table": "qtable"}


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
