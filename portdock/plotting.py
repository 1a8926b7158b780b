"""Matplotlib helpers: the port with its expansion layers, wind zones, paths and values.

Each function draws on a given ``ax`` (or a new one) and returns it, so chapters can
compose figures. Coordinates: column on x, row on y, row 0 at the top, the centre of
cell ``(r, c)`` at ``(c, r)``. The y axis is inverted (as ``imshow`` draws images), so
arrows are given in data coordinates: ``(d_col, d_row)``.

Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap

from .world.maps import PortMap
from .world.wind import DIRECTIONS, LEVELS, WindField

__all__ = ["plot_map", "plot_wind", "plot_paths", "plot_values", "plot_policy", "plot_learning_curves",
           "plot_counted_share", "plot_near_optimal_share", "use_book_style", "COLUMN_INCHES", "SCORE_FLOOR", "html_table",
           "sum_tree_walk", "draw_sum_tree"]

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


def _axes(ax):
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 5))
    return ax


def _finish(ax, port_map: PortMap, title: str | None):
    h, w = port_map.shape
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title)
    return ax


def plot_map(port_map: PortMap, layers: np.ndarray | None = None, ax=None, title=None,
             show_endpoints: bool = True):
    """The land grid, optional expansion layers (darker = closer to land), starts and berth."""
    ax = _axes(ax)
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
    return _finish(ax, port_map, title)


def plot_wind(wind: WindField, port_map: PortMap | None = None, ax=None, title=None,
              spacing: int = 5, zones: bool = True):
    """Wind zones coloured by level, with an arrow every ``spacing`` cells pointing downwind.

    Arrow length grows with the level. With ``zones=False`` only the arrows are drawn, all
    of one length, on top of whatever the axis already shows (a map with its expansion
    layers, say, which zone colours would be mistaken for): no colours, no legend, and the
    axis limits and title are left alone. Arrows are never drawn on ``port_map``'s land.
    """
    ax = _axes(ax)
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
        return _finish(ax, port_map, title)
    ax.set_aspect("equal")
    ax.set_title(title or "")
    return ax


def plot_paths(paths, labels=None, ax=None, colours=None, linewidth: float = 2.0, **kwargs):
    """Grid paths (lists of ``(row, col)``) or float routes (``(N, 2)`` arrays) as lines."""
    ax = _axes(ax)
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
    ax = _axes(ax)
    grid = np.asarray(values, dtype=float).reshape(port_map.shape)
    grid = np.where(port_map.land, np.nan, grid)
    im = ax.imshow(grid, cmap=cmap, interpolation="nearest", vmin=vmin, vmax=vmax)
    ax.figure.colorbar(im, ax=ax, fraction=0.035, pad=0.02)
    ax.imshow(np.where(port_map.land, 1.0, np.nan), cmap=ListedColormap([LAND]),
              interpolation="nearest")
    return _finish(ax, port_map, title)


def plot_policy(policy: np.ndarray, port_map: PortMap, ax=None, spacing: int = 2, colour="white"):
    """Arrows of a deterministic policy (one action per state) every ``spacing`` cells."""
    ax = _axes(ax)
    acts = np.asarray(policy).reshape(port_map.shape)
    h, w = port_map.shape
    rr, cc = np.mgrid[0:h:spacing, 0:w:spacing]
    keep = ~port_map.land[rr, cc]
    d = np.array([DIRECTIONS["N"], DIRECTIONS["S"], DIRECTIONS["W"], DIRECTIONS["E"]])[acts[rr, cc]]
    ax.quiver(cc[keep], rr[keep], d[..., 1][keep], d[..., 0][keep], angles="xy",
              scale_units="xy", scale=1.4, color=colour, width=0.003)
    return _finish(ax, port_map, None)


def plot_learning_curves(histories, label=None, ax=None, colour=None, key="eval/score",
                         floor: float = SCORE_FLOOR):
    """Median (line) and interquartile range (band) over seeds of a learner's exact score.

    ``histories`` are the per-seed dicts a trainer returns; the score at each evaluation
    is the worse of the starts, so a curve at 1 means optimal from every start. Scores
    below ``floor`` (-1: far worse than random) are drawn at ``floor`` so that the
    interesting range stays readable; the y label then says so, and the axis remembers
    it (``ax._portdock_clipped``). ``floor=None`` draws every score as it is.
    """
    ax = _axes(ax)
    steps = np.asarray(histories[0]["eval/step"])
    scores = np.array([np.min(np.asarray(h[key]), axis=1) for h in histories])
    clipped = floor is not None and bool((scores < floor).any())
    if floor is not None:
        scores = np.maximum(scores, floor)
    q1, med, q3 = np.percentile(scores, [25, 50, 75], axis=0)
    (line,) = ax.plot(steps, med, label=label, color=colour)
    ax.fill_between(steps, q1, q3, color=line.get_color(), alpha=0.25)
    ax.set_xlabel("env steps per learner")
    ax._portdock_clipped = getattr(ax, "_portdock_clipped", False) or clipped
    ax.set_ylabel("exact score (worst start)" + (f"\nbelow {floor:g} drawn at {floor:g}"
                                                  if ax._portdock_clipped else ""))
    ax.axhline(0.98, color="0.5", linestyle=":", linewidth=1)
    lower = min(-0.1, float(np.nanmin(q1)) - 0.05)  # at least floor - 0.05, see the clip above
    if getattr(ax, "_portdock_curves", False):  # several curves on one axis: never clip one
        lower = min(lower, ax.get_ylim()[0])
    ax._portdock_curves = True
    ax.set_ylim(lower, 1.05)
    if label:
        ax.legend(fontsize=MIN_FONT)
    return ax


def plot_counted_share(histories, label=None, ax=None, colour=None):
    """The share of runs that *count* as near-optimal (3 evaluations in a row) by each step.

    A step curve of :func:`portdock.stats.counted_fraction`: at env step ``t`` it is the
    fraction of runs whose first counted evaluation is at or before ``t`` (a run that never
    counts never enters). Returns the axis.
    """
    from .stats import counted_fraction  # plotting stays importable without scipy loaded

    ax = _axes(ax)
    steps, share = counted_fraction(histories)
    ax.step(steps, share, where="post", label=label, color=colour, linewidth=2)
    ax.set_xlabel("env steps per learner")
    ax.set_ylabel("share of runs counted\nnear-optimal")
    ax.set_ylim(-0.05, 1.05)
    if label:
        ax.legend(fontsize=MIN_FONT)
    return ax


def plot_near_optimal_share(histories, label=None, ax=None, colour=None, smooth: int = 1):
    """The share of runs whose greedy policy is near-optimal *at* each evaluation.

    Unlike :func:`plot_counted_share` a run can leave the count again: the curve shows how
    steady the learned policies are. ``smooth`` averages over that many evaluations (a
    centred moving mean; the curve is shorter by ``smooth - 1`` points). Returns the axis.
    """
    if isinstance(smooth, bool) or not isinstance(smooth, (int, np.integer)) or smooth < 1:
        raise ValueError(f"smooth must be a positive number of evaluations, got {smooth!r}")
    ax = _axes(ax)
    steps = np.asarray(histories[0]["eval/step"], dtype=float)
    share = np.mean([np.asarray(h["eval/near_optimal"], dtype=float) for h in histories], axis=0)
    share = np.convolve(share, np.ones(smooth) / smooth, mode="valid")
    first = (smooth - 1) // 2
    ax.plot(steps[first:first + len(share)], share, label=label, color=colour,
            drawstyle="steps-post" if smooth == 1 else "default")
    ax.set_xlabel("env steps per learner")
    ax.set_ylabel("share of runs\nnear-optimal")
    ax.set_ylim(-0.05, 1.05)
    if label:
        ax.legend(fontsize=MIN_FONT)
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


def html_table(rows, header, caption=None, align=None, notes=None):
    """A result table as an HTML object that the book renders as a table fitting the column.

    ``rows`` are sequences of cells (strings or numbers, shown with ``str``), ``header``
    the column names. ``align`` is one letter per column, ``"l"``, ``"r"`` or ``"c"``
    (default: left for the first column, right for the others). ``caption`` goes above the
    table, ``notes`` (a string) below it in small print. Text is HTML-escaped. Returns an
    ``IPython.display.HTML``: the last expression of a cell, ``display(...)``, or
    ``glue(key, table)`` shows it; in a terminal its ``.data`` is the HTML string.
    """
    from html import escape

    from IPython.display import HTML

    header = [str(h) for h in header]
    rows = [list(r) for r in rows]
    for i, r in enumerate(rows):
        if len(r) != len(header):
            raise ValueError(f"row {i} has {len(r)} cells for {len(header)} columns: {r!r}")
    align = align or "l" + "r" * (len(header) - 1)
    if len(align) != len(header) or set(align) - set("lrc"):
        raise ValueError(f"align needs one of l, r, c per column ({len(header)}), got {align!r}")
    side = {"l": "left", "r": "right", "c": "center"}
    style = "padding:0.15em 0.5em;"

    def cells(values, tag):
        return "".join(f'<{tag} style="{style}text-align:{side[a]}">{escape(str(v))}</{tag}>'
                       for v, a in zip(values, align))

    parts = ['<div style="overflow-x:auto;max-width:100%">',
             '<table class="portdock-table" style="border-collapse:collapse;font-size:0.9em">']
    if caption:
        parts.append(f'<caption style="caption-side:top;text-align:left">{escape(caption)}</caption>')
    parts.append(f"<thead><tr>{cells(header, 'th')}</tr></thead><tbody>")
    parts += [f"<tr>{cells(r, 'td')}</tr>" for r in rows]
    parts.append("</tbody></table>")
    if notes:
        parts.append(f'<p style="font-size:0.85em;margin-top:0.3em">{escape(notes)}</p>')
    parts.append("</div>")
    return HTML("".join(parts))


def sum_tree_walk(nodes, value: float):
    """The root-to-leaf search of a sum tree for ``value``, step by step.

    ``nodes`` is the flat array of :class:`portdock.replay.SumTree` (root at 1, children of
    ``i`` at ``2i`` and ``2i + 1``, leaves at ``n .. 2n - 1`` for ``n`` a power of two).
    Returns ``(leaf, steps)`` with one ``(node, v, left_sum, "left" | "right", v_after)`` per
    level: go left while ``v < left_sum``, else subtract ``left_sum`` and go right. The
    leaf is the one whose prefix-sum interval holds ``value`` (as ``SumTree.find``).

    Introduced in chapter 5, *Prioritized experience replay*.
    """
    nodes = np.asarray(nodes, dtype=float)
    n_leaves = len(nodes) // 2
    if n_leaves < 1 or n_leaves & (n_leaves - 1) or not 0 <= value < nodes[1]:
        raise ValueError(f"need a tree of 2n nodes (n a power of two) and 0 <= value < total "
                         f"{nodes[1] if len(nodes) > 1 else 'n/a'}, got {len(nodes)} nodes, {value}")
    node, steps = 1, []
    while node < n_leaves:
        left_sum = nodes[2 * node]
        if value < left_sum:
            steps.append((node, value, left_sum, "left", value))
            node = 2 * node
        else:
            steps.append((node, value, left_sum, "right", value - left_sum))
            value, node = value - left_sum, 2 * node + 1
    return node - n_leaves, steps


def draw_sum_tree(nodes, value: float, ax=None):
    """Draw a sum tree, the search for ``value`` in red, and the leaves' intervals below it.

    Every node shows its sum, the visited ones are outlined in red with the decision taken
    there, and the bar at the bottom lays the leaves' priorities end to end on
    ``[0, total)`` with ``value`` marked. Returns ``(ax, leaf)``.

    Introduced in chapter 5, *Prioritized experience replay*.
    """
    nodes = np.asarray(nodes, dtype=float)
    n = len(nodes) // 2
    found, steps = sum_tree_walk(nodes, value)
    ax = ax if ax is not None else plt.subplots(figsize=(COLUMN_INCHES, 4.6))[1]
    depth = int(np.log2(n))
    visited = {1} | {2 * node + (way == "right") for node, _, _, way, _ in steps}
    pos = {k: ((k - 2 ** int(np.log2(k)) + 0.5) * n / 2 ** int(np.log2(k)),
               depth - int(np.log2(k)) + 1.2) for k in range(1, 2 * n)}
    for k in range(2, 2 * n):  # edges, the search's in red
        hit = k in visited and k // 2 in visited
        (x0, y0), (x1, y1) = pos[k // 2], pos[k]
        ax.plot([x0, x1], [y0, y1], color="crimson" if hit else "0.6", lw=2.5 if hit else 1, zorder=1)
    colours = plt.cm.Pastel1(np.arange(n) % 9)
    for k, (x, y) in pos.items():
        leaf, on = k >= n, k in visited
        face = colours[k - n] if leaf else ("#ffe3e3" if on else "white")
        ax.text(x, y, f"p={nodes[k]:g}" if leaf else f"{nodes[k]:g}", ha="center", va="center",
                fontsize=MIN_FONT, zorder=3, bbox=dict(boxstyle="round,pad=0.3", fc=face,
                                                       ec="crimson" if on else "0.3", lw=2 if on else 1))
    for node, v, left_sum, way, rest in steps:  # the decisions, beside their nodes
        x, y = pos[node]
        text = f"v={v:g} {'<' if way == 'left' else '≥'} {left_sum:g}: {way}"
        ax.text(x + 0.45, y + 0.32, text, fontsize=MIN_FONT, color="crimson", va="center")
    cum = np.concatenate([[0.0], np.cumsum(nodes[n:2 * n])])
    scale = n / nodes[1]
    for i in range(n):  # the leaves' intervals on [0, total), each in its leaf's colour
        ax.barh(0, (cum[i + 1] - cum[i]) * scale, left=cum[i] * scale, height=0.35, color=colours[i],
                ec="crimson" if i == found else "0.3", lw=2 if i == found else 0.6)
        ax.text((cum[i] + cum[i + 1]) / 2 * scale, 0, str(i), ha="center", va="center",
                fontsize=MIN_FONT)
    ax.annotate(f"v = {value:g}", xy=(value * scale, -0.18), xytext=(value * scale, -0.8),
                ha="center", va="top", color="crimson", fontsize=MIN_FONT,
                arrowprops=dict(arrowstyle="->", color="crimson", lw=1.5))
    ax.set_xlim(-0.3, n + 0.3), ax.set_ylim(-1.2, depth + 1.8)
    ax.axis("off")
    return ax, found
