"""portdock.learn.presets: the book's settings, on known values."""

import pytest


def test_large_port_config_is_the_documented_marina_setting():
    from portdock.learn.presets import LARGE_PORT, large_port_config

    big = large_port_config()
    # the values its docstring and the README give, written out (not read back from LARGE_PORT)
    assert (big.hidden, big.batch_size, big.buffer_size, big.updates_per_iteration) == ((128, 128), 256, 100_000, 4)
    assert (big.epsilon_fraction, big.total_steps, big.eval_every) == (0.05, 300_000, 2_500)
    # and the book's settings elsewhere
    assert (big.gamma, big.learning_rate, big.n_envs, big.potential, big.target) == (0.99, 1e-3, 16, "chart", "double")
    assert large_port_config(learning_rate=3e-4, hidden=(32,)).hidden == (32,)
    assert large_port_config(learning_rate=3e-4).learning_rate == 3e-4
    with pytest.raises(TypeError):
        LARGE_PORT["hidden"] = (8,)  # read-only
