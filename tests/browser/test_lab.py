"""The precomputed controls of the rendered book (``portdock.plotting.lab``, chapter 9) in
headless Chromium, online and offline: every setting the data holds can be chosen with the
labelled controls; changing any control redraws the chart (a hash of the canvas's pixels
changes, and every setting has its own picture); the caption names the chosen setting and
its numbers are the data's; the route is drawn where the data puts it; the keyboard works."""

from __future__ import annotations

import re
import time

import pytest

#: A hash of the canvas's pixels (FNV-1a over the RGBA bytes) with its size.
CANVAS_HASH_JS = r"""
root => {
  const canvas = root.querySelector("canvas.pd-lab-canvas");
  const bytes = canvas.getContext("2d").getImageData(0, 0, canvas.width, canvas.height).data;
  let h = 2166136261;
  for (let i = 0; i < bytes.length; i++) { h ^= bytes[i]; h = Math.imul(h, 16777619); }
  return `${(h >>> 0).toString(16)} ${canvas.width}x${canvas.height}`;
}
"""

#: What the lab shows now: its setting, caption, title, the direction control's state, the
#: colour of the canvas at the centre of a cell and at the top left corner of some others.
STATE_JS = r"""
([root, cell, probes]) => {
  const canvas = root.querySelector("canvas.pd-lab-canvas");
  const data = JSON.parse(root.querySelector(".pd-lab-data").textContent);
  const size = canvas.width / data.shape[1];
  const px = canvas.getContext("2d").getImageData(Math.floor((cell[1] + 0.5) * size),
                                                  Math.floor((cell[0] + 0.5) * size), 1, 1).data;
  const corner = ([r, c]) => [...canvas.getContext("2d").getImageData(
    Math.floor(c * size) + 1, Math.floor(r * size) + 1, 1, 1).data].slice(0, 3);
  return {setting: root.getAttribute("data-setting"), corners: probes.map(corner),
          title: root.querySelector(".pd-lab-title").textContent,
          caption: root.querySelector(".pd-lab-caption").textContent,
          directionDisabled: root.querySelector(".pd-lab-direction").disabled,
          pixel: [px[0], px[1], px[2]]};
}
"""

#: Every control of the lab with the text of the label around it.
LABELS_JS = r"""
root => [...root.querySelectorAll("select, input")].map(el => {
  const label = el.closest("label");
  return [el.className, el.tagName.toLowerCase(), label ? label.textContent.trim() : ""];
})
"""

NAMES = {"N": "north", "E": "east", "S": "south", "W": "west"}
MOVES = {"U": (-1, 0), "D": (1, 0), "L": (0, -1), "R": (0, 1), ".": (0, 0)}
ROUTE_GREEN = (0x51, 0xCF, 0x66)
WATER_RED = 0x2B  # the red of the water colour, portdock.plotting.style.WATER


def _cells(start, moves):
    cells = [tuple(start)]
    for m in moves:
        cells.append((cells[-1][0] + MOVES[m][0], cells[-1][1] + MOVES[m][1]))
    return cells


def _key(level, direction, depth):
    return f"{level} {direction or '-'} {depth}"


def _title(level, direction, depth):
    wind = "no wind" if level == "none" else f"{level} wind blowing towards {NAMES[direction]}"
    return f"{wind}, expansion depth {depth}"


_PART = re.compile(r"from S(\d+): route of (\d+) moves(?: \((\d+) m\))?, P\(dock\) ([\d.]+), "
                   r"P\(collide\) ([\d.]+), ([\d.]+) steps expected")


def _caption_problems(caption: str, entry: dict, data: dict, title: str) -> list[str]:
    """What in ``caption`` disagrees with the setting's ``entry`` in the data."""
    problems = []
    if not caption.startswith(title + "."):
        problems.append(f"the caption does not start with the setting {title!r}: {caption[:80]!r}")
    parts = _PART.findall(caption)
    if [int(p[0]) for p in parts] != list(range(1, len(entry["routes"]) + 1)):
        return problems + [f"the caption does not give every start's numbers: {caption!r}"]
    for i, (_, moves, metres, dock, collide, steps) in enumerate(parts):
        want = entry["moves"][i]
        if int(moves) != want:
            problems.append(f"S{i + 1}: {moves} moves shown, the data has {want}")
        if data["cell_size"] and int(metres) != round(want * data["cell_size"]):
            problems.append(f"S{i + 1}: {metres} m shown for {want} moves of {data['cell_size']} m")
        for name, shown, value in (("P(dock)", dock, entry["dock"][i]),
                                   ("P(collide)", collide, entry["collide"][i]),
                                   ("steps", steps, entry["steps"][i])):
            decimals = len(shown.split(".")[1]) if "." in shown else 0
            if abs(float(shown) - value) > 0.5 * 10 ** -decimals + 1e-9:
                problems.append(f"S{i + 1}: {name} {shown} shown, the data has {value}")
    return problems


def _open(browser, server, mode, page_path):
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    if mode == "offline":
        origin = server.rstrip("/")
        context.route("**/*", lambda r, q: r.continue_() if q.url.startswith(origin)
                      or q.url.startswith(("data:", "blob:", "about:"))
                      else r.abort("internetdisconnected"))
    tab = context.new_page()
    errors = []
    tab.on("pageerror", lambda exc: errors.append(str(exc)))
    tab.goto(server + page_path, wait_until="load")
    return context, tab, errors


def _layer_probes(data) -> list[tuple[int, tuple[int, int]]]:
    """One water cell per layer of the deepest expansion, ``(layer, cell)``, away from the
    starts, the berth and the rows and columns of the wind arrows (every fifth from the
    third), so that the corner of the cell shows the water or the layer's red alone."""
    h, w = data["shape"]
    deepest = data["layers"][str(max(data["depths"]))]
    if deepest is None:
        return []
    marks = [tuple(p) for p in data["starts"]] + [tuple(data["goal"])]
    probes = {}
    for r in range(h):
        for c in range(w):
            layer = int(deepest[r * w + c])
            if (layer and layer not in probes and r % 5 in (0, 4) and c % 5 in (0, 4)
                    and all(max(abs(r - a), abs(c - b)) > 2 for a, b in marks)):
                probes[layer] = (r, c)
    return sorted(probes.items())


def _lab_pages(visits):
    return [p for p, r in visits.items() if r.load_error is None and r.facts.get("labs")]


def test_the_book_has_its_lab(visits, mode):
    """Chapter 9's wind-and-expansion controls are on a page (when chapter 9 is built)."""
    chapter9 = [p for p in visits if "09_wind_and_expansion" in p]
    if not chapter9:
        pytest.skip("this build has no chapter 9")
    assert _lab_pages(visits), f"({mode}): {chapter9[0]} has no precomputed controls (.pd-lab)"


def test_every_setting_of_the_lab_is_drawn_and_captioned(browser, server, visits, mode):
    """Walk every setting in the data by changing one control at a time: each change
    redraws the canvas, every setting has its own picture, the caption is the data's, the
    route's cells are drawn in the route's colour; the calm-route checkbox and the keyboard
    change the picture too."""
    pages = _lab_pages(visits)
    if not pages:
        pytest.skip("no page of this build has a lab")
    for page_path in pages:
        context, tab, errors = _open(browser, server, mode, page_path)
        try:
            for index in range(tab.locator(".pd-lab").count()):
                _check_lab(tab, tab.locator(".pd-lab").nth(index), f"{page_path} lab {index + 1} ({mode})")
            assert not errors, f"{page_path} ({mode}): script errors: {errors}"
        finally:
            context.close()


def _check_lab(tab, lab, where):
    start = time.perf_counter()
    root = lab.element_handle()
    data = tab.evaluate("root => JSON.parse(root.querySelector('.pd-lab-data').textContent)", root)
    labels = {cls.split()[0]: text for cls, _, text in tab.evaluate(LABELS_JS, root)}
    for control, text in (("pd-lab-level", "wind level"), ("pd-lab-direction", "wind blowing"),
                          ("pd-lab-depth", "expansion depth")):
        assert labels.get(control, "").startswith(text), (
            f"{where}: the control {control} has the label {labels.get(control)!r}, not {text!r}")
    level, direction, depth = lab.locator(".pd-lab-level"), lab.locator(".pd-lab-direction"), \
        lab.locator(".pd-lab-depth")
    offered = {"level": level.locator("option").evaluate_all("o => o.map(x => x.value)"),
               "direction": direction.locator("option").evaluate_all("o => o.map(x => x.value)"),
               "depth": [int(depth.get_attribute("min")), int(depth.get_attribute("max"))]}
    assert offered["level"] == data["levels"] and offered["direction"] == data["directions"], (
        f"{where}: the controls offer {offered}, the data {data['levels']}, {data['directions']}")
    assert offered["depth"] == [data["depths"][0], data["depths"][-1]], f"{where}: depths {offered}"

    seen: dict[str, str] = {}
    probes = _layer_probes(data)
    assert len(probes) == max(data["depths"]), f"{where}: no water cell to look at in every layer"
    settings = [(lv, d, k) for lv in data["levels"]
                for d in ([None] if lv == "none" else data["directions"]) for k in data["depths"]]
    missing = [_key(*s) for s in settings if _key(*s) not in data["settings"]]
    assert not missing, f"{where}: the controls offer settings the data lacks: {missing[:5]}"
    assert len(settings) == len(data["settings"]), (
        f"{where}: {len(data['settings']) - len(settings)} setting(s) of the data cannot be chosen")
    def change(control, name, value):
        """Set one control; when its value changes, the picture must change with it."""
        if control.input_value() == str(value):
            return
        before = tab.evaluate(CANVAS_HASH_JS, root)
        was = tab.evaluate("root => root.getAttribute('data-setting')", root)
        if name == "depth":
            control.fill(str(value))
        else:
            control.select_option(str(value))
        assert tab.evaluate(CANVAS_HASH_JS, root) != before, (
            f"{where}: changing the {name} from {was} to {value} left the picture as it was")
        changed[name] += 1

    changed = {"level": 0, "direction": 0, "depth": 0}
    for setting in settings:
        lv, d, k = setting
        change(level, "level", lv)
        if d is not None:
            change(direction, "direction", d)
        change(depth, "depth", k)
        picture = tab.evaluate(CANVAS_HASH_JS, root)
        key, entry = _key(*setting), data["settings"][_key(*setting)]
        route = _cells(data["starts"][0], entry["routes"][0])
        state = tab.evaluate(STATE_JS, [root, list(route[len(route) // 2]),
                                        [list(cell) for _, cell in probes]])
        for (layer, cell), (red, _, _) in zip(probes, state["corners"]):
            if (red - WATER_RED > 25) != (layer <= k):
                raise AssertionError(
                    f"{where}: {key}: cell {cell} of expansion layer {layer} is drawn "
                    f"{'red' if red - WATER_RED > 25 else 'as water'} at depth {k}")
        assert state["setting"] == key, f"{where}: chose {key}, the lab shows {state['setting']}"
        assert state["directionDisabled"] == (lv == "none"), (
            f"{where}: {key}: the direction control is "
            f"{'disabled' if state['directionDisabled'] else 'enabled'}")
        assert picture not in seen, (
            f"{where}: {key} draws the same picture as {seen.get(picture)}")
        seen[picture] = key
        assert state["title"] == _title(*setting), f"{where}: {key} is titled {state['title']!r}"
        problems = _caption_problems(state["caption"], entry, data, _title(*setting))
        assert not problems, f"{where}: {key}:\n  " + "\n  ".join(problems)
        assert all(abs(a - b) <= 8 for a, b in zip(state["pixel"], ROUTE_GREEN)), (
            f"{where}: {key}: the middle of S1's route {route[len(route) // 2]} is drawn "
            f"{state['pixel']}, not the route's green")
    assert len(seen) == len(data["settings"]), f"{where}: {len(seen)} pictures for {len(data['settings'])}"
    assert all(changed.values()), f"{where}: a control was never changed: {changed}"

    calm = lab.locator(".pd-lab-calm")
    if calm.count():
        before = tab.evaluate(CANVAS_HASH_JS, root)
        calm.click()
        assert tab.evaluate(CANVAS_HASH_JS, root) != before, f"{where}: the calm-route box changed nothing"
        calm.click()
        assert tab.evaluate(CANVAS_HASH_JS, root) == before, (
            f"{where}: ticking the calm-route box twice did not bring the picture back")

    # the keyboard: the depth slider moves with the arrow keys, Tab leads from control to control
    depth.fill(str(data["depths"][0]))
    depth.focus()
    before = tab.evaluate(CANVAS_HASH_JS, root)
    tab.keyboard.press("ArrowRight")
    state = tab.evaluate(STATE_JS, [root, [0, 0], []])
    assert state["setting"].endswith(f" {data['depths'][1]}"), (
        f"{where}: ArrowRight on the depth slider shows {state['setting']}")
    assert tab.evaluate(CANVAS_HASH_JS, root) != before, f"{where}: ArrowRight redrew nothing"
    level.focus()
    tab.keyboard.press("Tab")
    focused = tab.evaluate("root => root.contains(document.activeElement) && "
                           "document.activeElement.className", root)
    assert focused in ("pd-lab-direction", "pd-lab-depth"), (
        f"{where}: Tab from the wind level leads to {focused!r}, not the next control")
    print(f"\nbrowser: {where}: {len(seen)} settings checked in {time.perf_counter() - start:.1f} s")
