"""Chapter 6's eq. (7) explorer (``portdock.plotting.eq7_lab``) in headless Chromium, online
and offline: every δ, v and ε_min the data holds can be chosen with the labelled controls;
changing any control redraws the plot (a hash of the canvas's pixels changes, and every
setting has its own picture); the title names the setting; the caption's numbers are the
data's; the clipped curve is drawn where the data puts it; the keyboard works."""

from __future__ import annotations

import math
import re
import time

import pytest

from .test_lab import CANVAS_HASH_JS as _LAB_HASH_JS
from .test_lab import LABELS_JS, _open

CANVAS_HASH_JS = _LAB_HASH_JS.replace("canvas.pd-lab-canvas", "canvas.pd-eq7-canvas")

#: What the explorer shows now: its setting, title, caption, plot geometry and the colour
#: of the canvas at some points.
STATE_JS = r"""
([root, points]) => {
  const canvas = root.querySelector("canvas.pd-eq7-canvas");
  const ctx = canvas.getContext("2d");
  return {setting: root.getAttribute("data-setting"),
          plot: JSON.parse(root.getAttribute("data-plot")),
          title: root.querySelector(".pd-eq7-title").textContent,
          caption: root.querySelector(".pd-eq7-caption").textContent,
          pixels: points.map(([x, y]) => [...ctx.getImageData(x, y, 1, 1).data].slice(0, 3))};
}
"""

CLIPPED_BLUE = (0x1F, 0x77, 0xB4)

_CAPTION = re.compile(
    r"^δ = (?P<d>[\d.]+), v = (?P<v>[\d.]+), ε_min = (?P<e>[\d.]+): raw\(0\) = (?P<raw0>[\d.]+), "
    r"peak (?P<peak>[\d.]+) at t = (?P<peak_t>[\d.]+); "
    r"(?:eq\. \(7\) exceeds 1 from t = (?P<a>\d+) to t = (?P<b>\d+), where the clip holds ε at 1"
    r"|(?P<never>eq\. \(7\) never exceeds 1)); the clipped ε "
    r"(?:is down to ε_min from t = (?P<floor>\d+)|(?P<nofloor>is not down to ε_min by t = \d+))\.$")


def _g(x: float) -> str:
    return f"{x:g}"


def _title(data, i, j, k) -> str:
    return f"δ = {_g(data['deltas'][i])}, v = {data['vs'][j]:.1f}, ε_min = {_g(data['eps_mins'][k])}"


def _caption_problems(caption: str, data: dict, i: int, j: int, k: int) -> list[str]:
    """What in ``caption`` disagrees with the data of the setting ``(i, j, k)``."""
    m = _CAPTION.match(caption)
    if not m:
        return [f"the caption is not in the explorer's form: {caption!r}"]
    raw, clipped = data["raw"][f"{i} {j}"], data["clipped"][f"{i} {j} {k}"]
    problems = []
    if not caption.startswith(_title(data, i, j, k) + ":"):
        problems.append(f"the caption does not start with the setting {_title(data, i, j, k)!r}")
    for name, shown, value in (("raw(0)", m["raw0"], raw["raw0"]), ("peak", m["peak"], raw["peak"]),
                               ("peak t", m["peak_t"], raw["peak_t"])):
        decimals = len(shown.split(".")[1]) if "." in shown else 0
        if abs(float(shown) - value) > 0.5 * 10 ** -decimals + 1e-9:
            problems.append(f"{name} {shown} shown, the data has {value}")
    above = None if m["never"] else [int(m["a"]), int(m["b"])]
    if above != raw["above"]:
        problems.append(f"above 1 for {above} shown, the data has {raw['above']}")
    floor = None if m["nofloor"] else int(m["floor"])
    if floor != clipped["floor_t"]:
        problems.append(f"down to ε_min from {floor} shown, the data has {clipped['floor_t']}")
    return problems


def _curve(text: str, width: int, quantum: float) -> list[float]:
    return [int(text[i:i + width], 36) * quantum for i in range(0, len(text), width)]


def _probe(data, plot, i, j, k):
    """A canvas point on the clipped curve, away from the lines ε = 1 and ε = ε_min and the
    peak's ring, where the curve is not steep: ``[x, y]`` in canvas pixels, or None."""
    values = _curve(data["clipped"][f"{i} {j} {k}"]["curve"], data["widths"]["clipped"], data["quantum"])
    raw = data["raw"][f"{i} {j}"]
    eps_min, step = data["eps_mins"][k], data["t_step"]
    to_y = lambda y: plot["top"] + plot["height"] - y / plot["ymax"] * plot["height"]  # noqa: E731
    for n in range(1, len(values) - 1):
        y, t = values[n], n * step
        far = (abs(to_y(y) - to_y(1.0)) > 6 and abs(to_y(y) - to_y(eps_min)) > 6
               and abs(t - raw["peak_t"]) > 6 * step)
        flat = abs(to_y(values[n + 1]) - to_y(values[n - 1])) < 3
        if far and flat:
            # the pixel whose centre is nearest the curve's: inside the 2.5 px line throughout
            return [math.floor(plot["left"] + t / data["t_max"] * plot["width"]), math.floor(to_y(y))]
    return None


def _pages(visits):
    return [p for p, r in visits.items() if r.load_error is None and r.facts.get("eq7Labs")]


def test_chapter_6_has_its_explorer(visits, mode):
    """Chapter 6's precomputed eq. (7) controls are on its page (when chapter 6 is built)."""
    chapter6 = [p for p in visits if "06_dynamic_epsilon" in p]
    if not chapter6:
        pytest.skip("this build has no chapter 6")
    assert _pages(visits), f"({mode}): {chapter6[0]} has no precomputed eq. (7) controls (.pd-eq7)"


def test_every_setting_of_the_explorer_is_drawn_and_captioned(browser, server, visits, mode):
    """Walk every setting by changing one control at a time: each change redraws the plot,
    every setting has its own picture, its title and caption are the data's, the clipped
    curve is drawn where the data puts it; the keyboard changes the picture too."""
    pages = _pages(visits)
    if not pages:
        pytest.skip("no page of this build has an eq. (7) explorer")
    for page_path in pages:
        context, tab, errors = _open(browser, server, mode, page_path)
        try:
            for index in range(tab.locator(".pd-eq7").count()):
                _check(tab, tab.locator(".pd-eq7").nth(index), f"{page_path} explorer {index + 1} ({mode})")
            assert not errors, f"{page_path} ({mode}): script errors: {errors}"
        finally:
            context.close()


def _check(tab, lab, where):
    start = time.perf_counter()
    root = lab.element_handle()
    data = tab.evaluate("root => JSON.parse(root.querySelector('.pd-eq7-data').textContent)", root)
    labels = {cls.split()[0]: text for cls, _, text in tab.evaluate(LABELS_JS, root)}
    for control, text in (("pd-eq7-delta", "offset δ"), ("pd-eq7-v", "scale v"),
                          ("pd-eq7-eps", "lower clip ε_min")):
        assert labels.get(control, "").startswith(text), (
            f"{where}: the control {control} has the label {labels.get(control)!r}, not {text!r}")
    delta, v, eps = lab.locator(".pd-eq7-delta"), lab.locator(".pd-eq7-v"), lab.locator(".pd-eq7-eps")
    nd, nv, ne = len(data["deltas"]), len(data["vs"]), len(data["eps_mins"])
    assert [int(delta.get_attribute("min")), int(delta.get_attribute("max"))] == [0, nd - 1], where
    assert [int(v.get_attribute("min")), int(v.get_attribute("max"))] == [0, nv - 1], where
    offered = eps.locator("option").evaluate_all("o => o.map(x => [x.value, x.textContent])")
    assert offered == [[str(k), _g(e)] for k, e in enumerate(data["eps_mins"])], f"{where}: ε_min {offered}"
    assert len(data["clipped"]) == nd * nv * ne and len(data["raw"]) == nd * nv, where

    changed = {"δ": 0, "v": 0, "ε_min": 0}

    def change(control, name, value):
        """Set one control; when its value changes, the picture must change with it."""
        if control.input_value() == str(value):
            return
        before = tab.evaluate(CANVAS_HASH_JS, root)
        was = tab.evaluate("root => root.getAttribute('data-setting')", root)
        if control is eps:
            control.select_option(str(value))
        else:
            control.fill(str(value))
        assert tab.evaluate(CANVAS_HASH_JS, root) != before, (
            f"{where}: changing {name} from setting {was} to index {value} left the picture as it was")
        changed[name] += 1

    seen: dict[str, str] = {}
    probed = 0
    for i in range(nd):
        change(delta, "δ", i)
        for j in range(nv):
            change(v, "v", j)
            for k in range(ne):
                change(eps, "ε_min", k)
                key = f"{i} {j} {k}"
                picture = tab.evaluate(CANVAS_HASH_JS, root)
                state = tab.evaluate(STATE_JS, [root, []])
                point = _probe(data, state["plot"], i, j, k)
                if point:
                    state = tab.evaluate(STATE_JS, [root, [point]])
                    assert all(abs(a - b) <= 10 for a, b in zip(state["pixels"][0], CLIPPED_BLUE)), (
                        f"{where}: {key}: the clipped curve at {point} is drawn {state['pixels'][0]}, "
                        f"not its blue")
                    probed += 1
                assert state["setting"] == key, f"{where}: chose {key}, the explorer shows {state['setting']}"
                assert picture not in seen, f"{where}: {key} draws the same picture as {seen.get(picture)}"
                seen[picture] = key
                assert state["title"] == _title(data, i, j, k), f"{where}: {key} is titled {state['title']!r}"
                problems = _caption_problems(state["caption"], data, i, j, k)
                assert not problems, f"{where}: {key}:\n  " + "\n  ".join(problems)
    assert len(seen) == len(data["clipped"]), f"{where}: {len(seen)} pictures for {len(data['clipped'])}"
    assert all(changed.values()), f"{where}: a control was never changed: {changed}"
    assert probed >= len(seen) // 2, f"{where}: the clipped curve was found on only {probed} pictures"

    # the keyboard: the sliders move with the arrow keys, Tab leads from control to control
    for place, control in enumerate((delta, v)):
        control.fill("0")
        control.focus()
        before = tab.evaluate(CANVAS_HASH_JS, root)
        tab.keyboard.press("ArrowRight")
        setting = tab.evaluate(STATE_JS, [root, []])["setting"].split()
        assert setting[place] == "1", f"{where}: ArrowRight shows the setting {setting}"
        assert tab.evaluate(CANVAS_HASH_JS, root) != before, f"{where}: ArrowRight redrew nothing"
    delta.focus()
    tab.keyboard.press("Tab")
    focused = tab.evaluate("root => root.contains(document.activeElement) && "
                           "document.activeElement.className", root)
    assert focused == "pd-eq7-v", f"{where}: Tab from δ leads to {focused!r}, not the v slider"
    print(f"\nbrowser: {where}: {len(seen)} settings checked ({probed} with the curve's colour) "
          f"in {time.perf_counter() - start:.1f} s")
