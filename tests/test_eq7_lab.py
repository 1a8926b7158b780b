"""The eq. (7) explorer (portdock.plotting.eq7_lab): its grid, its curves against
PaperEpsilon, the caption's numbers with known answers, and the HTML element that carries it."""

import json
import math
import re

import numpy as np
import pytest

from portdock.learn.schedules import PaperEpsilon
from portdock.plotting import eq7_lab

H = PaperEpsilon.PEAK_HEIGHT


@pytest.fixture(scope="module")
def data():
    return eq7_lab.eq7_data()


def test_the_grid_has_every_delta_v_and_eps_min(data):
    nd, nv, ne = len(eq7_lab.DELTAS), len(eq7_lab.VS), len(eq7_lab.EPS_MINS)
    assert (nd, nv, ne) == (10, 7, 4)
    assert len(data["raw"]) == nd * nv and len(data["clipped"]) == nd * nv * ne
    assert set(data["raw"]) == {f"{i} {j}" for i in range(nd) for j in range(nv)}
    assert {0, 12, 24, 36} <= set(eq7_lab.DELTAS)  # the chapter's figures' offsets
    assert 50 in eq7_lab.VS and 400 in eq7_lab.VS and H in eq7_lab.VS
    assert 0.05 in eq7_lab.EPS_MINS  # the book's epsilon_end
    points = eq7_lab.T_MAX // eq7_lab.T_STEP + 1
    assert points == 101
    for entry in data["raw"].values():
        assert len(entry["curve"]) == points * eq7_lab.WIDTHS["raw"]
    for entry in data["clipped"].values():
        assert len(entry["curve"]) == points * eq7_lab.WIDTHS["clipped"]


def test_the_curves_are_paper_epsilon_at_their_points(data):
    t = np.arange(0, eq7_lab.T_MAX + 1, eq7_lab.T_STEP)
    for i, delta in enumerate(eq7_lab.DELTAS):
        for j, v in enumerate(eq7_lab.VS):
            raw = eq7_lab.decode_curve(data["raw"][f"{i} {j}"]["curve"], 3)
            np.testing.assert_allclose(raw, PaperEpsilon(delta, v).raw(t), atol=0.5e-3 + 1e-12)
            for k, eps_min in enumerate(eq7_lab.EPS_MINS):
                key = eq7_lab.setting_key(data, delta, v, eps_min)
                assert key == f"{i} {j} {k}"
                clipped = eq7_lab.decode_curve(data["clipped"][key]["curve"], 2)
                np.testing.assert_allclose(clipped, PaperEpsilon(delta, v, eps_min=eps_min)(t),
                                           atol=0.5e-3 + 1e-12)
                assert clipped.min() >= eps_min - 1e-12 and clipped.max() <= 1.0


def test_known_answers_of_the_caption(data):
    # δ = 0, v = 36³e⁻⁶: eq. (7) is 0 at t = 0 and peaks at exactly 1 at t = 36
    plain = data["raw"][eq7_lab.setting_key(data, 0, H)]
    assert plain["raw0"] == 0.0 and plain["peak_t"] == 36.0
    assert plain["peak"] == pytest.approx(1.0, abs=1e-12) and plain["above"] is None
    # δ = 36: it starts at the peak, 115.6 / v, and only falls
    start = data["raw"][eq7_lab.setting_key(data, 36, 50)]
    assert start["peak_t"] == 0.0 and start["raw0"] == pytest.approx(H / 50) == pytest.approx(start["peak"])
    # δ = 100 > 36: the largest value at t >= 0 is raw(0) = 100³ e⁻¹⁰ / v, not 115.6 / v
    late = data["raw"][eq7_lab.setting_key(data, 100, 25)]
    assert late["peak_t"] == 0.0 and late["peak"] == pytest.approx(1e6 * math.exp(-10) / 25)
    # δ = 12, v = 50: above 1 exactly on the whole steps where x³e^(-√x) > 50, x = t + 12
    over = [t for t in range(2000) if (t + 12) ** 3 * math.exp(-math.sqrt(t + 12)) > 50]
    assert data["raw"][eq7_lab.setting_key(data, 12, 50)]["above"] == [over[0], over[-1]]
    # the clipped ε at δ = 0, v = 36³e⁻⁶ is down to 0.05 from the first whole t past the peak
    # with raw <= 0.05, and for a smaller ε_min later
    floor = next(t for t in range(36, 10_000) if PaperEpsilon(0, H).raw(t) <= 0.05)
    assert data["clipped"][eq7_lab.setting_key(data, 0, H, 0.05)]["floor_t"] == floor
    assert data["clipped"][eq7_lab.setting_key(data, 0, H, 0.01)]["floor_t"] > floor


def test_curve_numbers_say_none_when_nothing_happens():
    # v = 10⁶: eq. (7) stays below 1.2e-4, never above 1
    tiny = eq7_lab.curve_numbers(PaperEpsilon(0, 1e6, eps_min=0.0), horizon=100)
    assert tiny["above"] is None
    assert tiny["floor_t"] is None  # ε_min = 0: raw > 0 at every t > 0, never down to it
    # with ε_min = 0.01 the clip holds ε at ε_min throughout; counted from the peak, t = 36
    assert eq7_lab.curve_numbers(PaperEpsilon(0, 1e6, eps_min=0.01), horizon=100)["floor_t"] == 36


def test_curves_round_trip_and_refuse_what_they_cannot_hold():
    assert eq7_lab.encode_curve([0, 0.001, 1.0, 1.295], 2) == "0001rszz"
    np.testing.assert_allclose(eq7_lab.decode_curve("0001rszz", 2), [0, 0.001, 1.0, 1.295])
    with pytest.raises(ValueError, match="must lie in"):
        eq7_lab.encode_curve([1.3], 2)
    with pytest.raises(ValueError, match="must lie in"):
        eq7_lab.encode_curve([-0.01], 3)
    with pytest.raises(ValueError, match="not a whole number of 3-digit"):
        eq7_lab.decode_curve("0001", 3)
    with pytest.raises(ValueError, match="not on the explorer's grid"):
        eq7_lab.setting_key(eq7_lab.eq7_data(deltas=[0], vs=[H], eps_mins=[0.05]), 5, H)
    with pytest.raises(ValueError, match="multiple of t_step"):
        eq7_lab.eq7_data(t_max=10, t_step=3)


def test_the_data_is_small(data):
    size = len(json.dumps(data, separators=(",", ":")))
    assert size < 150_000, f"the explorer's data is {size / 1000:.0f} kB"


def test_the_html_carries_the_data_labelled_controls_and_no_outside_file(data):
    html = eq7_lab.eq7_html(data, initial=(36, 400, 0.1), note="a note")
    payload = re.search(r'<script type="application/json" class="pd-eq7-data">(.*?)</script>',
                        html, re.S).group(1)
    shipped = json.loads(payload)
    assert shipped["initial"] == [eq7_lab.DELTAS.index(36), eq7_lab.VS.index(400), eq7_lab.EPS_MINS.index(0.1)]
    assert {k: shipped[k] for k in data} == json.loads(json.dumps(data))
    for label in ('offset δ <input type="range"', 'scale v <input type="range"', "lower clip ε_min <select"):
        assert label in html
    assert f'max="{len(eq7_lab.DELTAS) - 1}"' in html and "a note" in html
    assert not re.search(r"\b(src|href)=|https?://|@import|url\(", html), "the explorer must load no file"
    assert html.count("<script") == 2
    # a setting off the grid starts at the first value of each list
    fallback = re.search(r'class="pd-eq7-data">(.*?)</script>', eq7_lab.eq7_html(data, (5, 7, 0.5)), re.S)
    assert json.loads(fallback.group(1))["initial"] == [0, 0, 0]
