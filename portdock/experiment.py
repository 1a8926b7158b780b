"""The paper's convergence experiment as a resumable command that writes one results file.

DQN, Double DQN, Double DQN + PER and the improved learner (:mod:`portdock.learn.improved`)
train on the same task with the same env steps per learner (member); every run's exact
evaluations are kept. It is too long for a book build on two cores, so it runs as::

    python -m portdock experiment paper --seeds 10              # the full experiment
    python benchmarks/paper_experiment.py --seeds 10            # the same, from a checkout
    python benchmarks/paper_experiment.py --quick               # 3 seeds, a population of 4

(the command, its checks and its exit statuses: :func:`portdock.cli.commands.experiment_command`;
every unit trains through :func:`portdock.learn.improved.train`)

and writes ``results/paper_experiment.json`` (``--out``): every run's history, the spec
(task, settings, seeds), and its provenance (:func:`portdock.provenance.provenance`: the
exact command, the commit, the learning code's hash, the machine) with the seconds. The
work is split into *units* (one stacked :class:`portdock.learn.dqn.DQN` of all seeds of an arm,
or one PBT population); a unit in progress is checkpointed every ``--checkpoint-every``
env steps, and a finished unit is written into the results file at once, so an
interrupted experiment resumes where it stopped and loses at most one checkpoint
interval. A results file for another task or other settings is refused with one line.

:func:`load_results` (from :mod:`portdock.results`) reads such a file back for a chapter (with a clear
:class:`ResultsError` if it is missing, corrupt or stale) and :func:`summarize` turns it
into the figures the paper's Fig. 3 claim needs: steps and seconds to near-optimal
(censored where not reached), median and IQM with bootstrap intervals, and stability.

Introduced in chapter 8, *The improved learner on the marina*.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from .learn import improved
from .learn.config import HELP, HELP_LABELS, help_of
from .files import atomic_write_text, task_fingerprint
from .results import DEFAULT_OUT, FORMAT, ResultsError, read_results_file

__all__ = ["ExperimentSpec", "run_experiment", "return_curve", "units_of", "RATE_SWEEP", "TUNED_ALPHA", "RATES",
           "best_alphas"]

#: The learning-rate sweep of the baseline arms: arm -> {step size α: the row of
#: ``benchmarks/reward_alone.py`` (its ``VARIANTS``) that trains the arm at that α}. The rows'
#: figures are in ``benchmarks/results/reward_alone.json`` and ``reward_alone_baselines.json``
#: (3 seeds per row, 500 000 env steps, the reward alone).
RATE_SWEEP = {"dqn": {0.25: "dqn_alpha_025", 0.5: "dqn", 0.75: "dqn_alpha_075"},
              "ddqn": {0.25: "uniform_alpha_025", 0.5: "uniform", 0.75: "uniform_alpha_075"},
              "ddqn_per": {0.2: "alpha_02", 0.5: "base", 0.75: "alpha_075"}}

#: Each baseline arm's step size α in the experiment (``rates="tuned"``, the default): the best
#: of its :data:`RATE_SWEEP` by :func:`best_alphas` (a test checks these against the sweep's
#: files). The improved learner's PBT searches α from 0.25 to 0.75
#: (:func:`portdock.learn.improved.improved_pbt`), so each baseline gets the best rate of that
#: range measured for it, not the improved learner's starting value.
TUNED_ALPHA = {"dqn": 0.25, "ddqn": 0.25, "ddqn_per": 0.75}

#: What ``ExperimentSpec.rates`` can be: "tuned" (:data:`TUNED_ALPHA`) or "default" (each arm's
#: own rate, α = 0.5, as :func:`portdock.learn.improved.learner_config` sets it).
RATES = ("tuned", "default")


def best_alphas(rows: dict) -> dict:
    """Each arm's best α in :data:`RATE_SWEEP`, from the sweep's table ``rows`` (variant -> row).

    A row is the benchmark's ``[variant, change, "k of n", "median [min-max]" or "n.r.", ...]``.
    The best rate has the most seeds near-optimal, then the fewest median env steps to it.
    """
    def key(row):
        reached = int(row[2].split(" of ")[0])
        median = row[3].split(" ")[0].replace(",", "")
        return -reached, float("inf") if median == "n.r." else float(median)

    return {arm: min(sweep, key=lambda a: key(rows[sweep[a]])) for arm, sweep in RATE_SWEEP.items()}


@dataclasses.dataclass(frozen=True)
class ExperimentSpec:
    """What the experiment runs: the task, the arms and how many learners of each."""

    seeds: int = 10
    """learners per arm (DQN, Double DQN, Double DQN + PER), stacked in one DQN"""
    populations: int = 2
    """PBT populations of the improved learner"""
    members: int = 10
    """members per population"""
    budget: int | None = None
    """env steps per learner (member); None: :func:`portdock.learn.improved.default_budget`"""
    arms: tuple = tuple(improved.LEARNERS)
    """which arms to run"""
    port: str = "bundled"
    """the port: "bundled" (the marina, the paper's task) or "training" (the small harbour, for tests)"""
    wind: str = "medium"
    wind_seed: int = 0
    collision: float = improved.PAPER_COLLISION
    potential: str | None = None
    """the help (:data:`portdock.learn.config.HELP`; None: the default, "none", the reward alone)"""
    epsilon: str | None = None
    """the ε schedule of every arm (``DQNConfig.epsilon``; None: each arm's own)"""
    ranking: str = "returns"
    """what PBT ranks its members by (``PBTConfig.ranking``): "returns", the paper's Eval from
    the map's own starts, or "exact", the oracle's exact score (what PBT could do at best)"""
    rates: str = "tuned"
    """the baselines' step sizes (:data:`RATES`): "tuned", each at the best α of its sweep
    (:data:`TUNED_ALPHA`), or "default", all at the package's α = 0.5"""

    def __post_init__(self):
        object.__setattr__(self, "arms", tuple(self.arms))
        for name in self.arms:
            improved.check_learner(name)
        for name in ("seeds", "populations", "members"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive whole number, got {v!r}")
        if self.ranking not in ("returns", "exact"):
            raise ValueError(f"ranking must be 'returns' or 'exact', got {self.ranking!r}")
        if self.rates not in RATES:
            raise ValueError(f"rates must be one of {', '.join(RATES)}, got {self.rates!r}")
        if self.members < 2:
            raise ValueError(f"a PBT population needs at least 2 members, got {self.members}")
        if self.budget is not None and (isinstance(self.budget, bool) or not isinstance(self.budget, int)
                                        or self.budget < 1):
            raise ValueError(f"budget must be a positive number of env steps, got {self.budget!r}")

    def env(self):
        """The task."""
        from .world.ports import bundled, training_harbour
        if self.port not in ("bundled", "training"):
            raise ValueError(f"port must be 'bundled' or 'training', got {self.port!r}")
        pm = bundled() if self.port == "bundled" else training_harbour()
        return improved.paper_task(pm, wind=self.wind, wind_seed=self.wind_seed, collision=self.collision)

    def config(self, arm: str, port_map):
        """The arm's :class:`DQNConfig` on this task."""
        changes = {}
        if self.budget is not None:
            changes["total_steps"] = self.budget
        if self.potential is not None:
            changes.update(HELP[self.potential])
        if self.epsilon is not None:
            changes["epsilon"] = self.epsilon
        config = improved.learner_config(arm, port_map, **changes)
        if self.rates == "tuned" and arm in TUNED_ALPHA and config.optimizer == "sgd":
            config = dataclasses.replace(config, learning_rate=TUNED_ALPHA[arm] * config.batch_size)
        return config

    def pbt(self, population: int):
        """The PBT settings of population ``population``."""
        return improved.improved_pbt(population, members=self.members, ranking=self.ranking)


def units_of(spec: ExperimentSpec) -> list[tuple[str, str, list]]:
    """``(unit name, arm, seeds)`` for every unit of work, in the order they run."""
    units = []
    for arm in spec.arms:
        if arm == "improved":
            units += [(f"improved/pop{p}", arm, [p]) for p in range(spec.populations)]
        else:
            units.append((arm, arm, list(range(spec.seeds))))
    return units


def return_curve(history: dict) -> list:
    """Mean training-episode return in each window between two evaluations (env's own reward)."""
    ends = np.asarray(history["eval/step"], dtype=float)
    steps = np.asarray(history["charts/episode_step"], dtype=float)
    rets = np.asarray(history["charts/episodic_return"], dtype=float)
    out, lo = [], 0.0
    for hi in ends:
        sel = (steps > lo) & (steps <= hi)
        out.append(float(rets[sel].mean()) if sel.any() else None)
        lo = hi
    return out


def _compact(history: dict) -> dict:
    """The history as the results file keeps it: evaluations, and the returns per window."""
    keep = {k: v for k, v in history.items() if k.startswith("eval/") or k in ("charts/learning_rate",
                                                                                  "charts/epsilon")}
    keep["return_curve"] = return_curve(history)
    return keep


def _spec_record(spec: ExperimentSpec, env) -> dict:
    pm = env.unwrapped.port_map
    return {"spec": dataclasses.asdict(spec),
            "task": {"fingerprint": task_fingerprint(env.unwrapped.model), "map": pm.name,
                     "water_cells": int(np.asarray(pm.water).sum()), "wind": spec.wind, "wind_seed": spec.wind_seed,
                     "collision": spec.collision, "expansion_depth": env.unwrapped.expansion_depth},
            "configs": {arm: json.loads(spec.config(arm, pm).to_json()) for arm in spec.arms},
            "help": {arm: HELP_LABELS[help_of(spec.config(arm, pm))] for arm in spec.arms},
            "pbt": {f"pop{p}": dataclasses.asdict(spec.pbt(p)) for p in range(spec.populations)}}


def run_experiment(spec: ExperimentSpec = ExperimentSpec(), out=DEFAULT_OUT, checkpoint_every: int = 25_000,
                   progress: bool = True, argv=None, fresh: bool = False) -> dict:
    """Run (or resume) the experiment and return the results written to ``out``.

    Finished units already in ``out`` are kept; a unit with a checkpoint next to ``out``
    (``<out>.ckpt/``) continues from it. ``fresh=True`` starts over (the old file is
    replaced only when the first unit finishes).
    """
    from tqdm.auto import tqdm

    from .provenance import provenance

    out = Path(out)
    env = spec.env()
    record = json.loads(json.dumps(_spec_record(spec, env)))  # as the file holds it (tuples as lists)
    prov = provenance(argv, out=out)
    results = _resumed_or_new(out, record, prov, fresh)
    ckpt_dir = out.with_name(out.name + ".ckpt")
    if fresh and ckpt_dir.is_dir():  # checkpoints of the run being replaced
        for stale in ckpt_dir.glob("*.pt"):
            stale.unlink()
    todo = [u for u in units_of(spec) if u[0] not in results["units"]]
    bar = tqdm(total=len(units_of(spec)), initial=len(units_of(spec)) - len(todo), desc="experiment", unit="unit",
               disable=not progress)
    for name, arm, seeds in todo:
        bar.set_postfix(unit=name)
        path = ckpt_dir / (name.replace("/", "-") + ".pt")
        unit = _run_unit(spec, env, arm, seeds, path, checkpoint_every, progress)
        results["units"][name] = unit
        results["provenance"]["seconds"] = round(results["provenance"]["seconds"] + unit["wall"], 2)
        results["provenance"]["command"] = prov["command"]
        results["complete"] = len(results["units"]) == len(units_of(spec))
        if results["complete"]:
            results["provenance"]["finished"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        atomic_write_text(out, json.dumps(results))
        path.unlink(missing_ok=True)
        bar.update(1)
    bar.close()
    if ckpt_dir.is_dir() and not any(ckpt_dir.iterdir()):
        ckpt_dir.rmdir()
    return results


def _resumed_or_new(out: Path, record: dict, prov: dict, fresh: bool) -> dict:
    """The results in ``out`` to resume (refused if for another task, settings or code), or new ones."""
    if out.exists() and not fresh:
        old = read_results_file(out)
        for key in ("spec", "task", "configs", "pbt"):
            if old.get(key) != record[key]:
                raise ResultsError(f"{out} holds results of another {key} ({'task' if key == 'task' else 'settings'}); "
                                   "pass --fresh to start over, or --out for another file")
        if old["provenance"]["source_hash"] != prov["source_hash"]:
            raise ResultsError(f"{out} was computed by other learning code (source hash "
                               f"{old['provenance']['source_hash']}, now {prov['source_hash']}); pass --fresh to recompute")
        return old
    return {"experiment": "paper", "format": FORMAT, **record, "units": {}, "complete": False,
            "provenance": {**prov, "seconds": 0.0, "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}}


def _run_unit(spec: ExperimentSpec, env, arm: str, seeds: list, path: Path, checkpoint_every: int,
              progress: bool) -> dict:
    """Train one unit (checkpointed at ``path``, resumed from it) and return its record for the results file."""
    import os

    pm = env.unwrapped.port_map
    cfg = spec.config(arm, pm)
    load = [round(x, 2) for x in os.getloadavg()]
    t0, c0 = time.perf_counter(), time.process_time()
    trained = improved.train(env, arm, seeds, config=cfg, pbt=spec.pbt(seeds[0]) if arm == "improved" else None,
                             progress=progress, checkpoint_path=path, checkpoint_every=checkpoint_every,
                             resume=True)
    agent = trained.agent  # a stacked DQN, or a PBT population: the same Learner protocol
    unit = {"arm": arm, "seeds": agent.seeds, "wall": round(time.perf_counter() - t0, 2),
            "seconds": round(agent.seconds, 2), "cpu_seconds": round(time.process_time() - c0, 2),
            "load": {"start": load, "end": [round(x, 2) for x in os.getloadavg()]}, "histories": [_compact(h) for h in agent.histories]}
    if arm == "improved":
        unit["pbt"] = {k: trained.extra[k] for k in ("lineage", "lr_history", "eval_history")}
    return unit
