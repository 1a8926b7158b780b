"""The hand-written numpy forward / backward pass and Adam, against torch and its autograd.

The two sides compute the same float32 arithmetic with different kernels (numpy's BLAS
against torch's, a fused Adam against torch.optim's), which add and round in different
orders, so they agree only up to rounding, and how far depends on the machine's BLAS. The
tolerances follow the standard bound on a float32 sum of ``n`` terms (Higham, *Accuracy and
Stability of Numerical Algorithms*, ch. 3): its error is at most ``gamma_n = n u / (1 - n u)``
times the sum of the terms' absolute values, with ``u = 2^-24``. Through the network that
sum of absolute values is the same network evaluated on ``|features|``, ``|W|`` and ``|b|``
(ReLU only shrinks errors), and ``n`` the number of additions along the longest path. Each
side is within that bound of the exact result, so the two are within twice of each other.
"""

import dataclasses

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from portdock import PortDockingEnv, world
from portdock.learn.dqn import DQN
from portdock.learn.presets import book_config
from portdock.learn.networks import NumpyQNetwork, StackedQNetwork
from portdock.learn.optimizer import StackedAdam

from dqn_cases import clip_grad_norm_per_member
from torch_reference import torch_q_values

#: float32 unit roundoff, 2^-24
U = np.finfo(np.float32).eps / 2


def gamma(n: int) -> float:
    """Higham's gamma_n: relative error bound of a float32 sum or dot product of n terms."""
    return n * U / (1 - n * U)


def _terms(net) -> int:
    """Additions along the longest path through the network (each layer's fan-in plus its bias)."""
    return sum(layer.weight.shape[1] + 1 for layer in net.layers)


def _absolute(net):
    """The network's parameters as float64 absolute values (leaves that autograd can differentiate)."""
    return [(torch.tensor(np.abs(layer.weight.detach().numpy()), dtype=torch.float64, requires_grad=True),
             torch.tensor(np.abs(layer.bias.detach().numpy()), dtype=torch.float64, requires_grad=True))
            for layer in net.layers]


def _absolute_forward(net, states, params=None):
    """``(M, B, A)``: every output's sum of |terms| (the network on |x|, |W|, |b|, no ReLU)."""
    params = _absolute(net) if params is None else params
    x = torch.tensor(np.abs(net.features.numpy()), dtype=torch.float64)[torch.as_tensor(states)]
    for w, b in params:
        x = torch.baddbmm(b, x, w)
    return x


def forward_tolerance(net, states) -> np.ndarray:
    """Bound on the difference of two float32 evaluations of ``net`` at ``states``, per output."""
    return 2 * gamma(_terms(net)) * _absolute_forward(net, states).detach().numpy()


def gradient_tolerance(net, states, grad_q) -> np.ndarray:
    """Bound on the difference of two float32 gradients of ``sum(grad_q * q)``, flat ``(M, P)``.

    Each weight's gradient is a sum over the minibatch of products that went through the
    forward and backward passes; the gradient of ``sum |grad_q| * q~`` (``q~`` the
    absolute-value network) by ``|W|`` sums their absolute values (ReLU masks, dropped
    here, only remove terms). The longest chain of additions: the minibatch, the forward
    fan-ins and the backward fan-outs.
    """
    params = _absolute(net)
    q = _absolute_forward(net, states, params)
    (q[:, :grad_q.shape[1]] * torch.from_numpy(np.abs(grad_q)).double()).sum().backward()
    n = grad_q.shape[1] + 2 * _terms(net)
    scale = torch.cat([t.grad.reshape(t.shape[0], -1) for pair in params for t in pair], dim=1)
    return 2 * gamma(n) * scale.numpy()


def clipped_tolerance(grad: np.ndarray, tol: np.ndarray, norms: np.ndarray, max_norm: float) -> np.ndarray:
    """Carry a gradient's bound ``tol`` through per-member clipping to ``max_norm``.

    ``c g`` with ``c = max_norm / ||g||``: to first order ``|d(c g)| <= c |dg| + |c g| ||dg|| / ||g||``.
    ``grad`` is the clipped gradient, ``norms`` the norms before clipping.
    """
    c = np.minimum(max_norm / (norms + 1e-6), 1.0)[:, None]
    rel = (np.linalg.norm(tol, axis=1) / norms)[:, None]
    return c * tol + np.abs(grad) * rel + 4 * U * np.abs(grad)


def adam_tolerance(opt, grad_tol: np.ndarray) -> np.ndarray:
    """Bound on the difference of two Adam steps whose gradients differ by at most ``grad_tol``.

    From the same state, ``step = lr m^ / (sqrt(v^) + eps)`` with ``m = b1 m0 + (1 - b1) g``
    and ``v = b2 v0 + (1 - b2) g^2``; its derivative by ``g`` is at most
    ``lr / (1 - b1^t) [(1 - b1) / D + |m| (1 - b2) |g| / ((1 - b2^t) sqrt(v^) D^2)]``,
    ``D = sqrt(v^) + eps`` (read from the moments after the step). Plus the rounding of
    the new weights and of the kernel's own operations.
    """
    b1, b2 = opt.betas
    t = opt.step_count.numpy()[:, None]
    lr = opt.lr.numpy()[:, None]
    m = torch.cat([e.reshape(e.shape[0], -1) for e in opt.exp_avg], dim=1).numpy().astype(np.float64)
    v = torch.cat([e.reshape(e.shape[0], -1) for e in opt.exp_avg_sq], dim=1).numpy().astype(np.float64)
    g = opt.flat_grad.numpy().astype(np.float64)
    v_hat = v / (1 - b2 ** t)
    d = np.sqrt(v_hat) + opt.eps
    sens = lr / (1 - b1 ** t) * ((1 - b1) / d + np.abs(m) * (1 - b2) * np.abs(g)
                                  / ((1 - b2 ** t) * np.maximum(np.sqrt(v_hat), 1e-30) * d * d))
    # the rounding of the new weight on each side (half an ulp each), and of the kernel's
    # ten or so operations on a step of at most 3.2 lr (|m^ / sqrt(v^)| <= (1 - b1) / sqrt(1 - b2))
    return sens * grad_tol + 4 * U * np.abs(opt.flat.numpy()) + 20 * U * 3.2 * lr


def cfg_gamma(agent) -> float:
    return agent.config.gamma


def assert_within(got, want, tol, what: str) -> None:
    """``|got - want| <= tol`` elementwise, with the worst excess in the message."""
    err = np.abs(np.asarray(got, dtype=np.float64) - np.asarray(want, dtype=np.float64))
    excess = err - tol
    worst = np.unravel_index(np.argmax(excess), excess.shape)
    bound = np.broadcast_to(tol, err.shape)[worst]
    assert (excess <= 0).all(), (f"{what}: {int((excess > 0).sum())} of {err.size} beyond the bound; worst at "
                                 f"{worst}: difference {err[worst]:.3g}, bound {bound:.3g}")


def _network(members=3, hidden=(16, 8), n_states=40, dim=7, seed=0):
    feats = np.random.default_rng(seed).normal(size=(n_states, dim)).astype(np.float32)
    return StackedQNetwork(feats, seeds=list(range(members)), hidden=hidden)


def test_numpy_forward_is_the_torch_reference():
    net = _network()
    states = np.random.default_rng(1).integers(0, 40, size=(3, 25))
    with torch.no_grad():
        want = torch_q_values(net, states).numpy()
    got = NumpyQNetwork(net).q_values(states)
    assert_within(got, want, forward_tolerance(net, states), "Q-values")


def test_numpy_backward_is_autograds_gradient():
    net = _network(hidden=(16, 8, 8))
    rng = np.random.default_rng(2)
    states = rng.integers(0, 40, size=(3, 30))
    grad_q = rng.normal(size=(3, 20, 4)).astype(np.float32)  # only the first 20 rows take part
    q = torch_q_values(net, states)
    (q[:, :20] * torch.from_numpy(grad_q)).sum().backward()  # d/dq of sum(grad_q * q) is grad_q
    numpy_net = NumpyQNetwork(net)
    grads = [np.full(p.shape, np.nan, dtype=np.float32) for p in net.parameters()]
    numpy_net.backward(numpy_net.forward(states), grad_q, grads)
    tol = gradient_tolerance(net, states, grad_q)
    got = np.concatenate([g.reshape(g.shape[0], -1) for g in grads], axis=1)
    want = torch.cat([p.grad.reshape(p.shape[0], -1) for p in net.parameters()], dim=1).numpy()
    assert_within(got, want, tol, "gradients")


def _step_beside_torch(net, ours, torch_optimizer, rates, steps: int):
    """Step ``ours`` and one ``torch_optimizer`` per member on the same random gradients; return torch's copies.

    Member ``m``'s reference is a copy of its parameters stepped by ``torch_optimizer(lr=rates[m])``.
    """
    refs = [[p[m].detach().clone().requires_grad_(True) for p in net.parameters()] for m in range(len(rates))]
    torch_opts = [torch_optimizer(refs[m], lr=rates[m]) for m in range(len(rates))]
    gen = torch.Generator().manual_seed(0)
    for _ in range(steps):
        grads = [torch.randn(p.shape, generator=gen) for p in net.parameters()]
        for p, g in zip(net.parameters(), grads):
            p.grad = g.clone()
        ours.step()
        for m in range(len(rates)):
            for r, g in zip(refs[m], grads):
                r.grad = g[m].clone()
            torch_opts[m].step()
    return refs


def test_stacked_adam_is_torch_adam_with_a_rate_per_member():
    rates = [1e-2, 3e-3, 1e-2]  # members 0 and 2 share a rate, so they share one fused call
    M = len(rates)
    net = _network(members=M, hidden=(6,))
    refs = _step_beside_torch(net, StackedAdam(net.parameters(), lr=rates), torch.optim.Adam, rates, steps=5)
    # elementwise arithmetic only (no sums): each of the 5 steps rounds about ten times, each
    # rounding at most u of the step (|m^ / sqrt(v^)| <= (1 - b1) / sqrt(1 - b2) < 3.2 lr)
    # or of the weight it is added to
    for m in range(M):
        for p, r in zip(net.parameters(), refs[m]):
            w = r.detach().numpy()
            assert_within(p[m].detach().numpy(), w, 5 * (10 * U * 3.2 * rates[m] + 2 * U * np.abs(w)), "Adam")


def test_dqn_update_is_the_autograd_update():
    """One update by hand equals the update written with torch's autograd and F.huber_loss."""
    env = PortDockingEnv(world.training_harbour(), wind="medium")
    cfg = book_config(total_steps=3_000, learning_starts=500, n_envs=4, hidden=(16, 16), huber_delta=0.5,
                      max_grad_norm=0.05)  # a small norm, so that the clipping acts
    hand, ref = (DQN(env, cfg, seeds=[0, 5]) for _ in range(2))
    for agent in (hand, ref):
        agent.run(until=1_500, progress=False)
    hand.update()
    # the reference: the same minibatch (same generator state), the loss through autograd
    s = ref.replay.sample(cfg.batch_size, ref.beta())
    actions = torch.from_numpy(s.actions).unsqueeze(-1)
    q = torch_q_values(ref.online, s.obs).gather(-1, actions).squeeze(-1)
    y = torch.from_numpy(ref.td_targets(s.rewards, s.next_obs, s.terminated))
    loss = (torch.from_numpy(s.weights) * F.huber_loss(q, y, reduction="none", delta=cfg.huber_delta)).mean(1)
    ref.optimizer.zero_grad()
    loss.sum().backward()
    norms = clip_grad_norm_per_member(ref.online.parameters(), cfg.max_grad_norm)  # torch's own arithmetic
    assert (norms > cfg.max_grad_norm).all()  # the clipping was exercised
    _check_update(hand, ref, s, q, y, cfg, norms.numpy())
    ref.replay.update_priorities(s.indices, (y - q).abs().detach().numpy())
    # priorities p = (|delta| + eps)^alpha: compare |delta| = p^(1/alpha) - eps (float64, exact
    # enough), which differs between the sides by the Q-values' rounding alone (the targets
    # are the same computation); the slots not sampled are untouched on both sides
    delta = [r.replay.tree.priorities ** (1 / cfg.alpha) - cfg.priority_eps for r in (hand, ref)]
    tol = np.zeros_like(delta[0])
    q_tol = np.take_along_axis(forward_tolerance(ref.online, s.obs), s.actions[..., None], -1)[..., 0]
    np.maximum.at(tol, (np.arange(2)[:, None].repeat(cfg.batch_size, 1), s.indices), q_tol)
    assert_within(delta[0], delta[1], tol + 1e-12, "|TD errors| of the priorities")


def _check_update(hand, ref, s, q, y, cfg, norms) -> None:
    """The hand update's clipped gradient and new weights against the reference's, within
    the bounds of their rounding (the loss's gradient by Q is ``w clip(delta) / B``)."""
    td = (q - y).detach().numpy()
    grad_q = np.zeros(s.actions.shape + (4,))
    np.put_along_axis(grad_q, s.actions[..., None],
                      (s.weights * np.clip(td, -cfg.huber_delta, cfg.huber_delta) / cfg.batch_size)[..., None], -1)
    grad_tol = clipped_tolerance(ref.optimizer.flat_grad.numpy(), gradient_tolerance(ref.online, s.obs, grad_q),
                                 norms, cfg.max_grad_norm)
    assert_within(hand.optimizer.flat_grad.numpy(), ref.optimizer.flat_grad.numpy(), grad_tol, "clipped gradients")
    ref.optimizer.step()
    assert_within(hand.optimizer.flat.numpy(), ref.optimizer.flat.numpy(), adam_tolerance(ref.optimizer, grad_tol),
                  "weights after the Adam step")


def test_dqn_update_without_target_network_or_double_matches_too():
    env = PortDockingEnv(world.training_harbour(), wind="low")
    for changes in ({"target": "dqn"}, {"target": "none"}, {"prioritized": False}):
        cfg = book_config(total_steps=2_000, learning_starts=500, n_envs=4, hidden=(8,), **changes)
        hand, ref = (DQN(env, cfg, seeds=[1]) for _ in range(2))
        for agent in (hand, ref):
            agent.run(until=1_000, progress=False)
        hand.update()
        s = ref.replay.sample(cfg.batch_size, ref.beta())
        q = torch_q_values(ref.online, s.obs).gather(-1, torch.from_numpy(s.actions).unsqueeze(-1)).squeeze(-1)
        y = torch.from_numpy(ref.td_targets(s.rewards, s.next_obs, s.terminated))
        loss = (torch.from_numpy(s.weights) * F.huber_loss(q, y, reduction="none")).mean(1)
        ref.optimizer.zero_grad()
        loss.sum().backward()
        norms = clip_grad_norm_per_member(ref.online.parameters(), cfg.max_grad_norm)
        _check_update(hand, ref, s, q, y, dataclasses.replace(cfg, huber_delta=1.0), norms.numpy())


def test_td_targets_from_the_target_network_match_its_table():
    """On large ports the target net is evaluated per minibatch instead of tabulated: same targets."""
    env = PortDockingEnv(world.training_harbour(), wind="medium")
    for double in (True, False):
        agent = DQN(env, book_config(total_steps=2_000, learning_starts=500, n_envs=4, hidden=(16,),
                                     target="double" if double else "dqn"), seeds=[0, 3])
        agent.run(until=1_000, progress=False)  # the online and target nets now differ
        s = agent.replay.sample(32, agent.beta())
        assert agent.tabulate_target
        tabulated = agent.td_targets(s.rewards, s.next_obs, s.terminated)
        agent.tabulate_target = False
        evaluated = agent.td_targets(s.rewards, s.next_obs, s.terminated)
        # the same target network over all states (the table) and over the minibatch: r + gamma Q'(s', a*)
        bound = cfg_gamma(agent) * np.take_along_axis(
            forward_tolerance(agent.target, s.next_obs),
            (agent.net.q_values(s.next_obs).argmax(-1) if double else
             agent.target_net.q_values(s.next_obs).argmax(-1))[..., None], -1)[..., 0]
        assert_within(evaluated, tabulated, bound if double else
                      cfg_gamma(agent) * forward_tolerance(agent.target, s.next_obs).max(-1), "TD targets")
        assert not np.allclose(agent.target_net.q_values(s.next_obs), agent.net.q_values(s.next_obs))


# -- the table network and plain SGD ---------------------------------------------------
def _table(members=2, n_states=30):
    return StackedQNetwork(np.zeros((n_states, 5), np.float32), seeds=list(range(members)), hidden=(), table=True)


def test_table_network_is_a_one_hot_linear_layer_without_bias():
    net = _table()
    assert net.features.shape == (30, 0)  # no feature table is kept
    w = net.layers[0].weight.detach().numpy()  # (M, S, A)
    assert w.shape == (2, 30, 4) and np.all(np.abs(w) <= 1 / np.sqrt(30))
    assert np.all(net.layers[0].bias.detach().numpy() == 0)
    states = np.array([[0, 3, 3, 29], [5, 5, 1, 0]])
    one_hot = np.eye(30, dtype=np.float32)[states]  # (M, B, S)
    np.testing.assert_array_equal(NumpyQNetwork(net).q_values(states), np.matmul(one_hot, w))  # one term each
    np.testing.assert_array_equal(net.all_q_values(), w)


def test_table_backward_is_the_scatter_add_of_the_row_gradients():
    net = _table()
    states = np.array([[0, 3, 3, 29, 7], [5, 5, 1, 0, 2]])  # a repeated state adds its rows
    grad_q = np.arange(2 * 4 * 4, dtype=np.float32).reshape(2, 4, 4)  # the 5th column takes no part
    grads = [np.full(p.shape, np.nan, np.float32) for p in net.parameters()]
    numpy_net = NumpyQNetwork(net)
    numpy_net.backward(numpy_net.forward(states), grad_q, grads)
    want = np.zeros((2, 30, 4), np.float32)
    for m in range(2):
        for j in range(4):
            want[m, states[m, j]] += grad_q[m, j]
    np.testing.assert_array_equal(grads[0], want)  # sums of at most two small integers: exact
    np.testing.assert_array_equal(grads[1], 0)  # the bias is never trained


def test_table_network_refuses_hidden_layers():
    from portdock.learn.config import DQNConfig
    with pytest.raises(ValueError, match="no hidden layers"):
        StackedQNetwork(np.zeros((4, 1), np.float32), seeds=[0], hidden=(8,), table=True)
    with pytest.raises(ValueError, match="hidden=\\(\\)"):
        DQNConfig(network="table")
    with pytest.raises(ValueError, match="network must be one of"):
        DQNConfig(network="cnn")
    with pytest.raises(ValueError, match="optimizer must be one of"):
        DQNConfig(optimizer="rmsprop")


def test_stacked_sgd_is_torch_sgd_with_a_rate_per_member():
    from portdock.learn.optimizer import StackedSGD, make_optimizer

    rates = [0.5, 0.1, 0.0]  # a rate of 0 leaves its member where it is
    net = _network(members=3, hidden=(6,))
    ours = make_optimizer("sgd", net.parameters(), rates)
    assert isinstance(ours, StackedSGD)
    start = [p[2].detach().clone() for p in net.parameters()]
    refs = _step_beside_torch(net, ours, torch.optim.SGD, rates, steps=4)
    for m in range(3):  # one product and one subtraction per step, rounded the same way on both sides
        for p, r in zip(net.parameters(), refs[m]):
            w = r.detach().numpy()
            assert_within(p[m].detach().numpy(), w, 4 * 2 * U * (np.abs(w) + 4 * rates[m] * 5), "SGD")
    for p, s in zip(net.parameters(), start):
        np.testing.assert_array_equal(p[2].detach(), s)
    assert ours.state_dict()["step_count"].tolist() == [4, 4, 4]
    ours.copy_member(0, 2)
    assert ours.lr.tolist() == [0.5, pytest.approx(0.1), 0.5]


def test_make_optimizer_refuses_an_unknown_name():
    from portdock.learn.optimizer import make_optimizer
    with pytest.raises(ValueError, match="unknown optimizer 'lbfgs'; choose adam or sgd"):
        make_optimizer("lbfgs", _network().parameters(), 1e-3)


def test_sgd_on_the_table_moves_a_sampled_value_the_share_alpha_to_its_target():
    """With lr = α B and the squared error, one step is eq. (1)'s ``Q += α (y - Q)``; other states stay."""
    from portdock.learn.optimizer import make_optimizer

    B, alpha = 4, 0.25
    net = _table(members=1, n_states=10)
    opt = make_optimizer("sgd", net.parameters(), alpha * B)
    numpy_net, grads = NumpyQNetwork(net), opt.numpy_grads()
    before = net.all_q_values()[0].copy()
    states = np.array([[1, 2, 3, 4]])
    y = np.full((1, B, 4), 2.0, np.float32)
    out = numpy_net.forward(states)
    numpy_net.backward(out, ((out[-1] - y) / B).astype(np.float32), grads)
    opt.step()
    after = net.all_q_values()[0]
    np.testing.assert_allclose(after[1:5], before[1:5] + alpha * (2.0 - before[1:5]), rtol=0, atol=1e-6)
    np.testing.assert_array_equal(after[[0, 5, 6, 7, 8, 9]], before[[0, 5, 6, 7, 8, 9]])
