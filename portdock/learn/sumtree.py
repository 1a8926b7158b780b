"""The sum tree behind prioritized replay: a prefix-sum search in ``O(log N)``, for ``M`` memories at once.

Introduced in chapter 5, *Prioritized replay*: :class:`portdock.learn.prioritized.PrioritizedReplayBuffer`
keeps ``p_i^alpha`` in its leaves and draws a transition with probability ``P(i)`` of
eq. (5) by one walk from the root.
"""

from __future__ import annotations

import numba
import numpy as np

from ..validate import positive_int

__all__ = ["SumTree", "find_leaves", "set_leaves"]

# ufunc reduction: x.min() without its Python wrapper (hot paths)
_min = np.minimum.reduce


class SumTree:
    """Array-backed binary sum trees over ``capacity`` leaves, for any ``capacity``; one per member.

    Each internal node holds the sum of its two children, so the root holds the total
    and a prefix sum is found by one walk from the root: ``O(log N)`` per draw instead of
    ``O(N)``. Node ``i`` has children ``2i`` and ``2i + 1``. With ``M`` members the roots
    are nodes ``M .. 2M - 1`` and level ``d`` is nodes ``[M 2^d, 2M 2^d)``, an ``(M, 2^d)``
    array whose row ``m`` is member ``m``'s level, so one walk over flat node numbers
    updates or searches every tree at once. A single tree (``members=None``, ``M = 1``)
    has its root at node 1 and level ``d`` at ``[2^d, 2^(d+1))``, the textbook layout.
    The leaves are padded up to a power of two with zeros, so every leaf sits at the same
    depth and a capacity such as 10 000 is handled like any other (CleanRL #546 was a
    bug here). A single tree takes and returns 1-D arrays, ``M`` trees ``(M, B)`` arrays.
    """

    def __init__(self, capacity: int, members: int | None = None):
        self.single = members is None
        self.members = M = 1 if members is None else positive_int("members", members)
        self.capacity = positive_int("capacity", capacity)
        self._depth = d = (self.capacity - 1).bit_length()  # levels below the root
        self._tree = t = np.zeros(2 * M << d, dtype=np.float64)  # nodes [0, M) are unused
        self._leaves = t[M << d:2 * M << d].reshape(M, 1 << d)[:, :self.capacity]  # the leaf level, a view
        self._view = self._leaves.view()
        self._view.flags.writeable = False
        self._roots = np.arange(M, 2 * M)[:, None]  # (M, 1): member m's root is node M + m
        self._nodes = t.view()
        self._nodes.flags.writeable = False
        self._root_values = self._nodes[M:2 * M, None]  # (M, 1) view: each member's total

    def _rows(self, x, dtype) -> np.ndarray:
        """``x`` as ``(M, B)``: a single tree's 1-D batch gets the member axis."""
        x = np.asarray(x, dtype=dtype)
        return x.reshape(1, -1) if self.single else x

    @property
    def nodes(self) -> np.ndarray:
        """Read-only view of the flat node array: node ``i``'s children are ``2i`` and ``2i + 1``
        (nodes ``[0, M)`` are unused; chapter 5 draws a tree from it)."""
        return self._nodes

    @property
    def root_values(self) -> np.ndarray:
        """Read-only ``(M, 1)`` view of every member's root, the sum of its leaves."""
        return self._root_values

    def member_leaves(self, m: int) -> np.ndarray:
        """A copy of member ``m``'s ``capacity`` leaf values."""
        return self._leaves[m].copy()

    @property
    def priorities(self) -> np.ndarray:
        """Read-only view of the leaf values: ``(capacity,)``, or ``(M, capacity)``."""
        return self._view[0] if self.single else self._view

    def __getitem__(self, indices):
        """A single tree's leaf values at ``indices``."""
        return self._leaves[0][indices] if self.single else self._leaves[indices]

    def leaf_values(self, indices: np.ndarray) -> np.ndarray:
        """``(M, B)`` leaf values: row ``m`` at member ``m``'s leaves ``indices[m]``."""
        return self._tree[(self._roots << self._depth) + indices]

    def total(self):
        """The sum of all leaves (the root): a float, or ``(M,)`` for ``M`` trees."""
        roots = self._tree[self.members:2 * self.members]
        return float(roots[0]) if self.single else roots.copy()

    def max(self):
        """The largest leaf value: a float, or ``(M,)``."""
        peak = self._leaves.max(axis=1)
        return float(peak[0]) if self.single else peak

    def update(self, indices, priorities) -> None:
        """Set leaves ``indices`` to ``priorities`` (row ``m`` for member ``m``); on a repeat the last wins."""
        indices, priorities = self._rows(indices, np.int64), self._rows(priorities, np.float64)
        if indices.ndim != 2 or indices.shape[0] != self.members or indices.shape != priorities.shape:
            raise ValueError(f"{indices.size} indices but {priorities.size} priorities" if self.single else
                             f"indices {indices.shape} and priorities {priorities.shape} must both be "
                             f"({self.members}, B)")
        if indices.size == 0:
            return
        if indices.min() < 0 or indices.max() >= self.capacity:
            raise ValueError(f"indices must lie in [0, {self.capacity}), got [{indices.min()}, {indices.max()}]")
        if not (np.isfinite(priorities).all() and priorities.min() >= 0):
            raise ValueError("priorities must be finite and non-negative")
        self.set_unchecked(indices, priorities)

    def set_unchecked(self, indices: np.ndarray, priorities: np.ndarray) -> None:
        """:meth:`update` without the checks (int64 and float64 ``(M, B)`` arrays): :func:`set_leaves`."""
        set_leaves(self._tree, self.members, self._depth, indices, priorities)

    def find(self, values) -> np.ndarray:
        """Leaf indices ``i`` with ``cumsum[i-1] <= value < cumsum[i]``, for each value (row ``m``: member ``m``).

        This is ``np.searchsorted(np.cumsum(leaves), values, side="right")`` without the
        ``O(N)`` prefix sum: one walk down the ``O(log N)`` levels (:func:`find_leaves`). Values are clipped to ``[0, total]``; a
        leaf of value 0 is never returned, not even for ``value == total`` (it goes to the
        last positive leaf) or when rounding carries a value past a node's sum.
        """
        t, M = self._tree, self.members
        totals = t[M:2 * M]
        if not _min(totals) > 0:
            raise ValueError("cannot search a sum tree whose total is 0")
        values = np.minimum(np.maximum(self._rows(values, np.float64), 0.0), totals[:, None])
        if not _min(values, axis=None, initial=0.0) >= 0:
            raise ValueError("cannot search for NaN")
        leaves = self.find_unchecked(values)
        return leaves[0] if self.single else leaves

    def find_unchecked(self, values: np.ndarray) -> np.ndarray:
        """:meth:`find` without the checks: ``(M, B)`` float64 values in ``[0, total]``: :func:`find_leaves`."""
        return find_leaves(self._tree, self.members, self._depth, values)


@numba.njit(cache=True)
def find_leaves(tree, members, depth, values):  # pragma: no cover - compiled
    """The walk from the root down to a leaf, for every value of every member: ``(M, B)`` leaf indices.

    Member ``m``'s root is node ``M + m`` of the flat ``tree``, and node ``i``'s children are
    ``2i`` and ``2i + 1``. At each node a value goes left if it is below the left child's
    sum, else right with that sum taken off, but only into a subtree with mass, so that a
    walk never ends at a leaf of priority 0 (rounding can carry a value a hair past a
    node's sum). A member's ``B`` walks go down together, one level at a time, so that
    the memory reads of different walks overlap.
    """
    M, B = values.shape
    leaves = np.empty((M, B), dtype=np.int64)
    node, rest = np.empty(B, np.int64), np.empty(B, np.float64)
    for m in range(M):
        root = members + m
        for j in range(B):
            node[j], rest[j] = root, values[m, j]
        for _ in range(depth):  # one level down for every walk
            for j in range(B):
                left = 2 * node[j]
                if rest[j] >= tree[left] and tree[left + 1] > 0.0:
                    rest[j] -= tree[left]
                    node[j] = left + 1
                else:
                    node[j] = left
        for j in range(B):
            leaves[m, j] = node[j] - (root << depth)
    return leaves


@numba.njit(cache=True)
def set_leaves(tree, members, depth, indices, priorities):  # pragma: no cover - compiled
    """Set member ``m``'s leaves ``indices[m]`` to ``priorities[m]``, then every parent to the sum of its children.

    The leaves are written in order, so where an index repeats the last write wins; then
    the parents of the leaves written, level by level up to the root. ``(M, B)`` arrays.
    """
    M, B = indices.shape
    node = np.empty(B, np.int64)
    for m in range(M):
        base = (members + m) << depth
        for j in range(B):
            node[j] = base + indices[m, j]
            tree[node[j]] = priorities[m, j]
        for _ in range(depth):  # one level up: each parent is the sum of its two children
            for j in range(B):
                node[j] >>= 1
                tree[node[j]] = tree[2 * node[j]] + tree[2 * node[j] + 1]
