"""A Q-network that reads the port's chart and wind: :class:`MapQNet`, a value-iteration network.

The table network of chapter 3 learns one number per cell and action, so what it learns on
one port says nothing about another. :class:`MapQNet` instead computes every cell's action
values from the chart itself: the land, the berth, the expansion penalties and the wind's
drift probabilities and directions per cell (:func:`chart_channels`, what a chart and a
wind forecast give, no solved model). Its layers are value iteration (Tamar et al. 2016,
*Value Iteration Networks*) with learned local rules in place of the model's tables:

- a move takes the vessel from cell ``s`` to the neighbouring cell ``m`` of its action (or
  keeps it in place at the edge of the chart), which is geometry, not learned;
- from ``m`` the wind carries it to a cell ``m + o`` within two cells, with probabilities
  ``K(o | chart around m)``, a softmax over the 25 offsets computed by a small convolutional
  network from the chart's 5 x 5 neighbourhood of ``m`` (so it can see land or the berth in
  the way);
- the step ends at ``m + o`` with a learned reward ``R`` and a learned probability ``T`` that
  the episode ends there (land, the berth), both from the chart at ``m + o``;
- ``Q_k(s, a) = Σ_o K(o | m) [R(m + o) + γ (1 - T(m + o)) V_k(m + o)]``,
  ``V_{k+1} = max_a Q_k``, from ``V_0 = 0``, for as many iterations as the port needs.

The same few thousand weights serve every port of any size, which is what makes a policy on
a port it was never trained on possible at all. ``benchmarks/zero_shot.py`` fits it by
regression to the exact action values of generated training ports (help from solved models
of *those* ports, labelled so) and scores its greedy policy, untrained, on the 20 unseen
ports of ``benchmarks/unseen_ports.py``.

Introduced in chapter 8, *The improved learner on the marina* (section *Beyond the paper*), and on the book's page *Benchmarks*.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from ..world.model import ACTIONS

__all__ = ["MapQNet", "MapNetConfig", "chart_channels", "move_targets", "fit_ports", "CHANNELS"]

#: The chart's channels per cell, in order (:func:`chart_channels`).
CHANNELS = ("inside", "land", "berth", "penalty", "drift 0", "drift 1", "drift 2", "drift row", "drift col")

#: How far the wind carries a vessel after its move, in cells (the model's at most 2).
REACH = 2

#: The reward network's output is multiplied by this, so that the collision's -50 is a few units away.
REWARD_SCALE = 10.0


def chart_channels(model) -> np.ndarray:
    """``(C, H + 2 R, W + 2 R)`` float32: the chart's :data:`CHANNELS`, padded by ``R = REACH`` cells outside.

    From a :class:`portdock.world.model.PortModel`: the land, the berth, the expansion penalty
    of entering each cell (in units of the collision's size, so scales compare across ports),
    the wind's probabilities of drifting 0, 1 and 2 cells and its direction. Outside the
    chart every channel is 0 (``inside`` marks the chart).
    """
    pm = model.port_map
    h, w = pm.shape
    x = np.zeros((len(CHANNELS), h, w), np.float32)
    x[0] = 1.0
    x[1] = pm.land
    x[2][pm.goal] = 1.0
    x[3] = model.penalty / max(abs(model.rewards.collision), 1e-9)
    x[4:7] = np.moveaxis(model.drift_prob, -1, 0)
    x[7:9] = np.moveaxis(model.drift_vec, -1, 0)
    return np.pad(x, ((0, 0), (REACH, REACH), (REACH, REACH)))


def move_targets(shape) -> np.ndarray:
    """``(4, H W)``: the cell each action moves to from every cell (a move off the chart stays put)."""
    h, w = shape
    rr, cc = np.divmod(np.arange(h * w), w)
    mr, mc = rr[None] + ACTIONS[:, :1], cc[None] + ACTIONS[:, 1:]
    off = (mr < 0) | (mr >= h) | (mc < 0) | (mc >= w)
    return np.where(off, rr[None] * w + cc[None], mr * w + mc)


@dataclass(frozen=True)
class MapNetConfig:
    """The size of :class:`MapQNet` and how :func:`fit_ports` fits it."""

    hidden: int = 32
    """channels of the hidden layers of the kernel, reward and end networks"""
    steps: int = 1_500
    """Adam steps of :func:`fit_ports`, one training port per step"""
    learning_rate: float = 3e-3
    """Adam's learning rate"""
    advantage_weight: float = 25.0
    """weight of the advantage term of the loss against the action values' (the ranking decides)"""
    advantage_clip: float = 2.0
    """advantages are compared clipped to ``[-advantage_clip, 0]``: how much worse than the best a
    bad action is matters little to the greedy policy, which of the near-best ones is best matters"""
    seed: int = 0
    """seeds the weights and the order of the ports"""


class MapQNet(nn.Module):
    """Value iteration with learned local rules (see the module's docstring); the same weights on every port."""

    def __init__(self, config: MapNetConfig = MapNetConfig()):
        super().__init__()
        torch.manual_seed(config.seed)
        c, hdim, side = len(CHANNELS), config.hidden, 2 * REACH + 1
        self.config = config
        self.kernel = nn.Sequential(nn.Conv2d(c, hdim, side), nn.ReLU(), nn.Conv2d(hdim, hdim, 1), nn.ReLU(),
                                    nn.Conv2d(hdim, side * side, 1))
        self.outcome = nn.Sequential(nn.Conv2d(c, hdim, 1), nn.ReLU(), nn.Conv2d(hdim, 2, 1))
        with torch.no_grad():  # start as a calm sea: the move's own cell, no drift (offset 0 is the middle)
            self.kernel[-1].bias[side * side // 2] += 4.0
            self.outcome[-1].bias[1] -= 5.0  # and an episode that goes on wherever it lands
    def forward(self, chart: torch.Tensor, gamma: float, iterations: int) -> torch.Tensor:
        """``(4, H, W)`` action values of every cell from one port's padded chart ``(C, H + 2R, W + 2R)``."""
        c, hp, wp = chart.shape
        h, w = hp - 2 * REACH, wp - 2 * REACH
        x = chart[None]
        kernel = torch.softmax(self.kernel(x)[0].reshape(-1, h * w), dim=0)  # (25, H W): where the wind takes m
        out = self.outcome(x)[0]  # (2, H + 2R, W + 2R): reward and end logit of landing on each cell
        reward, keep = REWARD_SCALE * out[0], gamma * torch.sigmoid(-out[1])  # R, and γ (1 - T)
        moves = torch.as_tensor(move_targets((h, w)))
        v = torch.zeros(h, w)
        for _ in range(iterations):
            u = reward + keep * F.pad(v, (REACH, REACH, REACH, REACH))  # the value of landing on each cell
            landing = F.unfold(u[None, None], 2 * REACH + 1)[0]  # (25, H W): u at m + o, for every m
            arrive = (kernel * landing).sum(dim=0)  # (H W): the expected value of a move that ends at m
            q = arrive[moves]  # (4, H W)
            v = q.max(dim=0).values.reshape(h, w)
        return q.reshape(4, h, w)


def fit_ports(tasks, config: MapNetConfig = MapNetConfig(), gamma: float = 0.99, progress: bool = True):
    """Fit a :class:`MapQNet` by regression to the exact ``Q*`` of each task; return it and the losses.

    ``tasks`` are ``(chart, q_star, water)`` triples: :func:`chart_channels` of a port, its
    ``(S, 4)`` optimal action values at ``gamma`` and the water states the loss counts. This
    is help from a solved model of every *training* port; a port scored afterwards is never
    seen. Each step takes one port at random: the mean squared error of the action values over
    ten, plus ``advantage_weight`` times that of the advantages ``Q - max_a Q`` clipped to
    ``[-advantage_clip, 0]``, whose ranking near the best action is what a greedy policy follows. The iterations are the port's height plus
    width, enough for a value to travel across it.
    """
    from tqdm.auto import tqdm

    if not tasks:
        raise ValueError("give at least one training task")
    net = MapQNet(config)
    opt = torch.optim.Adam(net.parameters(), lr=config.learning_rate)
    rng = np.random.default_rng(config.seed)
    prepared = [(torch.as_tensor(c), torch.as_tensor(q.T.astype(np.float32)), torch.as_tensor(wat)) for c, q, wat in tasks]
    losses = []
    for step in tqdm(range(config.steps), disable=not progress, desc="map net", unit="step"):
        chart, q_star, water = prepared[int(rng.integers(len(prepared)))]
        h, w = chart.shape[1] - 2 * REACH, chart.shape[2] - 2 * REACH
        q = net(chart, gamma, h + w).reshape(4, -1)[:, water]
        target = q_star[:, water]
        adv, adv_star = q - q.max(dim=0).values, target - target.max(dim=0).values
        clip = config.advantage_clip
        loss = F.mse_loss(q / 10, target / 10) + config.advantage_weight * F.mse_loss(
            adv.clamp(-clip, 0.0), adv_star.clamp(-clip, 0.0))
        opt.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(net.parameters(), 10.0)
        opt.step()
        losses.append(float(loss.detach()))
    return net, losses
