"""Voyages under wind: sampled episodes of a policy and exact re-plans (drawn by :mod:`portdock.plotting.voyages`).

A *voyage* is one sampled episode of a deterministic policy in a windy port: the cells the
vessel passed and how it ended (``"docked"``, ``"collided"`` or ``"timeout"``). The paper's
Fig. 5 draws such voyages for a policy trained without wind (it is pushed onto the piers)
and for one trained in the wind (it keeps clear). A *plan* is the exact answer for one
wind and expansion depth: the optimal policy by value iteration, its nominal paths from
the map's starts, and its exact outcome (docking and collision probabilities, steps) in
that wind without the expansion's penalties, so outcomes compare across depths and rewards.

- :func:`voyages` samples voyages, :func:`collision_share` counts the ones that crashed
  (:func:`portdock.plotting.voyages.draw_voyages` draws them);
- :func:`exact_plan` is the one value iteration behind chapter 9's table, its widgets and
  its animation (and chapter 10's reference route); :func:`portdock.plotting.voyages.draw_plan`
  draws a plan on its chart;
- :func:`optimal_voyage` is *the* voyage's length that chapters 3, 8 and 10 quote: the
  exact optimum of the paper's task, in expected moves and along its nominal path.

Introduced in chapter 9, *Wind and edge expansion in training*; used by chapter 10.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np

from .exact.paths import nominal_path, rollout
from .exact.values import PolicyStats, policy_statistics, value_iteration
from .world.env import PortDockingEnv
from .world.model import Rewards

__all__ = ["voyages", "collision_share", "Plan", "exact_plan", "VoyageLength", "optimal_voyage"]


def voyages(policy, env, start, n: int, seed: int = 0) -> list[tuple[list[tuple[int, int]], str]]:
    """``n`` sampled voyages of a deterministic ``policy`` from ``start``: ``(cells, event)`` each.

    Voyage ``i`` samples the wind with seed ``seed + i`` (:func:`portdock.exact.paths.rollout`),
    so the same arguments give the same voyages.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive number of voyages, got {n!r}")
    trips = []
    for i in range(int(n)):
        cells, _, event = rollout(env, policy, start=start, seed=seed + i)
        trips.append((cells, event))
    return trips


def collision_share(trips) -> float:
    """The share of ``trips`` (from :func:`voyages`) that ended on land."""
    if len(trips) == 0:
        raise ValueError("the collision share of no voyages is undefined")
    return float(np.mean([event == "collided" for _, event in trips]))


class VoyageLength(NamedTuple):
    """How long the optimal voyage from each start is (:func:`optimal_voyage`), in moves."""

    expected: np.ndarray
    """the expected number of moves to the end of an episode in the task's wind, per start"""
    nominal: np.ndarray
    """the moves of the nominal path (the wind never pushes), per start"""

    def text(self, which: str = "expected") -> str:
        """``"123 moves from S1 and 78 from S2"`` for ``which`` (``"expected"`` or ``"nominal"``)."""
        moves = getattr(self, which) if which in ("expected", "nominal") else None
        if moves is None:
            raise ValueError(f"which must be 'expected' or 'nominal', got {which!r}")
        parts = [f"{moves[0]:.0f} moves from S1"] + [f"{m:.0f} from S{i + 2}" for i, m in enumerate(moves[1:])]
        return " and ".join(parts) if len(parts) < 3 else ", ".join(parts[:-1]) + " and " + parts[-1]


def optimal_voyage(env=None) -> VoyageLength:
    """The length of the exact (undiscounted) optimum's voyage from each start of ``env``.

    ``env`` defaults to the paper's task on the bundled marina
    (:func:`portdock.learn.improved.paper_task`), the one the book trains on from chapter 8:
    every chapter that says how long the voyage is calls this, so no two pages can quote
    different lengths. ``expected`` counts the moves in the wind, as
    :func:`portdock.exact.values.policy_statistics` does; ``nominal`` those of the path the
    policy takes when the wind never pushes (:func:`portdock.exact.paths.nominal_path`).
    """
    if env is None:
        from .learn.improved import paper_task  # torch only where the default is needed

        env = paper_task()
    env = env.unwrapped
    policy = value_iteration(env, 1.0)[1]
    expected = policy_statistics(env, policy).steps
    starts = env.model.port_map.starts
    nominal = np.array([len(nominal_path(env, policy, s)) - 1 for s in starts], dtype=float)
    return VoyageLength(np.asarray(expected, dtype=float), nominal)


class Plan(NamedTuple):
    """The exact optimum for one wind and expansion depth (:func:`exact_plan`)."""

    level: str
    """the wind level (``"none"``, ``"low"``, ``"medium"``, ``"high"``, ``"mixed"``)"""
    direction: str | None
    """where the wind blows towards, or ``None`` for zones drawn at random"""
    env: PortDockingEnv
    """the task the optimum was computed on (wind, expansion layers, rewards)"""
    policy: np.ndarray
    """the optimal deterministic policy, one action per state"""
    paths: list
    """its nominal path from each of the map's starts"""
    outcome: PolicyStats
    """its exact returns, docking and collision probabilities and steps per start, sailing in
    the same wind without expansion (the dynamics alone decide success and collision)"""
    seconds: float
    """wall clock of value iteration, paths and evaluation"""


def exact_plan(port_map, level, direction=None, depth: int = 0, rewards: Rewards | None = None,
               wind_seed: int | None = None, gamma: float = 1.0) -> Plan:
    """Value iteration for ``port_map`` under wind ``level`` blowing towards ``direction``.

    ``depth`` expansion layers with ``rewards`` (default: the environment's) define the task;
    ``direction=None`` with a ``wind_seed`` draws the zones at random as the environment does.
    ``gamma=1`` (default) gives the undiscounted optimum.
    """
    t0 = time.perf_counter()
    wind = dict(wind=level, wind_direction=direction, wind_seed=wind_seed)
    env = PortDockingEnv(port_map, expansion_depth=depth, rewards=rewards or Rewards(), **wind)
    policy = value_iteration(env, gamma)[1]
    paths = [nominal_path(env, policy, s) for s in port_map.starts]
    outcome = policy_statistics(PortDockingEnv(port_map, **wind), policy)
    return Plan(level, direction, env, policy, paths, outcome, time.perf_counter() - t0)
