"""The action values a learned agent holds for every state: :func:`q_table`.

Introduced in chapter 3, *DQN* (and used from chapter 8 on to look inside a trained agent).
"""

from __future__ import annotations

import numpy as np

from .dqn import DQN

__all__ = ["q_table"]


def q_table(agent, env_or_model=None, member: int | None = None) -> np.ndarray:
    """The action values of every state, on the environment's own reward scale.

    ``agent`` is a :class:`DQN`, a :class:`portdock.learn.pbt.PBT` or anything with a DQN in
    its ``agent`` attribute (a :class:`portdock.learn.improved.Trained` fresh from training), or
    a tabular Q-table ``(S, 4)`` (returned as a float array). For a DQN the values are its
    network's output plus its look-ahead advice Φ(s, a) (``potential="chart_q"``) and plus
    its shaping potential Φ(s) (the net of a state-potential-shaped learner estimates
    ``Q* - Φ``), so every learner's table estimates the same ``Q*``. With
    ``env_or_model`` the agent must have been trained on that task (a ValueError
    otherwise). Returns ``(M, S, 4)``, one table per learner, or ``(S, 4)`` for ``member``.
    """
    from ..files import task_fingerprint

    model = None
    if env_or_model is not None:
        model = getattr(getattr(env_or_model, "unwrapped", env_or_model), "model", env_or_model)
    if isinstance(agent, np.ndarray):
        q = np.asarray(agent, dtype=float)
        if q.ndim != 2 or (model is not None and q.shape[0] != model.n_states):
            raise ValueError(f"a Q-table is (states, actions); got shape {q.shape}"
                             + (f" for a task of {model.n_states} states" if model is not None else ""))
        return q
    learner = agent if isinstance(agent, DQN) else getattr(agent, "agent", None)
    if not isinstance(learner, DQN):
        raise TypeError(f"q_table needs a DQN, a PBT, a freshly trained result or a Q-table, got "
                        f"{type(agent).__name__}" + (" without its agent (loaded from the cache: it keeps only "
                                                     "the policies)" if hasattr(agent, "agent") else ""))
    if model is not None and task_fingerprint(model) != task_fingerprint(learner.env.model):
        raise ValueError("the agent was trained on another task (map, wind, expansion or rewards differ)")
    q = learner.action_values() + learner.potential[None, :, None]
    if member is None:
        return q
    if not 0 <= member < learner.members:
        raise ValueError(f"member must be in [0, {learner.members}), got {member}")
    return q[member]
