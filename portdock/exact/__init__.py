"""Reference planners and exact solvers (this facade gathers the names of the modules below).

- :func:`astar` (and :func:`dijkstra_costs`, its check): shortest paths on the expanded
  cost map, the classical planners the paper's introduction compares against.
- :func:`value_iteration`: optimal values and policy of the windy MDP from its exact
  model (:class:`portdock.world.model.PortModel`).
- :func:`evaluate_policy` and :func:`policy_statistics`: the exact expected return,
  success and collision probability of any policy under the time limit, with no sampling
  noise. Every learned policy in the book is scored with them.
- :func:`exact_planning_cost`: what value iteration will cost on a grid (time and memory),
  known before the model is built, and :data:`MAX_EXACT_CELLS`, the size up to which the
  command line plans exactly without being told to go further.

Every name lives in :mod:`~portdock.exact.paths`, :mod:`~portdock.exact.values`,
:mod:`~portdock.exact.cost` or :mod:`~portdock.exact.evaluation`. Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

from .paths import astar, cost_map, dijkstra_costs, nominal_path, path_cost, rollout  # noqa: F401
from .values import (GROUP_STATES, PolicyStats, evaluate_policy, horizon_of, policy_statistics,  # noqa: F401
                     policy_statistics_many, policy_values, q_value_iteration, uniform_policy, value_iteration)
from .evaluation import Score, Scorer, first_near_optimal  # noqa: F401
from .cost import (BYTES_PER_STATE, MAX_EXACT_CELLS, PROGRESS_DELAY, PlanningCost, SWEEP_SECONDS_PER_STATE,  # noqa: F401
                   exact_planning_cost, progress_bars)

__all__ = ["astar", "dijkstra_costs", "path_cost", "cost_map", "value_iteration", "q_value_iteration",
           "evaluate_policy", "policy_statistics", "policy_statistics_many", "policy_values", "PolicyStats",
           "uniform_policy", "nominal_path", "rollout", "exact_planning_cost", "PlanningCost", "MAX_EXACT_CELLS",
           "progress_bars", "Scorer", "Score", "first_near_optimal"]
