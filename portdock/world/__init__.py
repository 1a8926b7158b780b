"""The port and its physics (chapter 1): the grid, the bundled ports, wind, expansion, the MDP.

- :mod:`~portdock.world.imaging`: image to binary map to grid (the paper's Fig. 4);
- :mod:`~portdock.world.portmap`: :class:`PortMap`, the grid of land and water with its
  starts and berth; :mod:`~portdock.world.ports`: the bundled marina, the training
  harbour and Dalian's Xinghai Bay; :mod:`~portdock.world.coast`: a real shoreline (GSHHG)
  clipped to a box and drawn as a port image; :mod:`~portdock.world.generator`: seeded random ports;
- :mod:`~portdock.world.expansion`: graded edge expansion (depth by wind and complexity);
- :mod:`~portdock.world.wind`: wind at three levels from four directions, in zones;
- :mod:`~portdock.world.model`: the exact transition and reward model :class:`PortModel`;
- :mod:`~portdock.world.env`: the Gymnasium environment :class:`PortDockingEnv`;
  :mod:`~portdock.world.vector`: :class:`BatchedPortEnv`, many of them at once.

This facade gathers the names a reader imports (``from portdock.world import bundled``);
every name lives in one of the modules above. Introduced in chapter 1, *The port as a
grid world*.
"""

from __future__ import annotations

from .env import PortDockingEnv
from .generator import generate
from .model import PortModel, Rewards
from .portmap import Cell, NEIGHBOURS, NoWaterRouteError, PortMap, PortMapError
from .ports import (BUNDLED_BLOCK, BUNDLED_CELL_SIZE, BUNDLED_GOAL, BUNDLED_STARTS, DALIAN_INVENTED,
                    TRAINING_HARBOUR, bundled, bundled_image_path, dalian, dalian_outline, training_harbour)
from .vector import BatchedPortEnv
from .wind import WindField

__all__ = ["PortMap", "PortMapError", "NoWaterRouteError", "Cell", "NEIGHBOURS", "bundled", "bundled_image_path",
           "training_harbour", "dalian", "dalian_outline", "DALIAN_INVENTED", "generate", "BUNDLED_STARTS",
           "BUNDLED_GOAL", "BUNDLED_BLOCK", "BUNDLED_CELL_SIZE",
           "TRAINING_HARBOUR", "PortModel", "Rewards", "PortDockingEnv", "BatchedPortEnv", "WindField"]
