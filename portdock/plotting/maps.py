"""Map figures: the port with its expansion layers, wind zones, paths, values and a policy.

Coordinates: column on x, row on y, row 0 at the top, the centre of cell ``(r, c)`` at
``(c, r)``. The y axis is inverted (as ``imshow`` draws images), so arrows are given in data
coordinates: ``(d_col, d_row)``.

Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

import matplotlib.patheffects as path_effects
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap

from ..world.portmap import PortMap
from ..world.wind import DIRECTIONS, LEVELS, WindField
from .style import LAND, LEVEL_COLOURS, MIN_FONT, WATER, axes_or_new, finish_map, layer_colours, legend_below

__all__ = ["plot_map", "plot_wind", "plot_paths", "plot_values", "plot_policy"]


def plot_map(port_map: PortMap, layers: np.ndarray | None = None, ax=None, title=None,
             show_endpoints: bool = True):
    """The land grid, optional expansion layers (darker = closer to land), starts and berth.

    The layers are opaque, from orange next to land to light peach next to open water
    (:func:`portdock.plotting.style.layer_colours`), so that land, layers and water differ
    in lightness as well as in hue. Nothing here draws a legend: :func:`plot_paths` (or
    :func:`portdock.plotting.style.legend_below`) names the starts and the berth with the
    paths, below the map.
    """
    ax = axes_or_new(ax)
    h, w = port_map.shape
    ax.imshow(port_map.land, cmap=ListedColormap([WATER, LAND]), vmin=0, vmax=1,
              interpolation="nearest")
    if layers is not None and layers.max() > 0:
        depth = int(layers.max())
        overlay = np.zeros(port_map.shape + (4,))
        for k, rgb in enumerate(layer_colours(depth), start=1):
            overlay[layers == k] = (*rgb, 1.0)
        ax.imshow(overlay, interpolation="nearest")
    if show_endpoints:
        for i, (r, c) in enumerate(port_map.starts):
            ax.plot(c, r, marker="^", color="white", markeredgecolor="black", markersize=10,
                    label="start" if i == 0 else None)
            right = c > w / 2  # label on the inner side, so it stays inside the axes
            ax.annotate(f"S{i + 1}", (c, r), xytext=(-5 if right else 5, 4),
                        textcoords="offset points", ha="right" if right else "left",
                        color="white", fontsize=MIN_FONT, fontweight="bold")
        gr, gc = port_map.goal
        ax.plot(gc, gr, marker="*", color="#40c057", markeredgecolor="black", markersize=14,
                label="berth")
    return finish_map(ax, port_map, title)


def plot_wind(wind: WindField, port_map: PortMap | None = None, ax=None, title=None,
              spacing: int = 5, zones: bool = True):
    """Wind zones coloured by level, with an arrow every ``spacing`` cells pointing downwind.

    Arrow length grows with the level. The legend, below the axes, names only the levels
    that blow somewhere; a field without wind gets none. With ``zones=False`` only the
    arrows are drawn, all of one length, on top of whatever the axis already shows (a map
    with its expansion layers, say, which zone colours would be mistaken for): no colours,
    no legend, and the axis limits and title are left alone. Arrows are never drawn on
    ``port_map``'s land.
    """
    ax = axes_or_new(ax)
    levels = wind.level_grid()
    if zones:
        cmap = ListedColormap([LEVEL_COLOURS[lv] for lv in LEVELS])
        ax.imshow(levels, cmap=cmap, vmin=0, vmax=len(LEVELS) - 1, alpha=0.45, interpolation="nearest")
        if port_map is not None:
            ax.imshow(np.where(port_map.land, 1.0, np.nan), cmap=ListedColormap([LAND]),
                      interpolation="nearest")
    vec = wind.drift_vectors()
    h, w = wind.shape
    rr, cc = np.mgrid[spacing // 2:h:spacing, spacing // 2:w:spacing]
    strength = levels[rr, cc] / 3.0 if zones else (levels[rr, cc] > 0).astype(float)
    keep = strength > 0
    if port_map is not None:
        keep &= ~port_map.land[rr, cc]
    ax.quiver(cc[keep], rr[keep], vec[rr, cc, 1][keep] * strength[keep],
              vec[rr, cc, 0][keep] * strength[keep], angles="xy", scale_units="xy",
              scale=0.35 if zones else 0.5, color="#1c3d5a", width=0.004)
    if not zones:
        return ax
    present = [lv for i, lv in enumerate(LEVELS) if i > 0 and (levels == i).any()]
    handles = [plt.Rectangle((0, 0), 1, 1, color=LEVEL_COLOURS[lv], alpha=0.6, label=f"{lv} wind")
               for lv in present]
    legend_below(ax, handles)
    if port_map is not None:
        return finish_map(ax, port_map, title)
    ax.set_aspect("equal")
    ax.set_title(title or "")
    return ax


def plot_paths(paths, labels=None, ax=None, colours=None, linewidth: float = 2.0, **kwargs):
    """Grid paths (lists of ``(row, col)``) or float routes (``(N, 2)`` arrays) as lines.

    Each line has a thin black edge, so a light path stays visible on light expansion
    layers and a dark one on the water. With ``labels``, the legend (paths, starts and
    berth) sits below the map, never over the water.
    """
    ax = axes_or_new(ax)
    labels = labels or [None] * len(paths)
    colours = colours or ["#ffd43b", "#f03e3e", "#69db7c", "#e599f7", "#ffffff"]
    styles = ["-", "--", "-.", ":"]
    for i, (path, label) in enumerate(zip(paths, labels)):
        pts = np.asarray(path, dtype=float)
        edge = [path_effects.Stroke(linewidth=linewidth + 1.5, foreground="black"), path_effects.Normal()]
        kw = {"linestyle": styles[i % len(styles)], "path_effects": edge, **kwargs}
        ax.plot(pts[:, 1], pts[:, 0], color=colours[i % len(colours)], linewidth=linewidth,
                label=label, **kw)
    if any(labels):
        legend_below(ax)
    return ax


def plot_values(values: np.ndarray, port_map: PortMap, ax=None, title=None, cmap="viridis",
                vmin=None, vmax=None, label: str = "value (reward units)"):
    """A per-state quantity (``(S,)`` or ``(H, W)``) as a heat map, land blanked out.

    ``vmin``/``vmax`` fix the colour scale, so that several panels can share one;
    ``label`` names the quantity and its unit on the colour bar (it must not be empty).
    """
    if not str(label).strip():
        raise ValueError("a colour bar needs a label: the quantity and its unit")
    ax = axes_or_new(ax)
    grid = np.asarray(values, dtype=float).reshape(port_map.shape)
    grid = np.where(port_map.land, np.nan, grid)
    im = ax.imshow(grid, cmap=cmap, interpolation="nearest", vmin=vmin, vmax=vmax)
    bar = ax.figure.colorbar(im, ax=ax, fraction=0.035, pad=0.02)
    bar.set_label(label, fontsize=MIN_FONT)
    ax.imshow(np.where(port_map.land, 1.0, np.nan), cmap=ListedColormap([LAND]),
              interpolation="nearest")
    return finish_map(ax, port_map, title)


def plot_policy(policy: np.ndarray, port_map: PortMap, ax=None, spacing: int = 2, colour="white"):
    """Arrows of a deterministic policy (one action per state) every ``spacing`` cells."""
    ax = axes_or_new(ax)
    acts = np.asarray(policy).reshape(port_map.shape)
    h, w = port_map.shape
    rr, cc = np.mgrid[0:h:spacing, 0:w:spacing]
    keep = ~port_map.land[rr, cc]
    d = np.array([DIRECTIONS["N"], DIRECTIONS["S"], DIRECTIONS["W"], DIRECTIONS["E"]])[acts[rr, cc]]
    ax.quiver(cc[keep], rr[keep], d[..., 1][keep], d[..., 0][keep], angles="xy",
              scale_units="xy", scale=1.4, color=colour, width=0.003)
    return finish_map(ax, port_map, None)
