"""From a grid path to a smooth, collision-free route (the paper's Section III.E, Figs. 5-7).

- :mod:`portdock.route.grid`: the grid path a policy sails (:func:`grid_path`);
- :mod:`portdock.route.turns`: the turning points; :mod:`portdock.route.spline`: the
  B-spline; :mod:`portdock.route.clearance`: distances to land; :mod:`portdock.route.repair`:
  :func:`plan_route`, which repairs a spline until it clears.

Introduced in chapter 10, *The final route*.
"""

from .grid import drop_repeats, grid_path
from .clearance import FALLBACKS, Clearance, Route, RouteError, RouteReport, clearance, clearance_profile, collides
from .repair import plan_route
from .turns import simplify_turns, turning_points
from .spline import smooth

__all__ = ["grid_path", "drop_repeats", "plan_route", "turning_points", "simplify_turns", "smooth", "clearance",
           "clearance_profile", "collides", "Route", "RouteReport", "Clearance", "RouteError", "FALLBACKS"]
