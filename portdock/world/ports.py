"""The ports the package ships: the bundled marina (from its image) and a small training harbour.

Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from .portmap import Cell, PortMap

__all__ = ["BUNDLED_BLOCK", "BUNDLED_CELL_SIZE", "BUNDLED_GOAL", "BUNDLED_STARTS", "TRAINING_HARBOUR", "bundled",
           "bundled_image_path", "training_harbour"]


# -- the bundled marina --------------------------------------------------------------
#: Start cells of the bundled marina: open sea to the south-west and to the east (Fig. 6).
BUNDLED_STARTS: list[Cell] = [(46, 3), (28, 68)]
#: The berth of the bundled marina, alongside a pier deep inside the basin.
BUNDLED_GOAL: Cell = (21, 29)
#: Pixels per cell side in the bundled image (700 x 500 px -> 70 x 50 cells).
BUNDLED_BLOCK = 10
#: Metres per cell assumed for the bundled marina (a 350 m x 250 m harbour).
BUNDLED_CELL_SIZE = 5.0


def bundled_image_path() -> Path:
    """Path of the bundled synthetic marina image (``portdock/data/marina.png``)."""
    return Path(str(resources.files("portdock") / "data" / "marina.png"))


def bundled() -> PortMap:
    """The bundled port: a synthetic top-down marina image run through :meth:`PortMap.from_image`.

    The image is drawn by ``tools/draw_marina.py`` in the spirit of the paper's Fig. 4;
    it is not a real port.
    """
    return PortMap.from_image(
        bundled_image_path(),
        BUNDLED_STARTS,
        BUNDLED_GOAL,
        block=BUNDLED_BLOCK,
        cell_size=BUNDLED_CELL_SIZE,
        name="marina",
    )


# -- a small harbour for quick experiments --------------------------------------------
#: the ASCII chart of :func:`training_harbour` (``#`` land, ``S`` starts, ``G`` the berth)
TRAINING_HARBOUR = """
##################
##################
#....#....#......#
#....#....#......#
#....#..G.#......#
#....#....#......#
#.................
#.................
#######.....######
..................
S................S
..................
"""


def training_harbour() -> PortMap:
    """A 12 x 18 harbour (basin, two piers, a breakwater gap, two starts outside).

    Small enough that a DQN learns it in seconds, so the learners' chapters can compare
    variants over several seeds; the bundled marina is the benchmark.
    """
    return PortMap.from_ascii(TRAINING_HARBOUR, name="training harbour")
