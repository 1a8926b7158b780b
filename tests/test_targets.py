"""portdock.learn.targets: the bootstrapped targets of eqs. (2)-(4) against answers computed by hand."""

import numpy as np
import pytest

from portdock.learn.targets import TARGETS, bootstrapped_target

GAMMA = 0.9
# two transitions, three actions; the second one terminated
REWARDS = np.array([1.0, -0.5], dtype=np.float32)
TERMINATED = np.array([False, True])
Q_ONLINE = np.array([[1.0, 3.0, 2.0],   # the online net prefers a = 1 at s'_0
                     [0.0, 5.0, 1.0]], dtype=np.float32)
Q_TARGET = np.array([[4.0, 0.5, 6.0],   # the target net's max at s'_0 is a = 2
                     [7.0, 7.0, 7.0]], dtype=np.float32)


def test_double_dqn_target_is_the_target_net_at_the_online_argmax():
    """Eq. (4): y = r + γ Q_target(s', argmax_a Q_online(s', a)), y = r where terminated."""
    y = bootstrapped_target("double", REWARDS, TERMINATED, GAMMA, Q_ONLINE, Q_TARGET)
    assert y.tolist() == pytest.approx([1.0 + 0.9 * 0.5, -0.5])


def test_dqn_target_is_the_max_over_the_target_net():
    """Eq. (3): y = r + γ max_a Q_target(s', a)."""
    y = bootstrapped_target("dqn", REWARDS, TERMINATED, GAMMA, q_next_target=Q_TARGET)
    assert y.tolist() == pytest.approx([1.0 + 0.9 * 6.0, -0.5])


def test_no_target_network_bootstraps_from_the_online_net():
    """Eq. (2): y = r + γ max_a Q_online(s', a)."""
    y = bootstrapped_target("none", REWARDS, TERMINATED, GAMMA, q_next_online=Q_ONLINE)
    assert y.tolist() == pytest.approx([1.0 + 0.9 * 3.0, -0.5])


def test_the_double_target_differs_from_the_dqn_target_and_never_exceeds_it():
    double = bootstrapped_target("double", REWARDS, TERMINATED, GAMMA, Q_ONLINE, Q_TARGET)
    dqn = bootstrapped_target("dqn", REWARDS, TERMINATED, GAMMA, Q_ONLINE, Q_TARGET)
    assert double[0] != dqn[0] and np.all(double <= dqn)  # a max over the target net bounds any choice


def test_stacked_members_each_use_their_own_values():
    """(M, B) batches: member m's targets are those of its own rows alone."""
    rng = np.random.default_rng(0)
    q_on, q_tg = rng.normal(size=(2, 3, 5, 4)).astype(np.float32)
    r = rng.normal(size=(3, 5)).astype(np.float32)
    done = rng.random((3, 5)) < 0.3
    for target in TARGETS:
        y = bootstrapped_target(target, r, done, 0.99, q_on, q_tg)
        for m in range(3):
            assert np.array_equal(y[m], bootstrapped_target(target, r[m], done[m], 0.99, q_on[m], q_tg[m]))


def test_an_unknown_target_is_named():
    with pytest.raises(ValueError, match="target must be one of 'double', 'dqn', 'none', got 'triple'"):
        bootstrapped_target("triple", REWARDS, TERMINATED, GAMMA, Q_ONLINE, Q_TARGET)
