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

from .clearance import (Clearance, FALLBACKS, Route, RouteError, RouteReport, clearance, clearance_profile, collides)  # noqa: F401
from .turns import simplify_turns, turning_points  # noqa: F401
from .spline import smooth  # noqa: F401
from .repair import plan_route  # noqa: F401

__all__ = ["Route", "RouteReport", "Clearance", "RouteError", "FALLBACKS", "turning_points", "simplify_turns",
           "smooth", "clearance", "clearance_profile", "collides", "plan_route"]
