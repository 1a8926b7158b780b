"""Shared helpers for the portdock tests: an independent BFS and small hand-drawn maps."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from portdock import PortDockingEnv, PortMap


def bfs_distances(land: np.ndarray, source) -> np.ndarray:
    """Steps of the shortest 4-connected water path from ``source`` to every cell.

    Written here, independently of :meth:`PortMap.water_distance`, as the reference the
    package is checked against. Land and water cut off from ``source`` get ``inf``.
    """
    land = np.asarray(land, dtype=bool)
    h, w = land.shape
    dist = np.full((h, w), np.inf)
    dist[source] = 0.0
    queue = deque([tuple(source)])
    while queue:
        r, c = queue.popleft()
        for nr, nc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if 0 <= nr < h and 0 <= nc < w and not land[nr, nc] and np.isinf(dist[nr, nc]):
                dist[nr, nc] = dist[r, c] + 1
                queue.append((nr, nc))
    return dist


#: A small windy test port: a pier, a moored hull and a berth, two starts.
SMALL_PORT = """
S.......
..##....
..#..#..
..#.G#..
........
.......S
"""


@pytest.fixture
def small_port() -> PortMap:
    return PortMap.from_ascii(SMALL_PORT, name="small")


@pytest.fixture
def corridor() -> PortMap:
    """``S....G``: a 1 x 6 corridor of open water, start at col 0, berth at col 5."""
    return PortMap.from_ascii("S....G", name="corridor")


def make_env(port_map, **kwargs) -> PortDockingEnv:
    """An unwrapped env with no wind and no expansion unless asked for."""
    kwargs.setdefault("wind", "none")
    kwargs.setdefault("expansion_depth", 0)
    return PortDockingEnv(port_map, **kwargs)


def reload_and_compare(a, fresh, add_one, rounds: int = 3):
    """Save replay memory ``a``, load it into ``fresh`` and check the two continue alike.

    ``rounds`` times both sample 8 (beta 0.5), update the drawn priorities and store one
    more transition (``add_one(buffer)``); every sample must be identical. Returns the
    reloaded memory.
    """
    import io

    import torch

    f = io.BytesIO()
    torch.save(a.state_dict(), f)
    f.seek(0)
    fresh.load_state_dict(torch.load(f, weights_only=True))
    for _ in range(rounds):
        sa, sb = a.sample(8, 0.5), fresh.sample(8, 0.5)
        for x, y in zip(sa, sb):
            np.testing.assert_array_equal(x, y)
        a.update_priorities(sa.indices, sa.rewards)
        fresh.update_priorities(sb.indices, sb.rewards)
        add_one(a), add_one(fresh)
    return fresh
