"""Proportional prioritized replay (the paper's eqs. (5)-(6)): :class:`PrioritizedReplayBuffer`.

A :class:`portdock.learn.replay.ReplayBuffer` (the same member axis, the same
:class:`~portdock.learn.replay.ReplaySample`) whose draws follow a
:class:`portdock.learn.sumtree.SumTree` of ``p_i^alpha`` per member: eq. (6) sets the
priority (:func:`priority`), eq. (5) the probability of a draw
(:func:`sampling_probability`), Algorithm 1's line 9 the importance weights
(:func:`importance_weights`).

Introduced in chapter 5, *Prioritized replay*.
"""

from __future__ import annotations

import numpy as np

from .replay import ReplayBuffer, ReplaySample
from .sumtree import SumTree

__all__ = ["PrioritizedReplayBuffer", "priority", "sampling_probability", "importance_weights"]

# ufunc reductions: x.min(), x.max() without their Python wrappers (hot paths)
_min, _max = np.minimum.reduce, np.maximum.reduce


def priority(td_errors, eps: float) -> np.ndarray:
    """Eq. (6): the priority ``p_i = |δ_i| + ε`` of transitions with TD errors ``δ_i``."""
    return np.abs(td_errors) + eps  # eq. (6)


def sampling_probability(p_alpha, total) -> np.ndarray:
    """Eq. (5): ``P(i) = p_i^α / Σ_k p_k^α``, from the ``p_i^α`` drawn and their sum ``total``."""
    return p_alpha / total  # eq. (5)


def importance_weights(probs, size: int, beta: float) -> np.ndarray:
    """The importance weights ``w_i = (N P(i))^-β / max_j w_j`` of a batch (Algorithm 1, line 9).

    ``probs`` are the draws' ``P(i)`` of eq. (5), ``(..., B)``; ``size`` is ``N``, the number
    of stored transitions. Normalised by the batch's (last axis') largest weight, so the
    largest is 1 and the weights only ever scale an update down.
    """
    weights = (size * probs) ** -beta  # w_i = (N P(i))^-β
    return weights / weights.max(axis=-1, keepdims=True)  # normalised by the batch maximum


class PrioritizedReplayBuffer(ReplayBuffer):
    """Proportional prioritized replay (Schaul et al., 2016; the paper's eqs. (5)-(6)).

    A :class:`SumTree` per member holds ``p_i^alpha`` for every stored transition. New
    transitions get the largest priority their member has seen so far (Algorithm 1,
    line 5; ``p1 = 1`` at the start), so that they are replayed soon, before their TD
    error is known.

    Args:
        capacity, obs_shape, obs_dtype, rng, rngs: as for :class:`ReplayBuffer`.
        alpha: how much prioritization is used, eq. (5): 0 is uniform (Table II: 0.5).
        eps: the small constant of eq. (6) that keeps every priority positive.
    """

    def __init__(self, capacity: int, obs_shape=(), obs_dtype=np.int64, alpha: float = 0.5,
                 eps: float = 1e-3, rng=None, *, rngs=None):
        super().__init__(capacity, obs_shape, obs_dtype, rng, rngs=rngs)
        if not alpha >= 0:
            raise ValueError(f"alpha must be non-negative (0 = uniform), got {alpha!r}")
        if not eps >= 0:
            raise ValueError(f"eps must be non-negative, got {eps!r}")
        self.alpha, self.eps = float(alpha), float(eps)
        self.tree = SumTree(self.capacity, None if self.single else self.members)
        self._max_priority = np.ones(self.members)  # Algorithm 1, line 1: p1 = 1, per member

    @property
    def max_priority(self):
        """The largest priority seen (a float; ``(M,)`` for ``M`` members): new transitions get it."""
        return float(self._max_priority[0]) if self.single else self._max_priority

    def add(self, obs, actions, rewards, next_obs, terminated, ended=None) -> np.ndarray:
        """Store transitions, each at its member's maximal priority (Algorithm 1, line 5)."""
        slots = super().add(obs, actions, rewards, next_obs, terminated, ended)
        p = np.broadcast_to((self._max_priority ** self.alpha)[:, None], (self.members, slots.size))
        self.tree.set_unchecked(np.broadcast_to(slots, p.shape), p)
        return slots

    def sample(self, batch_size: int, beta: float | None = None) -> ReplaySample:
        """Draw ``batch_size`` transitions per member with ``P(i)`` of eq. (5), and their weights.

        Sampling is stratified: member ``m``'s ``[0, total_m)`` is cut into ``batch_size``
        equal segments and one prefix-sum value is drawn uniformly in each. The weights
        are ``w_i = (N * P(i))^(-beta)`` with ``N`` the current size, normalised by their
        maximum over the member's batch (Algorithm 1, line 9), so the largest weight is 1.
        """
        batch_size = self._check_can_sample(batch_size)
        if beta is None or not beta >= 0:
            raise ValueError(f"{type(self).__name__}.sample needs beta >= 0, got {beta!r}")
        total = self.tree.root_values  # (M, 1): the roots
        if not _min(total, axis=None) > 0:
            raise ValueError("every stored priority is 0 (eps = 0 and zero TD errors), so P(i) of eq. (5) "
                             "is undefined: give the buffer eps > 0")
        segment = total / batch_size
        u = self.rng.random(batch_size)[None] if self.single else np.stack([g.random(batch_size) for g in self.rngs])
        values = np.minimum((np.arange(batch_size) + u) * segment, total)  # in [0, total]
        indices = self.tree.find_unchecked(values)
        probs = sampling_probability(self.tree.leaf_values(indices), total)  # eq. (5), (M, B)
        weights = importance_weights(probs, self._size, beta)  # line 9, per member's batch
        return self._gather(indices, weights.astype(np.float32))

    def update_priorities(self, indices, td_errors) -> None:
        """Set ``p_i = |delta_i| + eps`` (eq. (6), :func:`priority`) for each member's sampled ``indices`` (line 11)."""
        indices = np.asarray(indices, dtype=np.int64)
        priorities = priority(np.asarray(td_errors, dtype=np.float64), self.eps)  # eq. (6)
        if self.single:
            indices, priorities = indices.reshape(1, -1), priorities.reshape(1, -1)
            if indices.shape != priorities.shape:
                raise ValueError(f"{indices.size} indices but {priorities.size} td_errors")
        elif indices.shape != priorities.shape or indices.ndim != 2 or indices.shape[0] != self.members:
            raise ValueError(f"indices {indices.shape} and td_errors {priorities.shape} must both be "
                             f"({self.members}, B)")
        if indices.size == 0:
            return
        if _min(indices, axis=None) < 0 or _max(indices, axis=None) >= self._size:
            raise ValueError(f"indices must be stored slots in [0, {self._size})")
        p_max = priorities.max(axis=1)
        if not _max(p_max) < np.inf:  # a NaN or an infinity among the TD errors
            raise ValueError("td_errors must be finite")
        np.maximum(self._max_priority, p_max, out=self._max_priority)
        self.tree.set_unchecked(indices, priorities ** self.alpha)  # the tree holds p^alpha

    def _single(self) -> "PrioritizedReplayBuffer":
        return PrioritizedReplayBuffer(self.capacity, self.obs_shape, self.obs_dtype, alpha=self.alpha, eps=self.eps)

    def _member_state(self, m: int) -> dict:
        return dict(super()._member_state(m), priorities=self.tree.member_leaves(m),
                    max_priority=float(self._max_priority[m]))

    def state_dict(self) -> dict:
        """As :meth:`ReplayBuffer.state_dict`, with the priorities and each member's max priority."""
        import torch

        state = super().state_dict()
        state.update(priorities=torch.as_tensor(self.tree.priorities.copy()),
                     max_priority=self.max_priority if self.single else torch.as_tensor(self._max_priority.copy()))
        return state

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict` (the trees are rebuilt, to the bit, from their leaves)."""
        super().load_state_dict(state)
        leaves = np.broadcast_to(np.arange(self.capacity), (self.members, self.capacity))
        self.tree.set_unchecked(leaves, np.asarray(state["priorities"], np.float64).reshape(self.members, -1))
        self._max_priority[:] = np.asarray(state["max_priority"], np.float64).reshape(-1)
