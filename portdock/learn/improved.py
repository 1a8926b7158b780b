"""The paper's improved Double DQN, assembled: Double DQN + PER + dynamic ε + PBT of the learning rate.

Chapters 3 to 7 build each improvement alone; this module puts them together, as the
paper's Section III does, and names the arms the paper compares it with:

=============  ======================================================================
``dqn``        DQN: the target of eq. (3), uniform replay, linear ε
``ddqn``       Double DQN: the target of eq. (4), uniform replay, linear ε
``ddqn_per``   Double DQN + prioritized replay (eqs. (5)-(6), α = β = 0.5), linear ε
``improved``   Double DQN + PER + the dynamic ε of eq. (7) + Population Based Training
               of the learning rate (10 members, Eval = mean of the last 10 episode
               returns, truncation 20 %, perturbation × U[0.8, 1.2]): the paper's learner
=============  ======================================================================

All four share one base (:func:`base_config`): the same network, minibatch, replay
size, updates per env step, exploration budget and help from the chart, so that they
differ only in what the paper changes. :data:`TABLE_II` names every value of the paper's
Table II, whether it is kept, and where not, why, with the measurement that shows it.

:func:`paper_task` is the paper's task on the bundled marina (medium wind, zones drawn at
random, the rule's expansion depth, a collision penalty of -50 that keeps docking optimal
at every wind level and direction); :func:`train` trains any arm on any task and
:func:`train_cached` reuses a trained agent from :mod:`portdock.learn.cache`.
:func:`default_budget` is the budget the command line gives a port it has never seen:
train until near-optimal on the exact score, up to a cap that grows with the water cells.

Introduced in chapter 8, *The improved learner on the marina*.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from typing import NamedTuple

import numpy as np

from .dqn import DQN
from .config import DQNConfig
from .presets import REWARD_ALONE, book_config
from ..exact.evaluation import first_near_optimal
from .pbt import PBT, PBTConfig
from .runs import Interrupted, write_record

__all__ = ["LEARNERS", "PAPER_COLLISION", "paper_task", "base_config", "learner_config", "improved_pbt", "default_budget", "train", "train_cached", "Trained", "check_learner", "populations_for", "choose_gamma", "port_config", "GAMMAS",
           "best_learner"]

#: The arms, in the order the book shows them: name -> label.
LEARNERS = {"dqn": "DQN", "ddqn": "Double DQN", "ddqn_per": "Double DQN + PER", "improved": "improved"}

#: The collision reward of the paper's task ("a great penalty value", Section IV).
PAPER_COLLISION = -50.0


def check_learner(name: str) -> str:
    """``name`` if it is one of :data:`LEARNERS`, else a ValueError that lists them."""
    if name not in LEARNERS:
        raise ValueError(f"unknown learner {name!r}; choose one of {', '.join(LEARNERS)}")
    return name


def paper_task(port_map=None, wind: str = "medium", wind_seed: int = 0, collision: float = PAPER_COLLISION,
               wind_direction: str | None = None, expansion_depth: int | None = None):
    """The paper's task: a port (default the bundled marina) under wind, with the rule's expansion.

    Medium wind with its zones drawn at random (``wind_seed``), the expansion depth of
    :func:`portdock.world.expansion.choose_depth` unless given, and a collision reward of -50:
    with the default -10, deep expansion can make crashing optimal (chapter 9 shows it).
    """
    from ..world.ports import bundled
    from ..world.env import PortDockingEnv
    from ..world.model import Rewards

    port_map = bundled() if port_map is None else port_map
    return PortDockingEnv(port_map, wind=wind, wind_seed=wind_seed, wind_direction=wind_direction,
                          expansion_depth=expansion_depth, rewards=Rewards(collision=collision))


#: The settings every arm shares, as changes to :func:`portdock.learn.presets.reward_alone_config`
#: (see TABLE_II): the table network stepped by SGD at α = 0.5, 8 updates of 64 per step of the
#: 16 episodes, a memory that keeps the whole budget, ε falling from 1 to 0.1 over the first 5 %
#: of it, episodes from the map's own starts, and **no help**: the environment's reward alone.
#: The help of chapter 8 (``potential="chart_q"``, the windless plan's action values) is a
#: labelled condition (:data:`portdock.learn.config.HELP`), never the default.
BASE = dict(REWARD_ALONE)

def default_budget(port_map) -> int:
    """The training budget (env steps per learner) for a port: 200 per water cell, at least 300 000.

    A cap, not a target: the command line and :func:`train` with ``stop="best"`` stop as
    soon as the learner counts as near-optimal on the exact score. The marina (2 540 water
    cells) gets 508 000: the reward-alone learner needs a median of about 250 000 there
    (``benchmarks/reward_alone.py``). Small ports get the floor: on a generated 20 x 28
    port of 390 water cells under medium wind, Double DQN + PER from the reward alone
    counted at 100 000 to 160 000 env steps (3 seeds), past a cap of 200 per water cell.
    """
    return int(max(300_000, 200 * int(np.asarray(port_map.water).sum())))


#: The discounts :func:`choose_gamma` tries, in order.
GAMMAS = (0.99, 0.995, 0.999)


def choose_gamma(env, candidates=GAMMAS, horizon: int | None = None) -> float:
    """The discount to train with on ``env``: the first of ``candidates`` whose optimum is near-optimal.

    A learner maximizes the discounted return, but is scored on the undiscounted one. On
    most ports the optimum of γ = 0.99 also docks near-optimally; on some small ones under
    wind it does not (its optimum loiters: a long detour discounted away is worth less than
    the drift penalties on the way), and no learner with that γ could count. This is chosen
    before training, from the port's model, by value iteration (a choice of the objective,
    not help to the learner: the learner never sees the values). The last candidate is
    returned when none is near-optimal. ``horizon``: the time limit of the score.
    """
    from ..exact.evaluation import Scorer
    from ..exact.values import q_value_iteration

    env = env.unwrapped
    scorer = Scorer(env, horizon=horizon)
    for gamma in candidates:
        if scorer(q_value_iteration(env, gamma).argmax(axis=1)).near_optimal:
            return float(gamma)
    return float(candidates[-1])


def port_config(learner: str, env, **changes) -> DQNConfig:
    """The default config of arm ``learner`` for the task ``env``: its port's budget, :func:`choose_gamma`'s γ."""
    if "gamma" not in changes:
        horizon = changes.get("max_episode_steps", DQNConfig.max_episode_steps)
        changes["gamma"] = choose_gamma(env, horizon=horizon)
    return learner_config(learner, env.unwrapped.port_map, **changes)


def base_config(port_map=None, **changes) -> DQNConfig:
    """The settings all four arms share, for ``port_map`` (budget :func:`default_budget`), with ``changes``."""
    budget = {} if port_map is None else {"total_steps": default_budget(port_map)}
    return book_config(**{**BASE, **budget, **changes})


#: What each arm changes in :func:`base_config`.
ARM_CHANGES = {"dqn": {"target": "dqn", "prioritized": False},
               "ddqn": {"target": "double", "prioritized": False},
               "ddqn_per": {"target": "double", "prioritized": True},
               "improved": {"target": "double", "prioritized": True, "epsilon": "paper"}}


def learner_config(learner: str, port_map=None, **changes) -> DQNConfig:
    """The :class:`DQNConfig` of arm ``learner`` (the members' config for ``improved``)."""
    return base_config(port_map, **{**ARM_CHANGES[check_learner(learner)], **changes})


def improved_pbt(seed: int = 0, **changes) -> PBTConfig:
    """The improved learner's Population Based Training (see :data:`TABLE_II`)."""
    lr = BASE["learning_rate"]
    base = dict(members=10, interval=1_250, truncation=0.2, perturb=(0.8, 1.2), lr_range=(lr / 2, lr * 1.5),
                eval_episodes=10, ranking="returns", seed=seed)
    return PBTConfig(**{**base, **changes})


class Trained(NamedTuple):
    """What :func:`train` returns."""

    learner: str
    policies: np.ndarray
    """``(M, S)`` the greedy policy of every learner (member) at the end"""
    histories: list
    """one :class:`portdock.learn.dqn.DQN` history per learner"""
    best: int
    """the learner whose run counted as near-optimal first (else the best final worst-start score)"""
    seconds: float
    """wall clock of training and evaluation"""
    extra: dict
    """for ``improved``: the PBT ``lineage``, ``lr_history``, ``eval_history`` and ``schedule`` of ``best``"""
    agent: object = None
    """the trained :class:`DQN` or :class:`PBT` (None when loaded from the cache)"""


def populations_for(learner: str, seeds) -> list:
    """How :func:`train` groups ``seeds``: one stacked :class:`DQN`, or one PBT population per seed."""
    seeds = [int(s) for s in ([seeds] if np.isscalar(seeds) else seeds)]
    return [[s] for s in seeds] if learner == "improved" else [seeds]


def best_learner(histories) -> int:
    """The learner whose run counted as near-optimal first, else the one with the best final worst-start score."""
    hits = [first_near_optimal(h) for h in histories]
    reached = [i for i, h in enumerate(hits) if h is not None]
    if reached:
        return min(reached, key=lambda i: hits[i]["step"])
    return int(np.argmax([min(h["eval/score"][-1]) if h["eval/score"] else -np.inf for h in histories]))


def _stopper(stop: str):
    if stop not in ("none", "best", "median", "all"):
        raise ValueError(f"stop must be 'none', 'best', 'median' or 'all', got {stop!r}")

    def should_stop(histories) -> bool:
        if stop == "none":
            return False
        hits = sum(first_near_optimal(h) is not None for h in histories)
        need = {"best": 1, "median": (len(histories) + 1) // 2, "all": len(histories)}[stop]
        return hits >= need
    return should_stop


def _seeds(seeds) -> list[int]:
    """``seeds`` (one or several) as a list of ints."""
    return [int(s) for s in ([seeds] if np.isscalar(seeds) else seeds)]


def _arguments(env, learner: str, config, seeds) -> tuple:
    """``(config, seeds)`` of :func:`train`: the arm's default config for the task's port, seeds as ints."""
    check_learner(learner)
    config = port_config(learner, env) if config is None else config
    return config, _seeds(seeds)


def _check_resumed(path, found, wanted, found_pbt=None, wanted_pbt=None) -> None:
    """Refuse to continue a checkpoint written with other settings (one line, what to do)."""
    if found != wanted or found_pbt != wanted_pbt:
        raise ValueError(f"the checkpoint {path} was written with other settings; remove it to start afresh")


def _resumed(env, learner: str, seeds, config, pbt, path):
    """The learner of the checkpoint at ``path``, refused if it contradicts the settings given (None: any)."""
    if learner == "improved":
        runner = PBT.load(path, env)
        seed = runner.pbt.seed if seeds is None else seeds[0]
        wanted = dataclasses.replace(runner.pbt if pbt is None else pbt, seed=seed)
        _check_resumed(path, runner.config, runner.config if config is None else config, runner.pbt, wanted)
        return runner
    runner = DQN.load(path, env)
    _check_resumed(path, runner.config, runner.config if config is None else config)
    if seeds is not None and runner.seeds != seeds:
        raise ValueError(f"the checkpoint {path} holds seeds {runner.seeds}, not {seeds}; remove it to start afresh")
    return runner


def _runner(env, learner: str, seeds, config, pbt, resume_from):
    """The learner :func:`train` trains: the checkpoint at ``resume_from`` if there is one, else a new one."""
    from pathlib import Path

    check_learner(learner)
    seeds = None if seeds is None else _seeds(seeds)
    if learner == "improved" and seeds is not None and len(seeds) != 1:
        raise ValueError(f"the improved learner trains one population per call: give one seed, got {seeds}")
    if resume_from is not None and Path(resume_from).is_file():
        return _resumed(env, learner, seeds, config, pbt, resume_from)
    config, seeds = _arguments(env, learner, config, [0] if seeds is None else seeds)
    if learner == "improved":
        pbt = improved_pbt(seeds[0]) if pbt is None else dataclasses.replace(pbt, seed=seeds[0])
        return PBT(env, config, pbt)
    return DQN(env, config, seeds=seeds)


def train(env, learner: str = "improved", seeds=(0,), config: DQNConfig | None = None,
          pbt: PBTConfig | None = None, until: int | None = None, stop: str = "none", progress: bool = True,
          checkpoint_path=None, checkpoint_every: int | None = None, resume: bool = False, record=None,
          command=None, on_start=None) -> Trained:
    """Train arm ``learner`` on ``env``; returns a :class:`Trained`. The one way every command trains.

    For ``dqn``, ``ddqn`` and ``ddqn_per`` one learner per seed, all stacked in one
    :class:`DQN`; for ``improved`` one population of ``pbt.members`` members (its
    :class:`PBTConfig` seed is the given seed; give one seed). ``config`` defaults to
    :func:`learner_config` for the task's port, ``until`` to its budget. ``stop``:
    ``"none"`` trains the whole budget, ``"best"`` stops once one learner counts as
    near-optimal, ``"median"`` once half of them do, ``"all"`` once all do.

    With ``checkpoint_path`` the run is saved every ``checkpoint_every`` env steps, at the
    end and on Ctrl-C or SIGTERM (:func:`portdock.learn.runs.signal_guard`), which then
    raises :class:`portdock.learn.runs.Interrupted`; ``resume=True`` continues the
    checkpoint there, if there is one, for any learner (a PBT population included): its
    settings must be those given, and ``seeds``, ``config`` or ``pbt`` given as None are
    the checkpoint's. ``record``: a path where the run's record
    (:func:`portdock.learn.runs.run_record`, with ``command``, the arguments after
    ``python -m portdock``) is written when training ends or is interrupted.
    ``on_start(runner)`` is called once the learner is built or loaded, before it trains.
    """
    should_stop = _stopper(stop)
    t0 = time.perf_counter()
    runner = _runner(env, learner, seeds, config, pbt, checkpoint_path if resume else None)
    if on_start is not None:
        on_start(runner)
    budget = runner.config.total_steps if until is None else int(until)
    try:
        runner.run(until=until, progress=progress, stop=lambda r: should_stop(r.histories),
                   checkpoint_path=checkpoint_path, checkpoint_every=checkpoint_every)
    except Interrupted:
        if record is not None:
            write_record(record, runner, "interrupted", checkpoint_path, budget, command)
        raise
    if record is not None:
        write_record(record, runner, "finished", checkpoint_path, budget, command)
    seconds = time.perf_counter() - t0
    best = best_learner(runner.histories)
    extra = {}
    if learner == "improved":
        extra = {"lineage": runner.lineage, "lr_history": runner.lr_history, "eval_history": runner.eval_history,
                 "schedule": runner.schedule_of(best)}
    return Trained(learner, runner.greedy_policies(), runner.histories, best, seconds, extra, runner)


def train_cached(env, learner: str = "improved", seeds=(0,), config: DQNConfig | None = None,
                 pbt: PBTConfig | None = None, until: int | None = None, stop: str = "none",
                 progress: bool = True, cache=None) -> Trained:
    """:func:`train`, or the same agent from the cache if it was trained before.

    The key covers the task, the learner, its settings, the seeds, ``until``, ``stop``
    and the learning code (:mod:`portdock.learn.cache`). A cached entry is re-scored exactly
    before use; one that is unreadable or scores differently is retrained with a warning.
    A cache folder that cannot be written warns once and the agent is simply not stored.
    """
    from . import cache as cache_mod
    from ..files import task_fingerprint
    from ..exact.evaluation import Scorer
    from ..provenance import source_hash

    config, seeds = _arguments(env, learner, config, seeds)
    if learner == "improved":
        pbt = improved_pbt(seeds[0]) if pbt is None else dataclasses.replace(pbt, seed=seeds[0])
    store = cache_mod.AgentCache() if cache is None else cache
    key = cache_mod.entry_key(task=task_fingerprint(env.unwrapped.model), learner=learner,
                              config=config.to_json(), pbt=dataclasses.asdict(pbt) if pbt else None,
                              seeds=seeds, until=until, stop=stop, source=source_hash())
    scorer = Scorer(env.unwrapped, horizon=config.max_episode_steps)

    def rescore(policies):
        return [float(s.score.min()) for s in scorer.many(policies)]

    entry = store.load(key, rescore=rescore)
    if entry is not None:
        return Trained(learner, entry["policies"], entry["histories"], best_learner(entry["histories"]), entry["seconds"],
                       entry["extra"], None)
    result = train(env, learner, seeds, config, pbt, until, stop, progress)
    try:
        store.store(key, result.policies, rescore(result.policies), result.histories, result.extra, result.seconds)
    except cache_mod.CacheError as err:
        warnings.warn(f"{err}; the trained agent is not cached", stacklevel=2)
    return result
