"""portdock.validate: the shared argument checks, on known answers."""

import numpy as np
import pytest

from portdock import PortDockingEnv, world
from portdock.validate import as_model, check_rng, positive_int


def test_positive_int_accepts_whole_numbers_from_one():
    assert positive_int("n", 3) == 3 and positive_int("n", np.int64(7)) == 7
    for bad in (0, -2, 2.0, True, "3", None):
        with pytest.raises(ValueError, match="n must be a positive integer"):
            positive_int("n", bad)


def test_check_rng_takes_a_generator_or_makes_one():
    g = np.random.default_rng(1)
    assert check_rng(g) is g
    assert isinstance(check_rng(None), np.random.Generator)
    with pytest.raises(TypeError, match="numpy.random.Generator"):
        check_rng(np.random.RandomState(0))


def test_as_model_unwraps_envs_and_passes_models():
    env = PortDockingEnv(world.training_harbour())
    import gymnasium as gym

    wrapped = gym.wrappers.TimeLimit(env, 10)
    assert as_model(env) is env.model and as_model(wrapped) is env.model and as_model(env.model) is env.model
    with pytest.raises(TypeError, match="expected a PortDockingEnv or PortModel, got int"):
        as_model(3)
