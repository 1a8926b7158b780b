"""Small tasks and configs the DQN tests share (imported by the test files, not collected)."""

import torch

from portdock import PortDockingEnv, PortMap
from portdock.learn.config import DQNConfig
from portdock.learn.networks import StackedQNetwork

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


def set_constant_q(net: StackedQNetwork, values):
    """Make every state's Q-values equal ``values`` (zero last-layer weights, given bias)."""
    with torch.no_grad():
        net.layers[-1].weight.zero_()
        net.layers[-1].bias.copy_(torch.tensor(values, dtype=torch.float32).view(1, 1, -1))


def strip_timing(history):
    return {k: v for k, v in history.items() if k not in ("eval/seconds", "charts/SPS")}


def clip_grad_norm_per_member(params, max_norm: float) -> torch.Tensor:
    """The reference for StackedAdam.clip_grad_norm_, in torch's own arithmetic: scale each
    member's gradient so that its global L2 norm is at most ``max_norm``.

    ``params`` have a leading member axis. Returns the norms before clipping, ``(M,)``.
    """
    params = [p for p in params if p.grad is not None]
    sq = sum(p.grad.pow(2).flatten(1).sum(1) for p in params)
    norms = sq.sqrt()
    scale = (max_norm / (norms + 1e-6)).clamp(max=1.0)
    for p in params:
        p.grad.mul_(scale.view(-1, *([1] * (p.grad.dim() - 1))))
    return norms
