"""The hand-written numpy forward / backward pass and Adam, against torch and its autograd."""

import numpy as np
import torch
import torch.nn.functional as F

from portdock import PortDockingEnv, maps
from portdock.dqn import DQN, book_config
from portdock.networks import NumpyQNetwork, StackedAdam, StackedQNetwork, clip_grad_norm_per_member


def _network(members=3, hidden=(16, 8), n_states=40, dim=7, seed=0):
    feats = np.random.default_rng(seed).normal(size=(n_states, dim)).astype(np.float32)
    return StackedQNetwork(feats, seeds=list(range(members)), hidden=hidden)


def test_numpy_forward_is_the_torch_forward():
    net = _network()
    states = np.random.default_rng(1).integers(0, 40, size=(3, 25))
    with torch.no_grad():
        want = net(torch.from_numpy(states)).numpy()
    got = NumpyQNetwork(net).q_values(states)
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-6)


def test_numpy_backward_is_autograds_gradient():
    net = _network(hidden=(16, 8, 8))
    rng = np.random.default_rng(2)
    states = rng.integers(0, 40, size=(3, 30))
    grad_q = rng.normal(size=(3, 20, 4)).astype(np.float32)  # only the first 20 rows take part
    q = net(torch.from_numpy(states))
    (q[:, :20] * torch.from_numpy(grad_q)).sum().backward()  # d/dq of sum(grad_q * q) is grad_q
    numpy_net = NumpyQNetwork(net)
    grads = [np.full(p.shape, np.nan, dtype=np.float32) for p in net.parameters()]
    numpy_net.backward(numpy_net.forward(states), grad_q, grads)
    for p, g in zip(net.parameters(), grads):
        np.testing.assert_allclose(g, p.grad.numpy(), rtol=1e-4, atol=1e-6)


def test_stacked_adam_is_torch_adam_with_a_rate_per_member():
    rates = [1e-2, 3e-3, 1e-2]  # members 0 and 2 share a rate, so they share one fused call
    M = len(rates)
    net = _network(members=M, hidden=(6,))
    refs = [[p[m].detach().clone().requires_grad_(True) for p in net.parameters()] for m in range(M)]
    torch_opts = [torch.optim.Adam(refs[m], lr=rates[m]) for m in range(M)]
    ours = StackedAdam(net.parameters(), lr=rates)
    gen = torch.Generator().manual_seed(0)
    for _ in range(5):
        grads = [torch.randn(p.shape, generator=gen) for p in net.parameters()]
        for p, g in zip(net.parameters(), grads):
            p.grad = g.clone()
        ours.step()
        for m in range(M):
            for r, g in zip(refs[m], grads):
                r.grad = g[m].clone()
            torch_opts[m].step()
    for m in range(M):
        for p, r in zip(net.parameters(), refs[m]):
            np.testing.assert_allclose(p[m].detach().numpy(), r.detach().numpy(), rtol=1e-5, atol=1e-6)


def test_dqn_update_is_the_autograd_update():
    """One update by hand equals the update written with torch's autograd and F.huber_loss."""
    env = PortDockingEnv(maps.training_harbour(), wind="medium")
    cfg = book_config(total_steps=3_000, learning_starts=500, n_envs=4, hidden=(16, 16), huber_delta=0.5,
                      max_grad_norm=0.05)  # a small norm, so that the clipping acts
    hand, ref = (DQN(env, cfg, seeds=[0, 5]) for _ in range(2))
    for agent in (hand, ref):
        agent.run(until=1_500, progress=False)
    hand.update()
    # the reference: the same minibatch (same generator state), the loss through autograd
    s = ref.replay.sample(cfg.batch_size, ref.beta())
    actions = torch.from_numpy(s.actions).unsqueeze(-1)
    q = ref.online(torch.from_numpy(s.obs)).gather(-1, actions).squeeze(-1)
    y = torch.from_numpy(ref.td_targets(s.rewards, s.next_obs, s.terminated))
    loss = (torch.from_numpy(s.weights) * F.huber_loss(q, y, reduction="none", delta=cfg.huber_delta)).mean(1)
    ref.optimizer.zero_grad()
    loss.sum().backward()
    norms = clip_grad_norm_per_member(ref.online.parameters(), cfg.max_grad_norm)  # torch's own arithmetic
    assert (norms > cfg.max_grad_norm).all()  # the clipping was exercised
    ref.optimizer.step()
    ref.replay.update_priorities(s.indices, (y - q).abs().detach().numpy())
    np.testing.assert_allclose(hand.optimizer.flat_grad.numpy(), ref.optimizer.flat_grad.numpy(), rtol=1e-4, atol=1e-7)
    np.testing.assert_allclose(hand.optimizer.flat.numpy(), ref.optimizer.flat.numpy(), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(hand.replay.tree.priorities, ref.replay.tree.priorities, rtol=1e-5)


def test_dqn_update_without_target_network_or_double_matches_too():
    env = PortDockingEnv(maps.training_harbour(), wind="low")
    for changes in ({"double": False}, {"double": False, "target_network": False}, {"prioritized": False}):
        cfg = book_config(total_steps=2_000, learning_starts=500, n_envs=4, hidden=(8,), **changes)
        hand, ref = (DQN(env, cfg, seeds=[1]) for _ in range(2))
        for agent in (hand, ref):
            agent.run(until=1_000, progress=False)
        hand.update()
        s = ref.replay.sample(cfg.batch_size, ref.beta())
        q = ref.online(torch.from_numpy(s.obs)).gather(-1, torch.from_numpy(s.actions).unsqueeze(-1)).squeeze(-1)
        y = torch.from_numpy(ref.td_targets(s.rewards, s.next_obs, s.terminated))
        loss = (torch.from_numpy(s.weights) * F.huber_loss(q, y, reduction="none")).mean(1)
        ref.optimizer.zero_grad()
        loss.sum().backward()
        clip_grad_norm_per_member(ref.online.parameters(), cfg.max_grad_norm)
        ref.optimizer.step()
        np.testing.assert_allclose(hand.optimizer.flat.numpy(), ref.optimizer.flat.numpy(), rtol=1e-5, atol=1e-6,
                                   err_msg=str(changes))


def test_td_targets_from_the_target_network_match_its_table():
    """On large ports the target net is evaluated per minibatch instead of tabulated: same targets."""
    env = PortDockingEnv(maps.training_harbour(), wind="medium")
    for double in (True, False):
        agent = DQN(env, book_config(total_steps=2_000, learning_starts=500, n_envs=4, hidden=(16,), double=double),
                    seeds=[0, 3])
        agent.run(until=1_000, progress=False)  # the online and target nets now differ
        s = agent.replay.sample(32, agent.beta())
        assert agent.tabulate_target
        tabulated = agent.td_targets(s.rewards, s.next_obs, s.terminated)
        agent.tabulate_target = False
        evaluated = agent.td_targets(s.rewards, s.next_obs, s.terminated)
        np.testing.assert_allclose(evaluated, tabulated, rtol=1e-5, atol=1e-6)
        assert not np.allclose(agent.target_net.q_values(s.next_obs), agent.net.q_values(s.next_obs))
