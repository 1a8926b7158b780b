"""Voyages and exact plans drawn on the chart: the figures of chapter 9, *Wind and edge expansion*.

The simulation is :mod:`portdock.voyages` (sampled voyages, exact re-plans); this module
only draws what it returns:

- :func:`draw_voyages`: sampled voyages as thin lines, a cross where one hit land;
- :func:`draw_chart`: the port with its expansion layers and downwind arrows;
- :func:`draw_plan`: a :class:`portdock.voyages.Plan` on its chart, with its nominal paths.

Introduced in chapter 9, *Wind and edge expansion in training*; used by chapter 10.
"""

from __future__ import annotations

import numpy as np

from .maps import plot_map, plot_paths, plot_wind

__all__ = ["draw_voyages", "draw_chart", "draw_plan"]


def draw_voyages(ax, trips, colour, alpha: float = 0.35, linewidth: float = 1.0):
    """Draw ``trips`` as thin lines on ``ax`` (a chart drawn by :func:`portdock.plotting.maps.plot_map`).

    Each voyage is a line of ``colour`` through its cells; one that collided ends in a red
    cross. Returns ``ax``.
    """
    for cells, event in trips:
        pts = np.asarray(cells, dtype=float)
        ax.plot(pts[:, 1], pts[:, 0], color=colour, alpha=alpha, linewidth=linewidth)
        if event == "collided":
            ax.plot(pts[-1, 1], pts[-1, 0], "x", color="crimson", markersize=7, mew=2)
    return ax


def draw_chart(ax, env, show_endpoints: bool = True):
    """The chart of ``env``'s port with its expansion layers (orange) and downwind arrows.

    The arrows are of equal length on water, without ``plot_wind``'s zone colours, which
    would look like expansion layers. Returns ``ax``.
    """
    env = env.unwrapped
    port_map = env.model.port_map
    plot_map(port_map, env.model.layers, ax=ax, show_endpoints=show_endpoints)
    plot_wind(env.wind, port_map, ax=ax, zones=False)
    return ax


def draw_plan(ax, plan, reference=None, title: str | None = None):
    """Draw ``plan`` (a :class:`portdock.voyages.Plan`) on ``ax``: :func:`draw_chart` of its task, then its paths.

    ``reference`` (optional) are paths drawn first in yellow (e.g. the windless path); the
    plan's own paths are green. The title defaults to the wind, the depth and the exact
    outcome from the worse start. Returns ``ax``.
    """
    ax.clear()
    draw_chart(ax, plan.env)
    reference = list(reference or [])
    labels = (["windless path"] + [None] * (len(reference) - 1) if reference else [])
    labels += ["re-planned path"] + [None] * (len(plan.paths) - 1)
    colours = ["#ffd43b"] * len(reference) + ["#2f9e44"] * len(plan.paths)
    plot_paths(reference + list(plan.paths), labels, ax=ax, colours=colours)
    if title is None:
        wind = f"{plan.level} wind" + (f" blowing {plan.direction}" if plan.direction else "")
        title = (f"{wind}, depth {plan.env.unwrapped.expansion_depth}: "
                 f"P(dock) {plan.outcome.success.min():.3f},\n"
                 f"P(collide) {plan.outcome.collision.max():.3f} (re-planned in {plan.seconds:.2f} s)")
    ax.set_title(title)
    return ax
