"""Routes and their distance to land: the route types, the exact clearance of a route.

A route is a polyline of samples and the B-spline between them; its clearance is the least
distance of either to a land cell, computed exactly (square cells, segment by segment).

Introduced in chapter 10, *The final route*.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree


__all__ = ["Clearance", "FALLBACKS", "LandIndex", "Route", "RouteError", "RouteReport", "as_points", "clearance",
           "clearance_profile", "collides", "cut_pieces", "land_of", "off_grid"]


TOL = 1e-9
PIECES_PER_CELL = 4  # distances are exact whatever this; shorter pieces prune better
#: Control point spacings tried leg by leg at level 3. A turn is rounded within half the
#: first piece of each leg; under 1 cell that stays inside the turning cell.
SPACINGS = (2.0, 0.75, 0.4)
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


# -- exact distance to land -----------------------------------------------------------
def land_of(land):
    """``(land array, cell_size)`` from a boolean array or a :class:`PortMap`."""
    if hasattr(land, "land"):
        return np.asarray(land.land, dtype=bool), getattr(land, "cell_size", None)
    return np.asarray(land, dtype=bool), None


def cut_pieces(points, per_cell: float) -> np.ndarray:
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


class LandIndex:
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
        q = cut_pieces(points, PIECES_PER_CELL)
        if len(q) == 1:
            return self.signed(q, threshold), q
        s = self.depth(q)
        d = np.minimum(self.distance(q[:-1], q[1:], threshold), np.minimum(s[:-1], s[1:]))
        return d, 0.5 * (q[:-1] + q[1:])


def as_points(route_points, who: str) -> np.ndarray:
    """``(N, 2)`` float points, or a clear error for an empty or ill-shaped input."""
    q = np.asarray(route_points, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != 2 or q.size == 0:
        raise ValueError(f"{who} needs a non-empty (N, 2) array of [row, col] points, got shape {q.shape}")
    if not np.isfinite(q).all():
        raise ValueError(f"{who}: the points must be finite numbers")
    return q


def off_grid(q: np.ndarray, shape) -> np.ndarray:
    return (q < -0.5).any(axis=1) | (q[:, 0] > shape[0] - 0.5) | (q[:, 1] > shape[1] - 0.5)


def clearance(route_points, land, cell_size: float | None = None) -> Clearance:
    """Least distance from the route, the polyline through ``route_points``, to land.

    Exact: each short piece of the polyline is measured to the nearest land square
    ``[r-0.5, r+0.5] x [c-0.5, c+0.5]`` (0 when touching, minus the depth when a sample
    lies inside land), in cells and, given ``cell_size`` or a :class:`PortMap` with one,
    in metres. ``land`` is a boolean grid or a :class:`PortMap`. No land gives ``inf``.
    """
    land, size = land_of(land)
    size = cell_size if cell_size is not None else size
    d, where = LandIndex(land).polyline(as_points(route_points, "clearance"))
    i = int(np.argmin(d))
    return Clearance(float(d[i]), None if size is None else float(d[i] * size), where[i])


def clearance_profile(route_points, land) -> np.ndarray:
    """``(N,)`` distance in cells from each route sample to the nearest land square.

    Exact for the samples themselves (0 on an edge, minus the depth inside land); the
    least distance of the whole polyline between them is :func:`clearance`. ``land`` is a
    boolean grid or a :class:`PortMap`. Draw it against ``Route.arc_length``.
    """
    land, _ = land_of(land)
    return LandIndex(land).signed(as_points(route_points, "clearance_profile"))


def collides(route_points, land) -> bool:
    """True if the polyline through the points meets a land square (edges count) or
    leaves the grid. ``land`` is a boolean grid or a :class:`PortMap`."""
    land, _ = land_of(land)
    q = as_points(route_points, "collides")
    return bool(off_grid(q, land.shape).any() or LandIndex(land).polyline(q, 0.0)[0].min() <= 0)
