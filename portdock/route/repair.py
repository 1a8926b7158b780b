"""From grid path to a checked route: fit, measure, repair until it keeps its clearance (Figs. 6-7).

Introduced in chapter 10, *The final route*.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import splev, splprep

from .clearance import (Clearance, FALLBACKS, LandIndex, PIECES_PER_CELL, Route, RouteError, RouteReport, SPACINGS,
                        TOL, clearance, cut_pieces, land_of, off_grid)
from .turns import as_path, simplify_indices, simplify_turns, turn_indices
from .spline import control_polygon, fit_spline, polyline_route, smooth

__all__ = ["plan_route"]


# -- the pipeline ---------------------------------------------------------------------
def _check(candidate, index: LandIndex, min_clearance: float):
    """``(parameters of the bad places or None, Clearance)`` of ``(route, tck, u)``.

    The polyline through the samples is measured exactly and, for a spline, the curve
    itself midway between samples, where it bulges out of the polyline.
    """
    route, tck, u = candidate
    d, where = index.polyline(route.points, min_clearance)
    q = cut_pieces(route.points, PIECES_PER_CELL)  # the same pieces, to place bad ones
    n = np.maximum(1, np.ceil(np.hypot(*np.diff(route.points, axis=0).T) * PIECES_PER_CELL
                              - 1e-9).astype(int))
    uq = np.r_[np.repeat(u[:-1], n), u[-1]]
    off = off_grid(q, index.land.shape)
    bad = (d < min_clearance - TOL) | (d <= 0) | off[:-1] | off[1:]
    ub = uq[:-1]
    if tck is not None:
        mid = 0.5 * (u[1:] + u[:-1])
        qm = np.array(splev(mid, tck)).T
        dm = index.signed(qm, min_clearance)
        badm = (dm < min_clearance - TOL) | (dm <= 0) | off_grid(qm, index.land.shape)
        d, where, ub, bad = np.r_[d, dm], np.r_[where, qm], np.r_[ub, mid], np.r_[bad, badm]
    i = int(np.argmin(d))
    return (ub[bad] if bad.any() else None), Clearance(float(d[i]), None, where[i])


def _resample(poly: np.ndarray, spacing) -> tuple[np.ndarray, np.ndarray]:
    """``(points, leg of each piece)``: each leg cut into equal pieces <= its spacing."""
    seg = np.diff(poly, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(*seg.T) / spacing - 1e-9).astype(int))
    idx = np.repeat(np.arange(len(seg)), n)
    t = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    return np.vstack([poly[idx] + t[:, None] * seg[idx], poly[-1:]]), idx


def _rounded(simple, cells, index, min_clearance, samples_per_cell):
    """Level 3: ``(candidate or None, Clearance, rejected)``, the control-polygon B-spline.

    Each leg of the simplified polygon starts with control points every 2 cells; legs
    at a bad place get the next finer spacing of :data:`SPACINGS`. When a bad leg is
    already finest, the path's own cells, every 1/2 cell, are tried last.
    """
    spacing, rejected = np.full(len(simple) - 1, SPACINGS[0]), 0
    while True:
        poly, leg = _resample(simple, spacing)
        cand = control_polygon(poly, samples_per_cell)
        bad_u, c = _check(cand, index, min_clearance)
        if bad_u is None:
            return cand, c, rejected
        rejected += 1
        k = cand[0].degree  # knot span j is shaped by control points j..j+k: legs j..j+k-1
        bad = np.unique(leg[np.clip(np.floor(bad_u).astype(int)[:, None] + np.arange(k),
                                    0, len(leg) - 1)])
        bad = np.unique(np.clip(np.r_[bad - 1, bad, bad + 1], 0, len(spacing) - 1))
        finer = bad[spacing[bad] > SPACINGS[-1]]
        if len(finer) == 0:
            break
        spacing[finer] = [SPACINGS[SPACINGS.index(s) + 1] for s in spacing[finer]]
    cand = control_polygon(_resample(cells, 0.5)[0], samples_per_cell)
    bad_u, c = _check(cand, index, min_clearance)
    return (cand if bad_u is None else None), c, rejected + (bad_u is not None)


def plan_route(path, land, min_clearance: float = 0.5, cell_size: float | None = None, *,
               degree: int = 3, smoothing: float = 0.0, samples_per_cell: float = 10,
               simplify: bool = True) -> tuple[Route, RouteReport]:
    """Grid path -> turning points -> B-spline -> checked, repaired route (Figs. 6-7).

    Each candidate is measured exactly (its sample polyline, and the spline between
    samples). If it leaves the grid or comes within ``min_clearance`` cells of land:

    1. the original turning points of the offending stretch (its control intervals and
       their neighbours) are reinserted and the spline refitted;
    2. when it has none left, its grid cells are; when none either, ``smoothing`` is
       cut (/10 down to 1e-3, then 0); when it is 0, every cell becomes a control point;
    3. a quadratic B-spline with the grid path as *control polygon*: it follows the
       straight legs exactly and rounds each turn within the hull of three control
       points, tighter (control points closer) only at the legs that need it;
    4. the polyline through the cell centres, which stays >= 0.5 cells from land.

    Each repair adds control points or steps smoothing or spacing down a finite list, so
    the loop ends. If even 4 misses ``min_clearance`` a :class:`RouteError` says what is
    achievable. A curve into a pier is never returned.

    Args:
        path: 4-connected ``(row, col)`` cells, e.g. from :func:`portdock.exact.paths.astar`.
        land: boolean land grid or a :class:`PortMap`.
        min_clearance: the least distance to land, in cells.
        cell_size: metres per cell for the report (default: the map's).
        degree, smoothing, samples_per_cell: as in :func:`smooth`.
        simplify: thin the turning points by line of sight (:func:`simplify_turns`)
            keeping ``max(min_clearance, 0.5)`` from land.

    Returns:
        ``(route, report)``: a :class:`Route` and a :class:`RouteReport`.
    """
    land, size = land_of(land)
    size = cell_size if cell_size is not None else size
    p = _checked_path(path, land, min_clearance)
    index, pf, turns = LandIndex(land), p.astype(np.float64), turn_indices(p)
    simple = turns[simplify_indices(pf[turns], index, max(min_clearance, 0.5))] if simplify else turns
    ctrl, s, level, repairs = simple, float(smoothing), 0, 0
    while True:  # levels 0-2: splprep through or near control points taken from the path
        cand = fit_spline(pf[ctrl], degree, s, samples_per_cell)
        bad_u, c = _check(cand, index, min_clearance)
        if bad_u is None:
            break
        repairs += 1
        extra, stretch_level = _stretch_points(ctrl, pf, turns, bad_u)
        level = max(level, stretch_level)
        if extra:  # (1) the turning points, then the cells, of the offending stretch
            ctrl = np.union1d(ctrl, extra)
        elif s > 0:  # (2) less smoothing
            s = s / 10 if s / 10 >= 1e-3 else 0.0
        elif len(ctrl) < len(p):  # (2) every cell of the path
            ctrl = np.arange(len(p))
        else:  # (3) the path as control polygon, then (4) the polyline
            cand, c, rejected, level = _last_resorts(simple, p, index, min_clearance, samples_per_cell, size)
            repairs += rejected
            break
    route = cand[0]
    return route, RouteReport(
        c.cells, None if size is None else c.cells * size, repairs, level, FALLBACKS[level],
        len(turns), len(simple), len(route.control_points), s,
        float(np.max(np.abs(route.curvature))))


def _checked_path(path, land: np.ndarray, min_clearance: float) -> np.ndarray:
    """``path`` as an ``(N, 2)`` int array of water cells; ValueError (one line) if it cannot be planned."""
    if min_clearance < 0:
        raise ValueError(f"min_clearance must be >= 0 cells, got {min_clearance}")
    p = as_path(path)
    if len(p) < 2:
        raise ValueError("the grid path needs at least two cells")
    if np.any((p < 0) | (p >= land.shape)) or land[p[:, 0], p[:, 1]].any():
        raise ValueError("the grid path leaves the grid or runs over land")
    return p


def _stretch_points(ctrl, pf, turns, bad_u) -> tuple[list, int]:
    """The path indices to add as control points where the spline came too close (repairs 1 and 2).

    ``bad_u`` are the offending chord-length parameters; the stretch is their control
    intervals and the neighbours (the spline's reach). Returns the original turning points
    inside it (level 1) or, when there are none, its grid cells (level 2), with the level.
    """
    u = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pf[ctrl], axis=0).T))]
    j = np.clip(np.searchsorted(u, bad_u, side="right") - 1, 0, len(ctrl) - 2)
    j = np.unique(np.clip(np.r_[j - 1, j, j + 1], 0, len(ctrl) - 2))  # the spline's reach
    spans = [(ctrl[a], ctrl[a + 1]) for a in j]
    extra = [t for t in turns if any(a < t < b for a, b in spans)]
    if extra:
        return extra, 1
    return [t for a, b in spans for t in range(a + 1, b)], 2


def _last_resorts(simple, p, index: LandIndex, min_clearance, samples_per_cell, size):
    """Repairs 3 and 4: the path as control polygon, else the polyline through the cells.

    Returns ``(candidate, clearance, rejected, level)``; :class:`RouteError` when even the
    polyline misses ``min_clearance``.
    """
    pf = p.astype(np.float64)
    cand, c, rejected = _rounded(pf[simple], pf, index, min_clearance, samples_per_cell)
    if cand is not None:
        return cand, c, rejected, 3
    cand = polyline_route(pf, samples_per_cell)
    c = _check(cand, index, min_clearance)[1]
    if c.cells < min_clearance - TOL:
        _raise_unreachable(c, p, index, min_clearance, size)
    return cand, c, rejected, 4


def _raise_unreachable(c: Clearance, p, index: LandIndex, min_clearance, size):
    ends = index.signed(p[[0, -1]].astype(np.float64))
    metres = "" if size is None else f" ({c.cells * size:.3g} m)"
    why = (" The start or the berth itself lies that close to land."
           if ends.min() < min_clearance - TOL else "")
    raise RouteError(
        f"no route with clearance >= {min_clearance:g} cells along this grid path: even the "
        f"polyline through its cell centres comes within {c.cells:.3g} cells{metres} of land "
        f"near (row, col) = ({c.point[0]:.1f}, {c.point[1]:.1f}).{why} Lower min_clearance "
        f"to at most {c.cells:.3g}, or plan the grid path with more edge expansion "
        "(astar(..., expansion_depth=...)) so that it keeps further from land.")
