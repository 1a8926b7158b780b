"""Matplotlib helpers: the port with its expansion layers, wind zones, paths and values.

Each function draws on a given ``ax`` (or a new one) and returns it, so chapters can
compose figures. Coordinates: column on x, row on y, row 0 at the top, the centre of
cell ``(r, c)`` at ``(c, r)``. The y axis is inverted (as ``imshow`` draws images), so
arrows are given in data coordinates: ``(d_col, d_row)``.

- :mod:`portdock.plotting.book`: :func:`setup_chapter`, the one call each chapter makes first
  (torch's threads, the book style, the near-optimal rule's glue);
- :mod:`portdock.plotting.style`: column width, fonts, colours, :func:`use_book_style`,
  :func:`legend_below` (a legend under the axes, off the map);
- :mod:`portdock.plotting.maps`: maps, layers, wind, paths, values, policies;
- :mod:`portdock.plotting.curves`: learning curves and near-optimal shares;
- :mod:`portdock.plotting.population`: a PBT population's rates, lineage and member scores;
- :mod:`portdock.plotting.tables`: HTML result tables;
- :mod:`portdock.plotting.sumtree`: the sum-tree search and its drawing;
- :mod:`portdock.plotting.voyages`: sampled voyages and exact plans on the chart (chapter 9;
  the simulation is :mod:`portdock.voyages`);
- :mod:`portdock.plotting.lab`: chapter 9's wind-and-expansion controls, precomputed data
  drawn by inline JavaScript (import it as ``from portdock.plotting import lab``).
- :mod:`portdock.plotting.eq7_lab`: chapter 6's eq. (7) explorer, the same for δ, v and
  ε_min (``from portdock.plotting import eq7_lab``).

Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

from .book import setup_chapter
from .curves import plot_counted_share, plot_learning_curves, plot_near_optimal_share, plot_start_returns
from .maps import plot_map, plot_paths, plot_policy, plot_values, plot_wind
from .population import plot_late_scores, plot_member_scores, plot_rates_and_lineage
from .style import COLUMN_INCHES, LAND, LEVEL_COLOURS, MIN_FONT, SCORE_FLOOR, WATER, legend_below, use_book_style
from .sumtree import draw_sum_tree, sum_tree_walk
from .tables import html_table
from .voyages import draw_chart, draw_plan, draw_voyages

__all__ = ["plot_map", "plot_wind", "plot_paths", "plot_values", "plot_policy", "plot_learning_curves",
           "plot_counted_share", "plot_near_optimal_share", "use_book_style", "legend_below", "COLUMN_INCHES", "SCORE_FLOOR", "html_table",
           "sum_tree_walk", "draw_sum_tree", "setup_chapter", "draw_voyages", "draw_chart", "draw_plan",
           "plot_start_returns", "plot_rates_and_lineage", "plot_member_scores", "plot_late_scores"]
