"""One SGD update of the table network, compiled: :func:`table_sgd_update`.

The reward-alone learner (``DQNConfig(network="table", optimizer="sgd")``, chapter 3) moves,
per update, only the few hundred table entries its minibatches drew. The general path of
:meth:`portdock.learn.dqn.DQN.update` (a forward pass, :func:`portdock.learn.targets.bootstrapped_target`,
:func:`portdock.learn.dqn.duplicates`, the backward pass, the per-member gradient clipping and
:class:`portdock.learn.optimizer.StackedSGD`) does that in some thirty numpy calls, three of which
sweep the whole ``(M, S, A)`` table and its gradient; at a few microseconds a call that is
most of a training run. :func:`table_sgd_update` is the same arithmetic in one compiled pass
over the minibatch, touching only the entries drawn. A test checks it against the general
path; ``benchmarks/update_rate.py`` measures the two.

Introduced in chapter 3, *DQN* (the table network).
"""

from __future__ import annotations

import numba
import numpy as np

from .targets import TARGETS

__all__ = ["table_sgd_update", "TARGET_CODES"]

#: The bootstrapped targets of :data:`portdock.learn.targets.TARGETS` as the kernel's codes.
TARGET_CODES = {name: code for code, name in enumerate(TARGETS)}


def table_sgd_update(table, target_table, advice, obs, actions, rewards, next_obs, terminated, discounts, weights,
                     lr, huber_delta: float, max_grad_norm: float, target: str):
    """One update of every member's table, in place; returns the TD errors ``(M, B)`` and the losses ``(M,)``.

    For member ``m`` and draw ``j`` of its minibatch: ``δ_j = Q(s_j, a_j) - y_j`` with
    ``y_j = r_j + γ_j (1 - terminated_j) v(s'_j)`` and ``v`` the next-state value of ``target``
    (eq. (2), (3) or (4); ``γ_j`` the discount of the bootstrap, ``γ^n`` for an ``n``-step
    return). The gradient by a drawn entry is the mean over its ``k`` draws of
    ``w_j clip(δ_j, ±huber_delta) / B``; the member's gradient is scaled down to a global L2
    norm of at most ``max_grad_norm``; the entry moves by ``-lr[m]`` times it. The loss is
    the minibatch mean of ``w_j huber(δ_j)``. All of it is computed from the table as it was
    before the update. ``advice`` (``(S, A)``, or None) is added to every action value, as
    the chart's look-ahead advice is.

    Args:
        table: ``(M, S, A)`` float32, the online tables (written in place).
        target_table: ``(M, S, A)`` float32, the target network's tables (unused for ``"none"``).
        obs, actions, next_obs: ``(M, B)`` integers; rewards, discounts, weights: ``(M, B)`` float32;
        terminated: ``(M, B)`` bool; lr: ``(M,)`` learning rates.
    """
    code = TARGET_CODES[target]
    has_advice = advice is not None
    adv = advice if has_advice else np.zeros((1, 1), np.float32)
    td = np.empty(obs.shape, np.float32)
    loss = np.empty(obs.shape[0], np.float64)
    _update(table, table if code == TARGET_CODES["none"] else target_table, adv, has_advice,
            np.ascontiguousarray(obs, np.int64), np.ascontiguousarray(actions, np.int64),
            np.ascontiguousarray(rewards, np.float32), np.ascontiguousarray(next_obs, np.int64),
            np.ascontiguousarray(terminated, np.bool_), np.ascontiguousarray(discounts, np.float32),
            np.ascontiguousarray(weights, np.float32), np.ascontiguousarray(lr, np.float32),
            float(huber_delta), float(max_grad_norm), code, td, loss)
    return td, loss


@numba.njit(cache=True)
def _value(table, adv, has_advice, m, s, a):  # pragma: no cover - compiled
    return table[m, s, a] + (adv[s, a] if has_advice else np.float32(0.0))


@numba.njit(cache=True)
def _update(table, target_table, adv, has_advice, obs, actions, rewards, next_obs, terminated, discounts, weights,
            lr, delta, max_norm, code, td, loss):  # pragma: no cover - compiled
    M, B = obs.shape
    A = table.shape[2]
    f32 = np.float32
    first = np.empty(B, np.int64)
    grad = np.zeros(B, np.float32)
    seen = np.full(table.shape[1] * A, -1, np.int64)  # an entry's first draw in this member's batch
    for m in range(M):  # in float32 as the general path computes, except the loss (float64)
        total = 0.0
        for j in range(B):  # the TD errors, all from the table before the update
            s2 = next_obs[m, j]
            v = f32(0.0)
            if not terminated[m, j]:
                if code == 0:  # Double DQN, eq. (4): the online table chooses, the target evaluates
                    best, best_q = 0, _value(table, adv, has_advice, m, s2, 0)
                    for a in range(1, A):
                        q = _value(table, adv, has_advice, m, s2, a)
                        if q > best_q:
                            best, best_q = a, q
                    v = _value(target_table, adv, has_advice, m, s2, best)
                else:  # eq. (3) on the target table, or eq. (2) on the online one (passed as the target)
                    v = _value(target_table, adv, has_advice, m, s2, 0)
                    for a in range(1, A):
                        v = max(v, _value(target_table, adv, has_advice, m, s2, a))
            y = f32(rewards[m, j] + discounts[m, j] * v)
            d = f32(_value(table, adv, has_advice, m, obs[m, j], actions[m, j]) - y)
            td[m, j] = d
            ad = abs(float(d))
            total += weights[m, j] * (0.5 * ad * ad if ad <= delta else delta * (ad - 0.5 * delta))
        loss[m] = total / B
        for j in range(B):  # each draw's entry: its first draw in the batch, and how often it is drawn
            key = obs[m, j] * A + actions[m, j]
            if seen[key] < 0:
                seen[key] = j
            first[j], grad[j] = seen[key], f32(0.0)
        for j in range(B):
            seen[obs[m, j] * A + actions[m, j]] = -1
        count = np.zeros(B, np.int64)
        for j in range(B):
            count[first[j]] += 1
        for j in range(B):  # the mean of an entry's clipped, weighted errors
            step = f32(f32(weights[m, j] * f32(min(max(td[m, j], f32(-delta)), f32(delta)))) / f32(B))
            grad[first[j]] += f32(step / count[first[j]])
        norm = f32(0.0)
        for j in range(B):
            if first[j] == j:
                norm += grad[j] * grad[j]
        scale = min(f32(max_norm) / (f32(np.sqrt(norm)) + f32(1e-6)), f32(1.0))
        for j in range(B):
            if first[j] == j:
                table[m, obs[m, j], actions[m, j]] -= f32(lr[m] * f32(grad[j] * scale))
