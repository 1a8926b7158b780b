"""portdock: USV port docking with an improved Double DQN, after Hou, Er & Liu.

The package behind the book. The port world (chapter 1):

- :class:`PortMap` and :mod:`portdock.maps` (bundled marina, seeded generator),
- :mod:`portdock.imaging` (image -> grid), :mod:`portdock.expansion` (edge expansion),
  :mod:`portdock.wind` (wind zones),
- :class:`PortDockingEnv` (registered as ``portdock/PortDocking-v0``), its exact model
  :mod:`portdock.model` and the batched :class:`BatchedPortEnv`,
- :mod:`portdock.planning` (A*, value iteration, exact policy evaluation) and
  :mod:`portdock.plotting`.
"""

import gymnasium as _gym

from .env import DEFAULT_MAX_EPISODE_STEPS, ENV_ID, PortDockingEnv
from .maps import NoWaterRouteError, PortMap, PortMapError
from .model import PortModel, Rewards
from .vector import BatchedPortEnv
from .wind import WindField

__all__ = [
    "PortMap",
    "PortMapError",
    "NoWaterRouteError",
    "PortDockingEnv",
    "PortModel",
    "Rewards",
    "BatchedPortEnv",
    "WindField",
    "ENV_ID",
    "DEFAULT_MAX_EPISODE_STEPS",
]
__version__ = "0.1.0"

if ENV_ID not in _gym.registry:
    _gym.register(
        id=ENV_ID,
        entry_point="portdock.env:PortDockingEnv",
        max_episode_steps=DEFAULT_MAX_EPISODE_STEPS,
    )
