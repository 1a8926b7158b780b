"""Reference planners and exact solvers.

- :func:`astar` (and :func:`dijkstra_costs`, its check): shortest paths on the expanded
  cost map, the classical planners the paper's introduction compares against.
- :func:`value_iteration`: optimal values and policy of the windy MDP from its exact
  model (:class:`portdock.model.PortModel`).
- :func:`evaluate_policy` and :func:`policy_statistics`: the exact expected return,
  success and collision probability of any policy under the time limit, with no sampling
  noise. Every learned policy in the book is scored with them.
- :func:`exact_planning_cost`: what value iteration will cost on a grid (time and memory),
  known before the model is built, and :data:`MAX_EXACT_CELLS`, the size up to which the
  command line plans exactly without being told to go further.

Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

import contextlib
import heapq
import math
import time
from typing import NamedTuple

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from .env import time_limit
from .expansion import expansion_layers, layer_penalties
from .maps import NEIGHBOURS, NoWaterRouteError, PortMap
from .model import ACTION_NAMES, COLLIDED, DOCKED, PortModel

__all__ = [
    "astar",
    "dijkstra_costs",
    "path_cost",
    "cost_map",
    "value_iteration",
    "q_value_iteration",
    "evaluate_policy",
    "policy_statistics",
    "policy_statistics_many",
    "policy_values",
    "PolicyStats",
    "uniform_policy",
    "nominal_path",
    "rollout",
    "exact_planning_cost",
    "PlanningCost",
    "MAX_EXACT_CELLS",
    "progress_bars",
]


# -- shortest paths ------------------------------------------------------------------
def cost_map(port_map: PortMap, expansion_depth: int = 0, layer_penalty: float = 0.5) -> np.ndarray:
    """Cost of entering each cell: 1 per step plus the expansion penalty; ``inf`` on land."""
    layers = expansion_layers(port_map.land, expansion_depth)
    cost = 1.0 + layer_penalties(layers, expansion_depth, layer_penalty)
    cost[port_map.goal] = 1.0
    return np.where(port_map.land, np.inf, cost)


def astar(port_map: PortMap, start=None, goal=None, *, cost: np.ndarray | None = None,
          expansion_depth: int = 0, layer_penalty: float = 0.5) -> list[tuple[int, int]]:
    """A* over 4-connected water cells: the cheapest path from ``start`` to ``goal``.

    ``start`` defaults to the map's first start, ``goal`` to its berth. ``cost`` is the
    cost of entering each cell (``inf`` = blocked); by default :func:`cost_map` with the
    given expansion, so on a bare map it is the shortest water path in steps. The
    heuristic is the Manhattan distance times the cheapest cell cost, which never
    overestimates, so the path is optimal. Returns the cells, both ends included.
    """
    start = port_map.starts[0] if start is None else port_map._as_cell(start, "start")
    goal = port_map.goal if goal is None else port_map._as_cell(goal, "goal")
    if cost is None:
        cost = cost_map(port_map, expansion_depth, layer_penalty)
    cost = np.asarray(cost, dtype=np.float64)
    if cost.shape != port_map.shape:
        raise ValueError(f"cost has shape {cost.shape}, the map {port_map.shape}")
    finite = cost[np.isfinite(cost)]
    if finite.size and finite.min() < 0:
        raise ValueError("A* needs non-negative cell costs")
    h_scale = float(finite.min()) if finite.size else 0.0
    h, w = port_map.shape

    def heuristic(cell):
        return h_scale * (abs(cell[0] - goal[0]) + abs(cell[1] - goal[1]))

    g = {start: 0.0}
    parent = {start: None}
    frontier = [(heuristic(start), 0.0, start)]
    closed = set()
    while frontier:
        _, g_cell, cell = heapq.heappop(frontier)
        if cell in closed:
            continue
        if cell == goal:
            path = []
            while cell is not None:
                path.append(cell)
                cell = parent[cell]
            return path[::-1]
        closed.add(cell)
        for dr, dc in NEIGHBOURS:
            nxt = (cell[0] + dr, cell[1] + dc)
            if not (0 <= nxt[0] < h and 0 <= nxt[1] < w) or not np.isfinite(cost[nxt]):
                continue
            g_new = g_cell + cost[nxt]
            if g_new < g.get(nxt, np.inf):
                g[nxt], parent[nxt] = g_new, cell
                heapq.heappush(frontier, (g_new + heuristic(nxt), g_new, nxt))
    raise NoWaterRouteError(f"no water route from {start} to {goal}")


def path_cost(path, cost: np.ndarray) -> float:
    """Sum of the entry costs of a path's cells after the first."""
    return float(sum(cost[c] for c in path[1:]))


def dijkstra_costs(port_map: PortMap, source=None, cost: np.ndarray | None = None) -> np.ndarray:
    """Cheapest cost from ``source`` (default: first start) to every cell, by scipy's Dijkstra.

    The graph's edge ``a -> b`` weighs ``cost[b]``; the result is ``(H, W)`` with ``inf``
    where unreachable. It is the independent check of :func:`astar`.
    """
    source = port_map.starts[0] if source is None else port_map._as_cell(source, "source")
    cost = cost_map(port_map) if cost is None else np.asarray(cost, dtype=np.float64)
    h, w = port_map.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, weights = [], [], []
    for dr, dc in NEIGHBOURS:
        r0, r1 = max(0, -dr), h - max(0, dr)
        c0, c1 = max(0, -dc), w - max(0, dc)
        a = idx[r0:r1, c0:c1]
        b = idx[r0 + dr:r1 + dr, c0 + dc:c1 + dc]
        wb = cost[r0 + dr:r1 + dr, c0 + dc:c1 + dc]
        ok = np.isfinite(wb) & np.isfinite(cost[r0:r1, c0:c1])
        rows.append(a[ok]), cols.append(b[ok]), weights.append(wb[ok])
    graph = sparse.csr_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w, h * w)
    )
    dist = csgraph.dijkstra(graph, directed=True, indices=idx[source])
    return dist.reshape(h, w)


# -- the exact MDP solvers -----------------------------------------------------------
def _model(env) -> PortModel:
    """The :class:`PortModel` behind an env (wrapped or not), or the model itself."""
    if isinstance(env, PortModel):
        return env
    model = getattr(getattr(env, "unwrapped", env), "model", None)
    if not isinstance(model, PortModel):
        raise TypeError(f"expected a PortDockingEnv or PortModel, got {type(env).__name__}")
    return model


def _horizon(env, horizon: int | None) -> int:
    """The time limit: given, else the env's ``TimeLimit``, else the default (400)."""
    if horizon is not None:
        if int(horizon) != horizon or horizon < 1:
            raise ValueError(f"horizon must be a positive whole number of steps, got {horizon!r}")
        return int(horizon)
    return time_limit(env)


def _check_gamma(gamma: float) -> float:
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")
    return float(gamma)


# -- what exact planning costs ---------------------------------------------------------
#: Grid cells (states) up to which the command line plans exactly without ``--max-cells``:
#: a 400 x 400 grid, about a minute of value iteration per solve on a 2-core x86_64 machine
#: (:func:`exact_planning_cost`); the bundled marina has 3 500 cells.
MAX_EXACT_CELLS = 160_000
#: Seconds of one value-iteration sweep per state (its 12 outcomes per action): 0.20 to
#: 0.29 microseconds measured on a 2-core x86_64 machine, numpy on one thread.
SWEEP_SECONDS_PER_STATE = 3.0e-7
#: Peak bytes per state of building the exact model's tables and one value iteration
#: (measured: about 1.5 kB; the tables themselves keep 0.4 kB).
BYTES_PER_STATE = 2_000


class PlanningCost(NamedTuple):
    """What one exact solve (the model's tables and a value iteration) is expected to cost."""

    cells: int
    """states of the grid, land included (value iteration sweeps them all)"""
    sweeps: int
    """sweeps of value iteration: about one per step of the longest water route (or of the
    grid's height plus width, where the routes are not known yet), plus 100"""
    seconds: float
    """expected seconds of one value iteration (machines differ 2x)"""
    bytes: int
    """expected peak memory in bytes"""


def exact_planning_cost(port_map_or_shape) -> PlanningCost:
    """Estimate the time and memory of exact planning on a map, or on a grid shape.

    A sweep of value iteration backs up every state once (``S`` states, 12 outcomes per
    action); the values travel about one cell per sweep, so it converges in about as many
    sweeps as the longest water route to the berth has steps, plus some for the wind's
    drift (measured: 240 to 340 sweeps where that route has 233 steps, 310 to 450 where it
    has 467). Given only a ``(rows, cols)`` shape, as before an image is decoded, the route
    length is taken as ``rows + cols``. No model is built, so this is cheap for any size.
    """
    if isinstance(port_map_or_shape, PortMap):
        rows, cols = port_map_or_shape.shape
        dist = port_map_or_shape.water_distance()
        longest = float(dist[np.isfinite(dist)].max())
    else:
        rows, cols = (int(v) for v in port_map_or_shape)
        longest = float(rows + cols)
    cells = rows * cols
    sweeps = int(longest) + 100
    return PlanningCost(cells, sweeps, SWEEP_SECONDS_PER_STATE * cells * sweeps, BYTES_PER_STATE * cells)


# -- progress --------------------------------------------------------------------------
#: Seconds a value iteration runs before it shows a progress bar.
PROGRESS_DELAY = 2.0
_progress = {"enabled": True}


@contextlib.contextmanager
def progress_bars(enabled: bool = True):
    """Within this block, long value iterations show a progress bar (``enabled``) or not.

    A bar appears only once a solve has run for :data:`PROGRESS_DELAY` seconds, so short
    solves (every port of the book) print nothing; the command line's ``--no-progress``
    turns bars off altogether.
    """
    before = _progress["enabled"]
    _progress["enabled"] = bool(enabled)
    try:
        yield
    finally:
        _progress["enabled"] = before


class _SweepProgress:
    """A progress bar for value iteration, on the log scale of its largest change.

    The largest change falls roughly geometrically from its first value to ``tol``, so
    ``log(first / change) / log(first / tol)`` is the fraction done.
    """

    def __init__(self, tol: float, desc: str):
        self.tol, self.desc = tol, desc
        self.t0 = time.perf_counter()
        self.first = None
        self.bar = None
        self.enabled = _progress["enabled"]

    def update(self, sweep: int, change: float) -> None:
        if not self.enabled:
            return
        if self.first is None and change > 0 and math.isfinite(change):
            self.first = max(change, self.tol * 10)
        if self.bar is None:
            if time.perf_counter() - self.t0 < PROGRESS_DELAY:
                return
            from tqdm.auto import tqdm

            self.bar = tqdm(total=100, desc=self.desc, unit="%", leave=False,
                            bar_format="{desc}: {percentage:3.0f}%|{bar}| [{elapsed}<{remaining}{postfix}]")
        if self.first is not None and change > 0 and math.isfinite(change):
            done = math.log(self.first / max(change, self.tol)) / math.log(self.first / self.tol)
            target = int(100 * min(max(done, 0.0), 1.0))
            if target > self.bar.n:
                self.bar.update(target - self.bar.n)
        self.bar.set_postfix_str(f"sweep {sweep}", refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def q_value_iteration(env, gamma: float = 0.99, tol: float = 1e-9, max_iter: int = 100_000):
    """Optimal action values ``Q*`` ``(S, 4)`` by value iteration on the exact model.

    Iterates ``Q(s,a) = sum_k p_k [r_k + gamma (1 - done_k) max_a' Q(s'_k, a')]`` until
    the largest change is below ``tol``. Land cells have value 0. With ``gamma = 1`` this
    is the stochastic shortest path problem; it converges because every start can reach
    the berth, and a cell that cannot ends by collision rather than sail forever. A solve
    that runs longer than :data:`PROGRESS_DELAY` seconds shows a progress bar (see
    :func:`progress_bars`); :func:`exact_planning_cost` says beforehand how long it takes.
    """
    m = _model(env)
    gamma = _check_gamma(gamma)
    r_bar = m.expected_reward()
    cont = m.prob * gamma * ~m.terminal  # (S, A, K)
    v = np.zeros(m.n_states)
    progress = _SweepProgress(tol, f"value iteration ({m.shape[0]} x {m.shape[1]} grid)")
    try:
        for sweep in range(max_iter):
            q = r_bar + (cont * v[m.next_state]).sum(axis=-1)
            v_new = q.max(axis=1)
            change = np.max(np.abs(v_new - v))
            if change < tol:
                return q
            v = v_new
            progress.update(sweep + 1, float(change))
    finally:
        progress.close()
    raise RuntimeError(f"value iteration did not converge in {max_iter} sweeps (gamma={gamma})")


def value_iteration(env, gamma: float = 0.99, tol: float = 1e-9, max_iter: int = 100_000):
    """Optimal state values and a greedy optimal policy: ``(values, policy)``.

    Both are arrays over states ``s = row * W + col`` (reshape to the map with
    ``.reshape(port_map.shape)``). Ties go to the lowest action index.
    """
    q = q_value_iteration(env, gamma, tol, max_iter)
    return q.max(axis=1), q.argmax(axis=1)


def uniform_policy(env) -> np.ndarray:
    """The uniform-random policy ``(S, 4)``, the baseline of the learners' score."""
    return np.full((_model(env).n_states, 4), 0.25)


def _deterministic(policy, model, who: str) -> np.ndarray:
    """``policy`` as ``(S,)`` integer actions, or a clear error (a stochastic ``(S, A)`` one, say)."""
    acts = np.asarray(policy)
    if acts.shape == model.shape:  # an (H, W) grid of actions, as evaluate_policy accepts
        acts = acts.reshape(-1)
    if acts.shape != (model.n_states,) or not np.issubdtype(acts.dtype, np.integer):
        raise ValueError(f"{who} needs a deterministic policy, {model.n_states} integer actions (one per "
                         f"state); got an array of shape {acts.shape} and dtype {acts.dtype}")
    if acts.size and (acts.min() < 0 or acts.max() >= 4):
        raise ValueError(f"{who}: a policy's actions must be 0..3 ({', '.join(ACTION_NAMES)}), "
                         f"got [{acts.min()}, {acts.max()}]")
    return acts


def _as_distribution(m: PortModel, policy) -> np.ndarray:
    """A policy as ``(S, 4)`` action probabilities, with clear errors on bad input."""
    policy = np.asarray(policy)
    S = m.n_states
    if policy.shape == (S,) or policy.shape == m.shape:
        return np.eye(4)[_deterministic(policy, m, "evaluating one action per state")]
    if policy.shape == (S, 4) or policy.shape == m.shape + (4,):
        pi = policy.reshape(S, 4).astype(np.float64)
        water = ~m.port_map.land.ravel()
        if pi.min() < 0 or not np.allclose(pi[water].sum(axis=1), 1.0, atol=1e-6):
            raise ValueError("a stochastic policy holds probabilities >= 0 summing to 1 per state")
        return pi
    raise ValueError(
        f"policy must have shape ({S},) (an action per state) or ({S}, 4) (action "
        f"probabilities per state), got {policy.shape}"
    )


class PolicyStats(NamedTuple):
    """Exact outcome of a policy from each start (arrays ordered like ``port_map.starts``)."""

    returns: np.ndarray
    """expected episode return (discounted by ``gamma``) within the time limit"""
    success: np.ndarray
    """probability of docking within the time limit"""
    collision: np.ndarray
    """probability of hitting land within the time limit"""
    steps: np.ndarray
    """expected episode length in steps (truncated episodes count the full limit)"""


def _finite_horizon(m: PortModel, pi: np.ndarray, gamma: float, horizon: int,
                    tol: float = 1e-12) -> np.ndarray:
    """Backups ``V_{t+1} = sum_a pi sum_k p [r + gamma (1-done) V_t(s')]``, ``horizon`` times.

    Four value channels at once: return, docking, collision and step indicators (the
    last three undiscounted). The policy's transition matrix is sparse (at most 12
    successors per state), so each backup is one sparse product. Stops early once no
    value changes by more than ``tol`` (the remaining backups could move it by at most
    ``horizon * tol``). Returns ``(S, 4)``.
    """
    return _finite_horizon_many(m, pi[None], gamma, horizon, tol)[0]


def _finite_horizon_many(m: PortModel, pis: np.ndarray, gamma: float, horizon: int,
                         tol: float = 1e-12) -> np.ndarray:
    """:func:`_finite_horizon` of ``M`` policies ``(M, S, 4)`` at once: ``(M, S, 4)``.

    The ``M`` transition matrices form one block-diagonal sparse matrix, so a backup of
    all policies is one sparse product (its cost is mostly the call, not the arithmetic).
    Each policy stops on its own test, as it would alone: once its values change by no
    more than ``tol``, they are kept as they were then, so every policy's result is, to
    the bit, what it gets evaluated alone.
    """
    M, S = pis.shape[0], m.n_states
    p = (m.prob[None] * pis[..., None]).reshape(M, S, -1)  # joint probability of action and outcome
    reward = np.stack(
        [m.reward, m.event == DOCKED, m.event == COLLIDED, np.ones_like(m.reward)], axis=-1
    ).reshape(S, -1, 4)
    r_bar = (p[..., None] * reward).sum(axis=2).reshape(M * S, 4)  # expected one-step indicators
    alive = p * (~m.terminal).reshape(S, -1)
    rows = np.repeat(np.arange(M * S), alive.shape[2])
    cols = (m.next_state.reshape(S, -1)[None] + S * np.arange(M)[:, None, None]).ravel()
    P = sparse.csr_matrix((alive.ravel(), (rows, cols)), shape=(M * S, M * S))
    P.eliminate_zeros()
    discount = np.array([gamma, 1.0, 1.0, 1.0])
    v, diff = np.zeros((M * S, 4)), np.empty((M * S, 4))
    result, done = np.zeros((M, S, 4)), np.zeros(M, dtype=bool)
    for _ in range(horizon):
        v_new = P @ v
        v_new *= discount
        v_new += r_bar  # V_{t+1} = r_bar + discount * P V_t
        np.subtract(v_new, v, out=diff)
        np.abs(diff, out=diff)
        if M == 1:  # one policy: one test
            if diff.max() <= tol:
                return v_new.reshape(1, S, 4)
            v = v_new
            continue
        change = diff.reshape(M, -1).max(axis=1)
        now = ~done & (change <= tol)
        if now.any():
            result[now] = v_new.reshape(M, S, 4)[now]
            done |= now
            if done.all():
                return result
        v = v_new
    result[~done] = v.reshape(M, S, 4)[~done]
    return result


def policy_values(env, policy, gamma: float = 1.0, horizon: int | None = None) -> np.ndarray:
    """Exact expected return of ``policy`` from every state within the time limit, ``(S,)``."""
    m = _model(env)
    pi = _as_distribution(m, policy)
    return _finite_horizon(m, pi, _check_gamma(gamma), _horizon(env, horizon))[:, 0]


def policy_statistics(env, policy, gamma: float = 1.0, horizon: int | None = None) -> PolicyStats:
    """Exact return, success and collision probability and length of ``policy`` per start."""
    m = _model(env)
    pi = _as_distribution(m, policy)
    v = _finite_horizon(m, pi, _check_gamma(gamma), _horizon(env, horizon))[m.start_states()]
    return PolicyStats(v[:, 0], v[:, 1], v[:, 2], v[:, 3])


#: :func:`policy_statistics_many` evaluates policies in groups of about this many states
#: in all (a speed knob with no effect on results): a backup of a small port costs mostly
#: its call, which a group shares, while on a large one a group would only wait for its
#: slowest member
GROUP_STATES = 4096


def policy_statistics_many(env, policies, gamma: float = 1.0, horizon: int | None = None) -> list[PolicyStats]:
    """:func:`policy_statistics` of each of ``policies`` (``(M, S)`` actions, or a list of
    policies of any accepted form): equal, to the bit, to evaluating them one by one.

    Policies of a small port are evaluated together, :data:`GROUP_STATES` states at a
    time, which is several times faster than one by one (the book's training harbour has
    216 states, so up to 18 policies share each backup).
    """
    m = _model(env)
    gamma, horizon = _check_gamma(gamma), _horizon(env, horizon)
    pis = np.stack([_as_distribution(m, p) for p in policies])
    group = max(1, GROUP_STATES // m.n_states)
    v = np.concatenate([_finite_horizon_many(m, pis[i:i + group], gamma, horizon)
                        for i in range(0, len(pis), group)])[:, m.start_states()]
    return [PolicyStats(x[:, 0], x[:, 1], x[:, 2], x[:, 3]) for x in v]


def evaluate_policy(env, policy, gamma: float = 1.0, horizon: int | None = None) -> np.ndarray:
    """The exact expected return of ``policy`` from each start, with no sampling noise.

    Args:
        env: a :class:`portdock.PortDockingEnv` (wrapped or not) or its ``PortModel``.
        policy: ``(S,)`` integer actions (deterministic) or ``(S, 4)`` probabilities
            (stochastic); ``(H, W)`` and ``(H, W, 4)`` are accepted too.
        gamma: discount; ``gamma=1`` gives the undiscounted episode return.
        horizon: the time limit; ``None`` reads it from the env's ``TimeLimit``
            wrapper, else uses ``DEFAULT_MAX_EPISODE_STEPS``.

    Returns:
        ``(len(port_map.starts),)`` array of expected returns.
    """
    return policy_statistics(env, policy, gamma, horizon).returns


# -- paths of a policy ---------------------------------------------------------------
def nominal_path(env, policy, start=None, max_steps: int | None = None) -> list[tuple[int, int]]:
    """The path a deterministic policy takes when the wind happens not to push (k = 0).

    Follows the most likely outcome of each step until docking, collision, a repeated
    cell (the policy loops) or ``max_steps``.
    """
    m = _model(env)
    acts = _deterministic(policy, m, "nominal_path")
    if start is None:
        cell = m.port_map.starts[0]
    elif isinstance(start, (int, np.integer)):
        cell = m.port_map.starts[int(start)]  # an index into the map's starts, as in reset()
    else:
        cell = tuple(int(v) for v in start)
    if max_steps is not None and (isinstance(max_steps, bool) or max_steps < 1):
        raise ValueError(f"max_steps must be a positive number of steps (or None: the horizon), got {max_steps!r}")
    path, seen = [cell], {cell}
    for _ in range(max_steps if max_steps is not None else _horizon(env, None)):
        s, a = m.state(cell), int(acts[m.state(cell)])
        cell = m.cell(m.next_state[s, a, 0])
        path.append(cell)
        if m.terminal[s, a, 0] or cell in seen:
            break
        seen.add(cell)
    return path


def rollout(env, policy, start=None, seed: int | None = None):
    """Sail one episode with a deterministic policy: ``(cells, total_reward, last_event)``.

    ``env`` is a (possibly wrapped) :class:`portdock.PortDockingEnv`; the wind is sampled
    from its generator, seeded by ``seed``.
    """
    acts = _deterministic(policy, _model(env), "rollout")
    options = None if start is None else {"start": start}
    _, info = env.reset(seed=seed, options=options)
    m = _model(env)
    cells, total = [info["cell"]], 0.0
    for _ in range(_horizon(env, None)):
        _, r, term, trunc, info = env.step(int(acts[m.state(cells[-1])]))
        cells.append(info["cell"])
        total += r
        if term or trunc:
            break
    return cells, total, info["event"]
