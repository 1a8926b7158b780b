"""Reading a results file of the paper's convergence experiment, and the figures it supports.

:func:`load_results` reads a file that :func:`portdock.experiment.run_experiment` wrote (with
a clear :class:`ResultsError` if it is missing, corrupt, unfinished, stale or for another
task), :func:`arm_histories` gathers each arm's runs, and :func:`summarize` turns it into the
figures the paper's Fig. 3 claim needs: steps and seconds to near-optimal (censored where not
reached), median and IQM with bootstrap intervals, and stability; :func:`format_summary`
prints them as a table.

Introduced in chapter 8, *The improved learner on the marina*.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import stats
from .learn import improved
from .files import task_fingerprint

__all__ = ["DEFAULT_OUT", "FORMAT", "ResultsError", "read_results_file", "load_results", "arm_histories",
           "summarize", "format_summary"]

#: Where the full experiment writes its results, relative to the checkout.
DEFAULT_OUT = Path("results") / "paper_experiment.json"
#: The layout version of a results file.
FORMAT = 1


class ResultsError(ValueError):
    """A results file that cannot be used: missing, unreadable, for another task, or stale."""


def read_results_file(path: Path) -> dict:
    """The parsed results file at ``path``, finished or not; :class:`ResultsError` if unreadable or not one."""
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ResultsError(f"cannot read the results file {path} ({type(err).__name__}: {err}); "
                           "run the experiment again or restore the file") from None
    if not isinstance(data, dict) or data.get("experiment") != "paper" or data.get("format") != FORMAT:
        raise ResultsError(f"{path} is not a results file of this experiment (format {FORMAT})")
    return data


def load_results(path=DEFAULT_OUT, check_source: bool = True, task=None) -> dict:
    """Read a results file; :class:`ResultsError` if missing, corrupt, incomplete, stale or for another task.

    ``check_source`` compares the recorded learning-code hash with the package's;
    ``task``, an env, must have the recorded task fingerprint.
    """
    from .provenance import source_hash

    path = Path(path)
    if not path.is_file():
        raise ResultsError(f"no results file at {path}; run `python -m portdock experiment paper` "
                           "(or benchmarks/paper_experiment.py) to make it")
    data = read_results_file(path)
    if not data.get("complete"):
        raise ResultsError(f"{path} holds an unfinished experiment ({len(data.get('units', {}))} units); "
                           "run the same command again to finish it")
    if check_source and data["provenance"]["source_hash"] != source_hash():
        raise ResultsError(f"{path} was computed by other learning code (source hash "
                           f"{data['provenance']['source_hash']}, the package's is {source_hash()}); "
                           "run the experiment again")
    if task is not None and data["task"]["fingerprint"] != task_fingerprint(task.unwrapped.model):
        raise ResultsError(f"{path} holds results for another task (map, wind, expansion or rewards)")
    return data


def arm_histories(results: dict) -> dict:
    """``{arm: [history, ...]}`` over all units of each arm, in the order of :data:`improved.LEARNERS`."""
    out = {}
    for unit in results["units"].values():
        out.setdefault(unit["arm"], []).extend(unit["histories"])
    return {a: out[a] for a in improved.LEARNERS if a in out}


def summarize(results: dict, confidence: float = 0.95) -> dict:
    """Per arm: runs, reached, steps and seconds to near-optimal, stability (see :mod:`portdock.stats`).

    Seconds are the training wall clock of the stacked unit a run belonged to (all its
    learners trained together) at the evaluation where the run counted; ``per_learner_s``
    divides it by the learners in the unit.
    """
    out = {}
    units_by_arm = {}
    for unit in results["units"].values():
        units_by_arm.setdefault(unit["arm"], []).append(unit)
    for arm in [a for a in improved.LEARNERS if a in units_by_arm]:
        hs, per = [], []
        for unit in units_by_arm[arm]:
            hs += unit["histories"]
            per += [len(unit["histories"])] * len(unit["histories"])
        steps, reached = stats.steps_to_threshold(hs, "step")
        secs, _ = stats.steps_to_threshold(hs, "seconds")
        stab = [stats.stability(h) for h in hs]
        kept = np.array([s.kept for s in stab])
        entry = {"label": improved.LEARNERS[arm], "runs": len(hs), "reached": int(reached.sum()),
                 "steps": steps.tolist(), "seconds": secs.tolist(),
                 "per_learner_s": (secs / np.array(per)).tolist(),
                 "median_steps": stats.bootstrap_ci(steps, confidence=confidence),
                 "iqm_steps": stats.bootstrap_ci(steps, stats.iqm, confidence=confidence),
                 "median_seconds": stats.bootstrap_ci(secs, confidence=confidence),
                 "kept": float(np.nanmedian(kept)) if np.isfinite(kept).any() else float("nan"),
                 "final_spread": float(np.median([s.final_spread for s in stab])),
                 "final_score": float(np.median([s.final_score for s in stab]))}
        if arm == "improved":
            best, median = [], []
            for unit in units_by_arm[arm]:
                st, _ = stats.steps_to_threshold(unit["histories"], "step")
                best.append(float(np.min(st)))
                median.append(stats.censored_median(st))
            entry["population_best_steps"], entry["population_median_steps"] = best, median
        out[arm] = entry
    return out


def _fmt_steps(v: float) -> str:
    return "not reached" if not np.isfinite(v) else f"{v / 1000:.0f} k"


def format_summary(summary: dict) -> str:
    """A table of :func:`summarize`'s figures."""
    lines = [f"{'arm':18s} {'reached':>8s} {'median steps [95% CI]':>28s} {'IQM steps':>10s} "
             f"{'median s':>9s} {'kept':>6s} {'spread':>7s}"]
    for s in summary.values():
        m, q, sec = s["median_steps"], s["iqm_steps"], s["median_seconds"]
        ci = f"{_fmt_steps(m.value)} [{_fmt_steps(m.low)}, {_fmt_steps(m.high)}]"
        lines.append(f"{s['label']:18s} {s['reached']:>3d}/{s['runs']:<4d} {ci:>28s} {_fmt_steps(q.value):>10s} "
                     f"{(f'{sec.value:.0f}' if np.isfinite(sec.value) else '-'):>9s} {s['kept']:6.2f} "
                     f"{s['final_spread']:7.3f}")
    return "\n".join(lines)
