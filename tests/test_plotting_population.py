"""plotting.setup_chapter and the PBT population figures, against known answers."""

import subprocess
import sys
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from portdock import plotting  # noqa: E402
from portdock.plotting.book import THRESHOLD_GLUE  # noqa: E402


def test_setup_chapter_glues_the_near_optimal_rule(monkeypatch):
    myst_nb = pytest.importorskip("myst_nb")
    glued = {}
    monkeypatch.setattr(myst_nb, "glue", lambda name, value, display=True: glued.update({name: (value, display)}))
    texts = plotting.setup_chapter()
    assert texts == THRESHOLD_GLUE == {"near_score": "0.98", "near_success": "0.99"}
    assert glued == {"near_score": ("0.98", False), "near_success": ("0.99", False)}
    assert plotting.setup_chapter(glue_thresholds=False) == {}


def test_setup_chapter_sets_torch_threads_and_the_book_style():
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    try:
        plotting.setup_chapter(torch_threads=2, glue_thresholds=False)
        assert torch.get_num_threads() == 2
        plotting.setup_chapter(glue_thresholds=False)
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)
    assert plt.rcParams["figure.figsize"][0] == pytest.approx(plotting.COLUMN_INCHES)


def test_setup_chapter_never_imports_torch():
    code = ("import sys; from portdock import plotting; plotting.setup_chapter(glue_thresholds=False); "
            "print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("bad", [0, -1, 1.5, True])
def test_setup_chapter_refuses_a_bad_thread_count(bad):
    with pytest.raises(ValueError, match="torch_threads"):
        plotting.setup_chapter(torch_threads=bad, glue_thresholds=False)


def _population():
    return SimpleNamespace(pbt=SimpleNamespace(members=3, interval=10), updates=20,
                           lr_history={"updates": [0, 10], "lr": [[1e-3, 2e-3, 3e-3], [1e-3, 2e-3, 2.2e-3]]},
                           lineage=[{"updates": 10, "member": 2, "donor": 1}])


def test_rates_and_lineage_draw_every_member_and_every_copy():
    fig = plotting.plot_rates_and_lineage(_population(), "PBT", grid_rates=[1e-4, 1e-2])
    top, bottom = fig.axes
    steps = top.lines[:3]
    # each member's rate held to the last update, member 2's rate changed at the copy
    assert [list(line.get_xdata()) for line in steps] == [[0, 10, 20]] * 3
    assert list(steps[2].get_ydata()) == pytest.approx([3e-3, 2.2e-3, 2.2e-3])
    assert [line.get_ydata()[0] for line in top.lines[3:]] == [1e-4, 1e-2]  # the grid, dotted
    assert top.get_yscale() == "log" and "dotted: the grid" in top.get_title()
    (arrow,) = [t for t in bottom.texts]
    assert arrow.xy == (10, 2) and arrow.xyann == (10 - 0.8 * 10, 1)  # from donor 1 to member 2
    assert bottom.get_xlim() == (0, 30) and list(bottom.get_yticks()) == [0, 1, 2]
    assert bottom.get_title().startswith("PBT: lineage")
    plt.close(fig)
    fig = plotting.plot_rates_and_lineage(_population(), "Ray")
    assert len(fig.axes[0].lines) == 3 and "dotted" not in fig.axes[0].get_title()
    plt.close(fig)


def test_member_scores_draw_the_worse_start_at_the_floor():
    hs = {"A": [{"eval/step": [0, 5], "eval/score": [[0.5, -3.0], [1.0, 0.9]]}], "B": []}
    fig = plotting.plot_member_scores(hs)
    assert len(fig.axes) == 2
    (line,) = [ln for ln in fig.axes[0].lines if len(ln.get_xdata()) == 2 and ln.get_xdata()[1] == 5]
    assert list(line.get_ydata()) == [plotting.SCORE_FLOOR, 0.9]
    assert fig.axes[0].get_title().startswith("A:")
    plt.close(fig)


def test_late_scores_place_each_arm_and_marker():
    late = {"x": {"best": [1.0, 0.5], "median": [0.2, 0.1], "worst": [-5.0, 0.0]},
            "y": {"best": [0.9, 0.9], "median": [0.8, 0.8], "worst": [0.7, 0.7]}}
    fig = plotting.plot_late_scores(late, ["g0", "g1"])
    ax = fig.axes[0]
    worst = np.asarray(ax.collections[2].get_offsets())
    assert list(worst[:, 0]) == pytest.approx([0.4, 4.4]) and list(worst[:, 1]) == pytest.approx([-1.0, 0.0])
    assert list(np.asarray(ax.collections[3].get_offsets())[:, 0]) == pytest.approx([0.9, 4.9])  # y, best
    assert [t.get_text() for t in ax.get_xticklabels()] == ["g0", "g1"]
    plt.close(fig)


def test_start_returns_turn_scores_back_into_returns():
    hs = [{"eval/step": [0, 10], "eval/score": [[0.0, 1.0], [1.0, 0.5]]}]
    ax = plotting.plot_start_returns(hs, g_star=[10.0, 4.0], g_rand=[-2.0, 0.0])
    s1, s2 = [ln for ln in ax.lines if len(ln.get_xdata()) == 2 and list(ln.get_xdata()) == [0, 10]]
    assert list(s1.get_ydata()) == [-2.0, 10.0] and list(s2.get_ydata()) == [4.0, 2.0]
    plt.close(ax.figure)
