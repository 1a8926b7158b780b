"""The bootstrapped targets of DQN and its family, eqs. (2)-(4): :data:`TARGETS` and :func:`bootstrapped_target`.

Every learner of the DQN family regresses ``Q(s, a)`` towards ``y = r + γ v(s')`` (``y = r``
where the transition terminated); they differ only in the next-state value ``v(s')``:

- ``"none"``, eq. (2): ``max_a' Q(s', a')`` of the online network itself, no target network;
- ``"dqn"``, eq. (3): ``max_a' Q_target(s', a')``, the periodically copied target network;
- ``"double"``, eq. (4), Double DQN: the online network chooses
  ``a* = argmax_a' Q(s', a')`` and the target network evaluates it, ``Q_target(s', a*)``.

:func:`bootstrapped_target` is that, on arrays of next-state action values; it is what
:meth:`portdock.learn.dqn.DQN.td_targets` calls once it has looked those values up (from
the target network's table, with the look-ahead advice, for every learner's minibatch).
numpy only.

Introduced in chapter 3, *DQN*; Double DQN in chapter 4, *Double DQN*.
"""

from __future__ import annotations

import numpy as np

__all__ = ["TARGETS", "bootstrapped_target"]

#: The bootstrapped targets (:attr:`portdock.learn.config.DQNConfig.target`) and what each one is.
TARGETS = {
    "double": "Double DQN, eq. (4): the online net chooses a*, the target net evaluates it",
    "dqn": "DQN, eq. (3): the max over the target net",
    "none": "eq. (2): bootstrap from the online net itself, no target network",
}


def bootstrapped_target(target: str, rewards, terminated, gamma: float, q_next_online=None,
                        q_next_target=None) -> np.ndarray:
    """``y = r + γ (1 - terminated) v(s')`` with the ``v(s')`` of ``target`` (one of :data:`TARGETS`).

    Args:
        target: ``"none"`` (eq. (2)), ``"dqn"`` (eq. (3)) or ``"double"`` (eq. (4)).
        rewards, terminated: the transitions' rewards and terminal flags, of any shape ``(..., B)``.
        gamma: the discount factor.
        q_next_online: ``(..., B, A)`` the online net's action values at ``s'`` (eqs. (2) and (4)).
        q_next_target: ``(..., B, A)`` the target net's action values at ``s'`` (eqs. (3) and (4)).

    A transition cut by the time limit only (not ``terminated``) bootstraps. The result
    is float32 where the values are.
    """
    if target == "none":
        v_next = q_next_online.max(axis=-1)  # eq. (2): the online net bootstraps from itself
    elif target == "dqn":
        v_next = q_next_target.max(axis=-1)  # eq. (3): the max over the target net
    elif target == "double":
        # Double DQN, eq. (4): choose a* with the online net, evaluate it with the target net
        a_star = q_next_online.argmax(axis=-1)
        v_next = np.take_along_axis(q_next_target, a_star[..., None], axis=-1)[..., 0]
    else:
        raise ValueError(f"target must be one of {', '.join(map(repr, TARGETS))}, got {target!r}")
    return rewards + np.where(terminated, 0.0, gamma).astype(np.float32) * v_next  # y = r + γ (1 - done) v(s')
