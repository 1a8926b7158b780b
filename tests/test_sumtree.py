"""Known-answer tests for the sum tree behind prioritized replay (portdock.learn.sumtree)."""

from __future__ import annotations

import numpy as np
import pytest

from portdock.learn.sumtree import SumTree

CAPACITIES = [1, 2, 3, 7, 300, 10_000]  # 10 000 walks below the top levels



# ---------------------------------------------------------------- sum tree


@pytest.mark.parametrize("capacity", CAPACITIES)
def test_sum_tree_total_and_every_node_after_1000_batched_updates(capacity):
    rng = np.random.default_rng(capacity)
    tree, leaves = SumTree(capacity), np.zeros(capacity)
    for step in range(1000):
        n = int(rng.integers(1, 65))
        idx = rng.integers(0, capacity, n)  # repeats are common: the last one must win
        prio = rng.random(n) * (rng.random(n) > 0.2)  # some exact zeros
        tree.update(idx, prio)
        for i, p in zip(idx, prio):  # the sequential reference
            leaves[i] = p
    np.testing.assert_array_equal(tree.priorities, leaves)
    assert tree.total() == pytest.approx(leaves.sum(), rel=1e-12)
    assert tree.max() == leaves.max()
    t = tree._tree
    internal = np.arange(1, t.size // 2)
    np.testing.assert_array_equal(t[internal], t[2 * internal] + t[2 * internal + 1])
    np.testing.assert_array_equal(t[t.size // 2 + capacity:], 0.0)  # padding stays empty


def test_sum_tree_repeated_index_last_write_wins():
    tree = SumTree(5)
    tree.update([3, 1, 3, 3], [1.0, 2.0, 7.0, 5.0])
    np.testing.assert_array_equal(tree.priorities, [0, 2, 0, 5, 0])
    assert tree.total() == 7.0 and tree[3] == 5.0


@pytest.mark.parametrize("capacity", CAPACITIES)
def test_find_matches_searchsorted_on_cumsum(capacity):
    rng = np.random.default_rng(1 + capacity)
    # integer priorities: every sum is exact, so the tree and np.cumsum agree to the bit
    leaves = rng.integers(0, 5, capacity).astype(float)
    leaves[rng.integers(capacity)] = 3.0  # at least one positive leaf
    tree = SumTree(capacity)
    tree.update(np.arange(capacity), leaves)
    cumsum = np.cumsum(leaves)
    boundaries = cumsum[cumsum < cumsum[-1]]
    values = np.concatenate([rng.random(5000) * cumsum[-1], [0.0], boundaries])
    expected = np.searchsorted(cumsum, values, side="right")
    np.testing.assert_array_equal(tree.find(values), expected)
    assert np.all(leaves[tree.find(values)] > 0)
    # value == total is past every bound: it goes to the last positive leaf
    assert tree.find([cumsum[-1]])[0] == np.flatnonzero(leaves)[-1]


def test_find_never_returns_a_zero_leaf_at_float_edges():
    rng = np.random.default_rng(2)
    for capacity in (3, 7, 300, 10_000):
        # priorities over 30 orders of magnitude, a third of them exactly 0
        leaves = 10.0 ** rng.uniform(-15, 15, capacity) * (rng.random(capacity) < 0.66)
        leaves[-1] = 0.0  # trailing zero: value == total must not land there
        leaves[0] = 1.0
        tree = SumTree(capacity)
        tree.update(np.arange(capacity), leaves)
        total, cumsum = tree.total(), np.cumsum(leaves)
        edges = np.concatenate([cumsum, np.nextafter(cumsum, 0), np.nextafter(cumsum, np.inf)])
        values = np.concatenate([edges, [0.0, total, np.nextafter(total, 0), -1.0, 2 * total],
                                 rng.random(20_000) * total])
        found = tree.find(values)
        assert np.all(leaves[found] > 0), "a zero-priority leaf was returned"


def test_find_on_an_empty_tree_or_nan_raises():
    tree = SumTree(4)
    with pytest.raises(ValueError, match="total is 0"):
        tree.find([0.0])
    tree.update([1], [2.0])
    with pytest.raises(ValueError, match="NaN"):
        tree.find([0.5, np.nan])
