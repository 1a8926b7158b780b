"""From grid path to a route a vessel can follow: turning points, B-spline, clearance check.

The planners return a 4-connected chain of cells. Section IV of the paper marks its key
turning points (Fig. 6) and smooths them with a B-spline into the final feasible route
(Fig. 7). A spline can cut a corner the grid path went round (Nav2 #2230), so
:func:`plan_route` measures the curve against the land squares and repairs it until it
clears, falling back, at worst, to the polyline through the path's cell centres.

Coordinates are grid coordinates ``[row, col]`` (row 0 at the top); land cell ``(r, c)``
is the square ``[r - 0.5, r + 0.5] x [c - 0.5, c + 0.5]``. A route is the polyline
through its samples, and distances to land are exact for that polyline.

Introduced in chapter 10, *The final feasible route*.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.interpolate import splev, splprep
from scipy.spatial import cKDTree

__all__ = ["Route", "RouteReport", "Clearance", "RouteError", "FALLBACKS", "turning_points",
           "simplify_turns", "smooth", "clearance", "clearance_profile", "collides", "plan_route"]

_TOL = 1e-9
_PIECES_PER_CELL = 4  # distances are exact whatever this; shorter pieces prune better
#: Control point spacings tried leg by leg at level 3. A turn is rounded within half the
#: first piece of each leg; under 1 cell that stays inside the turning cell.
_SPACINGS = (2.0, 0.75, 0.4)
FALLBACKS = ("as requested", "turning points reinserted", "grid cells / less smoothing",
             "B-spline on the path as control polygon", "polyline through cell centres")
"""Names of :attr:`RouteReport.level` 0-4."""


class RouteError(ValueError):
    """No route with the requested clearance exists along this grid path."""


class Route(NamedTuple):
    """A route sampled along its length; heading and curvature in the north-up chart frame
    x = column (east), y = -row (north)."""

    points: np.ndarray
    """``(N, 2)`` samples ``[row, col]``; the first and last are exactly the start and goal"""
    heading: np.ndarray
    """``(N,)`` radians, 0 = east (+col), pi/2 = north (decreasing row), in (-pi, pi]"""
    curvature: np.ndarray
    """``(N,)`` 1/cells, ``(x'y'' - y'x'') / (x'^2 + y'^2)^(3/2)``, > 0 turning left
    (counter-clockwise on the chart); 0 along a polyline, whose turns are heading jumps"""
    arc_length: np.ndarray
    """``(N,)`` cumulative length from the start, in cells"""
    control_points: np.ndarray | None = None
    """``(K, 2)`` the points the curve was built on"""
    degree: int = 3
    """the degree actually used (1 = polyline)"""

    @property
    def length(self) -> float:
        """Total length in cells."""
        return float(self.arc_length[-1])


class Clearance(NamedTuple):
    """The least distance from a route to land (see :func:`clearance`)."""

    cells: float
    """in cells: 0 when touching land, minus the depth when a sample lies inside land"""
    metres: float | None
    """``cells * cell_size``, or ``None`` without a scale"""
    point: np.ndarray
    """``[row, col]`` near which it is reached (within 1/8 cell)"""


@dataclass(frozen=True)
class RouteReport:
    """What :func:`plan_route` did."""

    clearance: float
    """least distance to a land square, in cells, of the route's polyline and of the
    spline between its samples"""
    clearance_m: float | None
    """the same in metres, when ``cell_size`` is known"""
    repairs: int
    """how many candidate curves were rejected as too close to land"""
    level: int
    """the repair level that gave the route, 0-4, named in :data:`FALLBACKS`"""
    fallback: str
    """``FALLBACKS[level]``"""
    n_turning_points: int
    """turning points of the grid path (Fig. 6)"""
    n_simplified: int
    """those kept by line-of-sight simplification"""
    n_control_points: int
    """points the final curve was built on"""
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
    bad = np.nonzero(np.abs(np.diff(p, axis=0)).sum(axis=1) != 1)[0]
    if len(bad):
        i = bad[0]
        raise ValueError(f"not a 4-connected grid path: {tuple(p[i])} -> {tuple(p[i + 1])}")
    return p


def _turn_indices(p: np.ndarray) -> np.ndarray:
    d = np.diff(p, axis=0)
    return np.unique(np.r_[0, np.nonzero(np.any(d[1:] != d[:-1], axis=1))[0] + 1, len(p) - 1])


def turning_points(path) -> list[tuple[int, int]]:
    """The key turning points of a 4-connected grid path (Fig. 6): start, turns, goal.

    A cell is a turning point where the direction of travel changes, so a staircase,
    which turns at every cell, keeps every cell; :func:`simplify_turns` thins it.
    """
    p = _as_path(path)
    return [(int(r), int(c)) for r, c in p[_turn_indices(p)]]


def simplify_turns(points, land, margin: float = 0.5) -> list[tuple]:
    """Drop turning points whose neighbours see each other with ``margin`` cells to spare.

    Greedy line of sight: from each kept point, jump to the last of the following points
    that are all in sight, the straight segment keeping at least ``margin`` from every
    land square (exact distance). A staircase in open water becomes one straight leg.
    ``land`` is a boolean grid or a :class:`PortMap`.
    """
    pts = _points(points, "simplify_turns")
    return [tuple(points[i]) for i in _simplify(pts, _LandIndex(_land_of(land)[0]), margin)]


def _simplify(pts: np.ndarray, index: _LandIndex, margin: float, chunk: int = 8) -> list[int]:
    keep = [0]
    while keep[-1] < len(pts) - 1:
        i = j = keep[-1]
        j += 1  # consecutive points stay joined, as in the grid path
        while j < len(pts) - 1:
            cand = np.arange(j + 1, min(j + 1 + chunk, len(pts)))
            ok = [index.polyline(pts[[i, c]], margin)[0].min() >= margin - _TOL for c in cand]
            n_ok = len(ok) if all(ok) else ok.index(False)
            j = int(cand[n_ok - 1]) if n_ok else j
            if n_ok < len(ok):
                break
        keep.append(j)
    return keep


# -- exact distance to land -----------------------------------------------------------
def _land_of(land):
    """``(land array, cell_size)`` from a boolean array or a :class:`PortMap`."""
    if hasattr(land, "land"):
        return np.asarray(land.land, dtype=bool), getattr(land, "cell_size", None)
    return np.asarray(land, dtype=bool), None


def _pieces(points, per_cell: float) -> np.ndarray:
    """The polyline's vertices plus points cutting every leg into pieces <= 1/per_cell."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    seg = np.diff(pts, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(*seg.T) * per_cell - 1e-9).astype(int))
    idx = np.repeat(np.arange(len(seg)), n)
    t = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    return np.vstack([pts[idx] + t[:, None] * seg[idx], pts[-1:]])


def _point_square(rel: np.ndarray) -> np.ndarray:
    """Distance from points ``rel`` (relative to a square's centre) to the unit square."""
    gap = np.maximum(np.abs(rel) - 0.5, 0.0)
    return np.hypot(gap[..., 0], gap[..., 1])


def _segment_square(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Exact distance from segments ``a -> b`` (relative to a square's centre) to the square.

    0 where they meet (separating axes: the box's two and the segment's normal); else the
    least of the ends' distances to the square and the corners' distances to the segment.
    """
    d = b - a
    box = np.all((np.minimum(a, b) <= 0.5) & (np.maximum(a, b) >= -0.5), axis=-1)
    line = np.abs(d[..., 0] * a[..., 1] - d[..., 1] * a[..., 0]) <= 0.5 * np.abs(d).sum(axis=-1)
    dist = np.minimum(_point_square(a), _point_square(b))
    dd = np.maximum((d * d).sum(axis=-1), 1e-300)
    for corner in ((-0.5, -0.5), (-0.5, 0.5), (0.5, -0.5), (0.5, 0.5)):
        t = np.clip(((np.asarray(corner) - a) * d).sum(axis=-1) / dd, 0.0, 1.0)
        foot = a + t[..., None] * d - corner
        dist = np.minimum(dist, np.hypot(foot[..., 0], foot[..., 1]))
    return np.where(box & line, 0.0, dist)


class _LandIndex:
    """KD-trees on the centres of the land (and water) squares, for exact distances.

    The nearest centre ``q0`` (at ``d0`` from a segment's midpoint, half length ``hl``)
    bounds the distance to land above by the distance to ``q0``'s square and below by
    ``d0 - sqrt(2)/2 - hl``. Only segments whose lower bound reaches ``max(threshold,
    least upper bound)`` are measured exactly, against the 12 nearest centres (the
    nearest square's centre lies within ``max(d0 - 1/2, 0) + sqrt(2)/2 + hl``; a segment
    whose 12th neighbour is inside that radius is measured against the whole ball). The
    rest keep their upper bound, above both, so minima and threshold tests are exact.
    """

    def __init__(self, land: np.ndarray):
        self.land = land
        self.land_set = self._trees(land)
        self.water_set = None

    @staticmethod
    def _trees(mask):
        centres = np.argwhere(mask).astype(np.float64)
        return centres, (cKDTree(centres) if len(centres) else None)

    def distance(self, a, b, threshold=-np.inf, squares=None) -> np.ndarray:
        """Distance from each segment ``a[i] -> b[i]`` (``a is b``: points) to the squares."""
        centres, tree = squares or self.land_set
        if tree is None:
            return np.full(len(a), np.inf)
        mid, hl = 0.5 * (a + b), 0.5 * np.hypot(*(b - a).T)
        d0, i0 = tree.query(mid)
        out = _segment_square(a - centres[i0], b - centres[i0])
        need = np.nonzero(d0 - 0.7072 - hl <= max(out.min(), threshold))[0]
        k = min(12, len(centres))
        if k > 1 and len(need):
            radius = np.maximum(d0[need] - 0.5, 0.0) + 0.7072 + hl[need]
            a, b, mid = a[need], b[need], mid[need]
            dist, idx = tree.query(mid, k=k)
            c = centres[idx]
            out[need] = _segment_square(a[:, None] - c, b[:, None] - c).min(axis=1)
            for i in np.nonzero((k < len(centres)) & (dist[:, -1] <= radius))[0]:
                near = centres[tree.query_ball_point(mid[i], radius[i])]
                out[need[i]] = _segment_square(a[i] - near, b[i] - near).min()
        return out

    def depth(self, q: np.ndarray) -> np.ndarray:
        """Minus the distance to the nearest water square for points inside land, else inf."""
        h, w = self.land.shape
        cell = np.floor(q + 0.5).astype(int)
        on = (cell[:, 0] >= 0) & (cell[:, 0] < h) & (cell[:, 1] >= 0) & (cell[:, 1] < w)
        inside = np.zeros(len(q), bool)
        inside[on] = self.land[cell[on, 0], cell[on, 1]]
        out = np.full(len(q), np.inf)
        if inside.any():
            self.water_set = self.water_set or self._trees(~self.land)
            out[inside] = 0.0 - self.distance(q[inside], q[inside], squares=self.water_set)
        return out

    def signed(self, q: np.ndarray, threshold=-np.inf) -> np.ndarray:
        """Distance from points to land; minus the depth inside land."""
        return np.minimum(self.distance(q, q, threshold), self.depth(q))

    def polyline(self, points, threshold=-np.inf) -> tuple[np.ndarray, np.ndarray]:
        """``(distances, midpoints)`` of the polyline's pieces, exact for the polyline."""
        q = _pieces(points, _PIECES_PER_CELL)
        if len(q) == 1:
            return self.signed(q, threshold), q
        s = self.depth(q)
        d = np.minimum(self.distance(q[:-1], q[1:], threshold), np.minimum(s[:-1], s[1:]))
        return d, 0.5 * (q[:-1] + q[1:])


def _points(route_points, who: str) -> np.ndarray:
    """``(N, 2)`` float points, or a clear error for an empty or ill-shaped input."""
    q = np.asarray(route_points, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != 2 or q.size == 0:
        raise ValueError(f"{who} needs a non-empty (N, 2) array of [row, col] points, got shape {q.shape}")
    if not np.isfinite(q).all():
        raise ValueError(f"{who}: the points must be finite numbers")
    return q


def _off_grid(q: np.ndarray, shape) -> np.ndarray:
    return (q < -0.5).any(axis=1) | (q[:, 0] > shape[0] - 0.5) | (q[:, 1] > shape[1] - 0.5)


def clearance(route_points, land, cell_size: float | None = None) -> Clearance:
    """Least distance from the route, the polyline through ``route_points``, to land.

    Exact: each short piece of the polyline is measured to the nearest land square
    ``[r-0.5, r+0.5] x [c-0.5, c+0.5]`` (0 when touching, minus the depth when a sample
    lies inside land), in cells and, given ``cell_size`` or a :class:`PortMap` with one,
    in metres. ``land`` is a boolean grid or a :class:`PortMap`. No land gives ``inf``.
    """
    land, size = _land_of(land)
    size = cell_size if cell_size is not None else size
    d, where = _LandIndex(land).polyline(_points(route_points, "clearance"))
    i = int(np.argmin(d))
    return Clearance(float(d[i]), None if size is None else float(d[i] * size), where[i])


def clearance_profile(route_points, land) -> np.ndarray:
    """``(N,)`` distance in cells from each route sample to the nearest land square.

    Exact for the samples themselves (0 on an edge, minus the depth inside land); the
    least distance of the whole polyline between them is :func:`clearance`. ``land`` is a
    boolean grid or a :class:`PortMap`. Draw it against ``Route.arc_length``.
    """
    land, _ = _land_of(land)
    return _LandIndex(land).signed(_points(route_points, "clearance_profile"))


def collides(route_points, land) -> bool:
    """True if the polyline through the points meets a land square (edges count) or
    leaves the grid. ``land`` is a boolean grid or a :class:`PortMap`."""
    land, _ = _land_of(land)
    q = _points(route_points, "collides")
    return bool(_off_grid(q, land.shape).any() or _LandIndex(land).polyline(q, 0.0)[0].min() <= 0)


# -- the B-spline ---------------------------------------------------------------------
def _dedupe(points) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    p = p[np.r_[True, np.any(np.diff(p, axis=0) != 0, axis=1)]]
    if len(p) < 2:
        raise ValueError("a route needs at least two distinct points")
    return p


def _heading(d: np.ndarray) -> np.ndarray:
    """Heading of ``[d_row, d_col]`` in (-pi, pi]: 0 east, pi/2 north, pi (not -pi) west."""
    h = np.arctan2(-d[:, 0], d[:, 1])
    return np.where(h <= -np.pi + 1e-12, h + 2 * np.pi, h)


def _polyline(p: np.ndarray, samples_per_cell: float) -> tuple[Route, None, np.ndarray]:
    pts = _pieces(p, samples_per_cell)
    d = np.diff(pts, axis=0)
    heading = _heading(d)
    arc = np.r_[0.0, np.cumsum(np.hypot(*d.T))]
    return Route(pts, np.r_[heading, heading[-1]], np.zeros(len(pts)), arc, p, 1), None, arc


def _sample(tck, u_end: float, length: float, samples_per_cell, ends, control, degree):
    """The route of a B-spline ``tck`` on ``[0, u_end]``: ``(route, tck, parameters)``."""
    u = np.linspace(0.0, u_end, max(2, math.ceil(length * samples_per_cell) + 1))
    r = np.array(splev(u, tck)).T
    d1, d2 = np.array(splev(u, tck, der=1)).T, np.array(splev(u, tck, der=2)).T
    r[0], r[-1] = ends  # exactly the start and the goal
    speed = np.hypot(d1[:, 0], d1[:, 1])
    # chart frame x = col, y = -row: x'y'' - y'x'' = row' col'' - col' row''; the power is 3/2
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.nan_to_num((d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed ** 3)
    heading = _heading(d1)
    arc = np.r_[0.0, np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(u))]  # trapezoid
    return Route(r, heading, kappa, arc, control, degree), tck, u


def _smooth(p: np.ndarray, degree: int, smoothing: float, samples_per_cell: float):
    if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)) or not 1 <= degree <= 5:
        raise ValueError(f"degree must be a whole number from 1 to 5 (scipy's splprep), got {degree!r}")
    if not smoothing >= 0:
        raise ValueError(f"smoothing must be >= 0 (0 interpolates the points), got {smoothing}")
    if not (samples_per_cell > 0 and np.isfinite(samples_per_cell)):
        raise ValueError(f"samples_per_cell must be a positive number, got {samples_per_cell}")
    k = min(degree, len(p) - 1)
    if k == 1:
        return _polyline(p, samples_per_cell)
    u = np.r_[0.0, np.cumsum(np.hypot(*np.diff(p, axis=0).T))]  # chord length
    w = np.ones(len(p))
    w[[0, -1]] = 100.0  # hold the ends near; their coefficients are then set exactly
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # FITPACK's notes on hard-to-meet s
        (t, c, k), _ = splprep(p.T, w=w, u=u, k=k, s=smoothing)
    c = [np.array(ci, dtype=np.float64)[: len(t) - k - 1] for ci in c]
    for dim in range(2):  # clamped knots: the curve starts at c[0] and ends at c[-1]
        c[dim][0], c[dim][-1] = p[0, dim], p[-1, dim]
    return _sample((t, c, k), u[-1], u[-1], samples_per_cell, (p[0], p[-1]), p, k)


def smooth(points, degree: int = 3, smoothing: float = 0.0, samples_per_cell: float = 10) -> Route:
    """A B-spline route through (``smoothing=0``) or near the points, sampled densely.

    Args:
        points: ``(K, 2)`` ``[row, col]`` points, e.g. :func:`turning_points`; repeated
            consecutive points are dropped.
        degree: spline degree, lowered to ``K - 1`` for few points (two points give a
            straight line); 1 gives the polyline through the points.
        smoothing: scipy's ``s`` (``splprep``): the bound on the sum of squared distances
            (cells^2) between curve and points. 0 interpolates. The ends are kept exactly.
        samples_per_cell: samples per cell of chord length (parameter = chord length).

    Curvature comes from the spline's derivatives with the power 3/2 (PythonRobotics'
    ``bspline_path.py`` uses 2/3, ~100x off on a radius-5 circle).
    """
    return _smooth(_dedupe(points), degree, float(smoothing), samples_per_cell)[0]


def _control_polygon(poly: np.ndarray, samples_per_cell: float, k: int = 2):
    """A clamped uniform B-spline of degree ``k`` with ``poly`` as control polygon.

    It keeps the ends, runs exactly along straight runs of the polygon and on each knot
    span stays in the hull of ``k + 1`` consecutive control points.
    """
    k = min(k, len(poly) - 1)
    n_span = len(poly) - k
    t = np.r_[np.zeros(k), np.arange(n_span + 1.0), np.full(k, float(n_span))]
    length = float(np.hypot(*np.diff(poly, axis=0).T).sum())
    return _sample((t, [poly[:, 0], poly[:, 1]], k), n_span, length, samples_per_cell,
                   (poly[0], poly[-1]), poly, k)


# -- the pipeline ---------------------------------------------------------------------
def _check(candidate, index: _LandIndex, min_clearance: float):
    """``(parameters of the bad places or None, Clearance)`` of ``(route, tck, u)``.

    The polyline through the samples is measured exactly and, for a spline, the curve
    itself midway between samples, where it bulges out of the polyline.
    """
    route, tck, u = candidate
    d, where = index.polyline(route.points, min_clearance)
    q = _pieces(route.points, _PIECES_PER_CELL)  # the same pieces, to place bad ones
    n = np.maximum(1, np.ceil(np.hypot(*np.diff(route.points, axis=0).T) * _PIECES_PER_CELL
                              - 1e-9).astype(int))
    uq = np.r_[np.repeat(u[:-1], n), u[-1]]
    off = _off_grid(q, index.land.shape)
    bad = (d < min_clearance - _TOL) | (d <= 0) | off[:-1] | off[1:]
    ub = uq[:-1]
    if tck is not None:
        mid = 0.5 * (u[1:] + u[:-1])
        qm = np.array(splev(mid, tck)).T
        dm = index.signed(qm, min_clearance)
        badm = (dm < min_clearance - _TOL) | (dm <= 0) | _off_grid(qm, index.land.shape)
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
    at a bad place get the next finer spacing of :data:`_SPACINGS`. When a bad leg is
    already finest, the path's own cells, every 1/2 cell, are tried last.
    """
    spacing, rejected = np.full(len(simple) - 1, _SPACINGS[0]), 0
    while True:
        poly, leg = _resample(simple, spacing)
        cand = _control_polygon(poly, samples_per_cell)
        bad_u, c = _check(cand, index, min_clearance)
        if bad_u is None:
            return cand, c, rejected
        rejected += 1
        k = cand[0].degree  # knot span j is shaped by control points j..j+k: legs j..j+k-1
        bad = np.unique(leg[np.clip(np.floor(bad_u).astype(int)[:, None] + np.arange(k),
                                    0, len(leg) - 1)])
        bad = np.unique(np.clip(np.r_[bad - 1, bad, bad + 1], 0, len(spacing) - 1))
        finer = bad[spacing[bad] > _SPACINGS[-1]]
        if len(finer) == 0:
            break
        spacing[finer] = [_SPACINGS[_SPACINGS.index(s) + 1] for s in spacing[finer]]
    cand = _control_polygon(_resample(cells, 0.5)[0], samples_per_cell)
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
        path: 4-connected ``(row, col)`` cells, e.g. from :func:`portdock.planning.astar`.
        land: boolean land grid or a :class:`PortMap`.
        min_clearance: the least distance to land, in cells.
        cell_size: metres per cell for the report (default: the map's).
        degree, smoothing, samples_per_cell: as in :func:`smooth`.
        simplify: thin the turning points by line of sight (:func:`simplify_turns`)
            keeping ``max(min_clearance, 0.5)`` from land.

    Returns:
        ``(route, report)``: a :class:`Route` and a :class:`RouteReport`.
    """
    land, size = _land_of(land)
    size = cell_size if cell_size is not None else size
    if min_clearance < 0:
        raise ValueError(f"min_clearance must be >= 0 cells, got {min_clearance}")
    p = _as_path(path)
    if len(p) < 2:
        raise ValueError("the grid path needs at least two cells")
    if np.any((p < 0) | (p >= land.shape)) or land[p[:, 0], p[:, 1]].any():
        raise ValueError("the grid path leaves the grid or runs over land")
    index, pf, turns = _LandIndex(land), p.astype(np.float64), _turn_indices(p)
    simple = turns[_simplify(pf[turns], index, max(min_clearance, 0.5))] if simplify else turns
    ctrl, s, level, repairs = simple, float(smoothing), 0, 0
    while True:  # levels 0-2: splprep through or near control points taken from the path
        cand = _smooth(pf[ctrl], degree, s, samples_per_cell)
        bad_u, c = _check(cand, index, min_clearance)
        if bad_u is None:
            break
        repairs += 1
        u = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pf[ctrl], axis=0).T))]
        j = np.clip(np.searchsorted(u, bad_u, side="right") - 1, 0, len(ctrl) - 2)
        j = np.unique(np.clip(np.r_[j - 1, j, j + 1], 0, len(ctrl) - 2))  # the spline's reach
        spans = [(ctrl[a], ctrl[a + 1]) for a in j]
        extra = [t for t in turns if any(a < t < b for a, b in spans)]
        level = max(level, 1 if extra else 2)
        extra = extra or [t for a, b in spans for t in range(a + 1, b)]
        if extra:  # (1) the turning points, then the cells, of the offending stretch
            ctrl = np.union1d(ctrl, extra)
        elif s > 0:  # (2) less smoothing
            s = s / 10 if s / 10 >= 1e-3 else 0.0
        elif len(ctrl) < len(p):  # (2) every cell of the path
            ctrl = np.arange(len(p))
        else:  # (3) the path as control polygon, then (4) the polyline
            cand, c, rejected = _rounded(pf[simple], pf, index, min_clearance, samples_per_cell)
            repairs, level = repairs + rejected, 3
            if cand is None:
                cand, level = _polyline(pf, samples_per_cell), 4
                c = _check(cand, index, min_clearance)[1]
                if c.cells < min_clearance - _TOL:
                    _raise_unreachable(c, p, index, min_clearance, size)
            break
    route = cand[0]
    return route, RouteReport(
        c.cells, None if size is None else c.cells * size, repairs, level, FALLBACKS[level],
        len(turns), len(simple), len(route.control_points), s,
        float(np.max(np.abs(route.curvature))))


def _raise_unreachable(c: Clearance, p, index: _LandIndex, min_clearance, size):
    ends = index.signed(p[[0, -1]].astype(np.float64))
    metres = "" if size is None else f" ({c.cells * size:.3g} m)"
    why = (" The start or the berth itself lies that close to land."
           if ends.min() < min_clearance - _TOL else "")
    raise RouteError(
        f"no route with clearance >= {min_clearance:g} cells along this grid path: even the "
        f"polyline through its cell centres comes within {c.cells:.3g} cells{metres} of land "
        f"near (row, col) = ({c.point[0]:.1f}, {c.point[1]:.1f}).{why} Lower min_clearance "
        f"to at most {c.cells:.3g}, or plan the grid path with more edge expansion "
        "(astar(..., expansion_depth=...)) so that it keeps further from land.")
