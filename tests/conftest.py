"""Shared helpers for the portdock tests: an independent BFS, small hand-drawn maps, and the
time limit of each notebook under ``make test``."""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np
import pytest

from portdock import PortDockingEnv, PortMap


# -- a time limit per notebook -------------------------------------------------------------
#: Seconds each notebook took in the fast budget (``PORTDOCK_FAST=1``) through nbmake, from
#: the ``--durations`` table that ``make test`` prints (a 2-core x86_64 machine, while a
#: benchmark ran beside it). Refresh them from that table when a chapter's budget changes.
NOTEBOOK_SECONDS = {
    "00_preface.ipynb": 8, "01_port_grid_world.ipynb": 9, "02_tabular_q_learning.ipynb": 24,
    "03_dqn.ipynb": 12, "04_double_dqn.ipynb": 15, "05_prioritized_replay.ipynb": 21,
    "06_dynamic_epsilon.ipynb": 25, "07_population_based_training.ipynb": 19,
    "08_improved_learner.ipynb": 27, "09_wind_and_expansion.ipynb": 28, "10_final_route.ipynb": 24,
    "11_dalian.ipynb": 25,
}
#: A notebook may take this many times its recorded time, and at least NOTEBOOK_MIN_SECONDS,
#: before pytest-timeout fails it by name: a hung kernel then costs minutes, not the
#: per-cell limit of 10 minutes (or more, cell after cell).
NOTEBOOK_FACTOR = 3
NOTEBOOK_MIN_SECONDS = 120
#: The limit of a notebook with no recorded time yet (a new or renamed chapter).
NOTEBOOK_DEFAULT_SECONDS = 600


def notebook_timeout(name: str) -> int:
    """The time limit in seconds of the notebook called ``name`` under ``make test``."""
    if name not in NOTEBOOK_SECONDS:
        return NOTEBOOK_DEFAULT_SECONDS
    return max(NOTEBOOK_MIN_SECONDS, NOTEBOOK_FACTOR * NOTEBOOK_SECONDS[name])


def pytest_collection_modifyitems(config, items):
    """Give each notebook collected by nbmake its own time limit (pytest-timeout's marker);
    ``--timeout`` on the command line stays the limit of every other test."""
    for item in items:
        path = Path(str(item.fspath))
        if path.suffix == ".ipynb" and item.get_closest_marker("timeout") is None:
            item.add_marker(pytest.mark.timeout(notebook_timeout(path.name)))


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


#: A 2 x 4 open corridor, start top-left and berth bottom-right (the bad-input cases use it).
CORRIDOR_MAP = PortMap.from_ascii("S...\n...G")

#: A small windy test port: a pier, a moored hull and a berth, two starts.
SMALL_PORT = """
S.......
..##....
..#..#..
..#.G#..
........
.......S
"""


def serpentine(length: int, width: int = 20) -> str:
    """A serpentine channel of rows ``width`` wide: the berth ``length`` steps from the start."""
    rows, walk, k = [], [], 0
    while len(walk) <= length:
        r = len(rows)
        rows.append(["."] * width)
        cols = range(width) if k % 2 == 0 else range(width - 1, -1, -1)
        walk += [(r, c) for c in cols]  # walk[i] is i steps from the start
        gap = width - 1 if k % 2 == 0 else 0
        rows.append(["#"] * width)
        rows[-1][gap] = "."
        walk.append((r + 1, gap))
        k += 1
    rows[0][0] = "S"
    rows[walk[length][0]][walk[length][1]] = "G"
    return "\n".join("".join(r) for r in rows)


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
