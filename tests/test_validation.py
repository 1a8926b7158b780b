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


# -- found in a second review --------------------------------------------------------
def test_paths_need_a_deterministic_policy_and_take_a_start_index():
    env = PortDockingEnv(CORRIDOR, wind="none", expansion_depth=0)
    with pytest.raises(ValueError, match="deterministic policy"):
        planning.rollout(env, planning.uniform_policy(env), seed=0)  # (S, 4) probabilities
    east = np.full(env.model.n_states, 3)
    assert planning.nominal_path(env, east, start=0) == planning.nominal_path(env, east, start=CORRIDOR.starts[0])
    assert planning.nominal_path(env, east.reshape(CORRIDOR.shape)) == planning.nominal_path(env, east)
    with pytest.raises(ValueError, match="max_steps must be a positive"):
        planning.nominal_path(env, east, max_steps=0)
    with pytest.raises(ValueError, match=r"actions must be 0..3"):
        planning.nominal_path(env, np.full(env.model.n_states, 4))


def test_sixteen_bit_images_keep_their_contrast(tmp_path):
    from PIL import Image

    pixels = np.full((20, 40), 20_000, np.uint16)
    pixels[:, 20:] = 60_000  # the right half is bright: land
    Image.fromarray(pixels).save(tmp_path / "port.png")
    np.testing.assert_allclose(np.unique(imaging.read_grayscale(tmp_path / "port.png")),
                               [20_000 * 255 / 65_535, 60_000 * 255 / 65_535])
    pm = PortMap.from_image(tmp_path / "port.png", starts=[(0, 0)], goal=(3, 1), block=5)
    assert pm.land[:, :4].sum() == 0 and pm.land[:, 4:].all()


def test_bad_images_masks_and_layers_are_refused():
    with pytest.raises(ValueError, match="finite numbers"):
        imaging.to_grayscale(np.array([[0.5, np.nan]]))
    with pytest.raises(ValueError, match="2-D pixel mask"):
        imaging.block_grid(np.zeros(10, bool), 2)
    from portdock.expansion import expansion_layers, layer_penalties

    land = np.zeros((1, 9), bool)
    land[0, 0] = True
    with pytest.raises(ValueError, match="depth is 2"):
        layer_penalties(expansion_layers(land, 4), 2)  # would give negative costs
    with pytest.raises(ValueError, match="whole zone indices"):
        WindField(np.array([[0.9, 1.7]]), ("low", "low"), ("E", "E"))


def test_cells_must_be_whole_and_a_single_start_is_accepted_everywhere():
    with pytest.raises(ValueError, match="whole cell indices"):
        PortMap.from_array(CORRIDOR.land, [(0.9, 1.6)], CORRIDOR.goal)
    assert CORRIDOR.replace(starts=(0, 1)).starts == [(0, 1)]


def test_the_batched_env_takes_the_time_limit_of_a_made_env():
    import gymnasium as gym

    from portdock.env import ENV_ID

    made = gym.make(ENV_ID, port_map=CORRIDOR, max_episode_steps=3)
    assert BatchedPortEnv(made, 2).max_episode_steps == 3 == planning._horizon(made, None)
    assert BatchedPortEnv(PortDockingEnv(CORRIDOR), 2).max_episode_steps == 400


def test_a_saved_batch_continues_exactly_under_another_block_size():
    env = PortDockingEnv(CORRIDOR, wind="high", expansion_depth=0)
    a = BatchedPortEnv(env, 3, block=7)
    a.reset(seed=[1, 2, 3])
    rng = np.random.default_rng(0)
    for _ in range(5):
        a.step(rng.integers(0, 4, 3))
    b = BatchedPortEnv(env, 3, block=1024)
    b.load_state_dict(a.state_dict())
    for _ in range(40):
        actions = rng.integers(0, 4, 3)
        for x, y in zip(a.step(actions)[:4], b.step(actions)[:4]):
            np.testing.assert_array_equal(x, y)


def test_the_docking_step_reports_plain_ints():
    import json

    env = PortDockingEnv(PortMap.from_ascii("S.G"), wind="none", expansion_depth=0)
    env.reset(seed=0)
    env.step(3)
    *_, info = env.step(3)
    assert info["event"] == "docked" and json.loads(json.dumps(info["cell"])) == [0, 2]


def test_routes_refuse_empty_and_impossible_requests():
    from portdock import routes

    with pytest.raises(ValueError, match="non-empty"):
        routes.clearance([], CORRIDOR.land)
    with pytest.raises(ValueError, match="non-empty"):
        routes.collides(np.zeros((0, 2)), CORRIDOR.land)
    with pytest.raises(ValueError, match="non-empty"):
        routes.simplify_turns([], CORRIDOR.land)
    pts = [(0, 0), (0, 5), (5, 5), (5, 9)]
    for kwargs, message in [({"samples_per_cell": 0}, "samples_per_cell"), ({"degree": 7}, "degree"),
                            ({"smoothing": -1}, "smoothing")]:
        with pytest.raises(ValueError, match=message):
            routes.smooth(pts, **kwargs)
