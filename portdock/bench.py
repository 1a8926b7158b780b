"""What every benchmark script prints the same way: the machine, best-of timings, censored medians, tables.

The scripts under ``benchmarks/`` import this module (``from portdock import bench``),
not each other:

- :func:`header`: the lines that say which machine and software measured the figures;
- :func:`best_of`: wall and CPU seconds of the fastest of some calls, after a warm-up;
- :class:`TimedScorer`: a :class:`portdock.exact.evaluation.Scorer` that notes the clock at
  every evaluation, passed to ``DQN(..., scorer=...)`` or ``train_q_learning(...,
  scorer=...)`` so that training scores its policies on its own path (one batched
  ``many`` call) while the benchmark times it;
- :func:`censored_median`: the median of run lengths where a run that never got there
  counts as longer than any that did;
- :func:`table`: rows of figures as aligned text.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

__all__ = ["header", "best_of", "TimedScorer", "run_outcome", "censored_median", "censored_summary", "table", "load"]


def load() -> float | None:
    """The 1-minute load average (None where the system does not tell)."""
    try:
        return round(os.getloadavg()[0], 2)
    except (OSError, AttributeError):
        return None


def header(**extra) -> str:
    """Lines naming the machine and software (as results files record them), then ``extra``."""
    from .provenance import machine

    m = machine()
    lines = [f"machine : {m['cpu']}, {m['cores']} cores, {m['arch']} {m['system']}, load {load()}",
             f"software: python {m['python']}, numpy {m['numpy']}, torch {m['torch']} "
             f"({m['torch_threads']} thread{'s' if m['torch_threads'] != 1 else ''})"]
    lines += [f"{k:8s}: {v}" for k, v in extra.items()]
    return "\n".join(lines)


def best_of(fn, repeats: int, warmup: bool = True) -> tuple[float, float]:
    """``(wall, cpu)`` seconds of the fastest of ``repeats`` calls of ``fn`` (by wall clock).

    One untimed call first, unless ``warmup=False``. The fastest call is the one least
    disturbed by other programs on the machine.
    """
    if repeats < 1:
        raise ValueError(f"repeats must be at least 1, got {repeats}")
    if warmup:
        fn()
    best = (math.inf, math.inf)
    for _ in range(repeats):
        w, c = time.perf_counter(), time.process_time()
        fn()
        best = min(best, (time.perf_counter() - w, time.process_time() - c))
    return best


class TimedScorer:
    """A scorer that notes the clock at every evaluation, and scores on the scorer's own path.

    ``marks[i]`` is ``(wall, cpu, eval_wall, eval_cpu)`` after the ``i``-th policy scored:
    seconds since :meth:`start` and the part of them spent scoring. ``many(policies)`` is
    one call of the wrapped scorer's ``many`` (what training uses) and adds one mark per
    policy, all at its end.
    """

    def __init__(self, scorer):
        self.scorer = scorer
        self.start()

    def start(self) -> None:
        """Restart the clocks and forget the marks."""
        self.w0, self.c0 = time.perf_counter(), time.process_time()
        self.eval_wall = self.eval_cpu = 0.0
        self.marks = []

    def _timed(self, fn, n: int):
        w, c = time.perf_counter(), time.process_time()
        result = fn()
        w1, c1 = time.perf_counter(), time.process_time()
        self.eval_wall += w1 - w
        self.eval_cpu += c1 - c
        self.marks.extend([(w1 - self.w0, c1 - self.c0, self.eval_wall, self.eval_cpu)] * n)
        return result

    def __call__(self, policy):
        """The score of one policy."""
        return self._timed(lambda: self.scorer(policy), 1)

    def many(self, policies) -> list:
        """The scores of several policies, in one evaluation."""
        return self._timed(lambda: self.scorer.many(policies), len(policies))

    def __getattr__(self, name):  # g_star, horizon, ...: the wrapped scorer's
        return getattr(self.__dict__["scorer"], name)


def run_outcome(steps, updates, scores, hits, marks, train_seconds, end_step) -> dict:
    """One run's figures from its per-evaluation records (one entry per evaluation).

    ``scores`` are the exact scores per start, ``hits`` the near-optimal flags, ``marks``
    :class:`TimedScorer` marks, ``train_seconds`` the training clock at each evaluation.
    The run's best evaluation is the one with the best worst start (ties: the better
    mean); where it counts as near-optimal (:func:`portdock.exact.evaluation.first_near_optimal`)
    also its step, updates and the clocks at that moment.
    """
    from .exact.evaluation import CONSECUTIVE, first_near_optimal

    worst = np.array([np.min(s) for s in scores])
    mean = np.array([np.mean(s) for s in scores])
    best = int(np.lexsort((mean, worst))[-1])  # the best worst start; ties go to the better mean
    out = {"reached": False, "best": float(worst[best]), "best_mean": float(mean[best]),
           "best_scores": np.round(scores[best], 3).tolist(),
           "best_step": int(steps[best]), "end_step": int(end_step), "load": load(),
           "end_wall": marks[-1][0] if marks else float("nan")}
    hit = first_near_optimal({"eval/near_optimal": hits, "eval/step": steps, "eval/updates": updates,
                              "eval/seconds": train_seconds}, CONSECUTIVE)
    if hit is not None:
        i = hit["index"]
        out.update(reached=True, step=int(hit["step"]), updates=int(hit["updates"]), train_s=float(hit["seconds"]),
                   wall_s=marks[i][0], cpu_s=marks[i][1])
    return out


def censored_median(values) -> float:
    """:func:`portdock.stats.censored_median` of run lengths where a run that never got there is None."""
    from .stats import censored_median as median

    return median([math.inf if v is None else v for v in values])


def censored_summary(values, kind: str = "int") -> str:
    """``"median [min-max]"`` of run figures, a run that never got there (None) counting as longest.

    ``kind`` ``"int"`` writes whole numbers with thousands separators, anything else one
    decimal; a median or bound that is never reached is ``n.r.``; the range is left out
    for one run or when no run got there.
    """
    x = [math.inf if v is None else float(v) for v in values]

    def text(v: float) -> str:
        if not math.isfinite(v):
            return "n.r."
        return f"{v:,.0f}" if kind == "int" else f"{v:.1f}"

    med, lo, hi = censored_median(values), min(x), max(x)
    if len(x) == 1 or not math.isfinite(lo):
        return text(med)
    return f"{text(med)} [{text(lo)}-{text(hi)}]"


def _cell(value, spec: str) -> str:
    if value is None:
        return "-"
    if isinstance(value, float) and math.isinf(value):
        return "never" if value > 0 else "-inf"
    if isinstance(value, (int, float, np.integer, np.floating)) and spec:
        return format(value, spec)
    return str(value)


def _numeric(value) -> bool:
    """A number, None, or a number written out (``"1,234"``, ``"2.50x"``, ``"< 1"``): right-aligned."""
    if value is None or isinstance(value, (int, float, np.integer, np.floating)):
        return True
    text = str(value).replace(",", "").rstrip("x%").lstrip("<>= ")
    try:
        float(text)
    except ValueError:
        return False
    return True


def table(rows, columns, formats=None) -> str:
    """``rows`` (tuples, one value per column) under ``columns`` as aligned text.

    ``formats`` gives a format spec per column (e.g. ``",.0f"``, ``".3f"``); numbers are
    right-aligned (numbers already written as text too), text left-aligned; None prints as
    ``-`` and infinity as ``never``.
    """
    formats = formats or [""] * len(columns)
    cells = [[_cell(v, f) for v, f in zip(row, formats)] for row in rows]
    numeric = [all(_numeric(r[i]) for r in rows) for i in range(len(columns))]
    widths = [max([len(c)] + [len(r[i]) for r in cells]) for i, c in enumerate(columns)]

    def line(values):
        return "  ".join(v.rjust(w) if num else v.ljust(w) for v, w, num in zip(values, widths, numeric)).rstrip()

    return "\n".join([line(columns), line(["-" * w for w in widths]), *map(line, cells)])
