"""From a grid path to a smooth, collision-free route (the paper's Section III.E, Figs. 5-7).

- :mod:`portdock.route.grid`: the grid path a policy sails (:func:`grid_path`);
- :mod:`portdock.route.routes`: turning points, the B-spline, clearance and repair
  (:func:`plan_route`).

Introduced in chapter 10, *The final route*.
"""

from .grid import drop_repeats, grid_path
from .routes import (Clearance, Route, RouteError, RouteReport, clearance, clearance_profile, collides,
                     plan_route, simplify_turns, smooth, turning_points)

__all__ = ["grid_path", "drop_repeats", "plan_route", "turning_points", "simplify_turns", "smooth", "clearance",
           "clearance_profile", "collides", "Route", "RouteReport", "Clearance", "RouteError"]
