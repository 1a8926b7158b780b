"""The grid path a learned (or optimal) policy sails, cleaned up for route planning.

:func:`portdock.exact.paths.nominal_path` follows a policy's most likely moves cell by
cell and ends where the vessel docks, collides or comes back to a cell it has visited. A
move against the chart's edge leaves the vessel where it was, so the path repeats that
cell; a repeated cell is not a move, and :func:`drop_repeats` removes it. What remains is
a 4-connected path of distinct moves, ready for :func:`portdock.route.plan_route`.

Introduced in chapter 10, *The final route*.
"""

from __future__ import annotations

from ..exact.paths import nominal_path

__all__ = ["drop_repeats", "grid_path"]


def drop_repeats(path) -> list[tuple[int, int]]:
    """``path`` without the cells that repeat the one before them (bumps against an edge)."""
    cells = [tuple(int(v) for v in c) for c in path]
    return [c for i, c in enumerate(cells) if i == 0 or c != cells[i - 1]]


def grid_path(env, policy, start=None, max_steps: int | None = None) -> list[tuple[int, int]]:
    """The nominal path of ``policy`` from ``start``, every cell a move (:func:`drop_repeats`).

    Arguments as for :func:`portdock.exact.paths.nominal_path`: ``start`` a cell, an
    index into the map's starts or None (the first start); ``max_steps`` defaults to the
    environment's time limit. The path docks iff its last cell is the map's berth.
    """
    return drop_repeats(nominal_path(env, policy, start, max_steps=max_steps))
