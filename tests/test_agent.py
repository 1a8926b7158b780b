"""portdock.learn.dqn: DQN's targets (eqs. (2)-(4)), stacked learners, seeding, advice; q_table."""

import dataclasses

import numpy as np
import pytest
import torch

from portdock import PortDockingEnv, world, exact
from portdock.learn.dqn import DQN
from portdock.learn.presets import book_config
from portdock.exact.evaluation import first_near_optimal
from portdock.learn import q_table
from portdock.learn.optimizer import StackedAdam
from portdock.learn.networks import StackedQNetwork

from dqn_cases import clip_grad_norm_per_member, set_constant_q, small_env, strip_timing, TINY
from torch_reference import torch_q_values

#: a few steps of a small learner, for q_table
FEW = dict(total_steps=64, n_envs=2, hidden=(8,), learning_starts=0, eval_every=32)


@pytest.fixture(scope="module")
def env():
    return PortDockingEnv(world.training_harbour(), wind="low")


def test_q_table_adds_the_state_potential_back(env):
    agent = DQN(env, book_config(potential="chart", **FEW), seeds=(0, 1))
    net = agent.online.all_q_values()  # what the network itself says: Q* - Φ(s)
    q = q_table(agent, env)
    assert q.shape == (2, env.model.n_states, 4)
    np.testing.assert_allclose(q, net + agent.potential[None, :, None], rtol=0, atol=1e-12)
    assert np.abs(agent.potential).max() > 0  # the chart potential is not zero, so the test bites
    np.testing.assert_array_equal(q_table(agent, member=1), q[1])


def test_q_table_adds_the_action_value_advice(env):
    agent = DQN(env, book_config(potential="chart_q", **FEW), seeds=(0,))
    net = agent.online.all_q_values()
    np.testing.assert_allclose(q_table(agent)[0], net[0] + agent.advice, rtol=0, atol=1e-6)
    # the greedy policy of the table is the agent's own
    np.testing.assert_array_equal(q_table(agent).argmax(-1), agent.greedy_policies())


def test_q_table_of_a_population_a_tabular_table_and_refusals(env):
    from portdock.learn.pbt import PBT, PBTConfig

    pop = PBT(env, book_config(**FEW), PBTConfig(members=2, interval=10, seed=1))
    np.testing.assert_array_equal(q_table(pop), q_table(pop.agent))
    table = np.arange(env.model.n_states * 4, dtype=float).reshape(-1, 4)
    np.testing.assert_array_equal(q_table(table, env), table)
    with pytest.raises(ValueError, match="states, actions"):
        q_table(table[:-1], env)
    other = PortDockingEnv(world.training_harbour(), wind="high")
    with pytest.raises(ValueError, match="another task"):
        q_table(pop.agent, other)
    with pytest.raises(TypeError, match="q_table needs a DQN"):
        q_table("not an agent")
    with pytest.raises(ValueError, match="member must be"):
        q_table(pop, member=2)


def test_double_dqn_target_differs_from_dqn_target_as_eq4_says():
    env = small_env()
    agent = DQN(env, dataclasses.replace(TINY, target="double"), seeds=[0])
    set_constant_q(agent.online, [1.0, 3.0, 2.0, 0.0])   # online net picks a* = 1
    set_constant_q(agent.target, [5.0, 0.5, 4.0, 2.0])   # target net's max is 5, its value at a* is 0.5
    r = np.array([[0.25, -1.0]], dtype=np.float32)
    s2 = np.array([[3, 9]])
    done = np.array([[False, True]])
    y_double = agent.td_targets(r, s2, done)
    np.testing.assert_allclose(y_double, [[0.25 + 0.95 * 0.5, -1.0]], rtol=1e-6)
    agent_dqn = DQN(env, dataclasses.replace(TINY, target="dqn"), seeds=[0])
    agent_dqn.online.load_state_dict(agent.online.state_dict())
    agent_dqn.target.load_state_dict(agent.target.state_dict())
    y_dqn = agent_dqn.td_targets(r, s2, done)
    np.testing.assert_allclose(y_dqn, [[0.25 + 0.95 * 5.0, -1.0]], rtol=1e-6)
    # no target network (eq. (2)): bootstrap from the online net's own max, 3
    agent_nt = DQN(env, dataclasses.replace(TINY, target="none"), seeds=[0])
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
    loss = torch_q_values(net, states)[1].pow(2).sum()  # a loss of member 1 only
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


def test_same_seed_gives_the_identical_history():
    env = small_env()
    h1 = DQN(env, TINY, seeds=[3]).run(progress=False)
    h2 = DQN(env, TINY, seeds=[3]).run(progress=False)
    assert strip_timing(h1[0]) == strip_timing(h2[0])
    h3 = DQN(env, TINY, seeds=[4]).run(progress=False)
    assert strip_timing(h3[0]) != strip_timing(h1[0])


def test_a_learner_does_not_depend_on_the_learners_stacked_with_it():
    env = small_env()
    alone = DQN(env, TINY, seeds=[3]).run(progress=False)[0]
    stacked = DQN(env, TINY, seeds=[7, 3, 11]).run(progress=False)[1]
    assert strip_timing(stacked) == strip_timing(alone)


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


def test_a_short_real_run_solves_a_small_map_exactly():
    env = small_env()
    cfg = dataclasses.replace(TINY, total_steps=8_000, shaping=1.0, exploring_starts=True,
                              train_episode_steps=30, epsilon_fraction=0.3)
    agent = DQN(env, cfg, seeds=[0])
    history = agent.run(progress=False)[0]
    policy = agent.greedy_policies()[0]
    g = exact.evaluate_policy(env, policy, gamma=1.0)
    np.testing.assert_allclose(g, agent.scorer.g_star, atol=1e-9)
    assert first_near_optimal(history) is not None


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


def test_start_share_puts_that_share_of_training_episodes_at_the_maps_starts():
    env = small_env()
    cfg = dataclasses.replace(TINY, exploring_starts=True, start_share=0.5)
    agent = DQN(env, cfg, seeds=[0])
    starts = agent.envs._starts
    own = env.unwrapped.model.start_states()
    assert abs(np.isin(starts, own).mean() - 0.5) < 0.05
    with pytest.raises(ValueError, match="start_share"):
        dataclasses.replace(cfg, start_share=1.0)


def test_a_given_scorer_is_the_one_that_scores_the_history():
    """DQN(..., scorer=) replaces the default Scorer: a plain function of one policy is called once per learner."""
    from portdock.exact.evaluation import Scorer

    env = small_env()
    real = Scorer(env.unwrapped, horizon=TINY.max_episode_steps)
    calls = []

    def scorer(policy):
        calls.append(policy.copy())
        return real(policy)

    agent = DQN(env, dataclasses.replace(TINY, total_steps=1_000), seeds=[0, 1], scorer=scorer)
    agent.run(progress=False)
    n_evals = len(agent.histories[0]["eval/step"])
    assert n_evals >= 2 and len(calls) == 2 * n_evals  # every evaluation of both learners, through it
    np.testing.assert_array_equal(calls[-1], agent.greedy_policies()[1])
    assert agent.histories[1]["eval/score"][-1] == real(calls[-1]).score.tolist()


def test_duplicates_counts_each_entrys_state_action_in_its_own_row():
    """Row 0 draws (3, 1) three times and (3, 2) once; row 1 draws four different pairs."""
    from portdock.learn.dqn import duplicates

    states = np.array([[3, 3, 3, 3], [1, 2, 3, 4]])
    actions = np.array([[1, 1, 2, 1], [0, 0, 0, 0]])
    np.testing.assert_array_equal(duplicates(states, actions), [[3, 3, 1, 3], [1, 1, 1, 1]])


def test_a_table_learner_moves_a_value_drawn_k_times_by_the_mean_of_its_errors():
    """One transition fills the minibatch: its value moves α of the way to its target, not kα."""
    from portdock.learn.dqn import DQN

    env = PortDockingEnv(world.training_harbour(), wind="none", expansion_depth=0)
    cfg = book_config(network="table", hidden=(), optimizer="sgd", learning_rate=0.5 * 8, batch_size=8,
                      huber_delta=100.0, shaping=0.0, prioritized=False, n_envs=1, learning_starts=1,
                      buffer_size=16, max_grad_norm=1e9, target="none", gamma=0.0)
    agent = DQN(env, cfg, seeds=[0])
    obs, _ = env.reset(seed=0)
    s, a = int(obs), 1
    nxt, r, term, trunc, _ = env.step(a)
    agent.replay.add(np.array([[s]]), np.array([[a]]), np.array([[r]], dtype=np.float32), np.array([[int(nxt)]]),
                     np.array([[term]]))
    before = agent.action_values()[0, s, a]
    agent.update()
    after = agent.action_values()[0, s, a]
    assert after - before == pytest.approx(0.5 * (r - before), rel=1e-5)


def test_soft_target_updates_move_the_target_the_share_tau_towards_the_online_net():
    """θ' <- τ θ + (1 - τ) θ' after every update, and no hard copy at the period."""
    env = small_env()
    tau = 0.25
    agent = DQN(env, dataclasses.replace(TINY, target_tau=tau, target_update_period=1, learning_starts=0), seeds=[0, 1])
    agent.collect()
    for _ in range(3):
        old = [p.detach().clone() for p in agent.target.parameters()]
        agent.update()
        for t, o, before in zip(agent.target.parameters(), agent.online.parameters(), old):
            torch.testing.assert_close(t.detach(), tau * o.detach() + (1 - tau) * before, rtol=1e-5, atol=1e-6)
            assert not torch.equal(t.detach(), o.detach())
    with pytest.raises(ValueError, match="target_tau must be in"):
        dataclasses.replace(TINY, target_tau=1.5)


def test_an_n_step_learner_regresses_on_the_n_step_return():
    """On the table with γ = 0 beyond the return and α = 1: the value becomes r_t + γ r_{t+1} + γ² v."""
    env = PortDockingEnv(world.training_harbour(), wind="none", expansion_depth=0)
    cfg = book_config(network="table", hidden=(), optimizer="sgd", learning_rate=1.0 * 2, batch_size=2,
                      huber_delta=100.0, shaping=0.0, prioritized=False, n_envs=1, learning_starts=1,
                      buffer_size=2, max_grad_norm=1e9, target="dqn", gamma=0.5, n_step=2)
    agent = DQN(env, cfg, seeds=[0])
    with torch.no_grad():
        agent.target.layers[-1].weight.fill_(4.0)  # every target value is 4
    # two moves of one episode: slot 0 then slot 1; both minibatch draws are slot 0
    agent.replay.add(np.array([[7]]), np.array([[1]]), np.array([[1.0]], np.float32), np.array([[8]]),
                     np.array([[False]]))
    agent.replay.add(np.array([[8]]), np.array([[2]]), np.array([[3.0]], np.float32), np.array([[9]]),
                     np.array([[False]]))
    R, nxt, term, disc = agent.replay.n_step(np.array([[0]]), 2, 0.5, 1)
    assert (R[0, 0], nxt[0, 0], term[0, 0], disc[0, 0]) == (1 + 0.5 * 3, 9, False, 0.25)
    q0 = agent.action_values()[0]
    agent.update()
    q1 = agent.action_values()[0]
    # slot 0 (7, 1) moves all the way to 1 + 0.5 * 3 + 0.25 * 4 = 3.5; slot 1 (8, 2) has no successor: 3 + 0.5 * 4 = 5
    moved = np.argwhere(~np.isclose(q1, q0))
    assert len(moved) >= 1
    for s, a in moved:
        assert q1[s, a] == pytest.approx({(7, 1): 3.5, (8, 2): 5.0}[(int(s), int(a))], rel=1e-5)


def test_a_short_real_run_with_three_step_returns_and_soft_targets_solves_a_small_map():
    env = small_env()
    cfg = dataclasses.replace(TINY, total_steps=8_000, shaping=1.0, exploring_starts=True, train_episode_steps=30,
                              epsilon_fraction=0.3, n_step=3, target_tau=0.02)
    agent = DQN(env, cfg, seeds=[0])
    history = agent.run(progress=False)[0]
    g = exact.evaluate_policy(env, agent.greedy_policies()[0], gamma=1.0)
    np.testing.assert_allclose(g, agent.scorer.g_star, atol=1e-9)
    assert first_near_optimal(history) is not None


@pytest.mark.parametrize("changes", [{}, {"target": "dqn", "prioritized": False}, {"target": "none"},
                                     {"shaping": 1.0, "potential": "chart_q", "n_step": 3},
                                     {"target_tau": 0.1, "max_grad_norm": 0.05}])
def test_the_compiled_table_update_is_the_general_update(changes):
    """The table network under SGD takes its updates in one compiled pass: the same tables, errors and losses."""
    env = PortDockingEnv(world.training_harbour(), wind="medium", wind_seed=1, expansion_depth=0)
    cfg = book_config(**{**dict(network="table", hidden=(), optimizer="sgd", learning_rate=0.5 * 16, batch_size=16,
                                huber_delta=1.0, shaping=0.0, n_envs=4, learning_starts=50, buffer_size=300,
                                total_steps=1_200, eval_every=400, updates_per_iteration=2, target_update_period=20),
                         **changes})
    fast, slow = DQN(env, cfg, seeds=[3, 4]), DQN(env, cfg, seeds=[3, 4])
    assert fast.compiled_update and slow.compiled_update
    slow.compiled_update = False  # the general path: forward, targets, backward, clipping, SGD
    fast.run(progress=False), slow.run(progress=False)
    np.testing.assert_allclose(fast.action_values(), slow.action_values(), rtol=1e-4, atol=1e-5)
    for hf, hs in zip(fast.histories, slow.histories):
        np.testing.assert_allclose(hf["losses/td_loss"], hs["losses/td_loss"], rtol=1e-4, atol=1e-7)
    assert fast.optimizer.step_count.tolist() == slow.optimizer.step_count.tolist() == [fast.updates] * 2
