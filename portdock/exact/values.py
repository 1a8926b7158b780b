"""Value iteration and exact policy evaluation on the windy MDP's exact model.

:func:`value_iteration` gives the optimal values and policy; :func:`evaluate_policy` and
:func:`policy_statistics` the exact expected return, success and collision probability of
any policy under the time limit, with no sampling noise. Every learned policy in the book
is scored with them.

Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
from scipy import sparse

from ..world.env import time_limit
from ..validate import as_model
from ..world.model import ACTION_NAMES, COLLIDED, DOCKED, PortModel

from .cost import SweepProgress

__all__ = ["GROUP_STATES", "PolicyStats", "check_gamma", "deterministic_actions", "evaluate_policy", "horizon_of",
           "policy_statistics", "policy_statistics_many", "policy_values", "q_value_iteration", "uniform_policy",
           "value_iteration"]


# -- the exact MDP solvers -----------------------------------------------------------
def horizon_of(env, horizon: int | None) -> int:
    """The time limit: given, else the env's ``TimeLimit``, else the default (400)."""
    if horizon is not None:
        if int(horizon) != horizon or horizon < 1:
            raise ValueError(f"horizon must be a positive whole number of steps, got {horizon!r}")
        return int(horizon)
    return time_limit(env)


def check_gamma(gamma: float) -> float:
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")
    return float(gamma)


def q_value_iteration(env, gamma: float = 0.99, tol: float = 1e-9, max_iter: int = 100_000):
    """Optimal action values ``Q*`` ``(S, 4)`` by value iteration on the exact model.

    Iterates ``Q(s,a) = sum_k p_k [r_k + gamma (1 - done_k) max_a' Q(s'_k, a')]`` until
    the largest change is below ``tol``. Land cells have value 0. With ``gamma = 1`` this
    is the stochastic shortest path problem; it converges because every start can reach
    the berth, and a cell that cannot ends by collision rather than sail forever. A solve
    that runs longer than :data:`PROGRESS_DELAY` seconds shows a progress bar (see
    :func:`progress_bars`); :func:`exact_planning_cost` says beforehand how long it takes.
    """
    m = as_model(env)
    gamma = check_gamma(gamma)
    r_bar = m.expected_reward()
    cont = m.prob * gamma * ~m.terminal  # (S, A, K)
    v = np.zeros(m.n_states)
    progress = SweepProgress(tol, f"value iteration ({m.shape[0]} x {m.shape[1]} grid)")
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
    return np.full((as_model(env).n_states, 4), 0.25)


def deterministic_actions(policy, model, who: str) -> np.ndarray:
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
        return np.eye(4)[deterministic_actions(policy, m, "evaluating one action per state")]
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
    m = as_model(env)
    pi = _as_distribution(m, policy)
    return _finite_horizon(m, pi, check_gamma(gamma), horizon_of(env, horizon))[:, 0]


def policy_statistics(env, policy, gamma: float = 1.0, horizon: int | None = None) -> PolicyStats:
    """Exact return, success and collision probability and length of ``policy`` per start."""
    m = as_model(env)
    pi = _as_distribution(m, policy)
    v = _finite_horizon(m, pi, check_gamma(gamma), horizon_of(env, horizon))[m.start_states()]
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
    m = as_model(env)
    gamma, horizon = check_gamma(gamma), horizon_of(env, horizon)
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
