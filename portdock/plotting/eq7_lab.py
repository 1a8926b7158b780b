"""The eq. (7) explorer: the paper's dynamic ε over a grid of δ, v and ε_min, drawn in the page.

A live notebook redraws eq. (7) from ipywidgets sliders; a rendered page has no kernel.
The explorer computes, when the book is built, eq. (7) with the package's own
:class:`~portdock.learn.schedules.PaperEpsilon` for every offset δ of :data:`DELTAS` and
every scale v of :data:`VS` (the raw curve, :meth:`PaperEpsilon.raw`) and, for each
ε_min of :data:`EPS_MINS` too, the clipped curve a learner would use
(:meth:`PaperEpsilon.__call__`), at the steps ``t = 0, 3, ..., 300`` (:data:`T_STEP`,
:data:`T_MAX`; with ``scale = 1``, ``t`` is the step). It ships them as *data*: each
curve a string of fixed-width base-36 numbers in thousandths (:func:`encode_curve`),
together with the numbers a caption gives:

- per δ and v: ``raw(0)``, the largest value of eq. (7) for ``t >= 0`` and the ``t`` where
  it is (``36 - δ``, or 0 once ``δ >= 36``), and the whole steps at which eq. (7) exceeds 1;
- per δ, v and ε_min: the first whole step after the peak at which the clipped ε is down
  to ε_min (the last column of the chapter's table), ``None`` if not within
  :data:`HORIZON` steps.

:func:`eq7_data` builds that dictionary (JSON-ready, some 100 kB), :func:`eq7_html` the page
element: a labelled slider for δ and one for v, a labelled ``<select>`` for ε_min, a small
canvas renderer in inline JavaScript (no file from the network) and a caption whose
numbers come from the data.

Introduced in chapter 6, *The dynamic ε*.
"""

from __future__ import annotations

import json
import math
import uuid
from html import escape

import numpy as np

from ..learn.schedules import PaperEpsilon

__all__ = ["DELTAS", "VS", "EPS_MINS", "T_MAX", "T_STEP", "HORIZON", "QUANTUM", "WIDTHS",
           "encode_curve", "decode_curve", "curve_numbers", "eq7_data", "eq7_html", "setting_key"]

#: The offsets δ the explorer offers (the chapter's figures use 0, 12, 24 and 36).
DELTAS = (0, 6, 12, 18, 24, 30, 36, 48, 72, 100)
#: The scales v it offers, from 10 to 1000; 36³e⁻⁶ (:attr:`PaperEpsilon.PEAK_HEIGHT`) is
#: the one whose peak is exactly 1.
VS = (10.0, 25.0, 50.0, PaperEpsilon.PEAK_HEIGHT, 200.0, 400.0, 1000.0)
#: The lower clips ε_min it offers (0.05 is the book's ``epsilon_end``, 0.01 the default).
EPS_MINS = (0.01, 0.05, 0.1, 0.2)
#: The drawn range of ``t``, from 0, and the spacing of the curves' points.
T_MAX, T_STEP = 300, 3
#: How many whole steps the caption's numbers look at (the chapter's table looks as far).
HORIZON = 10_000
#: A curve's unit: values are stored as whole thousandths.
QUANTUM = 0.001
#: Base-36 digits per value: raw curves (up to 46.655) and clipped ones (up to 1.295).
WIDTHS = {"raw": 3, "clipped": 2}


def _index(values, value, name: str) -> int:
    """Where ``value`` is in ``values`` (to rounding); a value off the grid is refused."""
    for i, x in enumerate(values):
        if math.isclose(x, value, rel_tol=1e-9, abs_tol=1e-12):
            return i
    raise ValueError(f"{name} = {value:g} is not on the explorer's grid {[f'{x:g}' for x in values]}")


def setting_key(data: dict, delta: float, v: float, eps_min: float | None = None) -> str:
    """The key in ``data`` (:func:`eq7_data`) of a setting: the indices of ``delta`` and ``v``
    in its ``deltas`` and ``vs`` (and of ``eps_min`` in its ``eps_mins``), e.g. ``"0 3"``
    (a raw curve) or ``"0 3 1"`` (a clipped one); a value off the grid is refused."""
    parts = [_index(data["deltas"], delta, "δ"), _index(data["vs"], v, "v")]
    if eps_min is not None:
        parts.append(_index(data["eps_mins"], eps_min, "ε_min"))
    return " ".join(map(str, parts))


def encode_curve(values, width: int) -> str:
    """Non-negative ``values`` as whole thousandths, each ``width`` base-36 digits, in one string."""
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 1 or values.size == 0 or not np.all(np.isfinite(values)):
        raise ValueError("a curve must be a non-empty 1-D array of finite values")
    units = np.rint(values / QUANTUM).astype(np.int64)
    if units.min() < 0 or units.max() >= 36**width:
        raise ValueError(f"a curve to encode in {width} base-36 digits must lie in "
                         f"[0, {(36**width - 1) * QUANTUM:g}], got [{values.min():g}, {values.max():g}]")
    return "".join(np.base_repr(int(u), 36).lower().rjust(width, "0") for u in units)


def decode_curve(text: str, width: int) -> np.ndarray:
    """The values of :func:`encode_curve` back (to the nearest thousandth)."""
    if len(text) % width:
        raise ValueError(f"{len(text)} characters are not a whole number of {width}-digit values")
    return np.array([int(text[i:i + width], 36) for i in range(0, len(text), width)]) * QUANTUM


def curve_numbers(schedule: PaperEpsilon, horizon: int = HORIZON) -> dict:
    """What the explorer's caption says about ``schedule`` (``scale = 1``), over the whole
    steps ``0 .. horizon``: ``raw0``, ``peak`` (the largest raw value at ``t >= 0``),
    ``peak_t`` (where), ``above`` (first and last step at which eq. (7) exceeds 1, or
    ``None``) and ``floor_t`` (the first step from the peak on at which the clipped ε is at
    ε_min, or ``None``)."""
    steps = np.arange(horizon + 1)
    peak_t = max(schedule.peak_step, 0.0)
    raw = schedule.raw(steps)
    over = np.flatnonzero(raw > 1.0 + 1e-9)
    floor = np.flatnonzero((schedule(steps) <= schedule.eps_min) & (steps >= schedule.peak_step))
    return {"raw0": float(schedule.raw(0)), "peak": float(schedule.raw(peak_t)), "peak_t": float(peak_t),
            "above": None if over.size == 0 else [int(over[0]), int(over[-1])],
            "floor_t": None if floor.size == 0 else int(floor[0])}


def eq7_data(deltas=DELTAS, vs=VS, eps_mins=EPS_MINS, t_max: int = T_MAX, t_step: int = T_STEP) -> dict:
    """The explorer's data: eq. (7) by :class:`PaperEpsilon` on the grid, JSON-ready.

    Keys: ``deltas``, ``vs``, ``eps_mins`` (what the controls offer), ``t_max``,
    ``t_step``, ``horizon`` (of :func:`curve_numbers`), ``quantum``, ``widths``, ``peak_height``; ``raw`` (per
    :func:`setting_key` of δ and v: the raw curve's string and its :func:`curve_numbers`
    ``raw0``, ``peak``, ``peak_t``, ``above``) and ``clipped`` (per key of δ, v and ε_min:
    the clipped curve's string and its ``floor_t``).
    """
    if not (deltas and vs and eps_mins):
        raise ValueError("the explorer needs at least one δ, one v and one ε_min")
    if t_max <= 0 or t_step <= 0 or t_max % t_step:
        raise ValueError(f"t_max ({t_max}) must be a positive multiple of t_step ({t_step})")
    t = np.arange(0, t_max + t_step, t_step, dtype=np.float64)
    data = {"deltas": [float(d) for d in deltas], "vs": [float(v) for v in vs],
            "eps_mins": [float(e) for e in eps_mins], "t_max": t_max, "t_step": t_step,
            "horizon": HORIZON, "quantum": QUANTUM, "widths": dict(WIDTHS), "peak_height": PaperEpsilon.PEAK_HEIGHT,
            "raw": {}, "clipped": {}}
    for i, delta in enumerate(deltas):
        for j, v in enumerate(vs):
            numbers = curve_numbers(PaperEpsilon(delta, v, eps_min=0.0))
            data["raw"][f"{i} {j}"] = {  # the keys of setting_key
                "curve": encode_curve(PaperEpsilon(delta, v).raw(t), WIDTHS["raw"]),
                **{k: numbers[k] for k in ("raw0", "peak", "peak_t", "above")}}
            for k, eps_min in enumerate(eps_mins):
                schedule = PaperEpsilon(delta, v, eps_min=eps_min)
                data["clipped"][f"{i} {j} {k}"] = {
                    "curve": encode_curve(schedule(t), WIDTHS["clipped"]),
                    "floor_t": curve_numbers(schedule)["floor_t"]}
    return data


def eq7_html(data: dict, initial: tuple[float, float, float] = (0, PaperEpsilon.PEAK_HEIGHT, 0.05),
             note: str = "") -> str:
    """The explorer for ``data`` (:func:`eq7_data`) as one HTML element with inline JavaScript.

    ``initial`` is the ``(δ, v, ε_min)`` shown first (the first of each list where a value is
    not in the data); ``note`` a line of text under the caption. The element works in a static
    page and in Jupyter alike; it loads nothing from the network.
    """
    def nearest(values, value):
        try:
            return _index(values, value, "")
        except ValueError:
            return 0

    first = [nearest(data[k], x) for k, x in zip(("deltas", "vs", "eps_mins"), initial)]
    uid = "pd-eq7-" + uuid.uuid4().hex[:8]
    payload = json.dumps(dict(data, initial=first), separators=(",", ":")).replace("</", "<\\/")
    eps = "".join(f'<option value="{k}">{e:g}</option>' for k, e in enumerate(data["eps_mins"]))
    return _TEMPLATE.format(uid=uid, payload=payload, nd=len(data["deltas"]) - 1, nv=len(data["vs"]) - 1,
                            d0=first[0], v0=first[1], eps=eps, note=escape(note),
                            script=_SCRIPT.replace("document.currentScript.parentNode",
                                                   f'document.getElementById("{uid}")'))


_TEMPLATE = """<div class="pd-eq7" id="{uid}" style="max-width:100%">
<fieldset class="pd-eq7-controls" style="border:none;padding:0;margin:0 0 0.4em 0;display:flex;flex-wrap:wrap;gap:0.4em 1.2em;align-items:center">
<legend style="font-weight:bold;font-size:1em;padding:0">Choose δ, v and ε_min of eq. (7)</legend>
<label>offset δ <input type="range" class="pd-eq7-delta" min="0" max="{nd}" step="1" value="{d0}"> <output class="pd-eq7-delta-value"></output></label>
<label>scale v <input type="range" class="pd-eq7-v" min="0" max="{nv}" step="1" value="{v0}"> <output class="pd-eq7-v-value"></output></label>
<label>lower clip ε_min <select class="pd-eq7-eps">{eps}</select></label>
</fieldset>
<p class="pd-eq7-title" style="font-weight:bold;margin:0.2em 0"></p>
<canvas class="pd-eq7-canvas" role="img" style="max-width:100%;height:auto;display:block"></canvas>
<p class="pd-eq7-legend" style="font-size:0.85em;margin:0.3em 0"></p>
<p class="pd-eq7-caption" aria-live="polite" style="margin:0.3em 0"></p>
<p class="pd-eq7-note" style="font-size:0.85em;margin:0.3em 0">{note}</p>
<script type="application/json" class="pd-eq7-data">{payload}</script>
<script>{script}</script>
</div>"""

#: The renderer: reads the data element of its explorer, draws the chosen curves on the canvas.
_SCRIPT = r"""
(function () {
  "use strict";
  var root = document.currentScript.parentNode;
  var D = JSON.parse(root.querySelector(".pd-eq7-data").textContent);
  var q = function (s) { return root.querySelector(s); };
  var delta = q(".pd-eq7-delta"), v = q(".pd-eq7-v"), eps = q(".pd-eq7-eps");
  var canvas = q(".pd-eq7-canvas"), ctx = canvas.getContext("2d");
  var WIDTH = 700, HEIGHT = 320, LEFT = 56, RIGHT = 20, TOP = 12, BOTTOM = 40;
  var PW = WIDTH - LEFT - RIGHT, PH = HEIGHT - TOP - BOTTOM;
  var RAW = "#555555", CLIPPED = "#1f77b4", ONE = "#dc143c", FLOOR = "#808080";
  canvas.width = WIDTH; canvas.height = HEIGHT;
  delta.value = D.initial[0]; v.value = D.initial[1]; eps.value = String(D.initial[2]);
  var g = function (x) { return Number(x).toPrecision(6).replace(/\.?0+$/, ""); };  // like %g
  var vText = function (x) { return x.toFixed(1); };
  function curve(text, width) {
    var out = [];
    for (var i = 0; i < text.length; i += width) out.push(parseInt(text.substr(i, width), 36) * D.quantum);
    return out;
  }
  function line(values, ymax, colour, width, dash) {
    ctx.save();
    ctx.beginPath(); ctx.rect(LEFT, TOP, PW, PH); ctx.clip();
    ctx.setLineDash(dash || []); ctx.strokeStyle = colour; ctx.lineWidth = width;
    ctx.lineJoin = "round";
    ctx.beginPath();
    values.forEach(function (y, i) {
      var px = LEFT + (i * D.t_step) / D.t_max * PW, py = TOP + PH - Math.min(y, ymax * 1.1) / ymax * PH;
      if (i === 0) ctx.moveTo(px, py); else ctx.lineTo(px, py);
    });
    ctx.stroke();
    ctx.restore();
  }
  function draw() {
    var i = +delta.value, j = +v.value, k = +eps.value;
    var d = D.deltas[i], vv = D.vs[j], e = D.eps_mins[k];
    var R = D.raw[i + " " + j], Cl = D.clipped[i + " " + j + " " + k];
    var raw = curve(R.curve, D.widths.raw), clipped = curve(Cl.curve, D.widths.clipped);
    q(".pd-eq7-delta-value").textContent = g(d);
    q(".pd-eq7-v-value").textContent = vText(vv);
    delta.setAttribute("aria-valuetext", "δ = " + g(d));
    v.setAttribute("aria-valuetext", "v = " + vText(vv));
    var ymax = Math.max(1.1, Math.min(R.peak * 1.05, 5));
    ctx.fillStyle = "#ffffff"; ctx.fillRect(0, 0, WIDTH, HEIGHT);
    var y1 = TOP + PH - 1 / ymax * PH;  // above 1: not a probability
    ctx.fillStyle = "rgba(220,20,60,0.07)"; ctx.fillRect(LEFT, TOP, PW, y1 - TOP);
    ctx.strokeStyle = "#000"; ctx.lineWidth = 1; ctx.strokeRect(LEFT + 0.5, TOP + 0.5, PW, PH);
    ctx.fillStyle = "#000"; ctx.font = "14px sans-serif";  // 10.5 pt at full size
    ctx.textAlign = "center"; ctx.textBaseline = "top";
    for (var t = 0; t <= D.t_max; t += 50) {
      var x = LEFT + t / D.t_max * PW;
      ctx.fillRect(x, TOP + PH, 1, 4); ctx.fillText(String(t), x, TOP + PH + 6);
    }
    ctx.font = "italic 16px serif"; ctx.fillText("t", LEFT + PW / 2, TOP + PH + 22);
    ctx.font = "14px sans-serif";
    var tick = ymax > 2.5 ? 1 : 0.25;
    ctx.textAlign = "right"; ctx.textBaseline = "middle";
    for (var y = 0; y <= ymax + 1e-9; y += tick) {
      var py = TOP + PH - y / ymax * PH;
      ctx.fillRect(LEFT - 4, py, 4, 1); ctx.fillText(g(y), LEFT - 6, py);
    }
    ctx.textAlign = "center"; ctx.font = "italic 16px serif"; ctx.fillText("ε", 10, TOP + PH / 2);
    [[1, ONE, 1, []], [e, FLOOR, 1, [2, 3]]].forEach(function (h) {  // ε = 1 and ε = ε_min
      var py = TOP + PH - h[0] / ymax * PH;
      ctx.save(); ctx.setLineDash(h[3]); ctx.strokeStyle = h[1]; ctx.lineWidth = h[2];
      ctx.beginPath(); ctx.moveTo(LEFT, py); ctx.lineTo(LEFT + PW, py); ctx.stroke(); ctx.restore();
    });
    line(raw, ymax, RAW, 1.2, [5, 4]);
    line(clipped, ymax, CLIPPED, 2.5);
    if (R.peak_t <= D.t_max && R.peak <= ymax) {  // the peak: a ring on the raw curve
      ctx.strokeStyle = RAW; ctx.lineWidth = 1.5;
      ctx.beginPath();
      ctx.arc(LEFT + R.peak_t / D.t_max * PW, TOP + PH - R.peak / ymax * PH, 5, 0, 2 * Math.PI);
      ctx.stroke();
    }
    var title = "δ = " + g(d) + ", v = " + vText(vv) + ", ε_min = " + g(e);
    q(".pd-eq7-title").textContent = title;
    q(".pd-eq7-legend").textContent = "Dashed grey: eq. (7) as written; solid blue: clipped to "
      + "[ε_min, 1], what a learner uses; red line and shading: ε = 1 and above (not a "
      + "probability); dotted grey: ε_min; ring: the peak. t from 0 to " + D.t_max
      + (R.peak > ymax ? "; the raw curve runs above the top of the drawing" : "") + ".";
    var text = title + ": raw(0) = " + R.raw0.toFixed(3) + ", peak " + R.peak.toFixed(2)
      + " at t = " + g(R.peak_t) + "; "
      + (R.above ? "eq. (7) exceeds 1 from t = " + R.above[0] + " to t = " + R.above[1]
         + ", where the clip holds ε at 1"
         : "eq. (7) never exceeds 1")
      + "; the clipped ε " + (Cl.floor_t === null ? "is not down to ε_min by t = " + D.horizon
                              : "is down to ε_min from t = " + Cl.floor_t) + ".";
    q(".pd-eq7-caption").textContent = text;
    canvas.setAttribute("aria-label", "Plot of eq. (7), " + text);
    root.setAttribute("data-setting", i + " " + j + " " + k);
    root.setAttribute("data-plot", JSON.stringify({left: LEFT, top: TOP, width: PW, height: PH,
                                                   ymax: ymax}));
  }
  [delta, v, eps].forEach(function (el) {
    el.addEventListener("input", draw);
    el.addEventListener("change", draw);
  });
  draw();
})();
"""
