"""portdock: USV port docking with an improved Double DQN, after Hou, Er & Liu.

The package behind the book, shaped like it:

- :mod:`portdock.world` (chapter 1): :class:`PortMap`, the bundled marina and the seeded
  generator, imaging, edge expansion, wind zones, the exact model :class:`PortModel`, the
  environment :class:`PortDockingEnv` (registered as ``portdock/PortDocking-v0``) and the
  batched :class:`BatchedPortEnv`;
- :mod:`portdock.exact`: shortest paths, value iteration, exact policy evaluation, the
  :class:`~portdock.exact.evaluation.Scorer`;
- :mod:`portdock.learn` (chapters 2-8): replay, networks, schedules, tabular Q-learning,
  DQN and its family, Population Based Training, the improved learner;
- :mod:`portdock.route` (chapter 10): grid path, turning points, B-spline, clearance, repair;
- above them: :mod:`portdock.plotting`, :mod:`portdock.stats`, :mod:`portdock.voyages`
  (simulation; its drawing is in :mod:`portdock.plotting.voyages`), the results files
  :mod:`portdock.results`, then :mod:`portdock.experiment` and the command line
  :mod:`portdock.cli`;
- underneath every layer: :mod:`portdock.files` (atomic writes, the task fingerprint),
  :mod:`portdock.provenance`, :mod:`portdock.threads`, :mod:`portdock.validate`
  (``tests/test_layers.py`` checks that no import goes back up).

Each module has one name, its home in a subpackage; each subpackage's ``__init__`` gathers
the names a reader imports (``from portdock.world import bundled``).

numpy's BLAS and torch run on one thread unless ``PORTDOCK_THREADS`` (or
``OMP_NUM_THREADS``) asks for more: see :mod:`portdock.threads`.
"""

from . import threads as _threads

# before numpy and torch load: one thread unless PORTDOCK_THREADS / OMP_NUM_THREADS say
# otherwise (small matrix products stall on a busy machine when split; see portdock.threads)
_threads.configure()

import gymnasium as _gym  # noqa: E402

from .world.env import DEFAULT_MAX_EPISODE_STEPS, ENV_ID, PortDockingEnv  # noqa: E402
from .world.portmap import NoWaterRouteError, PortMap, PortMapError  # noqa: E402
from .world.model import PortModel, Rewards  # noqa: E402
from .world.vector import BatchedPortEnv  # noqa: E402
from .world.wind import WindField  # noqa: E402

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
        entry_point="portdock.world.env:PortDockingEnv",
        max_episode_steps=DEFAULT_MAX_EPISODE_STEPS,
    )

#: the first module names of the package and where each concept lives now (an error names it)
_MOVED = {"checkpoint": "portdock.learn.checkpoint", "dqn": "portdock.learn.dqn", "env": "portdock.world.env",
          "evaluation": "portdock.exact.evaluation", "expansion": "portdock.world.expansion",
          "imaging": "portdock.world.imaging", "improved": "portdock.learn.improved", "maps": "portdock.world",
          "model": "portdock.world.model", "networks": "portdock.learn.networks", "pbt": "portdock.learn.pbt",
          "planning": "portdock.exact", "qlearning": "portdock.learn.qlearning", "replay": "portdock.learn.replay",
          "routes": "portdock.route", "schedules": "portdock.learn.schedules", "stacked_replay": "portdock.learn.replay",
          "vector": "portdock.world.vector", "wind": "portdock.world.wind", "cache": "portdock.learn.cache"}


def __getattr__(name):
    if name in _MOVED:
        raise AttributeError(f"portdock.{name} is gone: its names live in {_MOVED[name]} "
                             f"(e.g. from {_MOVED[name]} import ...)")
    raise AttributeError(f"module 'portdock' has no attribute {name!r}")
