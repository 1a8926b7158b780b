"""DQN, Double DQN and prioritized replay, for several seeds at once: the learner in one place.

The learner is split by responsibility, each part readable in one sitting; this module
gathers their public names (``from portdock.dqn import DQN, book_config``):

- :mod:`portdock.learn.config`: :class:`DQNConfig`, the hyperparameters (no torch), with
  the bootstrapped target as one named choice, ``config.target`` in :data:`TARGETS`
  (``"double"``: eq. 4, ``"dqn"``: eq. 3, ``"none"``: eq. 2);
- :mod:`portdock.learn.presets`: :func:`book_config`, :func:`large_port_config`;
- :mod:`portdock.learn.shaping`: the potentials and look-ahead advice that keep the
  optimal policy (:func:`distance_potential`, :func:`chart_potential`,
  :func:`chart_action_values`);
- :mod:`portdock.learn.agent`: :class:`DQN`, acting and the update of Algorithm 1
  (targets and gradient step, eqs. 2-4, in :meth:`DQN.td_targets` and :meth:`DQN.update`),
  and :func:`q_table`;
- :mod:`portdock.learn.loop`: the training loop with evaluations, callbacks, checkpoints
  and Ctrl-C (:func:`train_dqn`); :mod:`portdock.learn.state`: the checkpoint's contents.

Introduced in chapter 3, *DQN*; Double DQN in chapter 4, prioritized replay in chapter 5.
"""

from __future__ import annotations

from ..exact.evaluation import first_near_optimal  # re-exported, as before
from .agent import DQN
from .config import POTENTIALS, TARGETS, DQNConfig
from .loop import train_dqn
from .presets import LARGE_PORT, book_config, large_port_config
from .qtable import q_table
from .shaping import chart_action_values, chart_potential, distance_potential
from .state import CHECKPOINT_KEYS

__all__ = ["DQNConfig", "DQN", "train_dqn", "book_config", "large_port_config", "LARGE_PORT", "TARGETS",
           "first_near_optimal", "distance_potential", "chart_potential", "chart_action_values", "POTENTIALS",
           "q_table", "CHECKPOINT_KEYS"]
