"""The wind-and-expansion lab: every setting's exact plan precomputed, drawn in the page.

A live notebook re-plans the port with ipywidgets; a rendered page has no kernel. The lab
computes, when the book is built, the exact optimum (:func:`portdock.voyages.exact_plan`)
for every wind setting and expansion depth of :func:`settings`: no wind, or low, medium
and high wind blowing N, E, S or W (13 winds), at depths 0 to
:data:`~portdock.world.expansion.MAX_DEPTH`. It ships the result as *data*, not images:

- the land grid once, the expansion layers once per depth, the wind zones once per wind
  (grids are strings of digits, one per cell, row by row; equal zone grids are kept once);
- per setting, the nominal route from each start as a string of moves (``U D L R``, ``.``
  for a step that stays) and its exact outcome from each start (docking and collision
  probabilities, expected steps), in that wind without the expansion's penalties.

:func:`lab_data` builds that dictionary (JSON-ready), :func:`lab_html` the page element: a
labelled ``<select>`` for the wind level and the direction, a labelled slider for the
depth, a checkbox for the calm route, and a small canvas renderer in inline JavaScript
(no file from the network), with a caption whose numbers come from the data.

Introduced in chapter 9, *Wind and edge expansion in training*.
"""

from __future__ import annotations

import json
import uuid

import numpy as np

from ..world.expansion import MAX_DEPTH
from ..world.model import ACTIONS
from ..world.portmap import PortMap
from .style import LAND, LEVEL_COLOURS, WATER

__all__ = ["WINDS", "DEPTHS", "MOVES", "settings", "setting_key", "encode_grid", "decode_grid",
           "encode_route", "decode_route", "effective_zones", "lab_data", "lab_html"]

#: The lab's winds, ``(level, direction)``: no wind, then each level blowing towards N, E, S, W.
WINDS = (("none", None),) + tuple((level, d) for level in ("low", "medium", "high")
                                  for d in ("N", "E", "S", "W"))
#: The lab's expansion depths.
DEPTHS = tuple(range(MAX_DEPTH + 1))
#: One letter per action of :data:`portdock.world.model.ACTIONS` (up, down, left, right).
MOVES = "UDLR"


def settings(winds=WINDS, depths=DEPTHS) -> list[tuple[str, str | None, int]]:
    """Every ``(level, direction, depth)`` of ``winds`` x ``depths`` (all 65 by default)."""
    return [(level, direction, int(depth)) for level, direction in winds for depth in depths]


def setting_key(level: str, direction: str | None, depth: int) -> str:
    """The data's key of a setting, e.g. ``"medium N 3"`` or ``"none - 0"``."""
    return f"{level} {direction or '-'} {int(depth)}"


def encode_grid(grid) -> str:
    """A grid of small whole numbers (0 to 9) as one string of digits, row by row."""
    grid = np.asarray(grid)
    if grid.ndim != 2 or grid.size == 0:
        raise ValueError(f"a grid must be a non-empty 2-D array, got shape {grid.shape}")
    if grid.min() < 0 or grid.max() > 9 or np.any(grid != np.round(grid)):
        raise ValueError("a grid to encode must hold whole numbers from 0 to 9")
    return "".join(map(str, grid.astype(int).ravel()))


def decode_grid(text: str, shape) -> np.ndarray:
    """The grid of :func:`encode_grid` back, as integers of ``shape``."""
    h, w = shape
    if len(text) != h * w:
        raise ValueError(f"{len(text)} digits cannot fill a {h} x {w} grid")
    return np.frombuffer(text.encode("ascii"), dtype=np.uint8).astype(int).reshape(h, w) - ord("0")


def encode_route(path) -> str:
    """A path of ``(row, col)`` cells as its moves: a letter of :data:`MOVES` per step."""
    letters = {tuple(int(v) for v in step): MOVES[i] for i, step in enumerate(ACTIONS)}
    letters[(0, 0)] = "."
    moves = []
    for (r0, c0), (r1, c1) in zip(path[:-1], path[1:]):
        step = (int(r1) - int(r0), int(c1) - int(c0))
        if step not in letters:
            raise ValueError(f"the path jumps from {(r0, c0)} to {(r1, c1)}: not one move")
        moves.append(letters[step])
    return "".join(moves)


def decode_route(start, moves: str) -> list[tuple[int, int]]:
    """The cells of a route from ``start`` and its moves (:func:`encode_route`)."""
    steps = {MOVES[i]: tuple(int(v) for v in step) for i, step in enumerate(ACTIONS)}
    steps["."] = (0, 0)
    cell, path = (int(start[0]), int(start[1])), [(int(start[0]), int(start[1]))]
    for m in moves:
        if m not in steps:
            raise ValueError(f"unknown move {m!r} in a route; moves are {MOVES} and '.'")
        cell = (cell[0] + steps[m][0], cell[1] + steps[m][1])
        path.append(cell)
    return path


def effective_zones(wind) -> tuple[np.ndarray, list[str], list[str]]:
    """The zones of a :class:`~portdock.world.wind.WindField` that differ in their wind.

    Neighbouring Voronoi zones with the same level and direction blow alike; they are
    merged, so a wind of one level and direction everywhere is one zone. Returns the zone
    index of every cell and each zone's level and direction, in order of first appearance.
    """
    pairs = list(dict.fromkeys(zip(wind.levels, wind.directions)))
    index = np.array([pairs.index(p) for p in zip(wind.levels, wind.directions)])
    return index[wind.zones], [lv for lv, _ in pairs], [d for _, d in pairs]


def lab_data(port_map: PortMap, rewards=None, which=None) -> dict:
    """The lab's data for ``port_map``: one exact plan per setting, JSON-ready.

    ``rewards`` (default: the environment's) define the task each optimum is computed on;
    ``which`` is a list of settings (default :func:`settings`, all 65). Keys: ``shape``,
    ``cell_size``, ``starts``, ``goal``, ``land`` (a grid string), ``levels``,
    ``directions``, ``depths`` (what the controls offer), ``layers`` (per depth: a grid of
    layer indices, ``None`` at depth 0), ``zone_grids`` (distinct zone grids), ``winds``
    (per ``"level direction"``: ``None`` without wind, else the index of its zone grid and
    each zone's level and direction), ``settings`` (per :func:`setting_key`: ``routes``,
    ``moves``, ``dock``, ``collide``, ``steps``, one entry per start).
    """
    from ..voyages import exact_plan
    which = settings() if which is None else [tuple(s) for s in which]
    if not which:
        raise ValueError("the lab needs at least one setting")
    data = {
        "shape": list(port_map.shape), "cell_size": port_map.cell_size,
        "starts": [list(s) for s in port_map.starts], "goal": list(port_map.goal),
        "land": encode_grid(port_map.land),
        "levels": [lv for lv in ("none", "low", "medium", "high") if any(s[0] == lv for s in which)],
        "directions": [d for d in ("N", "E", "S", "W") if any(s[1] == d for s in which)],
        "depths": sorted({int(s[2]) for s in which}),
        "layers": {}, "zone_grids": [], "winds": {}, "settings": {},
        "colours": {"water": WATER, "land": LAND, **LEVEL_COLOURS},
    }
    for level, direction, depth in which:
        # zones of one level and direction blow alike whatever their seed: seed 0 keeps
        # the data the same from build to build
        plan = exact_plan(port_map, level, direction, depth, rewards, wind_seed=0)
        model = plan.env.unwrapped.model
        layers = None if depth == 0 else encode_grid(model.layers)
        if data["layers"].setdefault(str(depth), layers) != layers:
            raise RuntimeError(f"the expansion layers of depth {depth} differ between winds")
        wind_key = f"{level} {direction or '-'}"
        if level == "none":
            data["winds"][wind_key] = None
        else:
            zones, levels, directions = effective_zones(plan.env.unwrapped.wind)
            grid = encode_grid(zones)
            if grid not in data["zone_grids"]:
                data["zone_grids"].append(grid)
            data["winds"][wind_key] = {"grid": data["zone_grids"].index(grid),
                                       "levels": levels, "directions": directions}
        out = plan.outcome
        data["settings"][setting_key(level, direction, depth)] = {
            "routes": [encode_route(p) for p in plan.paths],
            "moves": [len(p) - 1 for p in plan.paths],
            "dock": [round(float(v), 6) for v in out.success],
            "collide": [round(float(v), 6) for v in out.collision],
            "steps": [round(float(v), 3) for v in out.steps],
        }
    return data


def lab_html(data: dict, initial: str = "medium N 3", calm: str | None = "none - 0", note: str = "") -> str:
    """The lab for ``data`` (:func:`lab_data`) as one HTML element with inline JavaScript.

    ``initial`` is the setting shown first (the first of the data's settings when it is not
    among them); ``calm`` the setting whose routes the checkbox draws for comparison
    (``None``: no checkbox). ``note`` is a line of text shown under the caption. The element
    works in a static page and in Jupyter alike; it loads nothing from the network.
    """
    if calm is not None and calm not in data["settings"]:
        raise ValueError(f"the calm setting {calm!r} is not in the lab's data")
    if initial not in data["settings"]:
        initial = next(iter(data["settings"]))
    from html import escape

    uid = "pd-lab-" + uuid.uuid4().hex[:8]
    payload = json.dumps(dict(data, calm=calm, initial=initial), separators=(",", ":")).replace("</", "<\\/")
    levels = "".join(f'<option value="{lv}">{lv}</option>' for lv in data["levels"])
    names = {"N": "north", "E": "east", "S": "south", "W": "west"}
    dirs = "".join(f'<option value="{d}">towards {names[d]} ({d})</option>' for d in data["directions"])
    depths = data["depths"]
    checkbox = ("" if calm is None else
                f'<label><input type="checkbox" class="pd-lab-calm" checked> show the calm route '
                f'(no wind, depth 0), dashed</label>')
    return _TEMPLATE.format(uid=uid, payload=payload, levels=levels, dirs=dirs, lo=depths[0],
                            hi=depths[-1], checkbox=checkbox, note=escape(note),
                            script=_SCRIPT.replace("document.currentScript.parentNode",
                                                   f'document.getElementById("{uid}")'))


_TEMPLATE = """<div class="pd-lab" id="{uid}" style="max-width:100%">
<fieldset class="pd-lab-controls" style="border:none;padding:0;margin:0 0 0.4em 0;display:flex;flex-wrap:wrap;gap:0.4em 1.2em;align-items:center">
<legend style="font-weight:bold;font-size:1em;padding:0">Choose the wind and the expansion depth</legend>
<label>wind level <select class="pd-lab-level">{levels}</select></label>
<label>wind blowing <select class="pd-lab-direction">{dirs}</select></label>
<label>expansion depth <input type="range" class="pd-lab-depth" min="{lo}" max="{hi}" step="1" value="{lo}"> <output class="pd-lab-depth-value"></output></label>
{checkbox}
</fieldset>
<p class="pd-lab-title" style="font-weight:bold;margin:0.2em 0"></p>
<canvas class="pd-lab-canvas" role="img" style="max-width:100%;height:auto;display:block"></canvas>
<p class="pd-lab-legend" style="font-size:0.85em;margin:0.3em 0"></p>
<p class="pd-lab-caption" aria-live="polite" style="margin:0.3em 0"></p>
<p class="pd-lab-note" style="font-size:0.85em;margin:0.3em 0">{note}</p>
<script type="application/json" class="pd-lab-data">{payload}</script>
<script>{script}</script>
</div>"""

#: The renderer: reads the data element of its lab, draws the chosen setting on the canvas.
_SCRIPT = r"""
(function () {
  "use strict";
  var root = document.currentScript.parentNode;
  var D = JSON.parse(root.querySelector(".pd-lab-data").textContent);
  var H = D.shape[0], W = D.shape[1], C = Math.max(4, Math.floor(700 / W));
  var q = function (s) { return root.querySelector(s); };
  var level = q(".pd-lab-level"), dir = q(".pd-lab-direction"), depth = q(".pd-lab-depth");
  var depthOut = q(".pd-lab-depth-value"), calm = q(".pd-lab-calm"), canvas = q(".pd-lab-canvas");
  var ctx = canvas.getContext("2d");
  var first = D.initial.split(" ");
  level.value = first[0];
  if (first[1] !== "-") dir.value = first[1];
  depth.value = first[2];
  canvas.width = W * C; canvas.height = H * C;
  var NAMES = {N: "north", E: "east", S: "south", W: "west"};
  var STEP = {U: [-1, 0], D: [1, 0], L: [0, -1], R: [0, 1], ".": [0, 0]};
  var DRIFT = {N: [-1, 0], E: [0, 1], S: [1, 0], W: [0, -1]};
  var STRENGTH = {low: 1 / 3, medium: 2 / 3, high: 1};
  var land = D.land;
  var at = function (grid, r, c) { return grid.charCodeAt(r * W + c) - 48; };
  function setting() {
    var lv = level.value;
    return {level: lv, direction: lv === "none" ? null : dir.value, depth: +depth.value};
  }
  function key(s) { return s.level + " " + (s.direction || "-") + " " + s.depth; }
  function windText(s) {
    return s.level === "none" ? "no wind" : s.level + " wind blowing towards " + NAMES[s.direction];
  }
  function route(start, moves) {
    var cell = [start[0], start[1]], cells = [cell];
    for (var i = 0; i < moves.length; i++) {
      var d = STEP[moves[i]];
      cell = [cell[0] + d[0], cell[1] + d[1]];
      cells.push(cell);
    }
    return cells;
  }
  function line(cells, colour, width, dash) {
    ctx.save();
    ctx.setLineDash(dash || []);
    ctx.lineJoin = "round"; ctx.lineCap = "round";
    ctx.strokeStyle = colour; ctx.lineWidth = width;
    ctx.beginPath();
    cells.forEach(function (p, i) {
      var x = (p[1] + 0.5) * C, y = (p[0] + 0.5) * C;
      if (i === 0) ctx.moveTo(x, y); else ctx.lineTo(x, y);
    });
    ctx.stroke();
    ctx.restore();
  }
  function arrow(x, y, dx, dy, len) {
    var x1 = x + dx * len, y1 = y + dy * len, h = Math.max(3, len * 0.35);
    var tx = x1 - dx * len * 0.5, ty = y1 - dy * len * 0.5;  // centred on (x, y)
    ctx.beginPath(); ctx.moveTo(x - dx * len * 0.5, y - dy * len * 0.5); ctx.lineTo(tx, ty);
    ctx.stroke();
    ctx.beginPath(); ctx.moveTo(tx, ty);
    ctx.lineTo(tx - dx * h - dy * h * 0.6, ty - dy * h + dx * h * 0.6);
    ctx.lineTo(tx - dx * h + dy * h * 0.6, ty - dy * h - dx * h * 0.6);
    ctx.closePath(); ctx.fill();
  }
  function draw() {
    var s = setting(), k = key(s), P = D.settings[k];
    dir.disabled = s.level === "none";
    depthOut.textContent = String(s.depth);
    depth.setAttribute("aria-valuetext", "depth " + s.depth);
    var r, c, title = windText(s) + ", expansion depth " + s.depth;
    q(".pd-lab-title").textContent = title;
    for (r = 0; r < H; r++) for (c = 0; c < W; c++) {
      ctx.fillStyle = at(land, r, c) ? D.colours.land : D.colours.water;
      ctx.fillRect(c * C, r * C, C, C);
    }
    var layers = D.layers[String(s.depth)];
    if (layers) {
      for (r = 0; r < H; r++) for (c = 0; c < W; c++) {
        var k2 = at(layers, r, c);
        if (k2 > 0) {  // red, stronger towards the land (as the book's maps draw it)
          var shade = (s.depth - k2 + 1) / s.depth;
          ctx.fillStyle = "rgba(230,51,38," + (0.15 + 0.55 * shade).toFixed(3) + ")";
          ctx.fillRect(c * C, r * C, C, C);
        }
      }
    }
    var wind = D.winds[s.level + " " + (s.direction || "-")];
    if (wind) {
      var zones = D.zone_grids[wind.grid];
      ctx.fillStyle = ctx.strokeStyle = "rgba(255,255,255,0.8)";
      ctx.lineWidth = 1;
      for (r = 0; r < H; r++) for (c = 0; c < W; c++) {  // dotted zone boundaries
        var z = at(zones, r, c);
        if (c + 1 < W && at(zones, r, c + 1) !== z) ctx.fillRect((c + 1) * C - 1, r * C + C / 2 - 1, 2, 2);
        if (r + 1 < H && at(zones, r + 1, c) !== z) ctx.fillRect(c * C + C / 2 - 1, (r + 1) * C - 1, 2, 2);
      }
      ctx.lineWidth = 2;
      for (r = 2; r < H; r += 5) for (c = 2; c < W; c += 5) {
        if (at(land, r, c)) continue;
        var zi = at(zones, r, c), d = DRIFT[wind.directions[zi]];
        arrow((c + 0.5) * C, (r + 0.5) * C, d[1], d[0], 3 * C * STRENGTH[wind.levels[zi]]);
      }
    }
    if (calm && calm.checked && D.calm) {
      D.settings[D.calm].routes.forEach(function (m, i) {
        line(route(D.starts[i], m), "#ffd43b", 3, [6, 5]);
      });
    }
    P.routes.forEach(function (m, i) {
      var cells = route(D.starts[i], m);
      line(cells, "#000000", 5.5);
      line(cells, "#51cf66", 3);
    });
    ctx.lineWidth = 1.5; ctx.strokeStyle = "#000";
    D.starts.forEach(function (p, i) {  // starts: white triangles, labelled S1, S2
      var x = (p[1] + 0.5) * C, y = (p[0] + 0.5) * C;
      ctx.fillStyle = "#fff";
      ctx.beginPath(); ctx.moveTo(x, y - 7); ctx.lineTo(x + 6, y + 5); ctx.lineTo(x - 6, y + 5);
      ctx.closePath(); ctx.fill(); ctx.stroke();
      ctx.font = "bold 13px sans-serif";
      ctx.textAlign = p[1] > W / 2 ? "right" : "left";
      ctx.lineWidth = 3; ctx.strokeText("S" + (i + 1), x + (p[1] > W / 2 ? -9 : 9), y - 6);
      ctx.fillText("S" + (i + 1), x + (p[1] > W / 2 ? -9 : 9), y - 6);
      ctx.lineWidth = 1.5;
    });
    var gx = (D.goal[1] + 0.5) * C, gy = (D.goal[0] + 0.5) * C;  // the berth: a green star
    ctx.fillStyle = "#40c057";
    ctx.beginPath();
    for (var i = 0; i < 10; i++) {
      var rad = i % 2 ? 3.5 : 9, a = -Math.PI / 2 + i * Math.PI / 5;
      ctx.lineTo(gx + rad * Math.cos(a), gy + rad * Math.sin(a));
    }
    ctx.closePath(); ctx.fill(); ctx.stroke();
    var legend = "Chart: water blue, land sand; white triangles: the starts S1 and S2; green star: the berth; "
      + "green line: the exact optimal route";
    if (calm && calm.checked && D.calm) legend += "; dashed yellow: the calm route";
    if (layers) legend += "; red: the " + s.depth + " expansion layer" + (s.depth > 1 ? "s" : "")
      + " (darker nearer the land)";
    if (wind) legend += "; white arrows: where the wind pushes (longer = stronger)"
      + (wind.levels.length > 1 ? ", dotted: wind-zone edges" : ", the same over the whole port");
    q(".pd-lab-legend").textContent = legend + ".";
    var parts = P.routes.map(function (m, i) {
      var metres = D.cell_size ? " (" + Math.round(P.moves[i] * D.cell_size) + " m)" : "";
      return "from S" + (i + 1) + ": route of " + P.moves[i] + " moves" + metres + ", P(dock) "
        + P.dock[i].toFixed(3) + ", P(collide) " + P.collide[i].toFixed(3) + ", "
        + P.steps[i].toFixed(1) + " steps expected";
    });
    var text = title + ". Exact optimum, sailing in this wind (without the expansion's "
      + "penalties): " + parts.join("; ") + ".";
    q(".pd-lab-caption").textContent = text;
    canvas.setAttribute("aria-label", "Chart of the port, " + text);
    root.setAttribute("data-setting", k);
  }
  [level, dir, depth, calm].forEach(function (el) {
    if (!el) return;
    el.addEventListener("input", draw);
    el.addEventListener("change", draw);
  });
  draw();
})();
"""
