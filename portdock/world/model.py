"""The exact model of the docking MDP: rewards, one-step dynamics, and transition tables.

:class:`PortModel` is what the environment simulates and what the exact solvers read.
States are grid cells, numbered ``s = row * W + col``; actions are 0 up, 1 down, 2 left,
3 right. One step:

1. **Move** one cell in the action's direction. Off the grid, the vessel stays put.
   Into land: a *collision*; the episode ends.
2. On the berth: *docked*; the episode ends (a moored vessel does not drift).
3. Otherwise **drift** ``k`` cells downwind, ``k`` drawn from the level of the zone the
   move ended in (:data:`portdock.world.wind.DRIFT`), one cell at a time: off the grid it stops
   at the edge, into land it is a collision, onto the berth it docks.

The reward of a step is ``rewards.step`` plus ``rewards.goal`` on docking, plus
``rewards.collision`` on a collision, otherwise minus the expansion penalty of the cell
the step ends in (the berth has none).

The same dynamics are written twice: :meth:`PortModel.simulate` follows one vessel with
plain Python (it is what the single environment runs, and reads like the list above),
and :meth:`PortModel._build_tables` enumerates every outcome of every state and action
with numpy (what value iteration and the batched environment use). Tests check that the
two agree.

Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .expansion import expansion_layers, layer_penalties
from .portmap import PortMap
from .wind import MAX_DRIFT, WindField

__all__ = ["Rewards", "PortModel", "ACTIONS", "ACTION_NAMES"]

#: Action index -> (d_row, d_col): up, down, left, right.
ACTIONS = np.array([(-1, 0), (1, 0), (0, -1), (0, 1)])
#: Human-readable action names.
ACTION_NAMES = ("up", "down", "left", "right")

#: Outcome events recorded in the tables.
MOVED, DOCKED, COLLIDED = 0, 1, 2


@dataclass(frozen=True)
class Rewards:
    """The environment's reward, documented in :class:`portdock.PortDockingEnv`."""

    goal: float = 10.0
    """reward on reaching the berth"""
    step: float = -0.1
    """reward of every step (a cost, so negative)"""
    collision: float = -10.0
    """reward on hitting land (the episode ends)"""
    layer_penalty: float = 0.5
    """cost of entering the innermost expansion layer; outer layers cost less"""

    def __post_init__(self):
        # NaN or an infinite reward would make value iteration run its full budget and fail
        # (NaN compares false with every tolerance); a negative layer penalty would pay the
        # vessel for skirting land, which no expansion layer of the paper does
        for name in ("goal", "step", "collision", "layer_penalty"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
                    or not np.isfinite(value):
                raise ValueError(f"Rewards.{name} must be a finite number, got {value!r}")
            object.__setattr__(self, name, float(value))
        if self.layer_penalty < 0:
            raise ValueError(f"Rewards.layer_penalty must be >= 0 (a cost), got {self.layer_penalty}")


class PortModel:
    """Dynamics, rewards and exact transition tables of one port, wind and expansion.

    Attributes:
        port_map, wind, depth, rewards: what the model was built from.
        layers: ``(H, W)`` expansion layer of each cell (0 = none).
        penalty: ``(H, W)`` cost of entering each cell (0 on the berth).
        next_state, prob, reward, event: ``(S, 4, 3)`` tables over the drift ``k``:
            the state reached, its probability, the step's reward and the outcome
            (``MOVED``, ``DOCKED`` or ``COLLIDED``). Land cells are absorbing dummies.
        terminal: ``(S, 4, 3)`` boolean, the outcome ends the episode.
        cdf: ``(S, 4, 3)`` cumulative of ``prob`` over ``k``: a uniform ``u`` selects
            ``k = #{j < 2 : u >= cdf[..., j]}``.
    """

    def __init__(self, port_map: PortMap, wind: WindField, depth: int, rewards: Rewards):
        if wind.shape != port_map.shape:
            raise ValueError(f"wind field of shape {wind.shape} does not cover a {port_map.shape} map")
        self.port_map, self.wind, self.depth, self.rewards = port_map, wind, int(depth), rewards
        self.shape = port_map.shape
        self.n_states = port_map.land.size
        self.layers = expansion_layers(port_map.land, depth)
        self.penalty = layer_penalties(self.layers, depth, rewards.layer_penalty)
        self.penalty[port_map.goal] = 0.0
        self.drift_prob = wind.drift_probabilities()  # (H, W, 3)
        self.drift_vec = wind.drift_vectors()  # (H, W, 2)
        self.drift_cdf = np.cumsum(self.drift_prob, axis=-1)
        self._build_tables()

    # -- cells and states -----------------------------------------------------------
    def state(self, cell) -> int:
        """State index of a ``(row, col)`` cell."""
        return int(cell[0]) * self.shape[1] + int(cell[1])

    def cell(self, state: int) -> tuple[int, int]:
        """``(row, col)`` of a state index."""
        return divmod(int(state), self.shape[1])

    def start_states(self) -> np.ndarray:
        """State indices of the map's starts, in order."""
        return np.array([self.state(s) for s in self.port_map.starts])

    def water_states(self) -> np.ndarray:
        """State indices of every water cell connected to the berth, the berth excluded."""
        ok = self.port_map.reachable().ravel().copy()
        ok[self.state(self.port_map.goal)] = False
        return np.flatnonzero(ok)

    # -- the reference simulator ----------------------------------------------------
    def drift_steps(self, cell, u: float) -> int:
        """How many cells the wind pushes a vessel at ``cell``, for a uniform draw ``u``."""
        cdf = self.drift_cdf[cell]
        return int(u >= cdf[0]) + int(u >= cdf[1])  # not bool + bool: numpy ORs them

    def simulate(self, cell, action: int, u: float):
        """One step of one vessel: ``(next_cell, reward, terminated, event)``.

        ``u`` is a uniform draw in [0, 1) that decides the drift.
        """
        land, goal, rw = self.port_map.land, self.port_map.goal, self.rewards
        h, w = self.shape
        r, c = cell
        dr, dc = ACTIONS[action]
        nr, nc = r + dr, c + dc
        if not (0 <= nr < h and 0 <= nc < w):
            nr, nc = r, c  # bumped the edge of the chart: stay put
        if land[nr, nc]:
            return (r, c), rw.step + rw.collision, True, COLLIDED
        if (nr, nc) == goal:
            return (int(nr), int(nc)), rw.step + rw.goal, True, DOCKED
        k = self.drift_steps((nr, nc), u)
        wr, wc = self.drift_vec[nr, nc]
        for _ in range(k):
            pr, pc = nr + wr, nc + wc
            if not (0 <= pr < h and 0 <= pc < w):
                break  # drifted to the edge of the chart
            if land[pr, pc]:
                return (int(nr), int(nc)), rw.step + rw.collision, True, COLLIDED
            nr, nc = pr, pc
            if (nr, nc) == goal:
                return (int(nr), int(nc)), rw.step + rw.goal, True, DOCKED
        return (int(nr), int(nc)), rw.step - self.penalty[nr, nc], False, MOVED

    # -- the exact tables -----------------------------------------------------------
    def _build_tables(self) -> None:
        """Enumerate every (state, action, drift) outcome with vectorized numpy."""
        w = self.shape[1]
        land, rw = self.port_map.land, self.rewards
        goal = self.port_map.goal
        rr, cc = np.divmod(np.arange(self.n_states), w)
        S, A, K = self.n_states, 4, MAX_DRIFT + 1
        mr, mc, hit, docked = _moves(rr, cc, land, goal)  # 1. the move
        pos_r, pos_c, event = _drifts(mr, mc, hit, docked, self.drift_vec, land, goal, K)  # 2. the drift
        # the starting cell is the outcome of a collision on the move
        pos_r = np.where(hit[..., None], rr[:, None, None], pos_r)
        pos_c = np.where(hit[..., None], cc[:, None, None], pos_c)
        # 3. probabilities: drift from the cell the move ended in; none on hit or dock
        prob = self.drift_prob[mr, mc]  # (S, A, K)
        fixed = hit | docked
        prob = np.where(fixed[..., None], np.array([1.0, 0.0, 0.0]), prob)
        # 4. rewards
        reward = np.where(
            event == COLLIDED,
            rw.step + rw.collision,
            np.where(event == DOCKED, rw.step + rw.goal, rw.step - self.penalty[pos_r, pos_c]),
        )
        # land cells are never occupied: make them absorbing with zero reward
        on_land = land.ravel()
        next_state = pos_r * w + pos_c
        next_state[on_land] = np.arange(S)[on_land, None, None]
        reward[on_land] = 0.0
        prob[on_land] = np.array([1.0, 0.0, 0.0])
        event[on_land] = MOVED
        terminal = event != MOVED
        terminal[on_land] = True
        self.next_state = next_state.astype(np.int64)
        self.prob = prob
        self.reward = reward.astype(np.float64)
        self.event = event.astype(np.int8)
        self.terminal = terminal
        self.cdf = np.cumsum(prob, axis=-1)
        assert self.next_state.shape == (S, A, K)

    def expected_reward(self) -> np.ndarray:
        """``(S, 4)`` expected one-step reward of each state and action."""
        return (self.prob * self.reward).sum(axis=-1)


def _moves(rr, cc, land: np.ndarray, goal):
    """Step 1 of the tables: the cell each action moves to from every state ``(rr, cc)``.

    A move off the grid stays put. Returns ``(mr, mc, hit, docked)``, each ``(S, 4)``:
    the cell moved to, whether it is land (a collision) and whether it is the berth.
    """
    h, w = land.shape
    mr = rr[:, None] + ACTIONS[None, :, 0]
    mc = cc[:, None] + ACTIONS[None, :, 1]
    off = (mr < 0) | (mr >= h) | (mc < 0) | (mc >= w)
    mr = np.where(off, rr[:, None], mr)
    mc = np.where(off, cc[:, None], mc)
    hit = land[mr, mc]
    docked = (mr == goal[0]) & (mc == goal[1]) & ~hit
    return mr, mc, hit, docked


def _drifts(mr, mc, hit, docked, drift_vec: np.ndarray, land: np.ndarray, goal, K: int):
    """Step 2 of the tables: the wind's drift of ``k`` cells after the move, for every ``k < K`` at once.

    The vessel drifts one cell at a time along ``drift_vec`` of the cell it moved to; it
    stops at the grid's edge, collides on land and docks on the berth. Returns
    ``(pos_r, pos_c, event)``, each ``(S, 4, K)``.
    """
    h, w = land.shape
    pos_r = np.repeat(mr[..., None], K, axis=2)
    pos_c = np.repeat(mc[..., None], K, axis=2)
    event = np.where(hit, COLLIDED, np.where(docked, DOCKED, MOVED))
    event = np.repeat(event[..., None], K, axis=2)
    wr = drift_vec[mr, mc, 0][..., None]
    wc = drift_vec[mr, mc, 1][..., None]
    ks = np.arange(K)
    for step in range(1, K):
        active = (event == MOVED) & (ks >= step)
        pr, pc = pos_r + wr, pos_c + wc
        inside = (pr >= 0) & (pr < h) & (pc >= 0) & (pc < w)
        moving = active & inside
        pr_c, pc_c = np.clip(pr, 0, h - 1), np.clip(pc, 0, w - 1)
        crash = moving & land[pr_c, pc_c]
        event = np.where(crash, COLLIDED, event)
        go = moving & ~crash
        pos_r, pos_c = np.where(go, pr, pos_r), np.where(go, pc, pos_c)
        arrive = go & (pos_r == goal[0]) & (pos_c == goal[1])
        event = np.where(arrive, DOCKED, event)
        # a vessel stopped by the edge stays stopped for larger k
        stopped = active & ~inside
        ks = np.where(stopped, -1, ks) if stopped.any() else ks
    return pos_r, pos_c, event
