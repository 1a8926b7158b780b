"""DQN / Double DQN: targets of eq. (3) and (4), stacked networks, seeding, checkpoints."""

import dataclasses

import numpy as np
import pytest
import torch

from portdock import PortDockingEnv, PortMap, planning
from portdock.checkpoint import CheckpointError
from portdock.dqn import DQN, DQNConfig, book_config, distance_potential, first_near_optimal
from portdock.networks import StackedAdam, StackedQNetwork, clip_grad_norm_per_member

SMALL = PortMap.from_ascii(
    """
    S.......
    ..##....
    ..#G....
    ..#.....
    ........
    """
)
TINY = DQNConfig(gamma=0.95, learning_rate=3e-3, n_envs=4, batch_size=32, buffer_size=2_000,
                 learning_starts=200, total_steps=2_000, eval_every=500, hidden=(32, 32),
                 target_update_period=50, features="fourier")


def small_env(**kw):
    return PortDockingEnv(SMALL, wind="none", expansion_depth=0, **kw)


def _set_constant_q(net: StackedQNetwork, values):
    """Make every state's Q-values equal ``values`` (zero last-layer weights, given bias)."""
    with torch.no_grad():
        net.layers[-1].weight.zero_()
        net.layers[-1].bias.copy_(torch.tensor(values, dtype=torch.float32).view(1, 1, -1))


def test_double_dqn_target_differs_from_dqn_target_as_eq4_says():
    env = small_env()
    agent = DQN(env, dataclasses.replace(TINY, double=True), seeds=[0])
    _set_constant_q(agent.online, [1.0, 3.0, 2.0, 0.0])   # online net picks a* = 1
    _set_constant_q(agent.target, [5.0, 0.5, 4.0, 2.0])   # target net's max is 5, its value at a* is 0.5
    r = np.array([[0.25, -1.0]], dtype=np.float32)
    s2 = np.array([[3, 9]])
    done = np.array([[False, True]])
    y_double = agent.td_targets(r, s2, done)
    np.testing.assert_allclose(y_double, [[0.25 + 0.95 * 0.5, -1.0]], rtol=1e-6)
    agent_dqn = DQN(env, dataclasses.replace(TINY, double=False), seeds=[0])
    agent_dqn.online.load_state_dict(agent.online.state_dict())
    agent_dqn.target.load_state_dict(agent.target.state_dict())
    y_dqn = agent_dqn.td_targets(r, s2, done)
    np.testing.assert_allclose(y_dqn, [[0.25 + 0.95 * 5.0, -1.0]], rtol=1e-6)
    # no target network (eq. 2): bootstrap from the online net's own max, 3
    agent_nt = DQN(env, dataclasses.replace(TINY, double=False, target_network=False), seeds=[0])
    agent_nt.online.load_state_dict(agent.online.state_dict())
    np.testing.assert_allclose(agent_nt.td_targets(r, s2, done), [[0.25 + 0.95 * 3.0, -1.0]], rtol=1e-6)


def test_stacked_members_are_independent_and_have_their_own_learning_rate():
    feats = np.eye(6, dtype=np.float32)
    net = StackedQNetwork(feats, seeds=[1, 2], hidden=(8,))
    single = StackedQNetwork(feats, seeds=[2], hidden=(8,))
    # member 1 of the stack starts exactly like a single network with the same seed
    for a, b in zip(net.parameters(), single.parameters()):
        torch.testing.assert_close(a[1], b[0])
    opt = StackedAdam(net.parameters(), lr=[0.0, 1e-2])
    before = [p.detach().clone() for p in net.parameters()]
    states = torch.tensor([[0, 1, 2], [3, 4, 5]])
    loss = net(states)[1].pow(2).sum()  # a loss of member 1 only
    loss.backward()
    for p in net.parameters():
        assert torch.count_nonzero(p.grad[0]) == 0  # member 0 gets no gradient from member 1
    opt.step()
    for p, b in zip(net.parameters(), before):
        torch.testing.assert_close(p[0], b[0])      # lr 0: member 0 unchanged
        assert not torch.equal(p[1], b[1])
    # per-member clipping: each member's norm is clipped on its own
    for p in net.parameters():
        p.grad = torch.ones_like(p)
        p.grad[0] *= 1e-4
    norms = clip_grad_norm_per_member(net.parameters(), max_norm=1.0)
    after = sum(p.grad.pow(2).flatten(1).sum(1) for p in net.parameters()).sqrt()
    assert after[0] == pytest.approx(float(norms[0]), rel=1e-5)  # small one untouched
    assert after[1] == pytest.approx(1.0, rel=1e-4)


def test_distance_potential_is_the_windless_value_on_a_corridor():
    env = PortDockingEnv(PortMap.from_ascii("S....G"), wind="none", expansion_depth=0)
    phi = distance_potential(env.model, gamma=0.9)
    values, _ = planning.value_iteration(env, gamma=0.9)
    np.testing.assert_allclose(phi[:5], values[:5], rtol=1e-9)
    assert phi[5] == 0.0


def _strip_timing(history):
    return {k: v for k, v in history.items() if k not in ("eval/seconds", "charts/SPS")}


def test_same_seed_gives_the_identical_history():
    env = small_env()
    h1 = DQN(env, TINY, seeds=[3]).run(progress=False)
    h2 = DQN(env, TINY, seeds=[3]).run(progress=False)
    assert _strip_timing(h1[0]) == _strip_timing(h2[0])
    h3 = DQN(env, TINY, seeds=[4]).run(progress=False)
    assert _strip_timing(h3[0]) != _strip_timing(h1[0])


def test_a_learner_does_not_depend_on_the_learners_stacked_with_it():
    env = small_env()
    alone = DQN(env, TINY, seeds=[3]).run(progress=False)[0]
    stacked = DQN(env, TINY, seeds=[7, 3, 11]).run(progress=False)[1]
    assert _strip_timing(stacked) == _strip_timing(alone)


def test_buffers_are_snapshots_of_each_learners_memory():
    env = small_env()
    agent = DQN(env, dataclasses.replace(TINY, total_steps=400), seeds=[0, 1])
    agent.run(progress=False)
    buffers = agent.buffers
    assert [len(b) for b in buffers] == [400, 400]
    np.testing.assert_array_equal(buffers[1].tree.priorities, agent.replay.tree.priorities[1])
    before = agent.replay.rngs[1].bit_generator.state
    buffers[1].sample(64, beta=0.5)
    assert agent.replay.rngs[1].bit_generator.state == before  # training's generator untouched


def test_checkpoint_round_trip_resumes_to_the_identical_history(tmp_path):
    env = small_env()
    straight = DQN(env, TINY, seeds=[0, 1]).run(progress=False)
    first = DQN(env, TINY, seeds=[0, 1])
    first.run(until=1_000, progress=False, checkpoint_path=tmp_path / "agent.pt")
    resumed = DQN.load(tmp_path / "agent.pt", env)
    assert resumed.step == 1_000
    rest = resumed.run(progress=False)
    for a, b in zip(straight, rest):
        assert _strip_timing(a) == _strip_timing(b)


def test_bad_checkpoints_raise_clear_errors_and_never_clobber_the_last_good_one(tmp_path, monkeypatch):
    env = small_env()
    agent = DQN(env, TINY, seeds=[0])
    path = agent.save(tmp_path / "agent.pt")
    good = path.read_bytes()
    # another map
    other = PortDockingEnv(PortMap.from_ascii("S..\n...\n..G"), wind="none", expansion_depth=0)
    with pytest.raises(CheckpointError, match="another task"):
        DQN.load(path, other)
    # a truncated file
    bad = tmp_path / "bad.pt"
    bad.write_bytes(good[: len(good) // 2])
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        DQN.load(bad, env)
    with pytest.raises(CheckpointError, match="no checkpoint"):
        DQN.load(tmp_path / "missing.pt", env)
    # a save that fails half-way leaves the previous checkpoint intact
    def failing_save(obj, f):
        f.write(b"partial")
        raise OSError("disk full")
    monkeypatch.setattr(torch, "save", failing_save)
    with pytest.raises(OSError, match="disk full"):
        agent.save(path)
    assert path.read_bytes() == good
    assert sorted(p.name for p in tmp_path.iterdir()) == ["agent.pt", "bad.pt"]


def test_a_short_real_run_solves_a_small_map_exactly():
    env = small_env()
    cfg = dataclasses.replace(TINY, total_steps=8_000, shaping=1.0, exploring_starts=True,
                              train_episode_steps=30, epsilon_fraction=0.3)
    agent = DQN(env, cfg, seeds=[0])
    history = agent.run(progress=False)[0]
    policy = agent.greedy_policies()[0]
    g = planning.evaluate_policy(env, policy, gamma=1.0)
    np.testing.assert_allclose(g, agent.scorer.g_star, atol=1e-9)
    assert first_near_optimal(history) is not None


def test_config_validation_and_json_round_trip():
    with pytest.raises(ValueError, match="epsilon"):
        DQNConfig(epsilon="cosine")
    with pytest.raises(ValueError, match="gamma"):
        DQNConfig(gamma=1.5)
    # values that would train silently wrong (a negative clip flips the gradient, a negative
    # rate climbs the loss) or fail only later are refused up front, naming the field
    for field, value in [("max_grad_norm", -1.0), ("learning_rate", -1e-3), ("huber_delta", 0.0),
                         ("updates_per_iteration", 0), ("epsilon_fraction", -1.0), ("learning_starts", -5),
                         ("batch_size", 2.5), ("batch_size", "32"), ("beta_end", -0.1), ("hidden", 5),
                         ("epsilon_end", 1.5), ("epsilon_start", 0.0), ("double", 1), ("features", "pixels"),
                         ("learning_rate", float("nan"))]:
        with pytest.raises(ValueError, match=field):
            DQNConfig(**{field: value})
    with pytest.raises(ValueError, match="0 < epsilon_end < epsilon_start"):
        DQNConfig(epsilon="exponential", epsilon_start=0.05, epsilon_end=0.05)
    assert DQNConfig(hidden=[8, 8]).hidden == (8, 8)  # a list (from JSON) is stored as a tuple
    cfg = dataclasses.replace(TINY, hidden=(16,), beta_end=1.0)
    assert DQNConfig.from_json(cfg.to_json()) == cfg


def test_large_port_config_changes_only_what_it_says():
    from portdock.dqn import LARGE_PORT, large_port_config

    big, base = large_port_config(), book_config()
    for field in dataclasses.fields(base):
        want = LARGE_PORT.get(field.name, getattr(base, field.name))
        assert getattr(big, field.name) == want, field.name
    assert large_port_config(learning_rate=3e-4, hidden=(32,)).hidden == (32,)
    assert large_port_config(learning_rate=3e-4).learning_rate == 3e-4
    with pytest.raises(TypeError):
        LARGE_PORT["hidden"] = (8,)  # read-only


def test_every_schedule_starts_at_epsilon_start_and_ends_at_epsilon_end():
    for kind in ("linear", "exponential", "paper"):
        cfg = DQNConfig(epsilon=kind, epsilon_start=0.3, epsilon_end=0.05, epsilon_fraction=0.5, total_steps=1_000)
        schedule = cfg.epsilon_schedule()
        assert float(schedule(0)) == pytest.approx(0.3, rel=1e-12), kind
        assert float(schedule(500)) == pytest.approx(0.05, rel=1e-9), kind


def test_the_final_weights_are_scored_when_the_budget_ends_between_evaluations():
    cfg = dataclasses.replace(TINY, total_steps=1_000, eval_every=300)
    agent = DQN(small_env(), cfg, seeds=[0])
    h = agent.run(progress=False)[0]
    assert h["eval/step"] == [300, 600, 900, 1_000]
    assert h["eval/score"][-1] == agent.scorer(agent.greedy_policies()[0]).score.tolist()
    again = agent.run(progress=False)[0]  # nothing left to train: no second final evaluation
    assert again["eval/step"] == [300, 600, 900, 1_000]


def test_bad_run_and_learner_arguments_are_refused():
    env = small_env()
    with pytest.raises(ValueError, match="checkpoint_every"):
        DQN(env, TINY, seeds=[0]).run(progress=False, checkpoint_path="x.pt", checkpoint_every=-5)
    with pytest.raises(ValueError, match="learning_rates must be 2 positive numbers"):
        DQN(env, TINY, seeds=[0, 1], learning_rates=[1e-3])
    with pytest.raises(ValueError, match="learning_rates"):
        DQN(env, TINY, seeds=[0, 1], learning_rates=[1e-3, -1e-3])
    with pytest.raises(ValueError, match="consecutive"):
        first_near_optimal({"eval/near_optimal": [False], "eval/step": [1]}, consecutive=0)


def test_checkpoint_files_refuse_unloadable_states_and_get_a_normal_mode(tmp_path):
    import os

    from portdock import checkpoint

    path = checkpoint.save({"kind": "x", "weights": torch.zeros(3)}, tmp_path / "a.pt")
    good = path.read_bytes()
    mask = os.umask(0o022)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask  # as open() would make it, not private
    # a state that torch.load(weights_only=True) would refuse is refused when saving, and the
    # last good file stays
    with pytest.raises(CheckpointError, match="would not load back safely"):
        checkpoint.save({"kind": "x", "weights": np.zeros(3)}, path)
    assert path.read_bytes() == good and [p.name for p in tmp_path.iterdir()] == ["a.pt"]
    empty = tmp_path / "empty.pt"
    empty.write_bytes(b"")
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        checkpoint.load(empty, "x")


def test_action_value_advice_with_equal_values_per_state_is_state_potential_shaping():
    # Φ(s, a) = φ(s) for every action is the state potential φ (Ng et al.'s shaping) in other
    # variables: the targets for the network differ by exactly φ(s), the greedy policies not at all
    env = small_env()
    cfg = dataclasses.replace(TINY, shaping=1.0, potential="distance")
    shaped = DQN(env, cfg, seeds=[0])
    advised = DQN(env, cfg, seeds=[0])
    phi = shaped.potential.copy()
    advised.potential = np.zeros_like(phi)
    advised.advice = np.repeat(phi[:, None], 4, axis=1).astype(np.float32)
    rng = np.random.default_rng(0)
    s, s2 = rng.integers(0, len(phi), size=(2, 1, 64))
    r = rng.normal(size=(1, 64)).astype(np.float32)
    done = rng.random((1, 64)) < 0.2
    train_r = r + cfg.gamma * phi[s2] * ~done - phi[s]  # what collect() stores under shaping
    y_shaped = shaped.td_targets(train_r.astype(np.float32), s2, done)
    y_advised = advised.td_targets(r, s2, done) - phi[s]  # the net's target: y - Φ(s, a)
    np.testing.assert_allclose(y_advised, y_shaped, rtol=1e-5, atol=1e-4)
    np.testing.assert_array_equal(advised.greedy_policies(), shaped.greedy_policies())


def test_chart_action_values_are_the_windless_optimum_and_the_untrained_learner_follows_them():
    env = PortDockingEnv(SMALL, wind="low", expansion_depth=0)
    agent = DQN(env, dataclasses.replace(TINY, shaping=1.0, potential="chart_q"), seeds=[0])
    calm = PortDockingEnv(SMALL, wind="none", expansion_depth=0)
    q = planning.q_value_iteration(calm, TINY.gamma)
    np.testing.assert_allclose(agent.advice, q, rtol=1e-5, atol=1e-5)
    _set_constant_q(agent.online, [0.0, 0.0, 0.0, 0.0])  # a network that outputs nothing
    np.testing.assert_array_equal(agent.greedy_policies()[0], q.argmax(axis=1))
    assert np.all(agent.potential == 0)  # the reward itself is not shaped


def test_start_share_puts_that_share_of_training_episodes_at_the_maps_starts():
    env = small_env()
    cfg = dataclasses.replace(TINY, exploring_starts=True, start_share=0.5)
    agent = DQN(env, cfg, seeds=[0])
    starts = agent.envs._starts
    own = env.unwrapped.model.start_states()
    assert abs(np.isin(starts, own).mean() - 0.5) < 0.05
    with pytest.raises(ValueError, match="start_share"):
        dataclasses.replace(cfg, start_share=1.0)


def test_ctrl_c_finishes_the_iteration_saves_and_raises(tmp_path):
    import os
    import signal

    env = small_env()
    agent = DQN(env, TINY, seeds=[0])

    def interrupt(a):
        if a.step == 640:
            os.kill(os.getpid(), signal.SIGINT)
        return False

    with pytest.raises(KeyboardInterrupt, match="640 env steps"):
        agent.run(progress=False, checkpoint_path=tmp_path / "agent.pt", callback=interrupt)
    assert DQN.load(tmp_path / "agent.pt", env).step == 640  # saved where it stopped
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # handler restored
