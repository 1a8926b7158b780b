"""Figures draw what they are given: arrows point along the actions, curves are the medians."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from portdock import PortMap, plotting  # noqa: E402
from portdock.model import ACTION_NAMES  # noqa: E402

PORT = PortMap.from_ascii("S...\n.#..\n...G")


def test_policy_arrows_point_along_the_actions():
    # every cell's action by name: up / down / left / right are -row / +row / -col / +col
    acts = np.arange(12) % 4
    ax = plotting.plot_policy(acts, PORT, spacing=1)
    quiver = [c for c in ax.collections if isinstance(c, matplotlib.quiver.Quiver)][0]
    xy = quiver.get_offsets()  # (col, row) of each arrow
    step = {"up": (0, -1), "down": (0, 1), "left": (-1, 0), "right": (1, 0)}  # (d col, d row)
    for (col, row), u, v in zip(xy, quiver.U, quiver.V):
        name = ACTION_NAMES[acts[int(row) * 4 + int(col)]]
        assert (u, v) == step[name], (row, col, name)
    assert len(xy) == 11 and (1, 1) not in {tuple(p) for p in xy.astype(int)}  # no arrow on land
    plt.close(ax.figure)


def test_learning_curve_is_the_median_of_the_worse_start_and_clips_at_minus_one():
    histories = [{"eval/step": [10, 20], "eval/score": [[0.2, 0.9], [1.0, 0.95]]},
                 {"eval/step": [10, 20], "eval/score": [[0.5, 0.4], [-3.0, 1.0]]},
                 {"eval/step": [10, 20], "eval/score": [[0.1, 0.7], [0.99, 0.98]]}]
    ax = plotting.plot_learning_curves(histories, label="x")
    line = ax.get_lines()[0]
    np.testing.assert_allclose(line.get_xdata(), [10, 20])
    np.testing.assert_allclose(line.get_ydata(), [np.median([0.2, 0.4, 0.1]), np.median([0.95, -1.0, 0.98])])
    plt.close(ax.figure)


def test_value_map_blanks_land():
    values = np.arange(12.0)
    ax = plotting.plot_values(values, PORT)
    grid = ax.get_images()[0].get_array()
    assert np.ma.is_masked(grid[1, 1]) or np.isnan(grid[1, 1])
    assert grid[2, 3] == 11.0 and grid[0, 0] == 0.0
    plt.close(ax.figure)
