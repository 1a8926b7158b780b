"""Population Based Training on Ray Tune: the same algorithm for populations beyond one machine.

:class:`portdock.learn.pbt.PBT` trains the whole population in one stacked network, the right
choice on one machine. This module runs the same algorithm (the paper's Section III.D)
on Ray Tune's ``PopulationBasedTraining``, one Tune trial per member, so that 10-80
members (the paper's range) can spread over a cluster:

- **a trial is one member**: one :class:`portdock.learn.dqn.DQN` learner (any
  :class:`DQNConfig`) with the member's seed and initial rate (drawn as :class:`PBT`
  draws them, step 1); it trains ``interval`` gradient updates per Tune step (step 2)
  and reports *Eval*, the mean of its last 10 episode returns (step 3), with the exact
  score of its greedy policy;
- **synchronous rounds** (step 4) every ``interval`` updates, the unit of :class:`PBTConfig`;
- **truncation selection** (step 5) by :func:`portdock.learn.pbt.truncation_selection`, so the
  bottom and top 20 % are those of the in-process engine; a bottom member restores the
  donor's checkpoint: weights, target network, Adam's moments and step count, and its
  replay memory (the in-process engine keeps the member's own memory; a checkpoint
  carries the whole learner), and draws new random streams for acting and sampling;
- **perturbation** (step 6) by :class:`PerturbLearningRate`, a factor from U[0.8, 1.2]
  (not Ray's default x0.8 / x1.2 or resampling). Every Tune step first writes the
  trial's rate into ``StackedAdam.lr``, the tensor its step reads, so a restored
  optimizer never keeps the donor's rate (the bug class of Ray #62173).

:func:`run` returns a :class:`RayPBT`, a :class:`PBT` record with the same lineage,
rate history and exact scores before each copy, so ``schedule_of``, ``best_member``,
:func:`portdock.learn.pbt.late_moments` and the plots of chapter 7 work on it unchanged. Ray
is imported only inside :func:`run`: ``import portdock.pbt_ray`` works without it.

The package has three modules: this one (:func:`run`, the checks, the results files),
:mod:`portdock.pbt_ray.trial` (what runs on Ray) and :mod:`portdock.pbt_ray.record` (the
record in the in-process format).

Introduced in chapter 7, *Population Based Training*.
"""

from __future__ import annotations

import json
import os
import socket
import sys
import time
from pathlib import Path

import numpy as np

from ..files import atomic_write_text, task_fingerprint
from ..learn.config import DQNConfig
from ..learn.pbt import PBTConfig
from ..provenance import LEARNING_MODULES
from ..provenance import source_hash as _source_hash
from .record import RayPBT, without_rollbacks, initial_rates
from .trial import INSTALL, PerturbLearningRate, import_tune, member_class, recorder, scheduler

__all__ = ["RayPBT", "PerturbLearningRate", "check_settings", "initial_rates", "member_class", "run", "source_hash",
           "load_results", "INSTALL", "LOOPBACK", "use_loopback", "without_rollbacks"]

#: ``ray.init`` settings of a local instance: its processes talk over the loopback address only.
LOOPBACK = {"_node_ip_address": "127.0.0.1"}


def use_loopback() -> dict:
    """Keep a local Ray instance on the loopback address; returns :data:`LOOPBACK` for ``ray.init``.

    Ray otherwise binds its local processes to the machine's network address. Its choice
    is read when Ray is imported, so call this before ``import ray`` (``run`` does it for a
    local instance); it changes nothing for a cluster joined through an address.
    """
    if "ray" not in sys.modules:
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")  # Ray's switch: local ip = 127.0.0.1
    return LOOPBACK

#: the modules of this package, for :func:`source_hash` (with the learning code's)
MODULES = ("pbt_ray/__init__", "pbt_ray/record", "pbt_ray/trial")


def source_hash() -> str:
    """The hash of the learning code and of this package; results files of Ray runs record it."""
    return _source_hash(LEARNING_MODULES + MODULES)


def load_results(path, check_source: bool = True) -> dict:
    """Read a results file of ``benchmarks/pbt_ray.py``; ValueError (one line) if missing, corrupt or stale."""
    path = Path(path)
    rerun = f"run `python benchmarks/pbt_ray.py{' --task marina' if 'marina' in path.name else ''}` to make it"
    try:
        results = json.loads(path.read_text())
        prov = results["provenance"]
        results["populations"][0]["ray"]
    except FileNotFoundError:
        raise ValueError(f"no results file at {path.name}: {rerun}") from None
    except (OSError, ValueError, KeyError, TypeError, IndexError) as err:
        raise ValueError(f"{path.name} is not a readable results file ({type(err).__name__}): {rerun} again") from None
    if check_source and prov["source_hash"] != source_hash():
        raise ValueError(f"{path.name} was made by other learning code (source {prov['source_hash']}, now "
                         f"{source_hash()}): {rerun} again")
    return results


def check_settings(pbt: PBTConfig, address: str | None = None) -> None:
    """Refuse, with one clear line each, what cannot run; before anything starts.

    A population whose bottom and top ``truncation`` hold no whole member, a cluster
    ``address`` ("host:port" or "ray://host:port") that does not answer, and Ray not
    installed. The perturbation range is checked by :class:`PBTConfig` itself.
    """
    if pbt.truncation * pbt.members < 1:
        raise ValueError(f"a population of {pbt.members} has no bottom or top {pbt.truncation:.0%} to copy between "
                         f"({pbt.truncation:.0%} of {pbt.members} is less than one member): use at least "
                         f"{int(np.ceil(1 / pbt.truncation))} members, or truncation >= {1 / pbt.members:.2f}")
    if address not in (None, "auto", "local"):
        host, _, port = address.removeprefix("ray://").rpartition(":")
        try:
            socket.create_connection((host, int(port)), timeout=5).close()
        except (OSError, ValueError):
            raise ConnectionError(f"cannot reach a Ray cluster at {address!r}: start one there with `ray start "
                                  f"--head`, or leave the address out for a local instance") from None
    import_tune()


def run(env, config: DQNConfig, pbt: PBTConfig = PBTConfig(), *, storage, name: str = "pbt",
        address: str | None = None, num_cpus: int | None = None, max_failures: int = 3, progress: bool = True,
        trainable=None, callbacks=()) -> RayPBT:
    """Train a population with Ray Tune; returns its :class:`RayPBT` record.

    ``address`` joins a running cluster (``ray.init(address=...)``); without it a local
    instance starts with ``num_cpus`` CPUs. Each member uses one CPU. Trials and their
    checkpoints live under ``storage/name`` (a folder every node can reach): a member that
    crashes is restored from its last checkpoint (at most ``max_failures`` times), and
    calling :func:`run` again with the same arguments resumes an interrupted population
    (a killed driver) from its checkpoints. ``trainable`` replaces :func:`member_class`
    (a subclass of it); ``callbacks`` are Tune callbacks.
    """
    check_settings(pbt, address)
    path = Path(storage).resolve() / name
    spec = {"task": task_fingerprint(env.unwrapped.model), "config": config.to_json(), "pbt": repr(pbt)}
    if (path / "portdock_run.json").is_file() and json.loads((path / "portdock_run.json").read_text()) != spec:
        raise ValueError(f"{path} holds another population (task, config or PBT settings differ): "
                         "give another storage or name, or delete that folder")
    tune = _start_ray(address, num_cpus)
    cls = tune.with_parameters(trainable or member_class(), env=env.unwrapped)
    t0 = time.perf_counter()
    if tune.Tuner.can_restore(str(path)):
        tuner = tune.Tuner.restore(str(path), trainable=cls, resume_errored=True)
    else:
        path.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path / "portdock_run.json", json.dumps(spec))
        run_config = tune.RunConfig(name=name, storage_path=str(path.parent), verbose=1 if progress else 0,
                                    failure_config=tune.FailureConfig(max_failures=max_failures),
                                    callbacks=[recorder(path / "reports.jsonl"), *callbacks],
                                    checkpoint_config=tune.CheckpointConfig(num_to_keep=4))
        tuner = _new_tuner(tune, cls, config, pbt, run_config)
    grid = tuner.fit()
    errors = [r.error for r in grid if r.error is not None]
    if errors:
        first = (str(errors[0]).strip().splitlines() or [type(errors[0]).__name__])[0]
        raise RuntimeError(f"{len(errors)} member(s) failed more than max_failures={max_failures} times (first: "
                           f"{first}); fix the cause and run again with the same storage and name to resume")
    record = RayPBT(pbt, config, _read_reports(path, pbt))
    record.seconds = time.perf_counter() - t0
    return record


def _start_ray(address, num_cpus):
    """Set Tune's reporting, start (or join) Ray, and return ``ray.tune``."""
    # one result per Tune step (PBT pauses members at rounds), no logger files besides ours, and
    # Tune's record of each member's latest checkpoint written every 2 s (a killed driver resumes from it)
    for var, value in (("TUNE_RESULT_BUFFER_LENGTH", "1"), ("TUNE_DISABLE_AUTO_CALLBACK_LOGGERS", "1"),
                       ("TUNE_GLOBAL_CHECKPOINT_S", "2"), ("TUNE_WARN_EXCESSIVE_EXPERIMENT_CHECKPOINT_SYNC_THRESHOLD_S", "0")):
        os.environ.setdefault(var, value)
    import logging

    local = address in (None, "local")
    if local:
        use_loopback()
    import ray
    from ray import tune

    logging.getLogger("ray.tune.analysis.experiment_analysis").setLevel(logging.ERROR)  # no logger files: ours
    if not ray.is_initialized():
        ray.init(address=None if local else address, num_cpus=num_cpus, include_dashboard=False,
                 logging_level="warning", log_to_driver=False, runtime_env={"env_vars": {"OMP_NUM_THREADS": "1"}},
                 **LOOPBACK if local else {})
    return tune


def _new_tuner(tune, cls, config: DQNConfig, pbt: PBTConfig, run_config):
    """A Tuner of one trial per member, seeded and rated as :class:`PBT` seeds and rates them (step 1)."""
    seeds = [pbt.seed * 1000 + m for m in range(pbt.members)]  # as PBT seeds its members
    rates = initial_rates(pbt).tolist()
    space = {"member": tune.grid_search(list(range(pbt.members))),
             "seed": tune.sample_from(lambda config: seeds[config["member"]]),
             "lr": tune.sample_from(lambda config: rates[config["member"]]),
             "dqn": config.to_json(), "interval": pbt.interval, "eval_episodes": pbt.eval_episodes}
    pbt_scheduler = scheduler(pbt, "score" if pbt.ranking == "exact" else "eval")
    return tune.Tuner(cls, param_space=space, run_config=run_config,
                      tune_config=tune.TuneConfig(scheduler=pbt_scheduler, reuse_actors=True,
                                                  trial_dirname_creator=lambda t: f"member_{t.config['member']:03d}"))


def _read_reports(path: Path, pbt: PBTConfig) -> dict:
    """Every member's reports from ``reports.jsonl``; KeyboardInterrupt if a member did not finish."""
    reports = {}
    for line in (path / "reports.jsonl").read_text().splitlines():
        try:
            row = json.loads(line)
        except ValueError:
            continue  # cut short by a killed driver; the member reported it again after its restore
        reports.setdefault(row["member"], []).append(row)
    unfinished = [m for m in range(pbt.members) if not without_rollbacks(reports.get(m, [{"done": False}]))[-1]["done"]]
    if unfinished:  # Ctrl-C: Tune saved its state; nothing is lost
        raise KeyboardInterrupt(f"the population stopped with {len(unfinished)} member(s) unfinished; run it again "
                                f"with the same storage ({path.parent}) and name to resume from Ray's checkpoints")
    return reports
