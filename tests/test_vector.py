"""BatchedPortEnv: the same episodes as single envs under TimeLimit, step for step."""

import gymnasium as gym
import numpy as np
import pytest

import portdock
from conftest import SMALL_PORT
from portdock import BatchedPortEnv, PortDockingEnv, PortMap, world
from conftest import CORRIDOR_MAP as CORRIDOR
from portdock import exact

N_ENVS, SEED, M = 8, 123, 30


def _lockstep(port_map, wind, n_steps, observation="index", block=1024):
    """Step a batched env and ``N_ENVS`` single envs with the same random actions.

    Yields, every step, the batched ``(obs, rewards, terminated, truncated, info)`` and the
    singles' lists of the same, the single envs reset (without a seed) after each episode.
    """
    kwargs = dict(port_map=port_map, wind=wind, wind_seed=7, observation=observation)
    singles = [gym.make(portdock.ENV_ID, max_episode_steps=M, **kwargs) for _ in range(N_ENVS)]
    batched = BatchedPortEnv(PortDockingEnv(**kwargs), N_ENVS, max_episode_steps=M, block=block)
    obs = batched.reset(seed=SEED)
    first = [env.reset(seed=SEED + i)[0] for i, env in enumerate(singles)]
    np.testing.assert_array_equal(obs, np.array(first))
    rng = np.random.default_rng(99)
    for _ in range(n_steps):
        actions = rng.integers(0, 4, size=N_ENVS)
        out = batched.step(actions)
        steps = [env.step(int(a)) for env, a in zip(singles, actions)]
        resets = [env.reset()[0] if (s[2] or s[3]) else s[0] for env, s in zip(singles, steps)]
        yield out, steps, resets


def _check(out, steps, resets):
    obs, rewards, terminated, truncated, info = out
    s_obs = np.array([s[0] for s in steps])
    np.testing.assert_array_equal(info["final_obs"], s_obs)
    np.testing.assert_array_equal(rewards, [s[1] for s in steps])
    np.testing.assert_array_equal(terminated, [s[2] for s in steps])
    np.testing.assert_array_equal(truncated, [s[3] for s in steps])
    np.testing.assert_array_equal(obs, np.array(resets))  # the new starts, same step


@pytest.fixture(scope="module")
def port():
    return world.generate(5, 20, 28)


def test_batched_agrees_with_single_envs_for_1000_steps(port):
    ends = {"terminated": 0, "truncated": 0, "both": 0}
    returns = np.zeros(N_ENVS)
    lengths = np.zeros(N_ENVS, dtype=int)
    for out, steps, resets in _lockstep(port, "medium", 1000):
        _check(out, steps, resets)
        obs, rewards, terminated, truncated, info = out
        np.testing.assert_array_equal(info["final_state"], [s[4]["cell"][0] * 28 + s[4]["cell"][1] for s in steps])
        returns += [s[1] for s in steps]
        lengths += 1
        done = terminated | truncated
        np.testing.assert_allclose(info["episode_return"], np.where(done, returns, 0.0), rtol=0, atol=1e-9)
        np.testing.assert_array_equal(info["episode_length"], np.where(done, lengths, 0))
        returns[done], lengths[done] = 0.0, 0
        ends["terminated"] += int(terminated.sum())
        ends["truncated"] += int(truncated.sum())
        ends["both"] += int((terminated & truncated).sum())
    assert ends["terminated"] > 50 and ends["truncated"] > 20  # both kinds of episode end
    # and at least once an episode ended on its last allowed step: as TimeLimit reports
    # it, that step is both terminated and truncated
    assert ends["both"] >= 1


def test_docking_on_the_last_allowed_step_is_terminated_and_truncated():
    # bug class: the batched env once reported truncated=False here, unlike TimeLimit
    pm = PortMap.from_ascii("S.G")
    single = gym.make(portdock.ENV_ID, port_map=pm, wind="none", max_episode_steps=2)
    single.reset(seed=0)
    batched = BatchedPortEnv(single, 1, max_episode_steps=2)
    batched.reset(seed=0)
    assert single.step(3)[2:4] == (False, False)
    assert single.step(3)[1:4] == (pytest.approx(9.9), True, True)
    _, _, terminated, truncated, _ = batched.step([3])
    assert not terminated[0] and not truncated[0]
    _, rewards, terminated, truncated, info = batched.step([3])
    assert rewards[0] == pytest.approx(9.9) and terminated[0] and truncated[0]
    assert info["final_state"][0] == 2 and info["episode_length"][0] == 2


def test_refill_block_size_has_no_effect(port):
    # a tiny block forces many refills of the per-env random stream
    for out, steps, resets in _lockstep(port, "high", 300, block=7):
        _check(out, steps, resets)


def test_batched_coords_observations_agree(port):
    for out, steps, resets in _lockstep(port, "mixed", 200, observation="coords"):
        _check(out, steps, resets)
        assert out[0].shape == (N_ENVS, 2) and out[0].dtype == np.float32


def test_batched_from_a_model_truncates_at_the_limit():
    pm = PortMap.from_ascii(SMALL_PORT)  # starts (0, 0) and (5, 7); 8 columns
    env = PortDockingEnv(pm, wind="none", expansion_depth=1)
    batched = BatchedPortEnv(env.model, 3, max_episode_steps=5)
    states = batched.reset(seed=[1, 2, 3])
    singles = [PortDockingEnv(pm, wind="none", expansion_depth=1) for _ in range(3)]
    np.testing.assert_array_equal(states, [e.reset(seed=s)[0] for e, s in zip(singles, [1, 2, 3])])
    assert set(states) == {0, 5 * 8 + 7}  # these seeds use both starts
    for t in range(1, 6):
        _, rewards, terminated, truncated, info = batched.step([0, 0, 0])  # 'up'
        np.testing.assert_allclose(rewards, -0.1)  # column 0 and 7 are clear of the layers
        assert not terminated.any() and truncated.all() == (t == 5)
    # (0, 0) bumps the top edge 5 times; (5, 7) sails up to (0, 7)
    np.testing.assert_array_equal(info["final_state"], np.where(states == 0, 0, 7))
    assert info["final_obs"].dtype == np.int64  # a bare model observes state indices
    np.testing.assert_allclose(info["episode_return"], -0.5)
    np.testing.assert_array_equal(info["episode_length"], 5)
    assert (batched.elapsed == 0).all() and (batched.episode_return == 0).all()


def test_bad_actions_and_arguments_raise(port):
    env = PortDockingEnv(port)
    batched = BatchedPortEnv(env, 4)
    with pytest.raises(RuntimeError, match="reset"):
        batched.step([0, 0, 0, 0])
    batched.reset(seed=0)
    for bad in ([0, 1, 2], [0, 1, 2, 4], [0, -1, 2, 3], [[0, 1, 2, 3]]):
        with pytest.raises(ValueError, match=r"actions must be 4 integers in 0\.\.3"):
            batched.step(bad)
    with pytest.raises(ValueError, match="3 seeds for 4 envs"):
        batched.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="n_envs must be at least 1"):
        BatchedPortEnv(env, 0)
    with pytest.raises(ValueError, match="max_episode_steps must be at least 1"):
        BatchedPortEnv(env, 2, max_episode_steps=0)
    with pytest.raises(TypeError, match="expected a PortDockingEnv or PortModel, got PortMap"):
        BatchedPortEnv(port, 2)


@pytest.mark.parametrize("bad", [[1.5, 0, 0, 0], ["3", "0", "0", "0"]])
def test_non_integer_actions_raise_like_the_single_env(port, bad):
    single = PortDockingEnv(port)
    single.reset(seed=0)
    with pytest.raises(ValueError):
        single.step(bad[0])
    batched = BatchedPortEnv(PortDockingEnv(port), 4)
    batched.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must be 4 integers in 0\.\.3"):
        batched.step(bad)


def test_exploring_starts_are_uniform_over_the_given_states():
    from scipy import stats

    pm = PortMap.from_ascii(SMALL_PORT)
    env = PortDockingEnv(pm)
    water = env.model.water_states()
    # every water cell connected to the berth, the berth itself excluded
    expected = [s for s in range(48) if not pm.land.ravel()[s] and s != env.model.state(pm.goal)]
    np.testing.assert_array_equal(water, expected)
    batched = BatchedPortEnv(env, 4000, start_states=water)
    states = batched.reset(seed=0)
    counts = np.array([(states == s).sum() for s in water])
    assert counts.sum() == 4000
    assert stats.chisquare(counts).pvalue > 1e-3


def test_water_states_leave_out_pockets():
    pm = PortMap.from_ascii("S.#.\n..#.\n..##\n...G")  # (0, 3) and (1, 3) are cut off
    env = PortDockingEnv(pm)
    np.testing.assert_array_equal(env.model.water_states(), [0, 1, 4, 5, 8, 9, 12, 13, 14])


def test_bad_start_states_raise(port):
    env = PortDockingEnv(port)
    land_state = int(np.flatnonzero(port.land.ravel())[0])
    with pytest.raises(ValueError, match="non-empty list of state indices"):
        BatchedPortEnv(env, 2, start_states=[])
    for bad in ([land_state], [-1], [port.land.size]):
        with pytest.raises(ValueError, match="every start state must be a water cell"):
            BatchedPortEnv(env, 2, start_states=bad)


# -- bad input (cases found in review) --------------------------------------------------
def test_batched_start_states_exclude_the_berth():
    env = PortDockingEnv(CORRIDOR)
    goal_state = env.model.state(CORRIDOR.goal)
    with pytest.raises(ValueError, match="not the berth"):
        BatchedPortEnv(env, 2, start_states=[goal_state])


def test_the_batched_env_takes_the_time_limit_of_a_made_env():
    import gymnasium as gym

    from portdock.world.env import ENV_ID

    made = gym.make(ENV_ID, port_map=CORRIDOR, max_episode_steps=3)
    assert BatchedPortEnv(made, 2).max_episode_steps == 3 == exact.horizon_of(made, None)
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
