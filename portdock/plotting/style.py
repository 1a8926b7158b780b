"""The book's figure style: column width, smallest font, map colours, and the axes helpers.

Every plotting module draws with these, so a figure made by any of them matches the others.
"""

from __future__ import annotations

import matplotlib.pyplot as plt

from ..world.portmap import PortMap

__all__ = ["COLUMN_INCHES", "SCORE_FLOOR", "MIN_FONT", "WATER", "LAND", "LEVEL_COLOURS",
           "axes_or_new", "finish_map", "use_book_style"]

#: width of the book's text column in inches (at matplotlib's 100 dpi, about 700 px): a figure
#: this wide is shown at its own size, so its font sizes are the sizes the reader sees
COLUMN_INCHES = 7.0
#: scores below this are drawn at it in :func:`plot_learning_curves` (the label says so)
SCORE_FLOOR = -1.0
#: the smallest font, in points, of any text the helpers draw
MIN_FONT = 10

#: colours of water and land in every map figure
WATER, LAND = "#2b5d8c", "#efe9d2"
#: colour of each wind level in the wind-zone figures
LEVEL_COLOURS = {"none": "#ffffff", "low": "#ffe08a", "medium": "#ffa94d", "high": "#e8590c"}


def axes_or_new(ax):
    """``ax`` itself, or the axis of a new figure when ``ax`` is None."""
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 5))
    return ax


def finish_map(ax, port_map: PortMap, title: str | None):
    """Frame ``ax`` on ``port_map``'s grid (row 0 at the top, square cells, no ticks) and title it."""
    h, w = port_map.shape
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title)
    return ax


def use_book_style():
    """Matplotlib settings for figures that are read at the book's column width.

    Figures default to :data:`COLUMN_INCHES` wide, so they are shown at their own size and
    every font is at least :data:`MIN_FONT` points on the page. Chapters call it once.
    """
    plt.rcParams.update({
        "figure.figsize": (COLUMN_INCHES, 0.6 * COLUMN_INCHES), "figure.dpi": 100,
        "font.size": 11, "axes.titlesize": 11, "axes.labelsize": 11, "legend.fontsize": MIN_FONT,
        "xtick.labelsize": MIN_FONT, "ytick.labelsize": MIN_FONT, "legend.title_fontsize": MIN_FONT,
        "figure.titlesize": 12,
    })
