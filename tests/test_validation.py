"""Bad input gets a clear error: cases found in review of the port world."""

import numpy as np
import pytest

from portdock import BatchedPortEnv, PortDockingEnv, PortMap, imaging, planning
from portdock.wind import WindField

CORRIDOR = PortMap.from_ascii("S...\n...G")


def test_float_image_outside_unit_range_is_rejected():
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        imaging.to_grayscale(np.full((4, 4), 40.0))


def test_reset_at_the_berth_is_rejected():
    env = PortDockingEnv(CORRIDOR)
    with pytest.raises(ValueError, match="berth itself"):
        env.reset(seed=0, options={"start": CORRIDOR.goal})


def test_windfield_with_a_direction_is_rejected():
    field = WindField.uniform(CORRIDOR.shape, "low", "E")
    with pytest.raises(ValueError, match="own directions"):
        PortDockingEnv(CORRIDOR, wind=field, wind_direction="N")


def test_dijkstra_source_is_validated():
    with pytest.raises(ValueError, match="off the grid"):
        planning.dijkstra_costs(CORRIDOR, source=(9, 9))


def test_from_array_accepts_a_single_start():
    pm = PortMap.from_array(CORRIDOR.land, (0, 0), CORRIDOR.goal)
    assert pm.starts == [(0, 0)]


def test_batched_start_states_exclude_the_berth():
    env = PortDockingEnv(CORRIDOR)
    goal_state = env.model.state(CORRIDOR.goal)
    with pytest.raises(ValueError, match="not the berth"):
        BatchedPortEnv(env, 2, start_states=[goal_state])
