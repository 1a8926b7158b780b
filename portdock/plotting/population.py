"""Figures of a PBT population: its members' learning rates and lineage, their scores.

The population may be the in-process :class:`portdock.learn.pbt.PBT` or the record of a Ray
run (:class:`portdock.pbt_ray.RayPBT`): both carry ``pbt`` (the :class:`PBTConfig`),
``lr_history``, ``lineage`` and ``updates`` in the same format, so one function draws both.

Introduced in chapter 7, *Population Based Training*.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..exact.evaluation import NEAR_OPTIMAL_SCORE
from .style import COLUMN_INCHES, SCORE_FLOOR

__all__ = ["member_colour", "plot_rates_and_lineage", "plot_member_scores", "plot_late_scores"]


def member_colour(m: int, members: int):
    """The colour of member ``m`` of ``members``: viridis from member 0 (purple) to the last (yellow)."""
    return plt.cm.viridis(m / max(members - 1, 1))


def _near_optimal_line(ax):
    ax.axhline(NEAR_OPTIMAL_SCORE, color="0.5", linestyle=":", linewidth=1)


def plot_rates_and_lineage(population, label: str, grid_rates=None):
    """Two stacked panels: every member's learning rate over time, and who copied whom.

    Top: each member's rate as a step function of the gradient updates (log scale), dotted
    lines at ``grid_rates`` where given (a grid of fixed rates to compare with). Bottom: the
    lineage, an arrow from the donor to the member at each copy of PBT's step 5, drawn
    ending at the round's update count. ``label`` starts both titles. Returns the figure.
    """
    n, every = population.pbt.members, population.pbt.interval
    updates = np.array(population.lr_history["updates"])
    rates = np.array(population.lr_history["lr"])  # (rounds + 1, members)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(COLUMN_INCHES, 8))
    for m in range(n):
        top.step(np.r_[updates, population.updates], np.r_[rates[:, m], rates[-1, m]], where="post",
                 color=member_colour(m, n), linewidth=1.5)
    for r in () if grid_rates is None else grid_rates:
        top.axhline(r, color="0.6", linestyle=":", linewidth=0.8)
    top.set_yscale("log")
    top.set_xlabel("gradient updates per member")
    top.set_ylabel("learning rate")
    top.set_title(f"{label}: learning rates\n(colour: member" +
                  ("; dotted: the grid)" if grid_rates is not None else ")"))
    for ev in population.lineage:
        bottom.annotate("", xy=(ev["updates"], ev["member"]), xytext=(ev["updates"] - every * 0.8, ev["donor"]),
                        arrowprops=dict(arrowstyle="->", color="C3", lw=1))
    for m in range(n):
        bottom.axhline(m, color=member_colour(m, n), linewidth=3, alpha=0.35)
    bottom.set_xlim(0, population.updates + every)
    bottom.set_ylim(-0.7, n - 0.3)
    bottom.set_yticks(range(n))
    bottom.set_xlabel("gradient updates per member")
    bottom.set_ylabel("member")
    bottom.set_title(f"{label}: lineage, from a donor to the member that copied it")
    fig.tight_layout()
    return fig


def plot_member_scores(histories: dict):
    """One panel per arm (stacked) of every member's exact score from its worse start.

    ``histories`` maps an arm's name to its members' histories (``eval/step``,
    ``eval/score``); scores below :data:`SCORE_FLOOR` are drawn at it, members are coloured
    by :func:`member_colour`, the near-optimal threshold is dotted. Returns the figure.
    """
    fig, axes = plt.subplots(len(histories), 1, figsize=(COLUMN_INCHES, 3 * len(histories)), sharex=True,
                             sharey=True, squeeze=False)
    for ax, (arm, members) in zip(axes[:, 0], histories.items()):
        for m, h in enumerate(members):
            score = np.maximum(np.min(np.asarray(h["eval/score"]), axis=1), SCORE_FLOOR)
            ax.plot(h["eval/step"], score, linewidth=1, color=member_colour(m, len(members)))
        _near_optimal_line(ax)
        ax.set_title(f"{arm}: every member's exact score (colour: member)")
        ax.set_ylabel(f"exact score\n(worse start, ≥ {SCORE_FLOOR:g})")
    axes[-1, 0].set_xlabel("env steps per member")
    axes[0, 0].set_ylim(SCORE_FLOOR - 0.05, 1.05)
    fig.tight_layout()
    return fig


def plot_late_scores(late: dict, groups, colours=("C0", "C2", "C1", "C3", "C4")):
    """The best, median and worst member's late score of each arm, side by side per group.

    ``late[arm]`` maps ``"best"``, ``"median"`` and ``"worst"`` to one value per group (a
    population, say), labelled by ``groups``; arms take ``colours`` in order. Scores below
    :data:`SCORE_FLOOR` are drawn at it. Two legends under the axes name the arms and the
    markers. Returns the figure.
    """
    arms = list(late)
    fig, ax = plt.subplots(figsize=(COLUMN_INCHES, 4.6))
    colour = dict(zip(arms, colours))
    markers = {"best": "^", "median": "o", "worst": "v"}
    for j, arm in enumerate(arms):
        for k, (key, marker) in enumerate(markers.items()):
            values = np.maximum(late[arm][key], SCORE_FLOOR)
            ax.scatter(np.arange(len(values)) * 4 + j * 0.9 + k * 0.2, values, marker=marker, color=colour[arm],
                       s=50)
    ax.set_xticks(np.arange(len(groups)) * 4 + 1.1, list(groups))
    _near_optimal_line(ax)
    ax.set_ylabel(f"late exact score\n(worse start; below {SCORE_FLOOR:g} at {SCORE_FLOOR:g})")
    arm_keys = [plt.Line2D([], [], color=colour[a], marker="s", linestyle="") for a in arms]
    mark_keys = [plt.Line2D([], [], color="0.3", marker=m, linestyle="") for m in markers.values()]
    first = ax.legend(arm_keys, arms, loc="upper left", bbox_to_anchor=(0, -0.12), ncol=3, title="arm")
    ax.add_artist(first)
    ax.legend(mark_keys, [f"{k} member" for k in markers], loc="upper left", bbox_to_anchor=(0, -0.40), ncol=3,
              title="marker")
    fig.tight_layout()
    return fig
