"""The settings the book's chapters train with: :func:`book_config` and :func:`large_port_config`.

Each preset is a :class:`portdock.learn.config.DQNConfig` with a few fields changed, and
every deviation from the paper's Table II is shown in a chapter. No torch is needed.

Introduced in chapter 3, *DQN*.
"""

from __future__ import annotations

import dataclasses
from types import MappingProxyType

from .config import DQNConfig

__all__ = ["book_config", "large_port_config", "LARGE_PORT", "reward_alone_config", "REWARD_ALONE"]


def book_config(**changes) -> DQNConfig:
    """The settings the book's chapters use, with ``changes`` applied (``dataclasses.replace``).

    Deviations from Table II, each shown in a chapter: ``gamma=0.99`` (with 0.9 the
    optimal discounted policy never docks, chapter 3), ``learning_rate=1e-3`` (1e-4 is
    ten times slower to converge at this scale), exploring starts with 100-step training
    episodes and shaping by the chart potential (plain ε-greedy from the map's starts does
    not find the berth, chapter 3), a small MLP (64, 64) and 16 episodes per learner.
    """
    base = DQNConfig(gamma=0.99, learning_rate=1e-3, n_envs=16, batch_size=64, updates_per_iteration=2,
                     hidden=(64, 64), target_update_period=250, exploring_starts=True, shaping=1.0,
                     potential="chart", train_episode_steps=100, epsilon_fraction=0.3,
                     total_steps=40_000, eval_every=1_000)
    return dataclasses.replace(base, **changes)


#: What :func:`large_port_config` changes in :func:`book_config` (read-only).
LARGE_PORT = MappingProxyType({"hidden": (128, 128), "batch_size": 256, "buffer_size": 100_000,
                               "updates_per_iteration": 4, "epsilon_fraction": 0.05, "total_steps": 300_000,
                               "eval_every": 2_500})


def large_port_config(**changes) -> DQNConfig:
    """The book's settings for a port the size of the bundled marina, with ``changes`` applied.

    :func:`book_config` is sized for the 12 x 18 training harbour. For the 50 x 70 marina
    :data:`LARGE_PORT` gives a (128, 128) network, minibatches of 256, a replay memory of
    100 000 and 4 updates per step of the episodes, for 300 000 env steps, with ε falling
    over the first 5 % of them. How it was found and what it reaches (seeds near-optimal,
    median steps) are measured by ``benchmarks/convergence.py`` (row ``ddqn_per_large``;
    the README gives the command, the machine and the figures).
    """
    return book_config(**{**LARGE_PORT, **changes})


#: What :func:`reward_alone_config` changes in :func:`book_config` (read-only).
REWARD_ALONE = MappingProxyType({
    "network": "table", "hidden": (), "optimizer": "sgd", "learning_rate": 0.5 * 64, "huber_delta": 100.0,
    "batch_size": 64, "buffer_size": 300_000, "updates_per_iteration": 8, "target_update_period": 50,
    "shaping": 0.0, "exploring_starts": False, "train_episode_steps": None, "epsilon_start": 1.0,
    "epsilon_end": 0.1, "epsilon_fraction": 0.05, "total_steps": 500_000, "eval_every": 5_000})


def reward_alone_config(**changes) -> DQNConfig:
    """A learner that learns the paper task from the environment's reward alone, with ``changes`` applied.

    No help of any kind: no shaping, no chart values, episodes from the map's own starts
    under the environment's time limit. The Q-network is the table network (one value per
    state and action; chapter 3 shows it is the network of the book that regression to Q*
    can fit), stepped by plain SGD at ``learning_rate = 0.5 * batch_size``, which moves a
    value drawn once in a minibatch half of the way to its target (eq. (1) with α = 0.5;
    scale it with ``batch_size``; a value drawn ``k`` times moves half of the way to the mean
    of its ``k`` targets, see :class:`portdock.learn.optimizer.StackedSGD`), 8 minibatches of 64 per step of the 16 episodes (32 replayed
    transitions per env step). The Huber threshold of 100 makes the loss the squared error
    on this reward scale (collisions -50), ε falls from 1 to 0.1 over the first 5 % of the
    budget and the table starts near 0, which is optimistic wherever the berth is more than
    a few dozen moves away: that optimism, more than ε, drives the exploration (a constant
    ε = 0.1 does as well). ``benchmarks/reward_alone.py`` measures these choices
    against their alternatives, one lever at a time (its figures:
    ``benchmarks/results/reward_alone.json`` and the book's page *Benchmarks*).
    """
    return book_config(**{**REWARD_ALONE, **changes})
