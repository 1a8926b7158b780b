"""Figures draw what they are given: arrows point along the actions, curves are the medians."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from portdock import PortMap, plotting  # noqa: E402
from portdock.world.model import ACTION_NAMES  # noqa: E402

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


def test_learning_curve_says_when_it_clips_and_draws_all_when_told_not_to():
    histories = [{"eval/step": [10, 20], "eval/score": [[-4.0, 0.5], [0.9, 1.0]]}] * 3
    ax = plotting.plot_learning_curves(histories)
    assert "below -1 drawn at -1" in ax.get_ylabel()
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), [-1.0, 0.9])
    plt.close(ax.figure)
    ax = plotting.plot_learning_curves(histories, floor=None)
    assert "drawn at" not in ax.get_ylabel()
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), [-4.0, 0.9])
    plt.close(ax.figure)


def test_counted_share_counts_three_in_a_row():
    # run a counts at step 30 (evaluations 1-3), run b never (no three in a row)
    a = {"eval/step": [10, 20, 30, 40], "eval/near_optimal": [True, True, True, False]}
    b = {"eval/step": [10, 20, 30, 40], "eval/near_optimal": [True, True, False, True]}
    ax = plotting.plot_counted_share([a, b])
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), [0.0, 0.0, 0.5, 0.5])
    plt.close(ax.figure)


def test_html_table_escapes_aligns_and_refuses_ragged_rows():
    t = plotting.html_table([["a<b", 1.5], ["c", 2]], ["arm", "value"], caption="T", notes="n & m")
    html = t.data
    assert "a&lt;b" in html and "n &amp; m" in html and "<caption" in html
    assert html.count("<tr>") == 3 and html.count("text-align:right") == 3
    import pytest
    with pytest.raises(ValueError, match="row 1 has 1 cells for 2 columns"):
        plotting.html_table([["a", 1], ["b"]], ["arm", "value"])
    with pytest.raises(ValueError, match="align"):
        plotting.html_table([["a", 1]], ["arm", "value"], align="lx")


def test_sum_tree_walk_finds_the_leaf_whose_interval_holds_the_value():
    from portdock.learn.sumtree import SumTree

    priorities = np.array([3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0])
    tree = SumTree(8)
    tree.update(np.arange(8), priorities)
    nodes = tree.nodes[:16]
    for value in [0.0, 2.99, 3.0, 13.5, 20.0, 30.99]:
        leaf, steps = plotting.sum_tree_walk(nodes, value)
        assert leaf == np.searchsorted(np.cumsum(priorities), value, side="right") == tree.find([value])[0]
        assert len(steps) == 3 and steps[0][0] == 1
    leaf, steps = plotting.sum_tree_walk(nodes, 20.0)  # 20 >= 9: right (11), 11 < 14: left, 11 >= 5: right
    assert leaf == 5 and [s[3] for s in steps] == ["right", "left", "right"] and steps[-1][4] == 6.0
    import pytest
    with pytest.raises(ValueError, match="0 <= value < total"):
        plotting.sum_tree_walk(nodes, 31.0)
    ax, found = plotting.draw_sum_tree(nodes, 20.0)
    assert found == 5
    plt.close(ax.figure)


def test_near_optimal_share_is_the_share_at_each_evaluation_and_smooths_centred():
    a = {"eval/step": [10, 20, 30, 40], "eval/near_optimal": [True, False, True, True]}
    b = {"eval/step": [10, 20, 30, 40], "eval/near_optimal": [False, False, True, False]}
    ax = plotting.plot_near_optimal_share([a, b])
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), [0.5, 0.0, 1.0, 0.5])
    ax = plotting.plot_near_optimal_share([a, b], smooth=3, ax=ax)
    line = ax.get_lines()[1]
    np.testing.assert_allclose(line.get_xdata(), [20, 30])
    np.testing.assert_allclose(line.get_ydata(), [0.5, 0.5])
    plt.close(ax.figure)


def test_wind_arrows_alone_point_downwind_at_one_length_and_skip_land():
    from portdock.world.wind import WindField

    port = PortMap.from_ascii("S...\n.#..\n...G")
    wind = WindField.uniform(port.shape, "high", "E")
    fig, ax = plt.subplots()
    ax.set_title("kept")
    plotting.plot_wind(wind, port, ax=ax, spacing=1, zones=False)
    assert not ax.get_images() and ax.get_legend() is None and ax.get_title() == "kept"
    quiver = [c for c in ax.collections if isinstance(c, matplotlib.quiver.Quiver)][0]
    assert len(quiver.get_offsets()) == 11  # every water cell, none on the land cell (1, 1)
    np.testing.assert_allclose(quiver.U, 1.0)  # east: +column, one length
    np.testing.assert_allclose(quiver.V, 0.0)
    plt.close(fig)
