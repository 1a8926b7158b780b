"""Turning points of a grid path (Section III.E), thinned by line of sight.

Introduced in chapter 10, *The final route*.
"""

from __future__ import annotations

import numpy as np

from .clearance import LandIndex, TOL, as_points, land_of

__all__ = ["as_path", "simplify_indices", "simplify_turns", "turn_indices", "turning_points"]


# -- turning points -------------------------------------------------------------------
def as_path(path) -> np.ndarray:
    """A grid path as ``(M, 2)`` ints, repeated cells dropped, 4-connectivity checked."""
    p = np.asarray(path, dtype=np.int64).reshape(-1, 2)
    if len(p) == 0:
        raise ValueError("the path is empty")
    p = p[np.r_[True, np.any(np.diff(p, axis=0) != 0, axis=1)]]
    bad = np.nonzero(np.abs(np.diff(p, axis=0)).sum(axis=1) != 1)[0]
    if len(bad):
        i = bad[0]
        raise ValueError(f"not a 4-connected grid path: {tuple(p[i])} -> {tuple(p[i + 1])}")
    return p


def turn_indices(p: np.ndarray) -> np.ndarray:
    d = np.diff(p, axis=0)
    return np.unique(np.r_[0, np.nonzero(np.any(d[1:] != d[:-1], axis=1))[0] + 1, len(p) - 1])


def turning_points(path) -> list[tuple[int, int]]:
    """The key turning points of a 4-connected grid path (Fig. 6): start, turns, goal.

    A cell is a turning point where the direction of travel changes, so a staircase,
    which turns at every cell, keeps every cell; :func:`simplify_turns` thins it.
    """
    p = as_path(path)
    return [(int(r), int(c)) for r, c in p[turn_indices(p)]]


def simplify_turns(points, land, margin: float = 0.5) -> list[tuple]:
    """Drop turning points whose neighbours see each other with ``margin`` cells to spare.

    Greedy line of sight: from each kept point, jump to the last of the following points
    that are all in sight, the straight segment keeping at least ``margin`` from every
    land square (exact distance). A staircase in open water becomes one straight leg.
    ``land`` is a boolean grid or a :class:`PortMap`.
    """
    pts = as_points(points, "simplify_turns")
    return [tuple(points[i]) for i in simplify_indices(pts, LandIndex(land_of(land)[0]), margin)]


def simplify_indices(pts: np.ndarray, index: LandIndex, margin: float, chunk: int = 8) -> list[int]:
    keep = [0]
    while keep[-1] < len(pts) - 1:
        i = j = keep[-1]
        j += 1  # consecutive points stay joined, as in the grid path
        while j < len(pts) - 1:
            cand = np.arange(j + 1, min(j + 1 + chunk, len(pts)))
            ok = [index.polyline(pts[[i, c]], margin)[0].min() >= margin - TOL for c in cand]
            n_ok = len(ok) if all(ok) else ok.index(False)
            j = int(cand[n_ok - 1]) if n_ok else j
            if n_ok < len(ok):
                break
        keep.append(j)
    return keep
