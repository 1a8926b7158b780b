"""Map figures: the port with its expansion layers, wind zones, paths, values and a policy.

Coordinates: column on x, row on y, row 0 at the top, the centre of cell ``(r, c)`` at
``(c, r)``. The y axis is inverted (as ``imshow`` draws images), so arrows are given in data
coordinates: ``(d_col, d_row)``.

Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap

from ..world.portmap import PortMap
from ..world.wind import DIRECTIONS, LEVELS, WindField
from .style import LAND, LEVEL_COLOURS, MIN_FONT, WATER, axes_or_new, finish_map

__all__ = ["plot_map", "plot_wind", "plot_paths", "plot_values", "plot_policy"]


def plot_map(port_map: PortMap, layers: np.ndarray | None = None, ax=None, title=None,
             show_endpoints: bool = True):
    """The land grid, optional expansion layers (darker = closer to land), starts and berth."""
    ax = axes_or_new(ax)
    h, w = port_map.shape
    ax.imshow(port_map.land, cmap=ListedColormap([WATER, LAND]), vmin=0, vmax=1,
              interpolation="nearest")
    if layers is not None and layers.max() > 0:
        depth = int(layers.max())
        shade = np.where(layers > 0, (depth - layers + 1) / depth, 0.0)
        overlay = np.zeros(port_map.shape + (4,))
        overlay[..., :3] = (0.9, 0.2, 0.15)  # red, stronger towards the obstacle
        overlay[..., 3] = np.where(layers > 0, 0.15 + 0.65 * shade, 0.0)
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

    Arrow length grows with the level. With ``zones=False`` only the arrows are drawn, all
    of one length, on top of whatever the axis already shows (a map with its expansion
    layers, say, which zone colours would be mistaken for): no colours, no legend, and the
    axis limits and title are left alone. Arrows are never drawn on ``port_map``'s land.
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
    handles = [plt.Rectangle((0, 0), 1, 1, color=LEVEL_COLOURS[lv], alpha=0.6) for lv in LEVELS[1:]]
    ax.legend(handles, LEVELS[1:], loc="lower right", fontsize=MIN_FONT, title="wind",
              title_fontsize=MIN_FONT)
    if port_map is not None:
        return finish_map(ax, port_map, title)
    ax.set_aspect("equal")
    ax.set_title(title or "")
    return ax


def plot_paths(paths, labels=None, ax=None, colours=None, linewidth: float = 2.0, **kwargs):
    """Grid paths (lists of ``(row, col)``) or float routes (``(N, 2)`` arrays) as lines."""
    ax = axes_or_new(ax)
    labels = labels or [None] * len(paths)
    colours = colours or ["#ffd43b", "#f03e3e", "#69db7c", "#e599f7", "#ffffff"]
    styles = ["-", "--", "-.", ":"]
    for i, (path, label) in enumerate(zip(paths, labels)):
        pts = np.asarray(path, dtype=float)
        kw = {"linestyle": styles[i % len(styles)], **kwargs}
        ax.plot(pts[:, 1], pts[:, 0], color=colours[i % len(colours)], linewidth=linewidth,
                label=label, **kw)
    if any(labels):
        ax.legend(loc="lower right", fontsize=MIN_FONT)
    return ax


def plot_values(values: np.ndarray, port_map: PortMap, ax=None, title=None, cmap="viridis",
                vmin=None, vmax=None):
    """A per-state quantity (``(S,)`` or ``(H, W)``) as a heat map, land blanked out.

    ``vmin``/``vmax`` fix the colour scale, so that several panels can share one.
    """
    ax = axes_or_new(ax)
    grid = np.asarray(values, dtype=float).reshape(port_map.shape)
    grid = np.where(port_map.land, np.nan, grid)
    im = ax.imshow(grid, cmap=cmap, interpolation="nearest", vmin=vmin, vmax=vmax)
    ax.figure.colorbar(im, ax=ax, fraction=0.035, pad=0.02)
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
