"""Learning to dock (chapters 2-8): tabular Q-learning, DQN and its family, PBT, the improved learner.

One concept per module:

- :mod:`~portdock.learn.learner` (:class:`Learner`, the protocol every learner satisfies) and
  :mod:`~portdock.learn.loop` (the training loop they share);
- :mod:`~portdock.learn.qlearning` (the tabular update, eq. (1), :func:`td_update`) and
  :mod:`~portdock.learn.qlearner` (:class:`QLearner`, tabular Q-learning), chapter 2;
- :mod:`~portdock.learn.targets` (the bootstrapped targets of eqs. (2)-(4),
  :func:`bootstrapped_target`), :mod:`~portdock.learn.config` (:class:`DQNConfig`, no
  torch), :mod:`~portdock.learn.presets`, :mod:`~portdock.learn.networks`,
  :mod:`~portdock.learn.optimizer`, :mod:`~portdock.learn.regression` (can a network
  represent the task's answer?), :mod:`~portdock.learn.shaping` and
  :mod:`~portdock.learn.dqn` (:class:`DQN`), chapters 3-4;
- :mod:`~portdock.learn.replay`, :mod:`~portdock.learn.sumtree` and
  :mod:`~portdock.learn.prioritized` (eqs. (5)-(6): :func:`priority`,
  :func:`sampling_probability`, :func:`importance_weights`), chapter 5;
- :mod:`~portdock.learn.schedules` (eq. (7), :func:`dynamic_epsilon`), chapter 6;
  :mod:`~portdock.learn.pbt` (:func:`truncation_selection`), chapter 7;
- :mod:`~portdock.learn.improved` (the paper's learner and its task) and
  :mod:`~portdock.learn.table2`, chapter 8;
- :mod:`~portdock.learn.starts`, :mod:`~portdock.learn.state`,
  :mod:`~portdock.learn.checkpoint`, :mod:`~portdock.learn.qtable`.

This facade gathers the names a reader imports (``from portdock.learn import DQN``). They
are imported on first use, so that ``import portdock.learn`` (and its torch-free modules,
such as the config) needs no torch.
"""

from __future__ import annotations

import importlib

#: each public name of the facade and the module (under ``portdock.learn``) that defines it
_HOMES = {
    "Learner": "learner",
    "QLearningConfig": "qlearning", "train_q_learning": "qlearner", "td_update": "qlearning",
    "epsilon_greedy": "qlearning", "QLearner": "qlearner",
    "TARGETS": "targets", "bootstrapped_target": "targets",
    "DQNConfig": "config", "POTENTIALS": "config", "FEATURES": "config", "NETWORKS": "config",
    "OPTIMIZERS": "config",
    "book_config": "presets", "large_port_config": "presets", "LARGE_PORT": "presets",
    "reward_alone_config": "presets", "REWARD_ALONE": "presets",
    "RegressionConfig": "regression", "fit_q_star": "regression", "representability": "regression",
    "DQN": "dqn", "train_dqn": "dqn", "q_table": "qtable", "CHECKPOINT_KEYS": "state",
    "distance_potential": "shaping", "chart_potential": "shaping", "chart_action_values": "shaping",
    "state_features": "networks", "StackedQNetwork": "networks", "NumpyQNetwork": "networks",
    "StackedAdam": "optimizer", "StackedSGD": "optimizer", "make_optimizer": "optimizer", "ReplayBuffer": "replay", "SumTree": "sumtree",
    "PrioritizedReplayBuffer": "prioritized", "priority": "prioritized", "sampling_probability": "prioritized",
    "importance_weights": "prioritized", "EPSILONS": "schedules", "epsilon_schedule": "schedules",
    "PaperEpsilon": "schedules", "dynamic_epsilon": "schedules",
    "PBT": "pbt", "PBTConfig": "pbt", "truncation_selection": "pbt",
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
