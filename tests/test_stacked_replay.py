"""Known answers for the stacked replay memories: member ``m`` is a single buffer, to the bit.

The single buffers of :mod:`portdock.learn.replay` are tested against the math in
``test_replay.py``; here every member of a stack is driven side by side with a single
buffer given the same transitions, TD errors and generator seed, and must agree with it
exactly, whatever the other members hold. The known answers (eq. (5) frequencies, the
weights formula) are checked on the stack directly too.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chisquare

from portdock.learn.prioritized import PrioritizedReplayBuffer
from portdock.learn.replay import ReplayBuffer
from portdock.learn.sumtree import SumTree

from conftest import reload_and_compare

CAPACITIES = [1, 3, 7, 300, 10_000]



def transitions(ids):
    """Every field encodes the id, as in test_replay.add_ids."""
    ids = np.asarray(ids)
    return ids, ids % 4, ids.astype(np.float32) / 2, ids + 1000, ids % 3 == 0


def drive(capacity, members, prioritized, rounds=6, n=5, batch=16, seed=0):
    """Drive a stack and one single buffer per member through the same calls; compare each step."""
    rng = np.random.default_rng(seed)
    seeds = [10 + m for m in range(members)]
    if prioritized:
        stack = PrioritizedReplayBuffer(capacity, rngs=[np.random.default_rng(s) for s in seeds], alpha=0.6)
        singles = [PrioritizedReplayBuffer(capacity, alpha=0.6, rng=np.random.default_rng(s)) for s in seeds]
    else:
        stack = ReplayBuffer(capacity, rngs=[np.random.default_rng(s) for s in seeds])
        singles = [ReplayBuffer(capacity, rng=np.random.default_rng(s)) for s in seeds]
    for r in range(rounds):
        ids = rng.integers(0, 500, size=(members, n))  # each member its own data
        fields = transitions(ids)
        slots = stack.add(*fields)
        for m, single in enumerate(singles):
            np.testing.assert_array_equal(single.add(*(f[m] for f in fields)), slots)
        s = stack.sample(batch, beta=0.4)
        for m, single in enumerate(singles):
            one = single.sample(batch, beta=0.4)
            for name, x, y in zip(s._fields, s, one):
                np.testing.assert_array_equal(x[m], y, err_msg=f"{name} of member {m}, round {r}")
        td = rng.normal(size=s.indices.shape) * rng.uniform(0.1, 5, size=(members, 1))
        stack.update_priorities(s.indices, td)
        for m, single in enumerate(singles):
            single.update_priorities(s.indices[m], td[m])
            if prioritized:
                np.testing.assert_array_equal(stack.tree.priorities[m], single.tree.priorities)
                assert stack.tree.total()[m] == single.tree.total()
                assert stack.max_priority[m] == single.max_priority
    return stack, singles


@pytest.mark.parametrize("capacity", CAPACITIES)
@pytest.mark.parametrize("prioritized", [True, False], ids=["per", "uniform"])
def test_each_member_is_a_single_buffer_to_the_bit(capacity, prioritized):
    drive(capacity, members=3, prioritized=prioritized, rounds=8 if capacity < 300 else 3)


def test_a_member_does_not_depend_on_the_other_members():
    alone, _ = drive(300, members=1, prioritized=True, seed=1)
    # the same calls for row 0 (as `drive` makes them), very different data in rows 1-3
    gens = [np.random.default_rng(10)] + [np.random.default_rng(99 + m) for m in range(3)]
    stack = PrioritizedReplayBuffer(300, rngs=gens, alpha=0.6)
    rng, other = np.random.default_rng(1), np.random.default_rng(5)
    for _ in range(6):
        ids = np.concatenate([rng.integers(0, 500, size=(1, 5)), other.integers(0, 500, size=(3, 5))])
        stack.add(*transitions(ids))
        s = stack.sample(16, beta=0.4)
        td0 = rng.normal(size=(1, 16)) * rng.uniform(0.1, 5, size=(1, 1))
        stack.update_priorities(s.indices, np.concatenate([td0, 1e3 * other.normal(size=(3, 16))]))
    np.testing.assert_array_equal(stack.tree.priorities[0], alone.tree.priorities[0])
    assert stack.max_priority[0] == alone.max_priority[0]


def test_sum_tree_nodes_are_sums_and_find_matches_searchsorted():
    rng = np.random.default_rng(3)
    tree = SumTree(1000, 3)
    alone = [SumTree(1000) for _ in range(3)]
    for _ in range(50):
        idx = rng.integers(0, 1000, size=(3, 40))
        prio = rng.exponential(size=(3, 40)) * (rng.random((3, 40)) < 0.8)
        tree.update(idx, prio)
        for m in range(3):
            alone[m].update(idx[m], prio[m])
    p = tree.priorities
    np.testing.assert_allclose(tree.total(), p.sum(axis=1), rtol=1e-12)
    values = rng.uniform(0, 1, size=(3, 500)) * tree.total()[:, None]
    found = tree.find(values)
    for m in range(3):
        expect = np.searchsorted(np.cumsum(p[m]), values[m], side="right")
        np.testing.assert_array_equal(found[m], alone[m].find(values[m]))  # member m's own tree, to the bit
        agree = found[m] == expect  # a prefix sum adds in another order: equal but at float boundaries
        assert agree.mean() > 0.99
        assert (p[m, found[m]] > 0).all()  # never a zero leaf


def test_sampling_frequencies_follow_p_to_the_alpha_per_member():
    n, alpha = 16, 0.5
    stack = PrioritizedReplayBuffer(n, rngs=[np.random.default_rng(m) for m in range(2)], alpha=alpha, eps=0.0)
    ids = np.broadcast_to(np.arange(n), (2, n))
    stack.add(*transitions(ids))
    td = np.stack([np.arange(1, n + 1, dtype=float), np.linspace(5, 0.1, n)])
    stack.update_priorities(ids, td)
    counts = np.zeros((2, n))
    for _ in range(2_000):
        s = stack.sample(32, beta=0.5)
        for m in range(2):
            counts[m] += np.bincount(s.indices[m], minlength=n)
    for m in range(2):
        expected = td[m] ** alpha / np.sum(td[m] ** alpha)  # eq. (5)
        assert chisquare(counts[m], expected * counts[m].sum()).pvalue > 1e-3


def test_importance_weights_by_hand_in_a_partly_filled_buffer():
    stack = PrioritizedReplayBuffer(10, rngs=[np.random.default_rng(m) for m in range(2)], alpha=1.0, eps=0.0)
    ids = np.broadcast_to(np.arange(4), (2, 4))
    stack.add(*transitions(ids))
    td = np.array([[1.0, 2.0, 3.0, 4.0], [4.0, 1.0, 1.0, 1.0]])
    stack.update_priorities(ids, td)
    s = stack.sample(8, beta=0.7)
    for m in range(2):
        P = td[m] / td[m].sum()
        w = (4 * P[s.indices[m]]) ** -0.7  # (N P(i))^-beta with N = 4 stored
        np.testing.assert_allclose(s.weights[m], w / w.max(), rtol=1e-6)


def test_new_transitions_take_their_own_members_max_priority():
    stack = PrioritizedReplayBuffer(8, rngs=[np.random.default_rng(m) for m in range(2)], alpha=0.5, eps=0.0)
    stack.add(*transitions(np.zeros((2, 2), int)))
    stack.update_priorities(np.array([[0], [1]]), np.array([[9.0], [0.25]]))
    stack.add(*transitions(np.zeros((2, 1), int)))
    np.testing.assert_allclose(stack.max_priority, [9.0, 1.0])
    np.testing.assert_allclose(stack.tree.priorities[:, 2], [3.0, 1.0])  # p^alpha of each member's max


@pytest.mark.parametrize("cls", [ReplayBuffer, PrioritizedReplayBuffer])
def test_state_dict_round_trip_continues_exactly(cls):
    pytest.importorskip("torch")
    a = cls(16, rngs=[np.random.default_rng(m) for m in range(3)])
    a.add(*transitions(np.arange(63).reshape(3, 21)))  # wrapped
    a.update_priorities(np.broadcast_to(np.arange(16), (3, 16)), np.linspace(-2, 3, 48).reshape(3, 16))
    b = reload_and_compare(a, cls(16, rngs=[np.random.default_rng(100 + m) for m in range(3)]),
                           lambda buf: buf.add(*transitions(np.full((3, 1), 99))))
    if cls is PrioritizedReplayBuffer:
        np.testing.assert_array_equal(a.tree._tree, b.tree._tree)
        np.testing.assert_array_equal(a.max_priority, b.max_priority)
    with pytest.raises(ValueError, match="memories of shape"):
        cls(16, rngs=[np.random.default_rng(0)]).load_state_dict(a.state_dict())


def test_member_is_a_detached_single_buffer():
    stack, singles = drive(50, members=2, prioritized=True, rounds=4)
    one = stack.member(1)
    assert isinstance(one, PrioritizedReplayBuffer) and len(one) == len(stack)
    np.testing.assert_array_equal(one.tree.priorities, singles[1].tree.priorities)
    assert one.max_priority == singles[1].max_priority
    before = stack.rngs[1].bit_generator.state
    one.sample(32, beta=0.5)  # its own copy of the generator
    assert stack.rngs[1].bit_generator.state == before
    assert isinstance(drive(50, 2, prioritized=False, rounds=1)[0].member(0), ReplayBuffer)


def test_bad_input_raises_clear_errors():
    with pytest.raises(TypeError, match="Generator"):
        ReplayBuffer(8, rngs=[0, 1])
    stack = PrioritizedReplayBuffer(8, rngs=[np.random.default_rng(0), np.random.default_rng(1)])
    with pytest.raises(ValueError, match="empty replay buffer"):
        stack.sample(2, beta=0.5)
    with pytest.raises(ValueError, match=r"actions must be a \(2, n\) batch"):
        stack.add(*transitions(np.arange(3)))
    with pytest.raises(ValueError, match=r"rewards has shape \(2, 2\), expected \(2, 3\)"):
        ids = np.zeros((2, 3), int)
        stack.add(ids, ids, np.zeros((2, 2)), ids, ids > 0)
    stack.add(*transitions(np.zeros((2, 3), int)))
    with pytest.raises(ValueError, match="beta"):
        stack.sample(2)
    with pytest.raises(ValueError, match="finite"):
        stack.update_priorities(np.zeros((2, 1), int), np.array([[np.nan], [1.0]]))
    with pytest.raises(ValueError, match="stored slots"):
        stack.update_priorities(np.full((2, 1), 5), np.ones((2, 1)))
