"""portdock.learn.shaping: the potentials and advice, on hand-solved corridors and the chart."""

import dataclasses

import numpy as np

from portdock import PortDockingEnv, PortMap, exact
from portdock.learn.dqn import DQN
from portdock.learn.shaping import distance_potential

from dqn_cases import set_constant_q, SMALL, TINY


def test_distance_potential_is_the_windless_value_on_a_corridor():
    env = PortDockingEnv(PortMap.from_ascii("S....G"), wind="none", expansion_depth=0)
    phi = distance_potential(env.model, gamma=0.9)
    values, _ = exact.value_iteration(env, gamma=0.9)
    np.testing.assert_allclose(phi[:5], values[:5], rtol=1e-9)
    assert phi[5] == 0.0


def test_chart_action_values_are_the_windless_optimum_and_the_untrained_learner_follows_them():
    env = PortDockingEnv(SMALL, wind="low", expansion_depth=0)
    agent = DQN(env, dataclasses.replace(TINY, shaping=1.0, potential="chart_q"), seeds=[0])
    calm = PortDockingEnv(SMALL, wind="none", expansion_depth=0)
    q = exact.q_value_iteration(calm, TINY.gamma)
    np.testing.assert_allclose(agent.advice, q, rtol=1e-5, atol=1e-5)
    set_constant_q(agent.online, [0.0, 0.0, 0.0, 0.0])  # a network that outputs nothing
    np.testing.assert_array_equal(agent.greedy_policies()[0], q.argmax(axis=1))
    assert np.all(agent.potential == 0)  # the reward itself is not shaped
