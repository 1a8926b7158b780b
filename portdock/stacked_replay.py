"""The replay memories of ``M`` learners as one: :class:`StackedReplayBuffer` and
:class:`StackedPrioritizedReplayBuffer`.

:class:`portdock.dqn.DQN` trains ``M`` learners side by side, and each has its own replay
memory. Held as ``M`` :class:`portdock.replay.PrioritizedReplayBuffer` objects, every
iteration costs ``M`` calls of ``add``, ``sample`` and ``update_priorities``, and that
Python loop, not the arithmetic, was most of what a second member cost. Here the ``M``
memories are one set of arrays with a leading member axis (row ``m`` is member ``m``'s
memory) and each operation is one pass of numpy calls for all members, the replay
counterpart of :class:`portdock.networks.StackedQNetwork`.

The math is :mod:`portdock.replay`'s, unchanged: priorities ``p = |delta| + eps`` (eq. 6),
draws with ``P(i) = p_i^alpha / sum_k p_k^alpha`` (eq. 5), stratified over the batch,
weights ``(N P(i))^-beta`` normalised by the batch maximum (Algorithm 1, line 9), new
transitions at the largest priority seen (line 5). Each member draws from its own
``numpy.random.Generator``, the only per-member loop left (one small call per member), so
member ``m`` draws exactly what a single buffer holding member ``m``'s transitions and
priorities draws with that generator, to the bit, whatever the other members hold. A
test checks it.

Introduced in chapter 5, *Prioritized replay* (the chapter uses the single buffers; this
module only makes the same thing cheaper for many learners).
"""

from __future__ import annotations

import json

import numpy as np

from .replay import PrioritizedReplayBuffer, ReplayBuffer, ReplaySample, SumTree, _all, _max, _min, _positive_int

__all__ = ["StackedSumTree", "StackedReplayBuffer", "StackedPrioritizedReplayBuffer"]



class StackedSumTree:
    """``members`` sum trees of ``capacity`` leaves in one array, updated and searched together.

    A :class:`portdock.replay.SumTree` keeps node ``i``'s children at ``2i`` and ``2i + 1``
    with the root at node 1. Put the roots at nodes ``M .. 2M - 1`` instead and the same
    rule holds ``M`` trees at once: level ``d`` is nodes ``[M 2^d, 2M 2^d)``, an ``(M, 2^d)``
    array whose row ``m`` is member ``m``'s level ``d``, and a node's parent is still
    ``i >> 1``. So one walk over flat node indices updates or searches every member's tree
    at once, with exactly the additions and comparisons that member's own ``SumTree``
    would make (the same ``TOP_NODES`` shortcut included).

    ``update(indices, priorities)`` and ``find(values)`` take ``(M, B)`` arrays, row ``m``
    for member ``m``; ``total()`` is ``(M,)``.
    """

    def __init__(self, members: int, capacity: int):
        self.members = M = _positive_int("members", members)
        self.capacity = _positive_int("capacity", capacity)
        self._depth = d = (self.capacity - 1).bit_length()
        self._tree = t = np.zeros(2 * M << d, dtype=np.float64)  # nodes [0, M) are unused
        self._even, self._odd = t[0::2], t[1::2]  # _even[i] = t[2i] (left child), _odd[i] = t[2i + 1]
        self._level = [t[M << k:2 * M << k].reshape(M, 1 << k) for k in range(d + 1)]  # views
        self._top = min(d, SumTree.TOP_NODES.bit_length() - 1)  # as SumTree: levels above are "top"
        self._leaves = self._level[d][:, :self.capacity]
        self._view = self._leaves.view()
        self._view.flags.writeable = False
        self._roots = np.arange(M, 2 * M)[:, None]  # (M, 1): member m's root is node M + m

    @property
    def priorities(self) -> np.ndarray:
        """Read-only ``(M, capacity)`` view of the leaf values."""
        return self._view

    def total(self) -> np.ndarray:
        """``(M,)`` each member's sum of leaves (its root)."""
        return self._tree[self.members:2 * self.members].copy()

    def update(self, indices, priorities) -> None:
        """Set member ``m``'s leaves ``indices[m]`` to ``priorities[m]``; a repeated index: the last wins."""
        indices = np.asarray(indices, dtype=np.int64)
        priorities = np.asarray(priorities, dtype=np.float64)
        if indices.ndim != 2 or indices.shape[0] != self.members or indices.shape != priorities.shape:
            raise ValueError(f"indices {indices.shape} and priorities {priorities.shape} must both be "
                             f"({self.members}, B)")
        if indices.size == 0:
            return
        if indices.min() < 0 or indices.max() >= self.capacity:
            raise ValueError(f"indices must lie in [0, {self.capacity}), got [{indices.min()}, {indices.max()}]")
        if not (np.isfinite(priorities).all() and priorities.min() >= 0):
            raise ValueError("priorities must be finite and non-negative")
        self._set(indices, priorities)

    def _set(self, indices: np.ndarray, priorities: np.ndarray) -> None:
        """:meth:`update` without the checks (int64 and float64 ``(M, B)`` arrays)."""
        nodes = ((self._roots << self._depth) + indices).ravel()  # the leaves' node numbers
        priorities = priorities.ravel()
        # rows follow each other in node order, so the flat batch is strictly increasing iff
        # every row is; otherwise keep each node's last write, as SumTree does
        if nodes.size > 1 and not _all(nodes[1:] > nodes[:-1]):
            nodes, last = np.unique(nodes[::-1], return_index=True)
            priorities = priorities[::-1][last]
        t, even, odd = self._tree, self._even, self._odd
        t[nodes] = priorities
        for _ in range(self._depth - self._top):  # the parents, level by level
            nodes >>= 1
            t[nodes] = even[nodes] + odd[nodes]
        M = self.members
        for k in range(self._top - 1, -1, -1):  # the small top levels, whole
            lo, hi = M << k, 2 * M << k
            np.add(even[lo:hi], odd[lo:hi], out=t[lo:hi])

    def find(self, values) -> np.ndarray:
        """``(M, B)`` leaf indices: row ``m`` is member ``m``'s :meth:`SumTree.find` of ``values[m]``.

        Values are clipped to ``[0, total]``; a zero leaf is never returned.
        """
        t, M = self._tree, self.members
        totals = t[M:2 * M]
        if not _min(totals) > 0:
            raise ValueError("cannot search a sum tree whose total is 0")
        values = np.minimum(np.maximum(np.asarray(values, dtype=np.float64), 0.0), totals[:, None])
        if not _min(values, axis=None, initial=0.0) >= 0:
            raise ValueError("cannot search for NaN")
        # cross the top levels at once: a prefix sum over each member's nodes of level `_top`
        # (np.searchsorted has no batch axis: one call per member, on that member's row)
        level = self._level[self._top]
        cumsum = np.cumsum(level, axis=1)
        pos = np.empty(values.shape, dtype=np.int64)
        for m in range(M):
            pos[m] = np.searchsorted(cumsum[m, :-1], values[m], side="right")
        rows = self._roots - M
        rest = values - (cumsum[rows, pos] - level[rows, pos])  # the value left inside node `pos`
        nodes = pos + (self._roots << self._top)
        even = self._even
        for _ in range(self._top, self._depth):  # then one level down per iteration
            left_sum = even[nodes]
            go_right = rest >= left_sum
            rest -= left_sum * go_right
            nodes += nodes
            nodes += go_right
        # rounding can carry a value past a node's sum, into a zero leaf: redo those draws
        # with the careful walk, which never enters an empty subtree
        if _min(t[nodes], axis=None) == 0:
            empty = t[nodes] == 0
            nodes[empty] = self._careful_find(values[empty], np.broadcast_to(self._roots, values.shape)[empty])
        return nodes - (self._roots << self._depth)

    def _careful_find(self, values: np.ndarray, roots: np.ndarray) -> np.ndarray:
        """The textbook walk from each value's root, going right only into subtrees with mass."""
        nodes = roots.copy()
        for _ in range(self._depth):
            left_sum, right_sum = self._even[nodes], self._odd[nodes]
            go_right = (values >= left_sum) & (right_sum > 0)
            values = np.where(go_right, values - left_sum, values)
            nodes = 2 * nodes + go_right
        return nodes


class StackedReplayBuffer:
    """``M`` ring buffers of ``capacity`` transitions, one per learner, sampled uniformly.

    Every member adds the same number of transitions per step (one per parallel env), so
    the ring position and size are shared; the contents and the generators are not.

    Args:
        rngs: one ``numpy.random.Generator`` per member (their number is ``M``).
        capacity: each member's replay memory size ``N`` (Table II: 10 000).
        obs_dtype: dtype of observations (state indices by default).
    """

    def __init__(self, rngs, capacity: int, obs_dtype=np.int64):
        self.rngs = list(rngs)
        if not self.rngs or not all(isinstance(g, np.random.Generator) for g in self.rngs):
            raise TypeError("rngs must be a non-empty list of numpy.random.Generator, one per member")
        self.members = M = len(self.rngs)
        self.capacity = N = _positive_int("capacity", capacity)
        self.obs_dtype = obs_dtype
        self._obs = np.zeros((M, N), dtype=obs_dtype)
        self._next_obs = np.zeros_like(self._obs)
        self._actions = np.zeros((M, N), dtype=np.int64)
        self._rewards = np.zeros((M, N), dtype=np.float32)
        self._terminated = np.zeros((M, N), dtype=bool)
        self._rows = np.arange(M)[:, None]
        self._pos = 0
        self._size = 0

    def __len__(self) -> int:
        """The number of transitions each member has stored (at most ``capacity``)."""
        return self._size

    def add(self, obs, actions, rewards, next_obs, terminated) -> np.ndarray:
        """Store ``n`` transitions per member (arrays ``(M, n)``); return their slots ``(n,)``."""
        actions = np.asarray(actions)
        M, n = actions.shape if actions.ndim == 2 else (-1, -1)
        if M != self.members or n < 1:
            raise ValueError(f"actions must be a ({self.members}, n) batch, got shape {actions.shape}")
        batch = [np.asarray(a) for a in (obs, actions, rewards, next_obs, terminated)]
        for name, arr in zip(("obs", "actions", "rewards", "next_obs", "terminated"), batch):
            if arr.shape != (M, n):
                raise ValueError(f"{name} has shape {arr.shape}, expected {(M, n)} as the actions")
        skip = max(0, n - self.capacity)  # overwritten within this very batch
        slots = (self._pos + skip + np.arange(n - skip)) % self.capacity
        for store, arr in zip((self._obs, self._actions, self._rewards, self._next_obs, self._terminated), batch):
            store[:, slots] = arr[:, skip:]
        self._pos = (self._pos + n) % self.capacity
        self._size = min(self._size + n, self.capacity)
        return slots

    def _gather(self, indices: np.ndarray, weights: np.ndarray) -> ReplaySample:
        r = self._rows
        return ReplaySample(self._obs[r, indices], self._actions[r, indices], self._rewards[r, indices],
                            self._next_obs[r, indices], self._terminated[r, indices], indices, weights)

    def _check_can_sample(self, batch_size) -> int:
        batch_size = _positive_int("batch_size", batch_size)
        if self._size == 0:
            raise ValueError("cannot sample from an empty replay buffer: add transitions first")
        return batch_size

    def sample(self, batch_size: int, beta: float | None = None) -> ReplaySample:
        """Draw ``batch_size`` transitions per member uniformly with replacement: ``(M, B)`` arrays."""
        batch_size = self._check_can_sample(batch_size)
        indices = np.stack([g.integers(0, self._size, size=batch_size) for g in self.rngs])
        return self._gather(indices, np.ones(indices.shape, dtype=np.float32))

    def update_priorities(self, indices, td_errors) -> None:
        """Do nothing: uniform replay has no priorities (kept so learners need no branch)."""

    # -- one member as a single buffer, and checkpoints ----------------------------
    def _single(self) -> ReplayBuffer:
        return ReplayBuffer(self.capacity, obs_dtype=self.obs_dtype)

    def member(self, m: int) -> ReplayBuffer:
        """A copy of member ``m``'s memory as a single :mod:`portdock.replay` buffer.

        Its generator starts from a copy of member ``m``'s, so sampling from it leaves
        training untouched (and neither sees the other's later changes).
        """
        single = self._single()
        single.load_state_dict(self._member_state(m))
        return single

    def _member_state(self, m: int) -> dict:
        arrays = {"obs": self._obs[m], "next_obs": self._next_obs[m], "actions": self._actions[m],
                  "rewards": self._rewards[m], "terminated": self._terminated[m]}
        return dict(arrays, pos=self._pos, size=self._size, rng=json.dumps(self.rngs[m].bit_generator.state))

    def state_dict(self) -> dict:
        """Everything needed to continue exactly: contents ``(M, N)``, ring position, generators."""
        import torch  # only checkpoints need torch

        arrays = {"obs": self._obs, "next_obs": self._next_obs, "actions": self._actions,
                  "rewards": self._rewards, "terminated": self._terminated}
        state = {k: torch.as_tensor(v.copy()) for k, v in arrays.items()}
        state.update(pos=self._pos, size=self._size, rngs=json.dumps([g.bit_generator.state for g in self.rngs]))
        return state

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict`; the number of members and the capacity must match."""
        obs = np.asarray(state["obs"])
        if obs.shape != self._obs.shape:
            raise ValueError(f"state holds memories of shape {obs.shape}, this buffer {self._obs.shape} (M, capacity)")
        for name in ("obs", "next_obs", "actions", "rewards", "terminated"):
            getattr(self, "_" + name)[...] = np.asarray(state[name])
        self._pos, self._size = int(state["pos"]), int(state["size"])
        for g, s in zip(self.rngs, json.loads(state["rngs"])):
            g.bit_generator.state = s


class StackedPrioritizedReplayBuffer(StackedReplayBuffer):
    """``M`` proportional prioritized replay memories (the paper's eqs. 5-6) in one.

    Member ``m`` behaves exactly as a :class:`portdock.replay.PrioritizedReplayBuffer`
    with member ``m``'s generator: a :class:`StackedSumTree` holds every member's
    ``p_i^alpha``, and each member keeps its own largest priority (Algorithm 1, line 1:
    ``p1 = 1``) for new transitions.

    Args:
        rngs, capacity, obs_dtype: as for :class:`StackedReplayBuffer`.
        alpha: how much prioritization is used, eq. (5): 0 is uniform (Table II: 0.5).
        eps: the small constant of eq. (6) that keeps every priority positive.
    """

    def __init__(self, rngs, capacity: int, obs_dtype=np.int64, alpha: float = 0.5, eps: float = 1e-3):
        super().__init__(rngs, capacity, obs_dtype)
        if not alpha >= 0:
            raise ValueError(f"alpha must be non-negative (0 = uniform), got {alpha!r}")
        if not eps >= 0:
            raise ValueError(f"eps must be non-negative, got {eps!r}")
        self.alpha, self.eps = float(alpha), float(eps)
        self.tree = StackedSumTree(self.members, self.capacity)
        self.max_priority = np.ones(self.members)  # Algorithm 1, line 1: p1 = 1, per member

    def add(self, obs, actions, rewards, next_obs, terminated) -> np.ndarray:
        """Store ``(M, n)`` transitions, each at its member's maximal priority (Algorithm 1, line 5)."""
        slots = super().add(obs, actions, rewards, next_obs, terminated)
        p = np.broadcast_to((self.max_priority ** self.alpha)[:, None], (self.members, slots.size))
        self.tree._set(np.broadcast_to(slots, p.shape), p)
        return slots

    def sample(self, batch_size: int, beta: float | None = None) -> ReplaySample:
        """Draw ``batch_size`` transitions per member with ``P(i)`` of eq. (5), and their weights.

        Stratified as :meth:`PrioritizedReplayBuffer.sample`: member ``m``'s ``[0, total_m)``
        is cut into ``batch_size`` equal segments, one value drawn uniformly in each.
        """
        batch_size = self._check_can_sample(batch_size)
        if beta is None or not beta >= 0:
            raise ValueError(f"StackedPrioritizedReplayBuffer.sample needs beta >= 0, got {beta!r}")
        total = self.tree.total()[:, None]  # (M, 1)
        segment = total / batch_size
        u = np.stack([g.random(batch_size) for g in self.rngs])
        indices = self.tree.find((np.arange(batch_size) + u) * segment)
        probs = self.tree._leaves[self._rows, indices] / total  # P(i), eq. (5)
        weights = (self._size * probs) ** -beta  # w_i = (N P(i))^-beta
        weights /= weights.max(axis=1, keepdims=True)  # normalised by each member's batch maximum (line 9)
        return self._gather(indices, weights.astype(np.float32))

    def update_priorities(self, indices, td_errors) -> None:
        """Set ``p_i = |delta_i| + eps`` (eq. 6) for each member's sampled ``indices`` (line 11)."""
        indices = np.asarray(indices, dtype=np.int64)
        priorities = np.abs(np.asarray(td_errors, dtype=np.float64)) + self.eps  # (6)
        if indices.shape != priorities.shape or indices.ndim != 2 or indices.shape[0] != self.members:
            raise ValueError(f"indices {indices.shape} and td_errors {priorities.shape} must both be "
                             f"({self.members}, B)")
        if indices.size == 0:
            return
        if _min(indices, axis=None) < 0 or _max(indices, axis=None) >= self._size:
            raise ValueError(f"indices must be stored slots in [0, {self._size})")
        p_max = priorities.max(axis=1)
        if not _max(p_max) < np.inf:  # a NaN or an infinity among the TD errors
            raise ValueError("td_errors must be finite")
        np.maximum(self.max_priority, p_max, out=self.max_priority)
        self.tree._set(indices, priorities ** self.alpha)  # the tree holds p^alpha

    def _single(self) -> PrioritizedReplayBuffer:
        return PrioritizedReplayBuffer(self.capacity, obs_dtype=self.obs_dtype, alpha=self.alpha, eps=self.eps)

    def _member_state(self, m: int) -> dict:
        return dict(super()._member_state(m), priorities=self.tree.priorities[m].copy(),
                    max_priority=float(self.max_priority[m]))

    def state_dict(self) -> dict:
        """As :meth:`StackedReplayBuffer.state_dict`, with the priorities and each member's max priority."""
        import torch

        state = super().state_dict()
        state.update(priorities=torch.as_tensor(self.tree.priorities.copy()),
                     max_priority=torch.as_tensor(self.max_priority.copy()))
        return state

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict` (the trees are rebuilt, to the bit, from their leaves)."""
        super().load_state_dict(state)
        leaves = np.broadcast_to(np.arange(self.capacity), (self.members, self.capacity))
        self.tree._set(leaves, np.asarray(state["priorities"], np.float64))
        self.max_priority[:] = np.asarray(state["max_priority"], np.float64)
