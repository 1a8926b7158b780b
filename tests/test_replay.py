"""Known-answer tests for the replay buffers: proportional PER and uniform replay (the sum tree: test_sumtree.py).

Each known bug class of these structures has a test that names it: a capacity that is
not a power of two (CleanRL #546), the newest transition never drawn (baselines #76),
a size-1 buffer, zero-priority leaves drawn.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
from scipy.stats import chisquare

from portdock.learn.prioritized import PrioritizedReplayBuffer, importance_weights, priority, sampling_probability
from portdock.learn.replay import ReplayBuffer, ReplaySample
from portdock.learn.sumtree import SumTree

from conftest import reload_and_compare

def add_ids(buffer, ids):
    """Add transitions numbered ``ids``; every field encodes the id, to check pairing."""
    ids = np.asarray(ids)
    return buffer.add(ids, ids % 4, ids.astype(np.float32) / 2, ids + 1000, ids % 3 == 0)


def check_pairing(s: ReplaySample):
    """The fields of each sampled row belong to one transition."""
    np.testing.assert_array_equal(s.actions, s.obs % 4)
    np.testing.assert_array_equal(s.rewards, s.obs.astype(np.float32) / 2)
    np.testing.assert_array_equal(s.next_obs, s.obs + 1000)
    np.testing.assert_array_equal(s.terminated, s.obs % 3 == 0)


def filled_per(td_errors, **kwargs) -> PrioritizedReplayBuffer:
    """A full prioritized buffer of ``len(td_errors)`` transitions with those TD errors."""
    n = len(td_errors)
    kwargs.setdefault("rng", np.random.default_rng(0))
    buffer = PrioritizedReplayBuffer(n, **kwargs)
    add_ids(buffer, np.arange(n))
    buffer.update_priorities(np.arange(n), td_errors)
    return buffer


def draw_counts(buffer, n_batches, batch_size=32, beta=0.5):
    counts = np.zeros(buffer.capacity, dtype=np.int64)
    for _ in range(n_batches):
        counts += np.bincount(buffer.sample(batch_size, beta).indices, minlength=buffer.capacity)
    return counts


# ---------------------------------------------------------------- prioritized replay


def test_capacity_10000_not_a_power_of_two_samples_every_region():
    """CleanRL #546: a sum tree whose capacity is not a power of two mis-sampled."""
    n = 10_000
    buffer = filled_per(np.zeros(n), eps=0.0, alpha=1.0)
    for leaf in (n - 1, 0, 8191, 8192, 5000):  # all the mass on one leaf
        buffer.tree.update(np.arange(n), np.zeros(n))
        buffer.tree.update([leaf], [1.0])
        s = buffer.sample(64, beta=0.5)
        np.testing.assert_array_equal(s.indices, leaf)
        np.testing.assert_array_equal(s.obs, leaf)
        np.testing.assert_array_equal(s.weights, 1.0)
    buffer.tree.update(np.arange(n), np.ones(n))  # uniform: each tenth gets a tenth
    per_tenth = draw_counts(buffer, 1000).reshape(10, -1).sum(1)
    assert chisquare(per_tenth).pvalue > 0.001
    assert per_tenth[-1] == pytest.approx(3200, rel=0.01)


@pytest.mark.parametrize("cls", [ReplayBuffer, PrioritizedReplayBuffer])
def test_size_one_buffer(cls):
    buffer = cls(1, rng=np.random.default_rng(0))
    add_ids(buffer, [7])
    s = buffer.sample(5, beta=0.4)
    np.testing.assert_array_equal(s.indices, 0)
    np.testing.assert_array_equal(s.obs, 7)
    np.testing.assert_array_equal(s.weights, 1.0)
    buffer.update_priorities(s.indices, np.full(5, 3.0))
    add_ids(buffer, [8, 9])  # the newest one replaces it
    assert len(buffer) == 1
    np.testing.assert_array_equal(buffer.sample(3, beta=0.4).obs, 9)


def test_newest_transition_gets_max_priority_and_is_drawn():
    """baselines #76: the sampler's range left out the newest transition."""
    buffer = filled_per(np.full(10, 0.1), alpha=1.0, eps=0.0)  # p = 0.1 each; max stays p1 = 1
    assert buffer.max_priority == 1.0
    (slot,) = add_ids(buffer, [10])  # overwrites slot 0, with the max priority 1
    assert slot == 0 and buffer.tree[0] == 1.0
    # total 1.9 in 32 strata of 1.9 / 32: the new leaf [0, 1) holds 16 or 17 of them
    for _ in range(50):
        s = buffer.sample(32, beta=0.5)
        assert np.sum(s.obs == 10) in (16, 17)
    buffer.update_priorities([0], [4.0])  # a larger TD error raises the max priority
    assert buffer.max_priority == 4.0
    (slot,) = add_ids(buffer, [11])
    assert buffer.tree[slot] == 4.0


@pytest.mark.parametrize("cls", [ReplayBuffer, PrioritizedReplayBuffer])
def test_newest_index_drawn_with_its_uniform_frequency(cls):
    """baselines #76 again: 7 of 10 slots filled, equal priorities, slot 6 is newest."""
    buffer = cls(10, rng=np.random.default_rng(3))
    add_ids(buffer, np.arange(7))
    counts = draw_counts(buffer, 2000)  # 64 000 draws, 1/7 each
    assert counts[7:].sum() == 0
    # five standard deviations: binomial for uniform draws; stratified draws give slot 6
    # 4 + Bernoulli(4/7) of each batch's 32 (32 / 7 = 4 4/7 strata per slot)
    sd = np.sqrt(64_000 / 7 * 6 / 7) if cls is ReplayBuffer else np.sqrt(2000 * 4 / 7 * 3 / 7)
    assert abs(counts[6] - 64_000 / 7) < 5 * sd


def test_zero_priority_leaf_never_drawn():
    buffer = filled_per(np.linspace(0.5, 2.0, 20))
    zeros = [0, 5, 6, 13, 19]  # the first, the last and two neighbours
    buffer.tree.update(zeros, np.zeros(len(zeros)))
    counts = draw_counts(buffer, 3125)  # 100 000 draws
    assert counts[zeros].sum() == 0
    assert counts.sum() == 100_000 and np.all(np.delete(counts, zeros) > 0)


@pytest.mark.parametrize("alpha", [0.5, 1.0])
def test_sampling_frequencies_follow_p_to_the_alpha(alpha):
    td = np.array([0.1, -2.0, 0.5, 3.0, -0.05, 1.0, 0.0, 4.0, -1.5, 0.2,
                   0.3, -0.7, 2.5, 0.01, 5.0, -0.4, 0.9, 1.2, -3.5, 0.6])
    buffer = filled_per(td, alpha=alpha, eps=1e-3)
    p_alpha = (np.abs(td) + 1e-3) ** alpha  # eq. (6), then eq. (5)
    np.testing.assert_allclose(buffer.tree.priorities, p_alpha, rtol=1e-12)
    counts = draw_counts(buffer, 2000)
    expected = counts.sum() * p_alpha / p_alpha.sum()
    assert chisquare(counts, expected).pvalue > 0.001
    assert chisquare(counts).pvalue < 1e-9  # and the test can tell them from uniform


def test_alpha_zero_is_uniform():
    buffer = filled_per(np.linspace(0, 10, 20), alpha=0.0)
    np.testing.assert_array_equal(buffer.tree.priorities, 1.0)
    s = buffer.sample(32, beta=1.0)
    np.testing.assert_array_equal(s.weights, 1.0)
    assert chisquare(draw_counts(buffer, 500)).pvalue > 0.001


@pytest.mark.parametrize("beta, weights", [
    (1.0, [0.25, 0.25, 0.5, 1.0]),  # (N P)^-1 = [1/2, 1/2, 1, 2] / 2
    (0.5, [0.5, 0.5, 2 ** -0.5, 1.0]),  # (N P)^-1/2 = [1/√2, 1/√2, 1, √2] / √2
])
def test_importance_weights_by_hand(beta, weights):
    # p = [4, 2, 1, 1], alpha 1, eps 0: P = [1/2, 1/4, 1/8, 1/8], N = 4, N P = [2, 1, 1/2, 1/2].
    # The 4 strata of width 2 give leaves 0, 0, 1 and then 2 or 3.
    buffer = filled_per([4.0, -2.0, 1.0, 1.0], alpha=1.0, eps=0.0)
    for _ in range(20):
        s = buffer.sample(4, beta=beta)
        np.testing.assert_array_equal(s.indices[:3], [0, 0, 1])
        assert s.indices[3] in (2, 3)
        np.testing.assert_allclose(s.weights, weights, rtol=1e-6)
        assert s.weights.max() == 1.0 and s.weights.dtype == np.float32


def test_eq6_priority_eq5_probability_and_the_weights_by_hand():
    """The pure functions of eqs. (5)-(6) and line 9, on numbers worked out by hand."""
    np.testing.assert_array_equal(priority(np.array([-2.0, 0.0, 0.5]), 0.25), [2.25, 0.25, 0.75])  # |δ| + ε
    p_alpha = np.array([4.0, 2.0, 1.0, 1.0])  # p^α with α = 1
    np.testing.assert_array_equal(sampling_probability(p_alpha, p_alpha.sum()), [0.5, 0.25, 0.125, 0.125])
    # N = 4: N P = [2, 1, 1/2, 1/2]; β = 1: (N P)^-1 = [1/2, 1, 2, 2], over the max 2
    np.testing.assert_allclose(importance_weights(np.array([0.5, 0.25, 0.125, 0.125]), 4, 1.0),
                               [0.25, 0.5, 1.0, 1.0], rtol=1e-15)
    # one row per member, each normalised by its own maximum; β = 0 weighs every draw 1
    w = importance_weights(np.array([[0.5, 0.25], [0.1, 0.4]]), 2, 0.5)
    np.testing.assert_allclose(w, [[2 ** -0.5, 1.0], [1.0, 0.5]], rtol=1e-15)
    assert importance_weights(np.array([0.3, 0.7]), 5, 0.0).tolist() == [1.0, 1.0]


def test_weights_formula_in_a_partly_filled_buffer():
    buffer = PrioritizedReplayBuffer(8, alpha=0.5, eps=0.0, rng=np.random.default_rng(4))
    add_ids(buffer, np.arange(3))  # N = 3, not the capacity 8
    buffer.update_priorities([0, 1, 2], [1.0, -4.0, 9.0])  # p^alpha = 1, 2, 3
    for _ in range(20):
        s = buffer.sample(5, beta=0.7)
        w = (3 * np.array([1.0, 2.0, 3.0])[s.indices] / 6.0) ** -0.7  # (N P(i))^-beta
        np.testing.assert_allclose(s.weights, w / w.max(), rtol=1e-6)


def test_weights_are_normalised_by_the_batch_maximum():
    # a batch of one always has weight 1; normalising by the buffer-wide maximum weight
    # (that of the smallest priority, 1) would give leaf 0 the weight (6 / 1)^-beta instead
    buffer = filled_per([6.0, 1.0, 1.0], alpha=1.0, eps=0.0)
    samples = [buffer.sample(1, beta=0.5) for _ in range(50)]
    assert {s.indices[0] for s in samples} == {0, 1, 2}
    assert all(s.weights[0] == 1.0 for s in samples)


def test_same_generator_seed_same_samples_and_global_state_untouched():
    state = np.random.get_state()[1].copy()
    a, b = (filled_per(np.arange(50.0), rng=np.random.default_rng(9)) for _ in range(2))
    for _ in range(5):
        sa, sb = a.sample(32, 0.5), b.sample(32, 0.5)
        np.testing.assert_array_equal(sa.indices, sb.indices)
    np.testing.assert_array_equal(np.random.get_state()[1], state)


# ---------------------------------------------------------------- uniform replay


def stored_obs(buffer) -> np.ndarray:
    """The observation slots of a single buffer (through its public checkpoint state)."""
    return np.asarray(buffer.state_dict()["obs"])


def test_uniform_buffer_wraps_around_and_keeps_the_newest():
    buffer = ReplayBuffer(10, rng=np.random.default_rng(5))
    start = 0
    for n in (3, 7, 4, 1, 5, 5):  # 25 transitions, 2.5 x capacity, in uneven batches
        add_ids(buffer, np.arange(start, start + n))
        start += n
    assert len(buffer) == 10
    np.testing.assert_array_equal(np.sort(stored_obs(buffer)), np.arange(15, 25))
    np.testing.assert_array_equal(stored_obs(buffer)[(25 + np.arange(10)) % 10], np.arange(15, 25))
    s = buffer.sample(1000)
    check_pairing(s)
    assert set(s.obs) == set(range(15, 25))
    np.testing.assert_array_equal(s.obs, stored_obs(buffer)[s.indices])
    assert s.indices.min() >= 0 and s.indices.max() < 10
    np.testing.assert_array_equal(s.weights, 1.0)
    twin = copy.deepcopy(buffer)
    assert buffer.update_priorities(s.indices, 1e3 * np.arange(1000.0)) is None  # uniform: no priorities
    np.testing.assert_array_equal(buffer.sample(50).indices, twin.sample(50).indices)  # nothing changed


def test_batch_larger_than_capacity_keeps_its_newest():
    buffer = ReplayBuffer(10, rng=np.random.default_rng(6))
    add_ids(buffer, np.arange(4))
    add_ids(buffer, np.arange(100, 123))  # 23 > 10
    np.testing.assert_array_equal(np.sort(stored_obs(buffer)), np.arange(113, 123))
    add_ids(buffer, [500])  # then the oldest kept one (113) goes
    np.testing.assert_array_equal(np.sort(stored_obs(buffer)), np.r_[np.arange(114, 123), 500])
    per = PrioritizedReplayBuffer(10, rng=np.random.default_rng(6))
    add_ids(per, np.arange(23))
    assert np.sort(stored_obs(per)).tolist() == list(range(13, 23)) and per.tree.total() == 10.0


def test_partly_filled_uniform_buffer_draws_only_stored_slots():
    buffer = ReplayBuffer(100, obs_shape=(3,), obs_dtype=np.float32,
                          rng=np.random.default_rng(7))
    obs = np.arange(12, dtype=np.float32).reshape(4, 3)
    buffer.add(obs, [0, 1, 2, 3], np.zeros(4), obs + 1, np.zeros(4, bool))
    s = buffer.sample(200)
    assert set(s.indices) == {0, 1, 2, 3}
    np.testing.assert_array_equal(s.obs, obs[s.indices])
    np.testing.assert_array_equal(s.next_obs, obs[s.indices] + 1)
    assert s.obs.dtype == np.float32


# ---------------------------------------------------------------- checkpoints


@pytest.mark.parametrize("cls", [ReplayBuffer, PrioritizedReplayBuffer])
def test_state_dict_round_trip_continues_exactly(cls):
    pytest.importorskip("torch")
    a = cls(16, rng=np.random.default_rng(8))
    add_ids(a, np.arange(21))  # wrapped
    a.update_priorities(np.arange(16), np.linspace(-2, 3, 16))
    b = reload_and_compare(a, cls(16, rng=np.random.default_rng(123)), lambda buf: add_ids(buf, [99]))
    if cls is PrioritizedReplayBuffer:
        np.testing.assert_array_equal(a.tree._tree, b.tree._tree)
        assert a.max_priority == b.max_priority
    with pytest.raises(ValueError, match="observations of shape"):
        cls(8).load_state_dict(a.state_dict())


# ---------------------------------------------------------------- bad input


def test_bad_input_raises_clear_errors():
    for bad in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match="capacity must be a positive integer"):
            ReplayBuffer(bad)
        with pytest.raises(ValueError, match="capacity must be a positive integer"):
            SumTree(bad)
    with pytest.raises(TypeError, match="numpy.random.Generator"):
        ReplayBuffer(4, rng=0)
    for cls in (ReplayBuffer, PrioritizedReplayBuffer):
        buffer = cls(4, obs_shape=(2,), obs_dtype=np.float32)
        with pytest.raises(ValueError, match="empty replay buffer"):
            buffer.sample(2, beta=0.5)
        obs = np.zeros((3, 2))
        with pytest.raises(ValueError, match=r"obs has shape \(3, 3\), expected \(3, 2\)"):
            buffer.add(np.zeros((3, 3)), [0, 1, 2], np.zeros(3), obs, np.zeros(3, bool))
        with pytest.raises(ValueError, match=r"rewards has shape \(2,\), expected \(3,\)"):
            buffer.add(obs, [0, 1, 2], np.zeros(2), obs, np.zeros(3, bool))
        with pytest.raises(ValueError, match="actions must be a non-empty 1-D batch"):
            buffer.add(obs[0], 1, 0.0, obs[0], False)  # one unbatched transition
        buffer.add(obs, [0, 1, 2], np.zeros(3), obs, np.zeros(3, bool))
        with pytest.raises(ValueError, match="batch_size must be a positive integer"):
            buffer.sample(0, beta=0.5)
    per = filled_per([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="needs beta"):
        per.sample(2)
    with pytest.raises(ValueError, match="2 indices but 3 td_errors"):
        per.update_priorities([0, 1], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="td_errors must be finite"):
        per.update_priorities([0, 1], [1.0, np.nan])
    with pytest.raises(ValueError, match=r"stored slots in \[0, 3\)"):
        per.update_priorities([3], [1.0])
    with pytest.raises(ValueError, match="alpha must be non-negative"):
        PrioritizedReplayBuffer(4, alpha=-0.5)
    zero = PrioritizedReplayBuffer(4, eps=0.0)  # eps = 0 and only zero TD errors: P(i) is 0/0
    zero.add([0], [0], [0.0], [1], [False])
    zero.update_priorities([0], [0.0])
    with pytest.raises(ValueError, match="every stored priority is 0.*eps > 0"):
        zero.sample(2, beta=0.5)
    tree = SumTree(4)
    with pytest.raises(ValueError, match="finite and non-negative"):
        tree.update([0], [-1.0])
    with pytest.raises(ValueError, match=r"indices must lie in \[0, 4\)"):
        tree.update([4], [1.0])


# ---------------------------------------------------------------- multi-step returns

def _episode_buffer(ended, terminated, rewards, cls=ReplayBuffer, stride=1):
    """A single buffer of len(rewards) transitions: obs i, next_obs 100 + i, the given flags."""
    n = len(rewards)
    buffer = cls(16, rng=np.random.default_rng(0))
    ids = np.arange(n)
    for lo in range(0, n, stride):
        sl = slice(lo, lo + stride)
        buffer.add(ids[sl], ids[sl] % 4, np.asarray(rewards, np.float32)[sl], 100 + ids[sl],
                   np.asarray(terminated)[sl], np.asarray(ended)[sl])
    return buffer


@pytest.mark.parametrize("cls", [ReplayBuffer, PrioritizedReplayBuffer])
def test_n_step_returns_sum_discounted_rewards_and_stop_at_episode_ends(cls):
    """Rewards 1, 2, 3, 4, 5, 6: the episode is cut by the time limit after 2, terminates after 4."""
    g = 0.5
    rewards = [1, 2, 3, 4, 5, 6]
    ended = [False, True, False, True, False, False]
    terminated = [False, False, False, True, False, False]
    buffer = _episode_buffer(ended, terminated, rewards, cls)
    R, nxt, term, disc = buffer.n_step(np.arange(6), 3, g)
    # from 0: two moves, then the time limit: bootstrap from s_2 = next_obs[1] with γ²
    # from 2: two moves, then termination: no bootstrap
    # from 4: two moves to the newest transition: bootstrap from next_obs[5] with γ²
    np.testing.assert_allclose(R, [1 + g * 2, 2, 3 + g * 4, 4, 5 + g * 6, 6])
    np.testing.assert_array_equal(nxt, [101, 101, 103, 103, 105, 105])
    np.testing.assert_array_equal(term, [False, False, True, True, False, False])
    np.testing.assert_allclose(disc, [g ** 2, g, g ** 2, g, g ** 2, g])
    # n = 1 is the stored transition and γ
    R1, nxt1, term1, disc1 = buffer.n_step(np.arange(6), 1, g)
    np.testing.assert_allclose(R1, rewards)
    np.testing.assert_array_equal(nxt1, 100 + np.arange(6))
    np.testing.assert_array_equal(term1, terminated)
    np.testing.assert_allclose(disc1, g)


def test_n_step_returns_follow_each_episode_every_stride_slots_and_each_member():
    """Two episodes stepped side by side (stride 2): slot 2t + e is episode e's move t."""
    g = 0.9
    buffer = ReplayBuffer(32, rngs=[np.random.default_rng(0), np.random.default_rng(1)])
    rewards = np.array([[1.0, 10.0], [2.0, 20.0], [3.0, 30.0], [4.0, 40.0]])  # (t, e), member 0
    for t in range(4):
        r = np.stack([rewards[t], -rewards[t]])  # member 1: the negated rewards
        term = np.array([[False, t == 1]] * 2)  # episode 1 terminates after its second move
        buffer.add(np.full((2, 2), t), np.zeros((2, 2), int), r.astype(np.float32), np.full((2, 2), 10 + t), term)
    idx = np.array([[0, 1, 4], [0, 1, 4]])
    R, nxt, term, disc = buffer.n_step(idx, 3, g, stride=2)
    want = [1 + g * 2 + g * g * 3, 10 + g * 20, 3 + g * 4]
    np.testing.assert_allclose(R, [want, [-w for w in want]], rtol=1e-6)
    np.testing.assert_array_equal(nxt, [[12, 11, 13]] * 2)
    np.testing.assert_array_equal(term, [[False, True, False]] * 2)
    np.testing.assert_allclose(disc, [[g ** 3, g ** 2, g ** 2]] * 2, rtol=1e-6)


def test_n_step_returns_past_the_ring_wrap():
    """A full ring of 4: the oldest slot's successors are found past the end of the array."""
    g = 0.5
    buffer = ReplayBuffer(4, rng=np.random.default_rng(0))
    for t in range(6):  # slots 0..3 then 0, 1 again: slot 2 is move 2, slot 0 is move 4
        buffer.add([t], [0], np.array([t], np.float32), [50 + t], [False])
    R, nxt, _, disc = buffer.n_step(np.array([2]), 3, g)
    np.testing.assert_allclose(R, [2 + g * 3 + g * g * 4])
    np.testing.assert_array_equal(nxt, [54])
    np.testing.assert_allclose(disc, [g ** 3])
