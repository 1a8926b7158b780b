"""What every benchmark script does the same way: the machine, best-of timings, censored medians, tables, files.

The scripts beside this file import it (``import bench``: a script's own folder is the
first entry of ``sys.path``), not each other; nothing in the package or the book does:

- :func:`header`: the lines that say which machine and software measured the figures;
- :func:`best_of`: wall and CPU seconds of the fastest of some calls, after a warm-up;
- :class:`TimedScorer`: a :class:`portdock.exact.evaluation.Scorer` that notes the clock at
  every evaluation, passed to ``DQN(..., scorer=...)`` or ``train_q_learning(...,
  scorer=...)`` so that training scores its policies on its own path (one batched
  ``many`` call) while the benchmark times it;
- :func:`censored_median`: the median of run lengths where a run that never got there
  counts as longer than any that did;
- :func:`table`: rows of figures as aligned text;
- :class:`Record`: the tables of one run, printed as they come and written at the end to
  ``benchmarks/results/NAME.json`` with the command, the commit, the machine, the load
  average at the start and the end, and the date;
- :func:`page`: the book's page *Benchmarks* (``book/benchmarks.md``), generated from those
  files. ``python benchmarks/bench.py`` rewrites it (every :meth:`Record.save` does too);
  ``tests/test_bench.py`` fails when the page differs from the files.
"""

from __future__ import annotations

import ast
import datetime
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["header", "best_of", "TimedScorer", "run_outcome", "censored_median", "censored_summary", "table", "load",
           "load_averages", "Record", "read_records", "page", "write_page", "HERE", "RESULTS", "PAGE", "SCRIPTS"]

#: This folder, the benchmarks' results files in it, and the book's page made from them.
HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
PAGE = HERE.parent / "book" / "benchmarks.md"
#: The layout version of a benchmark's results file.
FORMAT = 1


def load() -> float | None:
    """The 1-minute load average (None where the system does not tell)."""
    try:
        return round(os.getloadavg()[0], 2)
    except (OSError, AttributeError):
        return None


def header(**extra) -> str:
    """Lines naming the machine and software (as results files record them), then ``extra``."""
    from portdock.provenance import machine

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
    from portdock.exact.evaluation import CONSECUTIVE, first_near_optimal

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
    from portdock.stats import censored_median as median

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


def load_averages() -> list[float] | None:
    """The 1-, 5- and 15-minute load averages (None where the system does not tell)."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except (OSError, AttributeError):
        return None


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def _summary_line(script: Path) -> str:
    """The first line of a script's docstring."""
    doc = ast.get_docstring(ast.parse(script.read_text(encoding="utf-8"))) or ""
    return doc.strip().splitlines()[0] if doc.strip() else ""


class Record:
    """The figures of one benchmark run: tables printed as they come, written to a file at the end.

    ``Record(__file__, argv)`` at the start of a script notes the date and the load average;
    :meth:`setting` and :meth:`table` return the text to print and keep what they show;
    :meth:`save` notes the load average again and writes everything, with
    :func:`portdock.provenance.provenance` (the command as ``python benchmarks/NAME.py ...``,
    the commit, the learning code's hash and :func:`portdock.provenance.machine`), to
    ``out`` (default ``benchmarks/results/NAME.json``, ``NAME_VARIANT.json`` for a
    ``variant`` such as ``"quick"``), atomically; a file written there also rewrites the
    book's page (:func:`write_page`).
    """

    def __init__(self, script, argv=None, variant: str = "", out=None):
        from portdock.provenance import provenance

        script = Path(script).resolve()
        argv = sys.argv[1:] if argv is None else [str(a) for a in argv]
        self.name = script.stem + (f"_{variant}" if variant else "")
        self.out = Path(out) if out else RESULTS / f"{self.name}.json"
        self.data = {"benchmark": script.stem, "format": FORMAT, "variant": variant or None,
                     "description": _summary_line(script), **provenance([str(script), *argv]),
                     "started": _now(), "finished": None, "load": {"start": load_averages(), "end": None},
                     "settings": {}, "tables": []}

    def setting(self, key: str, value) -> str:
        """Keep ``key: value`` (what the run was set to) and return it as a header line."""
        self.data["settings"][key] = str(value)
        return f"{key:8s}: {value}"

    def table(self, rows, columns, formats=None, title: str = "", notes=()) -> str:
        """Keep a table (its cells as :func:`table` writes them, with ``title`` and ``notes``); return its text."""
        formats = formats or [""] * len(columns)
        cells = [[_cell(v, f) for v, f in zip(row, formats)] for row in rows]
        self.data["tables"].append({"title": title, "columns": list(columns), "rows": cells,
                                    "numeric": [all(_numeric(r[i]) for r in rows) for i in range(len(columns))],
                                    "notes": list(notes)})
        return table(rows, columns, formats)

    def save(self) -> Path:
        """Note the end (date, load average) and write the file atomically; return its path."""
        from portdock.files import atomic_write_text

        self.data["finished"], self.data["load"]["end"] = _now(), load_averages()
        self.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(self.out, json.dumps(self.data, indent=1) + "\n")
        if self.out.resolve().parent == RESULTS:
            write_page()
        return self.out


def read_records(folder=RESULTS) -> list[dict]:
    """The benchmark files in ``folder`` (``*.json`` of :data:`FORMAT`), in the order of :data:`SCRIPTS`."""
    order = list(SCRIPTS)
    out = []
    for path in sorted(Path(folder).glob("*.json")):
        data = json.loads(path.read_text(encoding="utf-8"))
        if isinstance(data, dict) and data.get("format") == FORMAT and "tables" in data:
            data["file"] = f"benchmarks/results/{path.name}"
            out.append(data)
    return sorted(out, key=lambda d: (order.index(d["benchmark"]) if d["benchmark"] in order else len(order),
                                      d["file"]))


#: Every benchmark script: ``name -> (command, where it writes its figures)``; ``None``:
#: ``benchmarks/results/NAME.json`` through :class:`Record`.
SCRIPTS = {
    "env_throughput": ("python benchmarks/env_throughput.py", None),
    "replay": ("python benchmarks/replay.py", None),
    "dqn_costs": ("python benchmarks/dqn_costs.py", None),
    "update_rate": ("python benchmarks/update_rate.py", None),
    "pbt": ("python benchmarks/pbt.py", None),
    "convergence": ("python benchmarks/convergence.py", None),
    "reward_alone": ("python benchmarks/reward_alone.py", None),
    "vs_sb3": (".venv-bench/bin/python benchmarks/vs_sb3.py",
               "prints its figures (needs Stable-Baselines3, `requirements-bench.txt`)"),
    "paper_experiment": ("make experiment",
                         "`results/paper_experiment.json`, read by chapter 8"),
    "unseen_ports": ("python benchmarks/unseen_ports.py", "`results/unseen_ports.json`"),
    "zero_shot": ("python benchmarks/zero_shot.py", None),
    "pbt_ray": (".venv-ray/bin/python benchmarks/pbt_ray.py", "`results/pbt_ray.json`, read by chapter 7"),
}


def _md(text) -> str:
    return str(text).replace("|", "\\|")


def _md_table(columns, rows, numeric) -> list[str]:
    lines = ["| " + " | ".join(map(_md, columns)) + " |",
             "| " + " | ".join("---:" if num else "---" for num in numeric) + " |"]
    return lines + ["| " + " | ".join(map(_md, row)) + " |" for row in rows]


def _machine(m: dict) -> str:
    threads = m.get("torch_threads")
    return (f"{m.get('cpu')}, {m.get('cores')} cores, {m.get('arch')} {m.get('system')}; python {m.get('python')}, "
            f"numpy {m.get('numpy')}, torch {m.get('torch')} ({threads} thread{'s' if threads != 1 else ''})")


def _loads(values) -> str:
    return "not known" if not values else " / ".join(f"{v:g}" for v in values)


def page(folder=RESULTS) -> str:
    """The book's page *Benchmarks*: each file of ``folder`` as tables with its command and machine."""
    records = read_records(folder)
    lines = ["# Benchmarks", "",
             "Scripts in `benchmarks/` time the package and print their figures; they are not tests. "
             "Each script below writes what it printed to `benchmarks/results/NAME.json`, with the command, "
             "the commit, the machine, the load average at the start and at the end of the run (1, 5 and "
             "15 minutes) and the date, and this page is generated from those files "
             "(`python benchmarks/bench.py`). Timings depend on the machine and on what else it runs: "
             "compare figures within one run, as ratios, and read the load beside them.", ""]
    for r in records:
        lines += [f"## `{r['benchmark']}`" + (f" ({r['variant']})" if r.get("variant") else ""), "",
                  r.get("description", ""), "",
                  f"- command: `{r['command']}`",
                  f"- commit: `{(r.get('commit') or 'unknown')[:12]}`" + (" (with changes)" if str(
                      r.get("commit", "")).endswith("+dirty") else ""),
                  f"- machine: {_machine(r['machine'])}",
                  f"- load average at the start: {_loads(r['load']['start'])}; at the end: {_loads(r['load']['end'])}",
                  f"- date: {r['started']} to {r['finished']} (UTC)",
                  f"- file: `{r['file']}`"]
        lines += [f"- {k}: {v}" for k, v in r.get("settings", {}).items()] + [""]
        for t in r["tables"]:
            if t.get("title"):
                lines += [f"**{t['title']}**", ""]
            lines += _md_table(t["columns"], t["rows"], t["numeric"]) + [""]
            for note in t.get("notes", []):
                lines += [note, ""]
    recorded = {r["benchmark"] for r in records}
    missing = [(name, cmd, where) for name, (cmd, where) in SCRIPTS.items() if name not in recorded]
    if missing:
        lines += ["## Not recorded on this page", "",
                  "These scripts have no file in `benchmarks/results/` yet, or write their figures elsewhere; "
                  "the command makes them.", ""]
        lines += _md_table(["script", "command", "figures"],
                           [(f"`{name}`", f"`{cmd}`", where or f"`benchmarks/results/{name}.json`")
                            for name, cmd, where in missing], [False, False, False]) + [""]
    return "\n".join(lines).rstrip() + "\n"


def write_page(folder=RESULTS, path=PAGE) -> Path:
    """Write :func:`page` of ``folder`` to ``path`` (the book's page), atomically."""
    from portdock.files import atomic_write_text

    atomic_write_text(Path(path), page(folder))
    return Path(path)


if __name__ == "__main__":
    print(write_page())
