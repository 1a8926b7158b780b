"""The sum tree behind prioritized replay: a prefix-sum search in ``O(log N)``, for ``M`` memories at once.

Introduced in chapter 5, *Prioritized replay*: :class:`portdock.learn.prioritized.PrioritizedReplayBuffer`
keeps ``p_i^alpha`` in its leaves and draws a transition with probability ``P(i)`` of
eq. (5) by one walk from the root.
"""

from __future__ import annotations

import numpy as np

from ..validate import positive_int

__all__ = ["SumTree"]

# ufunc reductions: x.min(), x.all() without their Python wrappers (hot paths)
_min, _all = np.minimum.reduce, np.logical_and.reduce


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

    #: a speed knob with no effect on results: the levels above the first one with this
    #: many nodes are small, so :meth:`update` recomputes them whole (one numpy call per
    #: level, cheaper than indexing) and :meth:`find` crosses them in one prefix sum
    TOP_NODES = 1024

    def __init__(self, capacity: int, members: int | None = None):
        self.single = members is None
        self.members = M = 1 if members is None else positive_int("members", members)
        self.capacity = positive_int("capacity", capacity)
        self._depth = d = (self.capacity - 1).bit_length()  # levels below the root
        self._tree = t = np.zeros(2 * M << d, dtype=np.float64)  # nodes [0, M) are unused
        self._even, self._odd = t[0::2], t[1::2]  # _even[i] = t[2i] (left child), _odd[i] = t[2i + 1]
        self._level = [t[M << k:2 * M << k].reshape(M, 1 << k) for k in range(d + 1)]  # views
        self._top = min(d, self.TOP_NODES.bit_length() - 1)  # levels above it are "top"
        self._leaves = self._level[d][:, :self.capacity]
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
        """:meth:`update` without the checks (int64 and float64 ``(M, B)`` arrays)."""
        nodes = ((self._roots << self._depth) + indices).ravel()  # the leaves' node numbers
        priorities = priorities.ravel()
        # numpy leaves the winner of a repeated fancy-index assignment unspecified, so keep
        # each node's last write; rows follow each other in node order, so the flat batch is
        # strictly increasing (no repeats) iff every row is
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
        """Leaf indices ``i`` with ``cumsum[i-1] <= value < cumsum[i]``, for each value (row ``m``: member ``m``).

        This is ``np.searchsorted(np.cumsum(leaves), values, side="right")`` without the
        ``O(N)`` prefix sum: one over the (at most ``TOP_NODES``) nodes of a level, then a
        walk down the ``O(log N)`` levels below it. Values are clipped to ``[0, total]``; a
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
        """:meth:`find` without the checks: ``(M, B)`` float64 values in ``[0, total]``."""
        # cross the top levels at once: a prefix sum over each member's nodes of level `_top`
        # (np.searchsorted has no batch axis: one call per member, on that member's row; searching
        # all but the last bound keeps pos in range when value == total)
        M, level = self.members, self._level[self._top]
        cumsum = np.cumsum(level, axis=1)
        pos = np.empty(values.shape, dtype=np.int64)
        for m in range(M):
            pos[m] = np.searchsorted(cumsum[m, :-1], values[m], side="right")
        rows = self._roots - M
        at = pos + rows * level.shape[1]  # node `pos` of row m, in the flat level
        rest = values - (cumsum.ravel()[at] - level.ravel()[at])  # the value left inside node `pos`
        nodes = pos + (self._roots << self._top)
        t, even = self._tree, self._even
        for _ in range(self._top, self._depth):  # then one level down per iteration
            left_sum = even[nodes]
            go_right = rest >= left_sum
            rest -= left_sum * go_right
            nodes += nodes
            nodes += go_right
        # rounding can carry a value past a node's sum, and on into a zero leaf: redo those
        # rare draws with the careful walk, which never enters an empty subtree
        leaves = nodes - (self._roots << self._depth)
        if _min(t[nodes], axis=None) == 0:
            empty = t[nodes] == 0
            leaves[empty] = self.careful_find(values[empty], np.broadcast_to(rows, values.shape)[empty])
        return leaves

    def careful_find(self, values: np.ndarray, members=0) -> np.ndarray:
        """The textbook walk from the root, going right only into subtrees with mass.

        ``values`` is a batch of prefix sums, ``members`` the member whose tree each one
        searches (default member 0, a single tree's). Returns their leaf indices.
        """
        nodes = self.members + np.broadcast_to(np.asarray(members, dtype=np.int64), np.shape(values))  # roots
        for _ in range(self._depth):
            left_sum, right_sum = self._even[nodes], self._odd[nodes]
            # every node entered has a positive sum, so the leaf reached does too
            go_right = (values >= left_sum) & (right_sum > 0)
            values = np.where(go_right, values - left_sum, values)
            nodes = 2 * nodes + go_right
        return nodes - ((self.members + np.asarray(members, dtype=np.int64)) << self._depth)
