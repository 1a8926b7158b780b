"""Edge expansion (the paper's Section III.C, Fig. 2): graded penalty layers around land.

Water cells within ``depth`` cells of an obstacle (chessboard distance, so diagonal
corners count) belong to an expansion layer. Layer 1 touches the obstacle, layer
``depth`` is the outermost. Entering a layer costs a penalty that grows from the outer
layer to the inner one; the obstacle itself carries the (much larger) collision penalty
of the environment. The depth is chosen from the wind level and a complexity measure of
the port, or set by hand.

Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from .wind import LEVELS, check_level

__all__ = [
    "expansion_layers",
    "layer_penalties",
    "complexity",
    "choose_depth",
    "WIND_DEPTH",
    "COMPLEX_PORT",
    "MAX_DEPTH",
]

#: Expansion depth for each wind level before the complexity adjustment.
WIND_DEPTH = {"none": 0, "low": 1, "medium": 2, "high": 3}
#: A port whose :func:`complexity` is at least this gets one more layer.
COMPLEX_PORT = 0.25
#: The deepest expansion :func:`choose_depth` returns.
MAX_DEPTH = 4


def expansion_layers(land: np.ndarray, depth: int) -> np.ndarray:
    """Layer index of every cell: 0 outside the expansion (and on land), else 1..depth.

    Layer ``k`` holds the water cells at chessboard distance ``k`` from the nearest land
    cell. The edge of the grid is open sea, not land.
    """
    land = np.asarray(land, dtype=bool)
    if int(depth) != depth or depth < 0:
        raise ValueError(f"expansion depth must be a whole number >= 0, got {depth!r}")
    if depth == 0 or not land.any():
        return np.zeros(land.shape, dtype=np.int16)
    # distance of every water cell to the nearest land cell (land cells get 0)
    dist = ndimage.distance_transform_cdt(~land, metric="chessboard")
    return np.where((dist >= 1) & (dist <= depth), dist, 0).astype(np.int16)


def layer_penalties(layers: np.ndarray, depth: int, innermost: float = 0.5) -> np.ndarray:
    """Penalty (a positive cost) for entering each cell, from its expansion layer.

    Layer ``k`` of ``depth`` costs ``innermost * (depth - k + 1) / depth``: the innermost
    layer (``k = 1``) costs ``innermost``, the outermost ``innermost / depth``; cells
    outside the expansion cost nothing.
    """
    layers = np.asarray(layers)
    if layers.size and layers.max() > depth:
        raise ValueError(f"layers go {layers.max()} deep but depth is {depth}: pass the depth the layers "
                         "were made with (expansion_layers(land, depth))")
    if depth == 0:
        return np.zeros(layers.shape)
    return np.where(layers > 0, innermost * (depth - layers + 1) / depth, 0.0)


def complexity(land: np.ndarray, radius: int = 2) -> float:
    """How cluttered a port is: the fraction of water cells within ``radius`` of an obstacle.

    Open sea scores near 0; a marina of narrow channels between piers and moored vessels
    scores high. Chessboard distance, as for the expansion layers.
    """
    land = np.asarray(land, dtype=bool)
    water = ~land
    if not water.any():
        raise ValueError("a map with no water has no complexity to measure")
    if not land.any():
        return 0.0
    dist = ndimage.distance_transform_cdt(water, metric="chessboard")
    return float((dist[water] <= radius).mean())


def choose_depth(wind_level: str, port_complexity: float) -> int:
    """The expansion depth for a wind level and a port complexity.

    The rule: ``WIND_DEPTH[level]`` (none 0, low 1, medium 2, high 3), plus one layer when
    ``port_complexity >= COMPLEX_PORT``, at most ``MAX_DEPTH``. Stronger wind pushes the
    vessel further off its line, so it needs a wider margin; a cluttered port has more
    edges to be pushed onto.
    """
    level = check_level(wind_level, allow_mixed=True)
    base = WIND_DEPTH["high"] if level == "mixed" else WIND_DEPTH[level]
    if not 0.0 <= port_complexity <= 1.0:
        raise ValueError(f"complexity must be in [0, 1], got {port_complexity}")
    return min(MAX_DEPTH, base + (1 if port_complexity >= COMPLEX_PORT else 0))


assert set(WIND_DEPTH) == set(LEVELS)
