"""Replay buffers: uniform :class:`ReplayBuffer` and proportional :class:`PrioritizedReplayBuffer`.

Introduced in chapter 5, *Prioritized replay*. The prioritized buffer follows Section III.A
and Algorithm 1 of the paper (proportional prioritization of Schaul et al., 2016):

- eq. (6): a transition's priority is ``p_i = |delta_i| + eps``;
- eq. (5): it is drawn with probability ``P(i) = p_i^alpha / sum_k p_k^alpha``;
- Algorithm 1, line 9: importance weights ``w_i = (N * P(i))^(-beta)``, normalised by their
  maximum over the sampled batch (as in Schaul et al.), so that the largest is 1.

Both buffers return a :class:`ReplaySample` that carries ``indices`` and ``weights``; the
uniform buffer returns weights of 1 and ignores ``update_priorities``, so a learner never
branches on the buffer class. Both take a batch of transitions per ``add`` (one per
parallel env) and draw their randomness from a ``numpy.random.Generator`` passed in.
"""

from __future__ import annotations

import json
from typing import NamedTuple

import numpy as np

__all__ = ["ReplaySample", "ReplayBuffer", "SumTree", "PrioritizedReplayBuffer"]


class ReplaySample(NamedTuple):
    """A minibatch of transitions, the same type from either buffer.

    ``indices`` are the buffer slots drawn (pass them back to ``update_priorities``);
    ``weights`` (float32) are the importance-sampling weights ``w_j`` of Algorithm 1, all
    1 when sampling is uniform. Rewards are float32, actions int64, ``terminated`` bool.
    """

    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_obs: np.ndarray
    terminated: np.ndarray
    indices: np.ndarray
    weights: np.ndarray


# ufunc reductions: x.min(), x.max(), x.all() without their Python wrappers (hot paths)
_min, _max, _all = np.minimum.reduce, np.maximum.reduce, np.logical_and.reduce


def _check_rng(rng) -> np.random.Generator:
    if rng is None:
        return np.random.default_rng()
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    return rng


def _positive_int(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


class ReplayBuffer:
    """Ring buffer of the last ``capacity`` transitions, sampled uniformly with replacement.

    Args:
        capacity: the replay memory size ``N`` (Table II: 10 000).
        obs_shape: shape of one observation (``()`` for a state index).
        obs_dtype: dtype of observations.
        rng: the ``numpy.random.Generator`` to sample with (default: a fresh one).
    """

    def __init__(self, capacity: int, obs_shape=(), obs_dtype=np.int64, rng=None):
        self.capacity = _positive_int("capacity", capacity)
        self.obs_shape = (obs_shape,) if isinstance(obs_shape, int) else tuple(obs_shape)
        self.rng = _check_rng(rng)
        self._obs = np.zeros((self.capacity, *self.obs_shape), dtype=obs_dtype)
        self._next_obs = np.zeros_like(self._obs)
        self._actions = np.zeros(self.capacity, dtype=np.int64)
        self._rewards = np.zeros(self.capacity, dtype=np.float32)
        self._terminated = np.zeros(self.capacity, dtype=bool)
        self._pos = 0  # the slot the next transition goes to
        self._size = 0

    def __len__(self) -> int:
        """The number of transitions stored (at most ``capacity``)."""
        return self._size

    def add(self, obs, actions, rewards, next_obs, terminated) -> np.ndarray:
        """Store a batch of ``n`` transitions (leading dimension ``n``); return their slots.

        The oldest transitions are overwritten once the buffer is full; if ``n`` exceeds
        ``capacity`` only the newest ``capacity`` of the batch are kept.
        """
        obs, next_obs = np.asarray(obs), np.asarray(next_obs)
        actions, rewards = np.asarray(actions), np.asarray(rewards)
        terminated = np.asarray(terminated)
        n = actions.shape[0] if actions.ndim == 1 else -1
        if n < 1:
            raise ValueError(f"actions must be a non-empty 1-D batch, got shape {actions.shape}")
        for name, arr, shape in (("obs", obs, (n, *self.obs_shape)),
                                 ("next_obs", next_obs, (n, *self.obs_shape)),
                                 ("rewards", rewards, (n,)), ("terminated", terminated, (n,))):
            if arr.shape != shape:
                raise ValueError(f"{name} has shape {arr.shape}, expected {shape} "
                                 f"(a batch of {n} transitions, as in actions)")
        skip = max(0, n - self.capacity)  # overwritten within this very batch
        slots = (self._pos + skip + np.arange(n - skip)) % self.capacity
        self._obs[slots], self._next_obs[slots] = obs[skip:], next_obs[skip:]
        self._actions[slots], self._rewards[slots] = actions[skip:], rewards[skip:]
        self._terminated[slots] = terminated[skip:]
        self._pos = (self._pos + n) % self.capacity
        self._size = min(self._size + n, self.capacity)
        return slots

    def _check_can_sample(self, batch_size) -> int:
        batch_size = _positive_int("batch_size", batch_size)
        if self._size == 0:
            raise ValueError("cannot sample from an empty replay buffer: add transitions first")
        return batch_size

    def _gather(self, indices: np.ndarray, weights: np.ndarray) -> ReplaySample:
        return ReplaySample(self._obs[indices], self._actions[indices], self._rewards[indices],
                            self._next_obs[indices], self._terminated[indices], indices, weights)

    def sample(self, batch_size: int, beta: float | None = None) -> ReplaySample:
        """Draw ``batch_size`` transitions uniformly with replacement (``beta`` is ignored).

        The weights are all 1, so the same learner code serves both buffers.
        """
        batch_size = self._check_can_sample(batch_size)
        indices = self.rng.integers(0, self._size, size=batch_size)
        return self._gather(indices, np.ones(batch_size, dtype=np.float32))

    def update_priorities(self, indices, td_errors) -> None:
        """Do nothing: uniform replay has no priorities (kept so learners need no branch)."""

    # -- checkpoints ----------------------------------------------------------------
    def state_dict(self) -> dict:
        """Everything needed to continue exactly: contents, ring position, generator state.

        Tensors, numbers and a JSON string, as ``torch.load(weights_only=True)`` accepts.
        """
        import torch  # only checkpoints need torch; the buffers themselves do not

        arrays = {"obs": self._obs, "next_obs": self._next_obs, "actions": self._actions,
                  "rewards": self._rewards, "terminated": self._terminated}
        state = {k: torch.as_tensor(v.copy()) for k, v in arrays.items()}
        state.update(pos=self._pos, size=self._size,
                     rng=json.dumps(self.rng.bit_generator.state))
        return state

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict`; the capacity and observation shape must match."""
        obs = np.asarray(state["obs"])
        if obs.shape != self._obs.shape:
            raise ValueError(f"state holds observations of shape {obs.shape}, this buffer "
                             f"{self._obs.shape} (capacity, *obs_shape)")
        for name in ("obs", "next_obs", "actions", "rewards", "terminated"):
            getattr(self, "_" + name)[...] = np.asarray(state[name])
        self._pos, self._size = int(state["pos"]), int(state["size"])
        self.rng.bit_generator.state = json.loads(state["rng"])


class SumTree:
    """Array-backed binary sum tree over ``capacity`` leaves, for any ``capacity``.

    Each internal node holds the sum of its two children, so the root holds the total
    and a prefix sum is found by one walk from the root: ``O(log N)`` per draw instead of
    ``O(N)``. Node ``i`` has children ``2i`` and ``2i + 1``; the root is node 1 and level
    ``d`` is nodes ``[2^d, 2^(d+1))``. The leaves are padded up to a power of two with
    zeros, so every leaf sits at the same depth and a capacity such as 10 000 is handled
    like any other (CleanRL #546 was a bug here). Everything is vectorised over a batch.
    """

    #: a speed knob with no effect on results: the levels above the first one with this
    #: many nodes are small, so :meth:`update` recomputes them whole (one numpy call per
    #: level, cheaper than indexing) and :meth:`find` crosses them in one prefix sum
    TOP_NODES = 1024

    def __init__(self, capacity: int):
        self.capacity = _positive_int("capacity", capacity)
        self._depth = (self.capacity - 1).bit_length()  # levels below the root
        self._leaf0 = 1 << self._depth  # array index of leaf 0
        self._tree = np.zeros(2 * self._leaf0, dtype=np.float64)  # _tree[0] is unused
        t, d = self._tree, self._depth
        self._level = [t[1 << k:2 << k] for k in range(d + 1)]  # views, root level first
        self._left = [t[2 << k:4 << k:2] for k in range(d)]  # left children of level k
        self._right = [t[(2 << k) + 1:4 << k:2] for k in range(d)]
        self._top = min(d, self.TOP_NODES.bit_length() - 1)  # levels above it are "top"
        self._leaves = self._level[d][:self.capacity]
        self._view = self._leaves.view()
        self._view.flags.writeable = False

    @property
    def priorities(self) -> np.ndarray:
        """Read-only view of the ``capacity`` leaf values."""
        return self._view

    def __getitem__(self, indices):
        """Leaf values at ``indices``."""
        return self._leaves[indices]

    def total(self) -> float:
        """The sum of all leaves (the root)."""
        return float(self._tree[1])

    def max(self) -> float:
        """The largest leaf value."""
        return float(self._leaves.max())

    def update(self, indices, priorities) -> None:
        """Set leaves ``indices`` to ``priorities``; on a repeated index the last one wins."""
        indices = np.asarray(indices, dtype=np.int64).ravel()
        priorities = np.asarray(priorities, dtype=np.float64).ravel()
        if indices.shape != priorities.shape:
            raise ValueError(f"{indices.size} indices but {priorities.size} priorities")
        if indices.size == 0:
            return
        if indices.min() < 0 or indices.max() >= self.capacity:
            raise ValueError(f"indices must lie in [0, {self.capacity}), got "
                             f"[{indices.min()}, {indices.max()}]")
        if not (np.isfinite(priorities).all() and priorities.min() >= 0):
            raise ValueError("priorities must be finite and non-negative")
        self._set(indices, priorities)

    def _set(self, indices: np.ndarray, priorities: np.ndarray) -> None:
        """:meth:`update` without the checks (int64 and float64 arrays of one shape)."""
        # numpy leaves the winner of a repeated fancy-index assignment unspecified, so
        # keep each index's last occurrence (a strictly increasing batch has no repeats)
        if indices.size > 1 and not _all(indices[1:] > indices[:-1]):
            indices, last = np.unique(indices[::-1], return_index=True)
            priorities = priorities[::-1][last]
        self._level[self._depth][indices] = priorities
        pos = indices.copy()  # position within the level
        for k in range(self._depth - 1, self._top - 1, -1):  # the parents, level by level
            pos >>= 1
            self._level[k][pos] = self._left[k][pos] + self._right[k][pos]
        for k in range(self._top - 1, -1, -1):  # the small top levels, whole
            np.add(self._left[k], self._right[k], out=self._level[k])

    def find(self, values) -> np.ndarray:
        """Leaf indices ``i`` with ``cumsum[i-1] <= value < cumsum[i]`` for each value.

        This is ``np.searchsorted(np.cumsum(leaves), values, side="right")`` without the
        ``O(N)`` prefix sum: one over the (at most ``TOP_NODES``) nodes of a level, then a
        walk down the ``O(log N)`` levels below it. Values are clipped to ``[0, total]``; a leaf of value 0 is never
        returned, not even for ``value == total`` (it goes to the last positive leaf) or
        when rounding carries a value past a node's sum at a boundary between leaves.
        """
        if not self._tree[1] > 0:
            raise ValueError("cannot search a sum tree whose total is 0")
        values = np.minimum(np.maximum(np.asarray(values, dtype=np.float64).ravel(), 0.0),
                            self._tree[1])
        if not _min(values, initial=0.0) >= 0:
            raise ValueError("cannot search for NaN")
        return self._find(values)

    def _find(self, values: np.ndarray) -> np.ndarray:
        """:meth:`find` without the checks, for a float64 array of ``values`` in ``[0, total]``."""
        # cross the top levels at once: a prefix sum over the nodes of level `_top`
        # (searching all but its last bound keeps pos in range when value == total)
        level = self._level[self._top]
        cumsum = np.cumsum(level)
        pos = np.searchsorted(cumsum[:-1], values, side="right")
        rest = values - (cumsum[pos] - level[pos])  # the value left inside node `pos`
        for k in range(self._top, self._depth):  # then one level down per iteration
            left_sum = self._left[k][pos]
            go_right = rest >= left_sum
            rest -= left_sum * go_right
            pos += pos
            pos += go_right
        # rounding can carry a value past a node's sum, and on into a zero leaf: redo
        # those rare draws with the careful walk, which never enters an empty subtree
        leaves = self._level[self._depth]  # with the zero padding
        if _min(leaves[pos]) == 0:
            empty = leaves[pos] == 0
            pos[empty] = self._careful_find(values[empty])
        return pos

    def _careful_find(self, values: np.ndarray) -> np.ndarray:
        """The textbook walk from the root, going right only into subtrees with mass."""
        pos = np.zeros(values.shape, dtype=np.int64)
        for k in range(self._depth):
            left_sum, right_sum = self._left[k][pos], self._right[k][pos]
            # every node entered has a positive sum, so the leaf reached does too
            go_right = (values >= left_sum) & (right_sum > 0)
            values = np.where(go_right, values - left_sum, values)
            pos = 2 * pos + go_right
        return pos


class PrioritizedReplayBuffer(ReplayBuffer):
    """Proportional prioritized replay (Schaul et al., 2016; the paper's eqs. 5-6).

    A :class:`SumTree` holds ``p_i^alpha`` for every stored transition. New transitions
    get the largest priority seen so far (Algorithm 1, line 5; ``p1 = 1`` at the start),
    so that they are replayed soon, before their TD error is known.

    Args:
        capacity, obs_shape, obs_dtype, rng: as for :class:`ReplayBuffer`.
        alpha: how much prioritization is used, eq. (5): 0 is uniform (Table II: 0.5).
        eps: the small constant of eq. (6) that keeps every priority positive.
    """

    def __init__(self, capacity: int, obs_shape=(), obs_dtype=np.int64, alpha: float = 0.5,
                 eps: float = 1e-3, rng=None):
        super().__init__(capacity, obs_shape, obs_dtype, rng)
        if not alpha >= 0:
            raise ValueError(f"alpha must be non-negative (0 = uniform), got {alpha!r}")
        if not eps >= 0:
            raise ValueError(f"eps must be non-negative, got {eps!r}")
        self.alpha, self.eps = float(alpha), float(eps)
        self.tree = SumTree(self.capacity)
        self.max_priority = 1.0  # Algorithm 1, line 1: p1 = 1

    def add(self, obs, actions, rewards, next_obs, terminated) -> np.ndarray:
        """Store a batch of transitions with the maximal priority (Algorithm 1, line 5)."""
        slots = super().add(obs, actions, rewards, next_obs, terminated)
        self.tree._set(slots, np.full(slots.size, self.max_priority ** self.alpha))
        return slots

    def sample(self, batch_size: int, beta: float | None = None) -> ReplaySample:
        """Draw ``batch_size`` transitions with ``P(i)`` of eq. (5), and their weights.

        Sampling is stratified: ``[0, total)`` is cut into ``batch_size`` equal segments
        and one prefix-sum value is drawn uniformly in each. The weights are
        ``w_i = (N * P(i))^(-beta)`` with ``N`` the current size, normalised by their
        maximum over this batch (Algorithm 1, line 9), so the largest weight is 1.
        """
        batch_size = self._check_can_sample(batch_size)
        if beta is None or not beta >= 0:
            raise ValueError(f"PrioritizedReplayBuffer.sample needs beta >= 0, got {beta!r}")
        total = self.tree.total()
        if not total > 0:
            raise ValueError("every stored priority is 0 (eps = 0 and zero TD errors), so P(i) of eq. (5) "
                             "is undefined: give the buffer eps > 0")
        segment = total / batch_size
        values = (np.arange(batch_size) + self.rng.random(batch_size)) * segment  # in [0, total)
        indices = self.tree._find(np.minimum(values, total))  # (rounding could pass total)
        probs = self.tree[indices] / total  # P(i), eq. (5)
        weights = (self._size * probs) ** -beta  # w_i = (N P(i))^-beta
        weights /= _max(weights)  # normalised by their maximum (Algorithm 1, line 9)
        return self._gather(indices, weights.astype(np.float32))

    def update_priorities(self, indices, td_errors) -> None:
        """Set ``p_i = |delta_i| + eps`` (eq. 6) for the sampled ``indices`` (line 11)."""
        indices = np.asarray(indices, dtype=np.int64).ravel()
        priorities = np.abs(np.asarray(td_errors, dtype=np.float64).ravel()) + self.eps  # (6)
        if indices.shape != priorities.shape:
            raise ValueError(f"{indices.size} indices but {priorities.size} td_errors")
        if indices.size == 0:
            return
        if _min(indices) < 0 or _max(indices) >= self._size:
            raise ValueError(f"indices must be stored slots in [0, {self._size})")
        p_max = _max(priorities)
        if not p_max < np.inf:  # a NaN or an infinity among the TD errors
            raise ValueError("td_errors must be finite")
        self.max_priority = max(self.max_priority, float(p_max))
        self.tree._set(indices, priorities ** self.alpha)  # the tree holds p^alpha

    def state_dict(self) -> dict:
        """As :meth:`ReplayBuffer.state_dict`, with the priorities and the max priority."""
        import torch

        state = super().state_dict()
        state.update(priorities=torch.as_tensor(self.tree.priorities.copy()),
                     max_priority=self.max_priority)
        return state

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict` (the tree is rebuilt, to the bit, from its leaves)."""
        super().load_state_dict(state)
        self.tree._set(np.arange(self.capacity), np.asarray(state["priorities"], np.float64))
        self.max_priority = float(state["max_priority"])
