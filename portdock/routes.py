"""From grid path to a route a vessel can follow: turning points, B-spline, clearance check.

The planners return a 4-connected chain of cells. Section IV of the paper marks its key
turning points (Fig. 6) and smooths them with a B-spline into the final feasible route
(Fig. 7). A spline can cut a corner the grid path went round (Nav2 #2230), so
:func:`plan_route` checks the curve against the land squares and repairs it until it
clears, falling back, at worst, to the polyline through the path's cell centres.

Coordinates are grid coordinates ``[row, col]`` (row 0 at the top); land cell ``(r, c)``
is the square ``[r - 0.5, r + 0.5] x [c - 0.5, c + 0.5]``.

Introduced in chapter 9, *The final feasible route*.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.interpolate import splev, splprep
from scipy.spatial import cKDTree

__all__ = ["Route", "RouteReport", "Clearance", "RouteError", "turning_points",
           "simplify_turns", "smooth", "clearance", "collides", "plan_route"]

#: Samples per cell of length at which clearance is checked.
CHECK_SAMPLES_PER_CELL = 20
_TOL = 1e-9
_FALLBACKS = ("as requested", "turning points reinserted", "grid cells reinserted / less smoothing",
              "polyline through cell centres")


class RouteError(ValueError):
    """No route with the requested clearance exists along this grid path."""


class Route(NamedTuple):
    """A route sampled along its length, in grid coordinates.

    Heading and curvature use the chart frame: x = column (east), y = -row (north up).
    """

    points: np.ndarray
    """``(N, 2)`` samples ``[row, col]``; the first and last are exactly the start and goal"""
    heading: np.ndarray
    """``(N,)`` radians: 0 = east (+col), pi/2 = north (decreasing row), in (-pi, pi]"""
    curvature: np.ndarray
    """``(N,)`` signed curvature in 1/cells, ``(x'y'' - y'x'') / (x'^2 + y'^2)^(3/2)``;
    > 0 turning left (counter-clockwise on a north-up chart). 0 on a polyline's segments"""
    arc_length: np.ndarray
    """``(N,)`` cumulative length in cells from the start"""
    control_points: np.ndarray | None = None
    """``(K, 2)`` the points the spline was fitted to"""
    degree: int = 3
    """the spline degree actually used (1 = polyline)"""

    @property
    def length(self) -> float:
        """Total length of the route in cells."""
        return float(self.arc_length[-1])


class Clearance(NamedTuple):
    """The least distance from a route to land (see :func:`clearance`)."""

    cells: float
    """in cells; 0 when touching land, negative (minus the depth) when inside land"""
    metres: float | None
    """``cells * cell_size``, or ``None`` without a scale"""
    point: np.ndarray
    """``[row, col]`` of the sample where the minimum is reached"""


@dataclass(frozen=True)
class RouteReport:
    """What :func:`plan_route` did to produce its route."""

    clearance: float
    """least distance from the route to a land square, in cells"""
    clearance_m: float | None
    """the same in metres, when ``cell_size`` is known"""
    repairs: int
    """how many times the curve was found too close to land and refitted"""
    level: int
    """0 as requested, 1 turning points reinserted, 2 grid cells / less smoothing, 3 polyline"""
    fallback: str
    """the name of ``level``"""
    n_turning_points: int
    """turning points of the grid path (Fig. 6)"""
    n_simplified: int
    """turning points kept after line-of-sight simplification"""
    n_control_points: int
    """points the final curve was fitted to"""
    smoothing: float
    """the spline smoothing finally used"""
    max_curvature: float
    """largest |curvature| along the route, 1/cells"""


# -- turning points -------------------------------------------------------------------
def _as_path(path) -> np.ndarray:
    """A grid path as ``(M, 2)`` ints, repeated cells dropped, 4-connectivity checked."""
    p = np.asarray(path, dtype=np.int64).reshape(-1, 2)
    if len(p) == 0:
        raise ValueError("the path is empty")
    p = p[np.r_[True, np.any(np.diff(p, axis=0) != 0, axis=1)]]
    steps = np.abs(np.diff(p, axis=0)).sum(axis=1)
    if np.any(steps != 1):
        i = int(np.argmax(steps != 1))
        raise ValueError(f"not a 4-connected grid path: step {i} goes from "
                         f"{tuple(p[i])} to {tuple(p[i + 1])}")
    return p


def _turn_indices(p: np.ndarray) -> np.ndarray:
    d = np.diff(p, axis=0)
    turns = np.nonzero(np.any(d[1:] != d[:-1], axis=1))[0] + 1
    return np.unique(np.r_[0, turns, len(p) - 1])


def turning_points(path) -> list[tuple[int, int]]:
    """The key turning points of a 4-connected grid path (Fig. 6): start, turns, goal.

    A cell is a turning point where the direction of travel changes. A staircase, which
    changes direction at every cell, keeps every cell; :func:`simplify_turns` thins it.
    """
    p = _as_path(path)
    return [tuple(int(v) for v in p[i]) for i in _turn_indices(p)]


def _land_of(land):
    """``(land array, cell_size)`` from a boolean array or a :class:`PortMap`."""
    if hasattr(land, "land"):
        return np.asarray(land.land, dtype=bool), getattr(land, "cell_size", None)
    return np.asarray(land, dtype=bool), None


def _densify(points: np.ndarray, samples_per_cell: float):
    """Linear samples along the polyline, vertices kept: ``(samples, segment, t)``."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) == 1:
        return pts.copy(), np.zeros(1, int), np.zeros(1)
    seg = np.diff(pts, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(*seg.T) * samples_per_cell).astype(int))
    idx = np.repeat(np.arange(len(seg)), n)
    t = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    out = np.vstack([pts[idx] + t[:, None] * seg[idx], pts[-1:]])
    return out, np.r_[idx, len(seg) - 1], np.r_[t, 1.0]


def _square_distance(q: np.ndarray, centres: np.ndarray, tree: cKDTree | None) -> np.ndarray:
    """Exact distance from each point of ``q`` to the nearest unit square at ``centres``.

    The nearest square's centre lies within ``d0 + (sqrt(2)/2 - 1/2)`` of the point, d0
    being the nearest centre distance; the k nearest centres are checked and points whose
    k-th neighbour is still inside that radius are checked against the whole ball.
    """
    if tree is None or len(centres) == 0:
        return np.full(len(q), np.inf)
    k = min(12, len(centres))
    dist, idx = tree.query(q, k=k)
    dist, idx = dist.reshape(len(q), k), idx.reshape(len(q), k)
    gap = np.abs(q[:, None, :] - centres[idx]) - 0.5
    d = np.hypot(*np.maximum(gap, 0.0).transpose(2, 0, 1)).min(axis=1)
    unsure = np.nonzero((k < len(centres)) & (dist[:, -1] <= dist[:, 0] + 0.2072))[0]
    for i in unsure:  # rare: many centres tie for nearest
        near = centres[tree.query_ball_point(q[i], dist[i, 0] + 0.2072)]
        d[i] = np.hypot(*np.maximum(np.abs(q[i] - near) - 0.5, 0.0).T).min()
    return d


def _signed_distance(q: np.ndarray, land: np.ndarray) -> np.ndarray:
    """Distance from each point to the land squares; minus the depth inside land."""
    centres = np.argwhere(land).astype(np.float64)
    d = _square_distance(q, centres, cKDTree(centres) if len(centres) else None)
    h, w = land.shape
    cell = np.floor(q + 0.5).astype(int)
    on = (cell[:, 0] >= 0) & (cell[:, 0] < h) & (cell[:, 1] >= 0) & (cell[:, 1] < w)
    inside = np.zeros(len(q), bool)
    inside[on] = land[cell[on, 0], cell[on, 1]]
    if inside.any():
        water = np.argwhere(~land).astype(np.float64)
        depth = _square_distance(q[inside], water, cKDTree(water) if len(water) else None)
        d[inside] = -depth
    return d


def _off_grid(q: np.ndarray, shape) -> np.ndarray:
    h, w = shape
    return (q[:, 0] < -0.5) | (q[:, 0] > h - 0.5) | (q[:, 1] < -0.5) | (q[:, 1] > w - 0.5)


def simplify_turns(points, land, margin: float = 0.5) -> list[tuple]:
    """Drop turning points whose neighbours see each other with ``margin`` cells to spare.

    Greedy line of sight: from each kept point jump to the farthest later point whose
    straight segment (sampled at 20 per cell) stays at least ``margin`` from every land
    square. This turns a staircase into the few long legs of Fig. 7.
    """
    land, _ = _land_of(land)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    return [tuple(points[i]) for i in _simplify_indices(pts, land, margin)]


def _simplify_indices(pts: np.ndarray, land: np.ndarray, margin: float) -> list[int]:
    keep, i = [0], 0
    while i < len(pts) - 1:
        cand = np.arange(i + 1, len(pts))
        segs = [_densify(pts[[i, j]], CHECK_SAMPLES_PER_CELL)[0] for j in cand]
        d = _signed_distance(np.vstack(segs), land)
        ok = np.minimum.reduceat(d, np.cumsum([0] + [len(s) for s in segs[:-1]])) >= margin - _TOL
        ok[0] = True  # consecutive points are always joined, as in the grid path
        i = int(cand[np.nonzero(ok)[0][-1]])
        keep.append(i)
    return keep


# -- the B-spline -----------------------------------------------------------------------
def _dedupe(points) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    p = p[np.r_[True, np.any(np.diff(p, axis=0) != 0, axis=1)]]
    if len(p) < 2:
        raise ValueError("a route needs at least two distinct points")
    return p


def _polyline(p: np.ndarray, samples_per_cell: float) -> Route:
    pts, seg, t = _densify(p, samples_per_cell)
    d = np.diff(p, axis=0)
    heading = np.arctan2(-d[:, 0], d[:, 1])[seg]
    arc = np.r_[0.0, np.cumsum(np.hypot(*d.T))]
    return Route(pts, heading, np.zeros(len(pts)), arc[seg] + t * (arc[seg + 1] - arc[seg]), p, 1)


def _fit(p: np.ndarray, degree: int, smoothing: float):
    """``(tck, u)``: a B-spline through/near ``p``, parameter = cumulative chord length."""
    u = np.r_[0.0, np.cumsum(np.hypot(*np.diff(p, axis=0).T))]
    k = min(degree, len(p) - 1)
    w = np.ones(len(p))
    w[[0, -1]] = 100.0  # hold the ends; their coefficients are then set exactly below
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        (t, c, k), _ = splprep(p.T, w=w, u=u, k=k, s=smoothing)
    c = [np.array(ci, dtype=np.float64) for ci in c]
    for dim in range(2):  # clamped knots: the curve starts at c[0] and ends at c[-1]
        c[dim][0], c[dim][len(t) - k - 2] = p[0, dim], p[-1, dim]
    return (t, c, k), u


def _evaluate(tck, u: np.ndarray):
    r = np.array(splev(u, tck)).T
    d1 = np.array(splev(u, tck, der=1)).T
    d2 = np.array(splev(u, tck, der=2)).T
    # chart frame x = col, y = -row:  x' y'' - y' x'' = row' col'' - col' row''
    speed = np.hypot(d1[:, 0], d1[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed ** 3  # exponent 3/2 of |r'|^2
    return r, np.arctan2(-d1[:, 0], d1[:, 1]), np.nan_to_num(kappa), speed


def smooth(points, degree: int = 3, smoothing: float = 0.0, samples_per_cell: float = 10) -> Route:
    """A B-spline route through (``smoothing=0``) or near the points, sampled densely.

    Args:
        points: ``(K, 2)`` ``[row, col]`` points, e.g. :func:`turning_points`; repeated
            consecutive points are dropped.
        degree: spline degree, lowered to ``K - 1`` for few points (two points give a
            straight line); ``1`` gives the polyline through the points.
        smoothing: scipy's ``s``: the bound on the sum of squared distances (cells^2)
            between curve and points. 0 interpolates; the ends are kept exactly anyway.
        samples_per_cell: samples per cell of chord length.

    Curvature is ``(x'y'' - y'x'') / (x'^2 + y'^2)^(3/2)`` from the spline's derivatives
    (not the 2/3 power of PythonRobotics' ``bspline_path.py``, ~100x off at radius 5).
    """
    return _smooth(_dedupe(points), degree, float(smoothing), samples_per_cell)[0]


def _smooth(p: np.ndarray, degree: int, smoothing: float, samples_per_cell: float):
    """``(route, tck or None, chord parameter of each sample)``."""
    if degree < 1:
        raise ValueError(f"degree must be at least 1, got {degree}")
    if min(degree, len(p) - 1) == 1:
        route = _polyline(p, samples_per_cell)
        return route, None, route.arc_length
    tck, u = _fit(p, degree, smoothing)
    n = max(2, math.ceil(u[-1] * samples_per_cell) + 1)
    uu = np.linspace(0.0, u[-1], n)
    r, heading, kappa, speed = _evaluate(tck, uu)
    r[0], r[-1] = p[0], p[-1]
    arc = np.r_[0.0, np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(uu))]  # trapezoid
    return Route(r, heading, kappa, arc, p, tck[2]), tck, uu


# -- clearance -----------------------------------------------------------------------
def clearance(route_points, land, cell_size: float | None = None,
              samples_per_cell: float = CHECK_SAMPLES_PER_CELL) -> Clearance:
    """Least distance from the route to any land square, in cells (and metres).

    The polyline through ``route_points`` is sampled at ``samples_per_cell`` and each
    sample's exact distance to the nearest land square is taken: 0 when touching, minus
    the depth when inside. Between samples the true value can be lower by at most half
    the spacing. ``land`` is a boolean grid or a :class:`PortMap` (which gives
    ``cell_size`` when none is passed). No land gives ``inf``.
    """
    land, size = _land_of(land)
    size = cell_size if cell_size is not None else size
    q = _densify(route_points, samples_per_cell)[0]
    d = _signed_distance(q, land)
    i = int(np.argmin(d))
    return Clearance(float(d[i]), None if size is None else float(d[i] * size), q[i])


def collides(route_points, land, samples_per_cell: float = CHECK_SAMPLES_PER_CELL) -> bool:
    """True if a sample of the route lies in (or on the edge of) a land square, or off the grid."""
    land, _ = _land_of(land)
    q = _densify(route_points, samples_per_cell)[0]
    return bool(_off_grid(q, land.shape).any() or (_signed_distance(q, land) <= 0).any())


# -- the pipeline ----------------------------------------------------------------------
def plan_route(path, land, min_clearance: float = 0.5, cell_size: float | None = None, *,
               degree: int = 3, smoothing: float = 0.0, samples_per_cell: float = 10,
               simplify: bool = True) -> tuple[Route, RouteReport]:
    """Grid path -> turning points -> B-spline -> checked, repaired route (Figs. 6-7).

    The curve is checked on its samples (polyline densified to 20 per cell) and at the
    spline midpoints between them. If it leaves the grid or comes closer than
    ``min_clearance`` cells to land, it is repaired and refitted:

    1. the original turning points of the offending stretch (the control intervals
       around the bad samples) are reinserted;
    2. if there are none left, the stretch's grid cells are; if none, ``smoothing`` is
       cut (/10, then 0); if it is 0, every cell of the path becomes a control point;
    3. if that fails too, the route is the polyline through the cell centres.

    Each repair adds a control point or lowers the smoothing through a finite sequence,
    so the loop ends. The last fallback runs through water cell centres, so it is at
    least 0.5 cells from land; if even it misses ``min_clearance`` a :class:`RouteError`
    says what is achievable. A curve into a pier is never returned.

    Args:
        path: 4-connected ``(row, col)`` cells, e.g. from :func:`portdock.planning.astar`.
        land: boolean land grid or a :class:`PortMap`.
        min_clearance: the least distance to land in cells.
        cell_size: metres per cell for the report (default: the map's).
        simplify: thin the turning points by line of sight (:func:`simplify_turns`),
            keeping ``max(min_clearance, 0.5)`` from land.

    Returns:
        ``(route, report)``, a :class:`Route` and a :class:`RouteReport`.
    """
    land, size = _land_of(land)
    size = cell_size if cell_size is not None else size
    if min_clearance < 0:
        raise ValueError(f"min_clearance must be >= 0 cells, got {min_clearance}")
    p = _as_path(path)
    h, w = land.shape
    if np.any((p < 0) | (p >= (h, w))) or land[p[:, 0], p[:, 1]].any():
        raise ValueError("the grid path leaves the grid or runs over land")
    if len(p) < 2:
        raise ValueError("the grid path needs at least two cells")
    pf = p.astype(np.float64)
    turns = _turn_indices(p)
    ctrl = turns[_simplify_indices(pf[turns], land, max(min_clearance, 0.5))] if simplify else turns
    n_simplified = len(ctrl)
    s, level, repairs = float(smoothing), 0, 0

    while True:
        route, tck, param = _smooth(pf[ctrl], degree, s, samples_per_cell)
        bad_u, c = _check(route, param, tck, land, min_clearance)
        if bad_u is None:
            break
        repairs += 1
        u = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pf[ctrl], axis=0).T))]
        j = np.unique(np.clip(np.searchsorted(u, bad_u, side="right") - 1, 0, len(ctrl) - 2))
        j = np.unique(np.clip(np.r_[j - 1, j, j + 1], 0, len(ctrl) - 2))
        spans = [(ctrl[a], ctrl[a + 1]) for a in j]
        extra = [t for t in turns if any(a < t < b for a, b in spans)]
        if extra:
            level = max(level, 1)
        else:
            extra = [t for a, b in spans for t in range(a + 1, b)]
            if extra or s > 0 or len(ctrl) < len(p):
                level = max(level, 2)
        if extra:
            ctrl = np.union1d(ctrl, extra)
        elif s > 0:
            s = s / 10 if s / 10 >= 1e-3 else 0.0
        elif len(ctrl) < len(p):
            ctrl = np.arange(len(p))
        else:
            route, level = _polyline(pf, samples_per_cell), 3
            _, c = _check(route, route.arc_length, None, land, min_clearance)
            if c.cells < min_clearance - _TOL:
                _raise_unreachable(c, p, land, min_clearance, size)
            break

    report = RouteReport(
        c.cells, None if size is None else c.cells * size, repairs, level, _FALLBACKS[level],
        len(turns), n_simplified, len(route.control_points), s,
        float(np.max(np.abs(route.curvature))))
    return route, report


def _bad(q: np.ndarray, land, min_clearance):
    d = _signed_distance(q, land)
    return d, (d < min_clearance - _TOL) | (d <= 0) | _off_grid(q, land.shape)


def _check(route: Route, param: np.ndarray, tck, land, min_clearance):
    """``(chord parameter of the bad samples, or None; Clearance)`` of a candidate route.

    Checks the polyline through the route's samples (densified) and, for a spline, the
    curve itself midway between the samples.
    """
    q, seg, t = _densify(route.points, CHECK_SAMPLES_PER_CELL)
    u = param[seg] + t * (param[np.minimum(seg + 1, len(param) - 1)] - param[seg])
    d, bad = _bad(q, land, min_clearance)
    if tck is not None:
        mid = 0.5 * (param[1:] + param[:-1])
        qm = np.array(splev(mid, tck)).T
        dm, badm = _bad(qm, land, min_clearance)
        q, u, d, bad = (np.r_[q, qm], np.r_[u, mid], np.r_[d, dm], np.r_[bad, badm])
    i = int(np.argmin(d))
    return (u[bad] if bad.any() else None), Clearance(float(d[i]), None, q[i])


def _raise_unreachable(c: Clearance, p, land, min_clearance, size):
    ends = _signed_distance(p[[0, -1]].astype(np.float64), land)
    metres = "" if size is None else f" ({c.cells * size:.3g} m)"
    why = (" The start or berth itself lies that close to land."
           if ends.min() < min_clearance - _TOL else "")
    raise RouteError(
        f"no route with clearance >= {min_clearance:g} cells along this grid path: even the "
        f"polyline through its cell centres comes within {c.cells:.3g} cells{metres} of land "
        f"near (row, col) = ({c.point[0]:.1f}, {c.point[1]:.1f}).{why} Lower min_clearance to "
        f"at most {c.cells:.3g}, or plan the grid path with more edge expansion "
        "(astar(..., expansion_depth=...)) so that it keeps further from land.")
