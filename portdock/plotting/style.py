"""The book's figure style: column width, smallest font, map colours, and the axes helpers.

Every plotting module draws with these, so a figure made by any of them matches the others.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import to_rgb

from ..world.portmap import PortMap

__all__ = ["COLUMN_INCHES", "SCORE_FLOOR", "MIN_FONT", "WATER", "LAND", "LEVEL_COLOURS", "LAYER_INNER",
           "LAYER_OUTER", "layer_colours", "contrast_ratio", "axes_or_new", "finish_map", "legend_below",
           "use_book_style"]

#: width of the book's text column in inches (at matplotlib's 100 dpi, about 700 px): a figure
#: this wide is shown at its own size, so its font sizes are the sizes the reader sees
COLUMN_INCHES = 7.0
#: scores below this are drawn at it in :func:`plot_learning_curves` (the label says so)
SCORE_FLOOR = -1.0
#: the smallest font, in points, of any text the helpers draw
MIN_FONT = 10

#: colours of water and land in every map figure
WATER, LAND = "#1b3f63", "#efe9d2"
#: colours of the innermost expansion layer (next to land) and of the outermost one: the
#: layers are opaque, from orange beside the beige land to a light peach beside the dark
#: water, so each layer stands out from what it borders (:func:`contrast_ratio`)
LAYER_INNER, LAYER_OUTER = "#e8590c", "#ffd8a8"
#: colour of each wind level in the wind-zone figures
LEVEL_COLOURS = {"none": "#ffffff", "low": "#ffe08a", "medium": "#ffa94d", "high": "#e8590c"}


def layer_colours(depth: int) -> list[tuple[float, float, float]]:
    """The RGB colour of expansion layers ``1 .. depth``: :data:`LAYER_INNER` to :data:`LAYER_OUTER`.

    Layer 1 (next to land, the largest penalty) is the darkest; with one layer it is
    :data:`LAYER_INNER`.
    """
    if isinstance(depth, bool) or not isinstance(depth, (int, np.integer)) or depth < 1:
        raise ValueError(f"depth must be a positive number of layers, got {depth!r}")
    inner, outer = np.array(to_rgb(LAYER_INNER)), np.array(to_rgb(LAYER_OUTER))
    share = np.linspace(0.0, 1.0, depth) if depth > 1 else np.zeros(1)
    return [tuple(float(v) for v in inner + t * (outer - inner)) for t in share]


def contrast_ratio(colour_a, colour_b) -> float:
    """The WCAG contrast ratio of two colours, from 1 (the same) to 21 (black on white).

    ``(L1 + 0.05) / (L2 + 0.05)`` of their relative luminances, the lighter on top; 3 is
    WCAG's minimum for the parts of a graphic that must be told apart.
    """
    def luminance(colour):
        rgb = np.array(to_rgb(colour))
        linear = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
        return float(linear @ [0.2126, 0.7152, 0.0722])

    high, low = sorted([luminance(colour_a), luminance(colour_b)], reverse=True)
    return (high + 0.05) / (low + 0.05)


def legend_below(ax, handles=None, labels=None, **kwargs):
    """A legend centred below ``ax``, outside the axes, so that it never hides the map.

    ``handles`` and ``labels`` default to the axis' labelled artists; up to three entries
    share a row. Other keyword arguments go to :meth:`matplotlib.axes.Axes.legend`. The
    legend sits under the axis (and under its x label, if any); ``tight_layout`` and the
    book's ``bbox_inches="tight"`` make room for it. Returns the legend, or None when there
    is nothing to name.
    """
    if handles is None:
        handles, found = ax.get_legend_handles_labels()
        labels = found if labels is None else labels
    elif labels is None:
        labels = [h.get_label() for h in handles]
    if not handles:
        return None
    kwargs.setdefault("ncol", min(len(handles), 3))
    kwargs.setdefault("fontsize", MIN_FONT)
    below = -0.02 - (0.12 if ax.get_xlabel() else 0.0)
    return ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, below),
                     borderaxespad=0.0, **kwargs)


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
