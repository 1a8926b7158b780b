"""Help that keeps the optimal policy: shaping potentials and look-ahead advice.

*Potential-based shaping* (Ng, Harada & Russell, 1999) adds ``F = γ Φ(s') - Φ(s)`` to the
training reward: every policy's value moves by ``-Φ(s)``, so the optimal policy is the
same, and the learner fits ``Q* - Φ``, smaller and smoother than ``Q*`` where ``Φ`` is
a good guess. *Look-ahead advice* (Wiewiora, Cottrell & Elkan, 2003) adds action values
``Φ(s, a)`` to the network's output instead. Scores are always taken on the
environment's own reward. :func:`shaping_terms` gives what a :class:`portdock.learn.dqn.DQN`
uses for a config.

Introduced in chapter 3, *DQN* (the distance potential); the chart's potentials in
chapter 8, *The improved learner on the marina*.
"""

from __future__ import annotations

import numpy as np

__all__ = ["distance_potential", "chart_potential", "chart_action_values", "shaping_terms"]


def distance_potential(model, gamma: float) -> np.ndarray:
    """``(S,)`` the value of sailing straight to the berth along the shortest water path.

    With ``d`` the water distance of a state, ``Φ(s) = Σ_{t<d-1} γ^t r_step +
    γ^(d-1) (r_step + r_goal)``: what the vessel would earn with no wind and no expansion.
    As a shaping potential it is policy-invariant like any other, and it makes the shaped
    values ``Q* - Φ`` small and smooth, which a network fits more easily than ``Q*``.
    Cells cut off from the berth get the value of the farthest reachable cell.
    """
    rw = model.rewards
    dist = model.port_map.water_distance().ravel()
    far = dist[np.isfinite(dist)].max()
    d = np.where(np.isfinite(dist), dist, far)
    if gamma < 1:
        steps = rw.step * (1 - gamma ** np.maximum(d - 1, 0)) / (1 - gamma)
    else:
        steps = rw.step * np.maximum(d - 1, 0)
    phi = steps + gamma ** np.maximum(d - 1, 0) * (rw.step + rw.goal)
    return np.where(d == 0, 0.0, phi)


def chart_potential(model, gamma: float) -> np.ndarray:
    """``(S,)`` the optimal values on the known chart *without wind*.

    The vessel knows its chart: land, berth and expansion penalties. What it does not
    know is the wind. Value iteration on the windless port gives a potential whose shaped
    values ``Q* - Φ`` are just the wind's correction. Policy-invariant like any
    potential; the learner still has to find out what the wind does.
    """
    from ..exact.values import value_iteration
    from ..world.env import PortDockingEnv

    calm = PortDockingEnv(model.port_map, wind="none", expansion_depth=model.depth, rewards=model.rewards)
    values, _ = value_iteration(calm, gamma)
    return values


def chart_action_values(model, gamma: float) -> np.ndarray:
    """``(S, 4)`` the optimal *action* values on the known chart *without wind*.

    The action-value version of :func:`chart_potential`, used as *look-ahead advice*
    (Wiewiora, Cottrell & Elkan, 2003): the learner's action values are
    ``Q(s, a) = Q_net(s, a) + Φ(s, a)`` and the network learns only the wind's correction
    ``Q* - Φ``. It is a change of variables, not of the reward: the targets are the same
    Bellman targets of the environment's own reward, written for ``Q_net``, so the optimal
    policy is unchanged. Unlike a state potential it also ranks the actions from the
    start, so the untrained learner sails the windless optimum instead of a random walk.
    """
    from ..exact.values import q_value_iteration
    from ..world.env import PortDockingEnv

    calm = PortDockingEnv(model.port_map, wind="none", expansion_depth=model.depth, rewards=model.rewards)
    return q_value_iteration(calm, gamma)


def shaping_terms(model, config) -> tuple[np.ndarray, np.ndarray | None]:
    """``(Φ(s), Φ(s, a))`` of a :class:`DQNConfig` on ``model``: the state potential ``(S,)``
    that shapes the training reward (zeros when there is none) and the float32 action-value
    advice ``(S, 4)`` added to the network's output (``potential="chart_q"``; else None).

    Both are scaled by ``config.shaping``; with ``shaping=0`` there is no help at all.
    """
    potential, advice = np.zeros(model.n_states), None
    if config.shaping and config.potential == "chart_q":
        advice = (config.shaping * chart_action_values(model, config.gamma)).astype(np.float32)
    elif config.shaping:
        make = chart_potential if config.potential == "chart" else distance_potential
        potential = config.shaping * make(model, config.gamma)
    return potential, advice
