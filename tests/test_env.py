"""PortDockingEnv: Gymnasium contract, dynamics, rewards, wind statistics, resets, rendering."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from scipy import stats

import portdock
from conftest import make_env
from portdock import PortDockingEnv, PortMap
from portdock.world.wind import DRIFT, WindField
from conftest import CORRIDOR_MAP as CORRIDOR

#: a rock at (1, 2); the berth in the south-east corner.
ROCK = """
S....
..#..
....G
"""


def _open_sea(level, direction="E", size=30):
    """An all-water ``size x size`` chart with the berth in a corner and uniform wind."""
    pm = PortMap.from_array(np.zeros((size, size), dtype=bool), [(0, 0)], (size - 1, size - 1))
    return PortDockingEnv(pm, wind=WindField.uniform(pm.shape, level, direction), expansion_depth=0)


# -- the Gymnasium contract ----------------------------------------------------------
@pytest.mark.filterwarnings("ignore:.*Not able to test alternative render modes")
@pytest.mark.parametrize("observation", ["index", "coords", "local", "onehot"])
def test_check_env_passes(small_port, observation):
    env = PortDockingEnv(small_port, wind="mixed", wind_seed=2, observation=observation)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a checker warning is a failure here
        check_env(env.unwrapped, skip_render_check=True)
    for mode in ("ansi", "rgb_array"):
        check_env(PortDockingEnv(small_port, observation=observation, render_mode=mode))


def test_make_registered_env_has_a_time_limit_of_400():
    assert portdock.ENV_ID == "portdock/PortDocking-v0"
    env = gym.make("portdock/PortDocking-v0")
    assert env.spec.max_episode_steps == 400
    assert isinstance(env.unwrapped, PortDockingEnv)
    assert env.unwrapped.port_map.shape == (50, 70)  # the bundled marina by default
    _, info = env.reset(seed=0, options={"start": 0})
    assert info["cell"] == (46, 3)
    for t in range(1, 401):
        # sailing south: open sea down to the chart's edge, then bumping it forever
        _, reward, terminated, truncated, info = env.step(1)
        assert not terminated
        assert truncated == (t == 400), t
    assert info["cell"] == (49, 3)


def test_make_with_another_time_limit(small_port):
    env = gym.make(portdock.ENV_ID, port_map=small_port, max_episode_steps=3)
    env.reset(seed=0, options={"start": 0})
    flags = [env.step(0)[3] for _ in range(3)]  # 'up' at row 0: stays put
    assert flags == [False, False, True]


def test_same_seed_twins_agree_at_every_step(small_port):
    def make():
        return gym.make(portdock.ENV_ID, port_map=small_port, wind="high", wind_seed=4,
                        observation="local", max_episode_steps=25)

    a, b = make(), make()
    oa, ia = a.reset(seed=11)
    ob, ib = b.reset(seed=11)
    rng = np.random.default_rng(0)
    episodes = 0
    for _ in range(600):
        np.testing.assert_array_equal(oa, ob)
        assert ia == ib
        act = int(rng.integers(4))
        oa, ra, ta, tra, ia = a.step(act)
        ob, rb, tb, trb, ib = b.step(act)
        assert (ra, ta, tra) == (rb, tb, trb)
        np.testing.assert_array_equal(oa, ob)
        assert ia == ib
        if ta or tra:
            episodes += 1
            oa, ia = a.reset()
            ob, ib = b.reset()
    assert episodes >= 20  # the comparison spans many episodes and resets


def test_different_seeds_give_different_wind(small_port):
    def drifts(seed):
        env = PortDockingEnv(small_port, wind="high", wind_seed=4)
        env.reset(seed=seed)
        cells = []
        for _ in range(100):
            env.reset(options={"start": (4, 1)})
            cells.append(env.step(3)[4]["cell"])  # right, then the wind's say
        return cells

    assert drifts(1) == drifts(1)
    assert drifts(1) != drifts(2)


# -- wind drift statistics -----------------------------------------------------------
def _drift_counts(level, n=20_000, direction="E", seed=2024):
    env = _open_sea(level, direction)
    env.reset(seed=seed)
    start = np.array((15, 10))
    moved = start + (-1, 0)  # action 'up'
    unit = np.array(portdock.world.wind.DIRECTIONS[direction])
    counts = np.zeros(3, dtype=np.int64)
    for _ in range(n):
        env.reset(options={"start": tuple(start)})
        _, reward, terminated, _, info = env.step(0)
        offset = np.array(info["cell"]) - moved
        k = int(offset @ unit)
        np.testing.assert_array_equal(offset, k * unit)  # drift only downwind
        assert not terminated and reward == -0.1
        counts[k] += 1
    return counts


def test_high_wind_drift_frequencies_follow_drift_table():
    counts = _drift_counts("high")
    expected = np.array(DRIFT["high"]) * counts.sum()
    assert stats.chisquare(counts, expected).pvalue > 1e-3
    assert counts[2] > 0


def test_medium_wind_drift_frequencies_follow_drift_table():
    counts = _drift_counts("medium")
    assert counts[2] == 0  # medium wind never drifts two cells
    expected = np.array(DRIFT["medium"][:2]) * counts.sum()
    assert stats.chisquare(counts[:2], expected).pvalue > 1e-3


@pytest.mark.parametrize("direction", ["S", "W", "N"])
def test_drift_goes_downwind_in_every_direction(direction):
    counts = _drift_counts("high", n=3000, direction=direction, seed=5)
    assert (counts > 0).all()  # 0, 1 and 2 cells, all along the wind (checked inside)


def test_no_wind_never_drifts():
    np.testing.assert_array_equal(_drift_counts("none", n=2000), [2000, 0, 0])


# -- dynamics and rewards ------------------------------------------------------------
def test_collision_terminates_and_leaves_the_vessel_on_its_cell():
    env = make_env(PortMap.from_ascii(ROCK))
    env.reset(seed=0, options={"start": (1, 1)})
    obs, reward, terminated, truncated, info = env.step(3)  # right, into the rock at (1, 2)
    assert reward == pytest.approx(-0.1 + -10.0, abs=1e-12)
    assert terminated and not truncated
    assert info == {"cell": (1, 1), "event": "collided"}
    assert obs == 1 * 5 + 1 and env.cell == (1, 1)


def test_docking_terminates_with_step_plus_goal():
    env = make_env(PortMap.from_ascii(ROCK))
    env.reset(seed=0, options={"start": (1, 4)})
    obs, reward, terminated, truncated, info = env.step(1)  # down onto the berth (2, 4)
    assert reward == pytest.approx(-0.1 + 10.0, abs=1e-12)
    assert terminated and not truncated
    assert info == {"cell": (2, 4), "event": "docked"}
    assert obs == 2 * 5 + 4


def test_off_grid_move_stays_put():
    env = make_env(PortMap.from_ascii(ROCK))
    env.reset(seed=0, options={"start": 0})
    for action in (0, 2):  # up and left off the north-west corner
        obs, reward, terminated, _, info = env.step(action)
        assert (obs, reward, terminated, info["cell"], info["event"]) == (0, -0.1, False, (0, 0), "moved")
    obs, reward, *_ = env.step(3)
    assert obs == 1 and reward == -0.1


def test_layer_penalty_of_the_entered_cell_is_in_the_reward():
    pm = PortMap.from_ascii(
        """
        S.......
        ...#....
        ........
        ........
        .......G
        """
    )
    env = make_env(pm, expansion_depth=2)  # penalties: layer 1 0.5, layer 2 0.25
    cases = [
        ((3, 6), 0, (2, 6), -0.1),  # chessboard distance 3 from the rock: no layer
        ((3, 6), 2, (3, 5), -0.1 - 0.25),  # layer 2
        ((2, 5), 2, (2, 4), -0.1 - 0.5),  # layer 1
        ((0, 1), 3, (0, 2), -0.1 - 0.5),  # layer 1
        ((2, 4), 1, (3, 4), -0.1 - 0.25),  # layer 2
    ]
    for start, action, cell, expected in cases:
        env.reset(seed=0, options={"start": start})
        _, reward, terminated, _, info = env.step(action)
        assert info["cell"] == cell and not terminated
        assert reward == pytest.approx(expected, abs=1e-12), (start, action)


def test_the_berth_is_exempt_from_the_layer_penalty():
    env = make_env(PortMap.from_ascii("S.......\n...#G...\n........"), expansion_depth=3)
    assert env.model.layers[1, 4] == 1
    env.reset(seed=0, options={"start": (1, 5)})
    _, reward, terminated, _, info = env.step(2)
    assert info["event"] == "docked" and terminated
    assert reward == pytest.approx(9.9, abs=1e-12)


def test_custom_rewards_are_used():
    rewards = portdock.Rewards(goal=3.0, step=-1.0, collision=-7.0, layer_penalty=2.0)
    env = make_env(PortMap.from_ascii(ROCK), expansion_depth=1, rewards=rewards)
    env.reset(seed=0, options={"start": (0, 0)})
    assert env.step(3)[1] == pytest.approx(-1.0 - 2.0)  # into layer 1 at (0, 1)
    assert env.step(1)[1] == pytest.approx(-1.0 - 2.0)  # into layer 1 at (1, 1)
    assert env.step(3)[1:3] == (pytest.approx(-1.0 - 7.0), True)  # into the rock at (1, 2)
    env.reset(options={"start": (1, 4)})
    assert env.step(1)[1:3] == (pytest.approx(-1.0 + 3.0), True)  # onto the berth


# -- resets --------------------------------------------------------------------------
def test_reset_picks_starts_uniformly(small_port):
    env = make_env(small_port)
    env.reset(seed=3)
    n = 4000
    first = sum(env.reset()[1]["cell"] == small_port.starts[0] for _ in range(n))
    assert abs(first / n - 0.5) < 4 * np.sqrt(0.25 / n)


def test_reset_options_choose_the_start(small_port):
    env = make_env(small_port)
    obs, info = env.reset(seed=0, options={"start": 1})
    assert info["cell"] == (5, 7) and obs == 5 * 8 + 7
    obs, info = env.reset(options={"start": (4, 1)})
    assert info == {"cell": (4, 1), "event": "moved"} and obs == 4 * 8 + 1
    obs, info = env.reset(options={"start": np.int64(0)})
    assert info["cell"] == (0, 0)


@pytest.mark.parametrize(
    "start, message",
    [
        (2, r"start index 2 out of range: the map has 2 starts"),
        (-1, r"start index -1 out of range"),
        ((1, 2), r"start \(1, 2\) is on land"),
        ((9, 0), r"start \(9, 0\) is off the grid"),
        ("top", r"start must be a \(row, col\) pair"),
    ],
)
def test_bad_reset_options_raise(small_port, start, message):
    env = make_env(small_port)
    with pytest.raises(ValueError, match=message):
        env.reset(options={"start": start})


def test_reset_to_a_cut_off_cell_raises():
    env = make_env(PortMap.from_ascii("S.#.\n..#.\n..##\n...G"))
    with pytest.raises(ValueError, match=r"start \(0, 3\) has no water route to the berth \(3, 3\)"):
        env.reset(options={"start": (0, 3)})


def test_step_before_reset_and_bad_actions_raise(small_port):
    env = make_env(small_port)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset(seed=0)
    for bad in (4, -1, 1.5, "up"):
        with pytest.raises(ValueError, match=r"action must be 0\.\.3"):
            env.step(bad)


# -- arguments -----------------------------------------------------------------------
def test_bad_arguments_raise_clear_errors(small_port):
    with pytest.raises(ValueError, match="unknown wind level 'storm'; choose one of none, low, medium, high, mixed"):
        PortDockingEnv(small_port, wind="storm")
    with pytest.raises(ValueError, match="unknown wind direction 'NW'"):
        PortDockingEnv(small_port, wind="low", wind_direction="NW")
    with pytest.raises(ValueError, match="unknown observation encoding 'pixels'; choose one of index, coords, local, onehot"):
        PortDockingEnv(small_port, observation="pixels")
    with pytest.raises(ValueError, match=r"render_mode must be one of \['ansi', 'rgb_array'\]"):
        PortDockingEnv(small_port, render_mode="human")
    with pytest.raises(TypeError, match="port_map must be a portdock.PortMap .* got ndarray"):
        PortDockingEnv(np.zeros((5, 5), dtype=bool))
    with pytest.raises(ValueError, match=r"wind field of shape \(3, 3\) does not cover a \(6, 8\) map"):
        PortDockingEnv(small_port, wind=WindField.uniform((3, 3), "low"))


def test_expansion_depth_is_chosen_from_wind_and_complexity(small_port):
    # the small port is cluttered (complexity >= 0.25): one layer more than the wind's
    assert portdock.world.expansion.complexity(small_port.land) >= 0.25
    assert PortDockingEnv(small_port, wind="none").expansion_depth == 1
    assert PortDockingEnv(small_port, wind="low").expansion_depth == 2
    assert PortDockingEnv(small_port, wind="medium").expansion_depth == 3
    assert PortDockingEnv(small_port, wind="high").expansion_depth == 4
    assert PortDockingEnv(small_port, wind="high", expansion_depth=1).expansion_depth == 1
    assert _open_sea("high").expansion_depth == 0


# -- observations --------------------------------------------------------------------
def test_observation_encodings_of_a_known_cell():
    pm = PortMap.from_ascii(ROCK)  # 3 x 5
    coords = make_env(pm, observation="coords")
    obs, _ = coords.reset(seed=0, options={"start": (1, 4)})
    np.testing.assert_allclose(obs, [0.5, 1.0])
    assert coords.observation_space.shape == (2,) and coords.observation_space.contains(obs)

    onehot = make_env(pm, observation="onehot")
    obs, _ = onehot.reset(seed=0, options={"start": (2, 1)})
    expected = np.zeros(15, dtype=np.float32)
    expected[11] = 1.0
    np.testing.assert_array_equal(obs, expected)

    local = make_env(pm, observation="local", expansion_depth=1)
    obs, _ = local.reset(seed=0, options={"start": (0, 0)})
    blocked = [  # 5 x 5 around (0, 0): the chart's edge and the rock are blocked
        [1, 1, 1, 1, 1],
        [1, 1, 1, 1, 1],
        [1, 1, 0, 0, 0],
        [1, 1, 0, 0, 1],
        [1, 1, 0, 0, 0],
    ]
    penalty = [  # penalty / innermost: the ring around the rock is layer 1
        [0, 0, 0, 0, 0],
        [0, 0, 0, 0, 0],
        [0, 0, 0, 1, 1],
        [0, 0, 0, 1, 0],
        [0, 0, 0, 1, 1],
    ]
    expected = np.concatenate([[0.0, 0.0], np.ravel(blocked), np.ravel(penalty)]).astype(np.float32)
    np.testing.assert_array_equal(obs, expected)
    assert local.observation_space.shape == (52,) and obs.dtype == np.float32


# -- rendering -----------------------------------------------------------------------
def test_render_ansi_shows_land_layers_vessel_and_berth():
    env = make_env(PortMap.from_ascii(ROCK), expansion_depth=1, render_mode="ansi")
    env.reset(seed=0)
    assert env.render() == "V+++.\n.+#+.\n.+++G\n"
    env.step(1)
    assert env.render() == ".+++.\nV+#+.\n.+++G\n"


def test_render_rgb_array():
    env = make_env(PortMap.from_ascii(ROCK), expansion_depth=1, render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.dtype == np.uint8 and img.shape == (3 * 8, 5 * 8, 3)

    def cell(r, c):
        block = img[8 * r: 8 * r + 8, 8 * c: 8 * c + 8].reshape(-1, 3)
        assert (block == block[0]).all()  # one colour per cell
        return tuple(int(v) for v in block[0])

    assert cell(0, 0) == (250, 230, 40)  # the vessel
    assert cell(2, 4) == (60, 200, 80)  # the berth
    assert cell(1, 2) == (205, 195, 165)  # land
    assert cell(1, 0) == (40, 90, 160)  # open water
    assert cell(0, 1) == (154, 108, 100)  # innermost layer: water 60% of the way to orange


def test_render_without_mode_returns_none(small_port):
    env = make_env(small_port)
    env.reset(seed=0)
    assert env.render() is None


# -- bad input (cases found in review) --------------------------------------------------
def test_reset_at_the_berth_is_rejected():
    env = PortDockingEnv(CORRIDOR)
    with pytest.raises(ValueError, match="berth itself"):
        env.reset(seed=0, options={"start": CORRIDOR.goal})


def test_windfield_with_a_direction_is_rejected():
    field = WindField.uniform(CORRIDOR.shape, "low", "E")
    with pytest.raises(ValueError, match="own directions"):
        PortDockingEnv(CORRIDOR, wind=field, wind_direction="N")


def test_the_docking_step_reports_plain_ints():
    import json

    env = PortDockingEnv(PortMap.from_ascii("S.G"), wind="none", expansion_depth=0)
    env.reset(seed=0)
    env.step(3)
    *_, info = env.step(3)
    assert info["event"] == "docked" and json.loads(json.dumps(info["cell"])) == [0, 2]
