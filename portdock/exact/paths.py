"""Paths on the grid: shortest water paths (A*, Dijkstra) and the paths a policy sails.

:func:`astar` (and :func:`dijkstra_costs`, its check) are the classical planners the paper's
introduction compares against; :func:`nominal_path` and :func:`rollout` follow a policy.

Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

import heapq

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from ..world.expansion import expansion_layers, layer_penalties
from ..world.portmap import NEIGHBOURS, NoWaterRouteError, PortMap
from ..validate import as_model

from .values import deterministic_actions, horizon_of

__all__ = ["astar", "cost_map", "dijkstra_costs", "nominal_path", "path_cost", "rollout"]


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
    start = port_map.starts[0] if start is None else port_map.as_cell(start, "start")
    goal = port_map.goal if goal is None else port_map.as_cell(goal, "goal")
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
    source = port_map.starts[0] if source is None else port_map.as_cell(source, "source")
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


# -- paths of a policy ---------------------------------------------------------------
def nominal_path(env, policy, start=None, max_steps: int | None = None) -> list[tuple[int, int]]:
    """The path a deterministic policy takes when the wind happens not to push (k = 0).

    Follows the most likely outcome of each step until docking, collision, a repeated
    cell (the policy loops) or ``max_steps``.
    """
    m = as_model(env)
    acts = deterministic_actions(policy, m, "nominal_path")
    if start is None:
        cell = m.port_map.starts[0]
    elif isinstance(start, (int, np.integer)):
        cell = m.port_map.starts[int(start)]  # an index into the map's starts, as in reset()
    else:
        cell = tuple(int(v) for v in start)
    if max_steps is not None and (isinstance(max_steps, bool) or max_steps < 1):
        raise ValueError(f"max_steps must be a positive number of steps (or None: the horizon), got {max_steps!r}")
    path, seen = [cell], {cell}
    for _ in range(max_steps if max_steps is not None else horizon_of(env, None)):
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
    acts = deterministic_actions(policy, as_model(env), "rollout")
    options = None if start is None else {"start": start}
    _, info = env.reset(seed=seed, options=options)
    m = as_model(env)
    cells, total = [info["cell"]], 0.0
    for _ in range(horizon_of(env, None)):
        _, r, term, trunc, info = env.step(int(acts[m.state(cells[-1])]))
        cells.append(info["cell"])
        total += r
        if term or trunc:
            break
    return cells, total, info["event"]
