"""Learning-curve figures: exact score over env steps, and the share of runs near-optimal.

``histories`` are the per-seed dicts a trainer returns (``eval/step``, ``eval/score``,
``eval/near_optimal``).
"""

from __future__ import annotations

import numpy as np

from .style import MIN_FONT, SCORE_FLOOR, axes_or_new

__all__ = ["plot_learning_curves", "plot_counted_share", "plot_near_optimal_share", "plot_start_returns"]


def plot_learning_curves(histories, label=None, ax=None, colour=None, key="eval/score",
                         floor: float = SCORE_FLOOR):
    """Median (line) and interquartile range (band) over seeds of a learner's exact score.

    ``histories`` are the per-seed dicts a trainer returns; the score at each evaluation
    is the worse of the starts, so a curve at 1 means optimal from every start. Scores
    below ``floor`` (-1: far worse than random) are drawn at ``floor`` so that the
    interesting range stays readable; the y label then says so, and the axis remembers
    it (``ax._portdock_clipped``). ``floor=None`` draws every score as it is.
    """
    ax = axes_or_new(ax)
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
    from ..stats import counted_fraction  # plotting stays importable without scipy loaded

    ax = axes_or_new(ax)
    steps, share = counted_fraction(histories)
    ax.step(steps, share, where="post", label=label, color=colour, linewidth=2)
    return _share_axis(ax, "share of runs counted\nnear-optimal", label)


def plot_near_optimal_share(histories, label=None, ax=None, colour=None, smooth: int = 1):
    """The share of runs whose greedy policy is near-optimal *at* each evaluation.

    Unlike :func:`plot_counted_share` a run can leave the count again: the curve shows how
    steady the learned policies are. ``smooth`` averages over that many evaluations (a
    centred moving mean; the curve is shorter by ``smooth - 1`` points). Returns the axis.
    """
    if isinstance(smooth, bool) or not isinstance(smooth, (int, np.integer)) or smooth < 1:
        raise ValueError(f"smooth must be a positive number of evaluations, got {smooth!r}")
    ax = axes_or_new(ax)
    steps = np.asarray(histories[0]["eval/step"], dtype=float)
    share = np.mean([np.asarray(h["eval/near_optimal"], dtype=float) for h in histories], axis=0)
    share = np.convolve(share, np.ones(smooth) / smooth, mode="valid")
    first = (smooth - 1) // 2
    ax.plot(steps[first:first + len(share)], share, label=label, color=colour,
            drawstyle="steps-post" if smooth == 1 else "default")
    return _share_axis(ax, "share of runs\nnear-optimal", label)


def _share_axis(ax, ylabel: str, label):
    """Label a share-of-runs axis (env steps on x, a share in [0, 1] on y) and add the legend."""
    ax.set_xlabel("env steps per learner")
    ax.set_ylabel(ylabel)
    ax.set_ylim(-0.05, 1.05)
    if label:
        ax.legend(fontsize=MIN_FONT)
    return ax


def plot_start_returns(histories, g_star, g_rand, ax=None, colours=("tab:blue", "tab:orange"),
                       title="return per start; dotted: uniform random policy"):
    """The exact expected return from each start over training: median and IQR over seeds.

    A score ``s`` from start ``i`` is the return ``g_rand[i] + s * (g_star[i] - g_rand[i])``
    (the score's definition, chapter 2, read backwards), so 1 is drawn at the optimum's
    return ``g_star[i]`` (dashed) and 0 at the uniform random policy's ``g_rand[i]``
    (dotted). Start ``i`` takes ``colours[i]``; ``title`` heads the axis. Returns the axis.
    """
    ax = axes_or_new(ax)
    steps = histories[0]["eval/step"]
    for i, colour in enumerate(colours[: len(g_star)]):
        gap = g_star[i] - g_rand[i]
        returns = np.array([g_rand[i] + np.asarray(h["eval/score"])[:, i] * gap for h in histories])
        q1, med, q3 = np.percentile(returns, [25, 50, 75], axis=0)
        ax.plot(steps, med, color=colour, label=f"greedy policy from S{i + 1}")
        ax.fill_between(steps, q1, q3, color=colour, alpha=0.25)
        ax.axhline(g_star[i], color=colour, linestyle="--", linewidth=1, label=f"optimum from S{i + 1}")
        ax.axhline(g_rand[i], color=colour, linestyle=":", linewidth=1)
    ax.set_xlabel("env steps per learner")
    ax.set_ylabel("exact expected return\n(undiscounted)")
    ax.set_title(title)
    ax.legend(loc="lower right", ncols=2)
    return ax
