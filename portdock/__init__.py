"""portdock: USV port docking with an improved Double DQN, after Hou, Er & Liu.

The package behind the book. The port world (chapter 1):

- :class:`PortMap` and :mod:`portdock.maps` (bundled marina, seeded generator),
- :mod:`portdock.imaging` (image -> grid), :mod:`portdock.expansion` (edge expansion),
  :mod:`portdock.wind` (wind zones),
- :class:`PortDockingEnv` (registered as ``portdock/PortDocking-v0``), its exact model
  :mod:`portdock.model` and the batched :class:`BatchedPortEnv`,
- :mod:`portdock.planning` (A*, value iteration, exact policy evaluation) and
  :mod:`portdock.plotting`.

numpy's BLAS and torch run on one thread unless ``PORTDOCK_THREADS`` (or
``OMP_NUM_THREADS``) asks for more: see :mod:`portdock.threads`.
"""

from . import threads as _threads

# before numpy and torch load: one thread unless PORTDOCK_THREADS / OMP_NUM_THREADS say
# otherwise (small matrix products stall on a busy machine when split; see portdock.threads)
_threads.configure()

import gymnasium as _gym  # noqa: E402

from .env import DEFAULT_MAX_EPISODE_STEPS, ENV_ID, PortDockingEnv  # noqa: E402
from .maps import NoWaterRouteError, PortMap, PortMapError  # noqa: E402
from .model import PortModel, Rewards  # noqa: E402
from .vector import BatchedPortEnv  # noqa: E402
from .wind import WindField  # noqa: E402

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
