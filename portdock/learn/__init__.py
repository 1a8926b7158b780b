"""Learning to dock (chapters 2-8): tabular Q-learning, DQN and its family, PBT, the improved learner.

One concept per module:

- :mod:`~portdock.learn.qlearning` (the tabular update, eq. 1) and
  :mod:`~portdock.learn.qlearner` (tabular Q-learning in the shared loop), chapter 2;
- :mod:`~portdock.learn.config` (:class:`DQNConfig`, no torch), :mod:`~portdock.learn.presets`,
  :mod:`~portdock.learn.networks`, :mod:`~portdock.learn.optimizer`,
  :mod:`~portdock.learn.shaping` and :mod:`~portdock.learn.dqn` (:class:`DQN`, eqs. 2-4),
  chapters 3-4;
- :mod:`~portdock.learn.replay`, :mod:`~portdock.learn.sumtree` and
  :mod:`~portdock.learn.prioritized` (eqs. 5-6), chapter 5;
- :mod:`~portdock.learn.schedules` (eq. 7), chapter 6; :mod:`~portdock.learn.pbt`, chapter 7;
- :mod:`~portdock.learn.improved` (the paper's learner and its task) and
  :mod:`~portdock.learn.table2`, chapter 8;
- :mod:`~portdock.learn.loop` (the training loop every learner shares),
  :mod:`~portdock.learn.starts`, :mod:`~portdock.learn.state`,
  :mod:`~portdock.learn.checkpoint`, :mod:`~portdock.learn.qtable`.

This facade gathers the names a reader imports (``from portdock.learn import DQN``). They
are imported on first use, so that ``import portdock.learn`` (and its torch-free modules,
such as the config) needs no torch.
"""

from __future__ import annotations

import importlib

#: each public name of the facade and the module (under ``portdock.learn``) that defines it
_HOMES = {
    "QLearningConfig": "qlearning", "train_q_learning": "qlearning", "td_update": "qlearning",
    "epsilon_greedy": "qlearning", "QLearner": "qlearner",
    "DQNConfig": "config", "TARGETS": "config", "POTENTIALS": "config", "FEATURES": "config",
    "book_config": "presets", "large_port_config": "presets", "LARGE_PORT": "presets",
    "DQN": "dqn", "train_dqn": "loop", "q_table": "qtable", "CHECKPOINT_KEYS": "state",
    "distance_potential": "shaping", "chart_potential": "shaping", "chart_action_values": "shaping",
    "state_features": "networks", "StackedQNetwork": "networks", "NumpyQNetwork": "networks",
    "StackedAdam": "optimizer", "ReplayBuffer": "replay", "SumTree": "sumtree",
    "PrioritizedReplayBuffer": "prioritized", "EPSILONS": "schedules", "epsilon_schedule": "schedules",
    "PaperEpsilon": "schedules", "PBT": "pbt", "PBTConfig": "pbt", "truncation_selection": "pbt",
    "paper_task": "improved", "learner_config": "improved", "improved_pbt": "improved", "train": "improved",
    "LEARNERS": "improved", "TABLE_II": "table2",
}

__all__ = sorted(_HOMES)


def __getattr__(name):
    if name in _HOMES:
        return getattr(importlib.import_module(f".{_HOMES[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_HOMES))
