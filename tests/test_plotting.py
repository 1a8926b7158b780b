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


# ---------------------------------------------------------------- figures a student can read

def _water_overlap(fig, port):
    """Per legend of ``fig``: the water cells (of ``port``, on that legend's axes) its box covers."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    found = []
    for ax in fig.axes:
        legend = ax.get_legend()
        if legend is None:
            continue
        box = legend.get_window_extent(renderer)
        hidden = []
        for r, c in zip(*np.nonzero(port.water)):
            (x0, y0), (x1, y1) = ax.transData.transform([(c - 0.5, r - 0.5), (c + 0.5, r + 0.5)])
            if min(x0, x1) < box.x1 and max(x0, x1) > box.x0 and min(y0, y1) < box.y1 and max(y0, y1) > box.y0:
                hidden.append((int(r), int(c)))
        found.append(hidden)
    return found


def _map_figures():
    """Every map-figure function of the package, drawn on the bundled marina: (name, figure, port)."""
    from portdock import world
    from portdock.world.env import PortDockingEnv
    from portdock.world.wind import WindField

    port = world.bundled()
    env = PortDockingEnv(port, wind="medium", wind_direction="E")
    path = [port.starts[0], (port.starts[0][0], port.starts[0][1] + 1)]
    figures = []
    fig, ax = plt.subplots()
    plotting.plot_map(port, env.model.layers, ax=ax)
    plotting.plot_paths([path, path], ["one", "two"], ax=ax)
    figures.append(("plot_map + plot_paths", fig))
    fig, ax = plt.subplots()
    plotting.plot_wind(WindField.random(port.shape, "mixed", seed=3, n_zones=6), port, ax=ax)
    figures.append(("plot_wind", fig))
    fig, ax = plt.subplots()
    plotting.plot_values(np.arange(port.land.size, dtype=float), port, ax=ax, label="V* (return)")
    plotting.plot_paths([path], ["a path"], ax=ax)
    figures.append(("plot_values + plot_paths", fig))
    fig, ax = plt.subplots()
    plotting.draw_chart(ax, env)
    plotting.plot_paths([path], ["a path"], ax=ax)
    figures.append(("draw_chart + plot_paths", fig))
    fig, ax = plt.subplots()
    plotting.draw_voyages(plotting.plot_wind(env.wind, port, ax=ax), [(path, "collided")], "red")
    figures.append(("plot_wind + draw_voyages", fig))
    return port, figures


def test_no_legend_of_a_map_figure_covers_water():
    port, figures = _map_figures()
    for name, fig in figures:
        overlaps = _water_overlap(fig, port)
        assert overlaps, f"{name}: the figure should have a legend"
        assert all(not cells for cells in overlaps), f"{name}: legend over water cells {overlaps[0][:5]}"
        plt.close(fig)


def test_the_water_check_catches_a_legend_inside_the_map():
    # the old placement ("lower right" inside the axes) covers the marina's outer water
    from portdock import world

    port = world.bundled()
    fig, ax = plt.subplots()
    plotting.plot_map(port, ax=ax)
    ax.plot([0, 1], [0, 1], label="a path")
    ax.legend(loc="lower right")
    assert _water_overlap(fig, port)[0]
    plt.close(fig)


def test_every_colour_bar_is_labelled_and_an_empty_label_is_refused():
    import pytest

    fig, ax = plt.subplots()
    plotting.plot_values(np.arange(12.0), PORT, ax=ax, label="error (reward units)")
    bars = [a for a in fig.axes if a is not ax]
    assert len(bars) == 1 and bars[0].get_ylabel() == "error (reward units)"
    fig2, ax2 = plt.subplots()
    plotting.plot_values(np.arange(12.0), PORT, ax=ax2)
    assert all(a.get_ylabel().strip() for a in fig2.axes if a is not ax2)
    with pytest.raises(ValueError, match="label"):
        plotting.plot_values(np.arange(12.0), PORT, ax=ax2, label=" ")
    plt.close(fig), plt.close(fig2)


def test_no_wind_legend_without_wind_and_only_the_levels_that_blow():
    from portdock.world.wind import WindField

    fig, ax = plt.subplots()
    plotting.plot_wind(WindField.uniform(PORT.shape, "none", "E"), PORT, ax=ax)
    assert ax.get_legend() is None
    ax.clear()
    plotting.plot_wind(WindField.uniform(PORT.shape, "high", "E"), PORT, ax=ax)
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["high wind"]
    plt.close(fig)


def test_land_layers_and_water_stand_apart():
    from portdock.plotting import style

    # WCAG: 1 for equal colours, 21 for black on white
    assert style.contrast_ratio("#000000", "#ffffff") == 21.0 and style.contrast_ratio(style.WATER, style.WATER) == 1.0
    assert style.contrast_ratio(style.WATER, style.LAND) >= 4.5
    for depth in range(1, 5):
        colours = style.layer_colours(depth)
        assert style.contrast_ratio(colours[0], style.LAND) >= 2.5  # the innermost layer against land
        assert style.contrast_ratio(colours[-1], style.WATER) >= 2.5  # the outermost against water
        lightness = [np.dot(c, [0.2126, 0.7152, 0.0722]) for c in colours]
        assert lightness == sorted(lightness)  # darker closer to land
    # plot_map draws each layer in its colour, opaque
    layers = np.array([[0, 1, 2, 0], [1, 0, 1, 0], [2, 1, 0, 0]])
    ax = plotting.plot_map(PORT, layers, show_endpoints=False)
    overlay = ax.get_images()[1].get_array()
    np.testing.assert_allclose(overlay[0, 1, :3], style.layer_colours(2)[0])
    np.testing.assert_allclose(overlay[0, 2], (*style.layer_colours(2)[1], 1.0))
    assert overlay[0, 0, 3] == 0.0
    plt.close(ax.figure)
