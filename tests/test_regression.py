"""Regression to Q* (portdock.learn.regression): which network can represent the paper task's answer.

Known answers, measured: the table network fitted to Q* of the paper task docks near-optimally
from both starts on every seed, on the marina and on two generated ports of other sizes; the
(128, 128) MLP on the Fourier features, fitted the same way, does not (its greedy policy
loops on the marina; chapter 3 shows it with 20 000 steps, the test with 5 000).
"""

import numpy as np
import pytest

from portdock.exact.values import q_value_iteration
from portdock.learn.improved import paper_task
from portdock.learn.regression import RegressionConfig, fit_q_star, representability
from portdock.world.generator import generate

TABLE = RegressionConfig(network="table", hidden=(), optimizer="sgd", learning_rate=0.5 * 256, steps=2_000)


@pytest.mark.parametrize("port", ["marina", (101, 24, 32), (102, 40, 56)])
def test_the_table_network_fitted_to_q_star_docks_near_optimally(port):
    env = paper_task() if port == "marina" else paper_task(generate(*port))
    found = representability(env, TABLE, seeds=(0, 1, 2))
    assert found.near_optimal == [True, True, True], found.scores
    assert min(found.agreement) > 0.99


def test_the_fitted_table_is_q_star_on_the_water():
    """SGD at α = 0.5 on the squared error halves the error of a state drawn once: after 2 000 steps the table is Q*."""
    env = paper_task(generate(101, 24, 32))
    model = env.unwrapped.model
    q_star = q_value_iteration(model, 0.99)
    fitted = fit_q_star(model, q_star, RegressionConfig(network="table", hidden=(), optimizer="sgd",
                                                        learning_rate=0.5 * 256, huber_delta=None, steps=2_000))
    water = model.water_states()
    np.testing.assert_allclose(fitted[0][water], q_star[water], atol=1e-4)  # float32 of values up to 50


def test_the_mlp_fitted_to_q_star_does_not_dock_on_the_marina():
    found = representability(paper_task(), RegressionConfig(steps=5_000), seeds=(0,))
    assert found.near_optimal == [False], found.scores


def test_the_regression_knows_the_names_the_learners_know():
    from portdock.learn.config import NETWORKS, OPTIMIZERS
    from portdock.learn.optimizer import OPTIMIZERS as MADE

    assert set(OPTIMIZERS) == set(MADE)
    for network in NETWORKS:
        RegressionConfig(network=network, hidden=() if network == "table" else (8,))
    for optimizer in OPTIMIZERS:
        RegressionConfig(optimizer=optimizer)


def test_bad_regression_settings_are_refused_in_one_line():
    with pytest.raises(ValueError, match="no hidden layers"):
        RegressionConfig(network="table")
    with pytest.raises(ValueError, match="network must be"):
        RegressionConfig(network="cnn")
    with pytest.raises(ValueError, match="q_star must be"):
        fit_q_star(paper_task(generate(101, 24, 32)), np.zeros((3, 4)), TABLE)
