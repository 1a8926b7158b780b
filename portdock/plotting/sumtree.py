"""The sum tree of prioritized replay, searched and drawn step by step.

Introduced in chapter 5, *Prioritized experience replay*.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .style import COLUMN_INCHES, MIN_FONT

__all__ = ["sum_tree_walk", "draw_sum_tree"]


def sum_tree_walk(nodes, value: float):
    """The root-to-leaf search of a sum tree for ``value``, step by step.

    ``nodes`` is the flat array of :class:`portdock.learn.sumtree.SumTree` (root at 1, children of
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
