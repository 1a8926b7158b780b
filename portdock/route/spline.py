"""The B-spline through (or near) a route's control points, sampled by arc length.

Introduced in chapter 10, *The final route*.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy.interpolate import splev, splprep

from .clearance import Route, cut_pieces
from .turns import turning_points

__all__ = ["control_polygon", "fit_spline", "polyline_route", "smooth"]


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


def polyline_route(p: np.ndarray, samples_per_cell: float) -> tuple[Route, None, np.ndarray]:
    pts = cut_pieces(p, samples_per_cell)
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


def fit_spline(p: np.ndarray, degree: int, smoothing: float, samples_per_cell: float):
    if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)) or not 1 <= degree <= 5:
        raise ValueError(f"degree must be a whole number from 1 to 5 (scipy's splprep), got {degree!r}")
    if not smoothing >= 0:
        raise ValueError(f"smoothing must be >= 0 (0 interpolates the points), got {smoothing}")
    if not (samples_per_cell > 0 and np.isfinite(samples_per_cell)):
        raise ValueError(f"samples_per_cell must be a positive number, got {samples_per_cell}")
    k = min(degree, len(p) - 1)
    if k == 1:
        return polyline_route(p, samples_per_cell)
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
    return fit_spline(_dedupe(points), degree, float(smoothing), samples_per_cell)[0]


def control_polygon(poly: np.ndarray, samples_per_cell: float, k: int = 2):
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
