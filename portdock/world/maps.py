"""The port as a grid, under one name: :class:`PortMap`, the bundled ports and the generator.

Gathers :mod:`portdock.world.portmap`, :mod:`portdock.world.ports` and
:mod:`portdock.world.generator` (``from portdock.maps import PortMap, bundled``).

Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

from .portmap import Cell, NEIGHBOURS, NoWaterRouteError, PortMap, PortMapError  # noqa: F401
from .ports import (BUNDLED_BLOCK, BUNDLED_CELL_SIZE, BUNDLED_GOAL, BUNDLED_STARTS, TRAINING_HARBOUR, bundled,  # noqa: F401
                    bundled_image_path, training_harbour)
from .generator import generate  # noqa: F401

__all__ = ["PortMap", "PortMapError", "NoWaterRouteError", "bundled", "generate", "BUNDLED_STARTS", "BUNDLED_GOAL",
           "training_harbour"]
