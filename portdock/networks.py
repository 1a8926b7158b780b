"""Q-networks for many independent learners at once, and their optimizer.

Every comparison in the book trains several seeds, and Population Based Training trains
several members. Instead of a Python loop over networks, :class:`StackedQNetwork` holds
``M`` independent MLPs as one set of tensors with a leading member axis, and evaluates all
of them with one batched matrix product per layer (``torch.baddbmm``), as PureJaxRL does
with ``vmap``. Member ``m`` only ever sees its own weights, its own gradients and its own
learning rate: :class:`StackedAdam` is Adam with a learning rate per member, and
:func:`clip_grad_norm_per_member` clips each member's gradient on its own.

The input of a state is a fixed feature vector looked up from a table
(:func:`state_features`): Fourier features of the cell's coordinates, which let an MLP
resolve single cells of the grid, and the 5 x 5 window of obstacles and penalties around
it.

Introduced in chapter 3, *DQN*.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from .env import encode
from .model import PortModel

__all__ = ["state_features", "StackedLinear", "StackedQNetwork", "StackedAdam", "clip_grad_norm_per_member"]


def state_features(model: PortModel, kind: str = "fourier", n_frequencies: int = 6) -> np.ndarray:
    """``(S, D)`` float32 input features of every state.

    - ``"coords"``: the scaled row and column.
    - ``"local"``: ``coords`` and the 5 x 5 obstacle / penalty window (see
      :func:`portdock.env.encode`).
    - ``"fourier"``: ``local`` plus ``sin`` and ``cos`` of ``pi 2^j x`` for each scaled
      coordinate ``x`` and ``j < n_frequencies`` (with 6, the finest has 32 half-periods
      across the port).
    - ``"onehot"``: one column per state (a table in disguise).
    """
    states = np.arange(model.n_states)
    if kind in ("coords", "local", "onehot"):
        return encode(model, kind, states).astype(np.float32)
    if kind != "fourier":
        raise ValueError(f"unknown feature kind {kind!r}; choose coords, local, fourier or onehot")
    local = encode(model, "local", states)
    coords = local[:, :2].astype(np.float64)
    freqs = math.pi * 2.0 ** np.arange(n_frequencies)
    angles = coords[:, :, None] * freqs  # (S, 2, F)
    fourier = np.concatenate([np.sin(angles), np.cos(angles)], axis=-1).reshape(len(states), -1)
    return np.concatenate([local, fourier], axis=1).astype(np.float32)


class StackedLinear(nn.Module):
    """``M`` independent linear layers: ``y[m] = x[m] @ W[m] + b[m]``.

    Initialised like ``torch.nn.Linear`` (uniform in ``+-1/sqrt(in_features)``), each
    member from its own ``torch.Generator`` so member ``m``'s start does not depend on how
    many members there are.
    """

    def __init__(self, generators: list[torch.Generator], in_features: int, out_features: int):
        super().__init__()
        bound = 1.0 / math.sqrt(in_features)
        w = [torch.empty(in_features, out_features).uniform_(-bound, bound, generator=g) for g in generators]
        b = [torch.empty(1, out_features).uniform_(-bound, bound, generator=g) for g in generators]
        self.weight = nn.Parameter(torch.stack(w))
        self.bias = nn.Parameter(torch.stack(b))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``x`` of shape ``(M, B, in_features)`` -> ``(M, B, out_features)``."""
        return torch.baddbmm(self.bias, x, self.weight)


class StackedQNetwork(nn.Module):
    """``M`` MLP Q-networks over a fixed state-feature table.

    ``forward(states)`` takes integer states ``(M, B)`` and returns Q-values
    ``(M, B, n_actions)``; member ``m`` evaluates its own row of states.
    """

    def __init__(self, features: np.ndarray, seeds: list[int], hidden=(256, 256), n_actions: int = 4):
        super().__init__()
        self.register_buffer("features", torch.as_tensor(features, dtype=torch.float32))
        gens = [torch.Generator().manual_seed(int(s)) for s in seeds]
        sizes = [self.features.shape[1], *hidden, n_actions]
        self.layers = nn.ModuleList(StackedLinear(gens, a, b) for a, b in zip(sizes[:-1], sizes[1:]))
        self.members = len(seeds)

    def forward(self, states: torch.Tensor) -> torch.Tensor:
        """Q-values ``(M, B, n_actions)`` of integer states ``(M, B)``."""
        x = self.features[states]
        for layer in self.layers[:-1]:
            x = torch.relu(layer(x))
        return self.layers[-1](x)

    def all_q_values(self) -> torch.Tensor:
        """Q-values ``(M, S, n_actions)`` of every state, for every member."""
        states = torch.arange(self.features.shape[0]).expand(self.members, -1)
        with torch.no_grad():
            return self(states)


def clip_grad_norm_per_member(params, max_norm: float) -> torch.Tensor:
    """Scale each member's gradient so that its global L2 norm is at most ``max_norm``.

    ``params`` have a leading member axis. Returns the norms before clipping, ``(M,)``.
    """
    params = [p for p in params if p.grad is not None]
    sq = sum(p.grad.pow(2).flatten(1).sum(1) for p in params)
    norms = sq.sqrt()
    scale = (max_norm / (norms + 1e-6)).clamp(max=1.0)
    for p in params:
        p.grad.mul_(scale.view(-1, *([1] * (p.grad.dim() - 1))))
    return norms


class StackedAdam:
    """Adam (Kingma & Ba) over stacked parameters with one learning rate per member.

    ``lr`` is a float tensor ``(M,)``; ``lr[m]`` scales member ``m``'s update and nothing
    else, so Population Based Training can change one member's rate (or copy another's
    state) by writing a slice. Everything else is elementwise, as in ``torch.optim.Adam``.
    """

    def __init__(self, params, lr, betas=(0.9, 0.999), eps: float = 1e-8):
        self.params = list(params)
        members = self.params[0].shape[0]
        self.lr = torch.as_tensor(lr, dtype=torch.float32).expand(members).clone()
        self.betas, self.eps = betas, eps
        self.step_count = torch.zeros(members)
        self.exp_avg = [torch.zeros_like(p) for p in self.params]
        self.exp_avg_sq = [torch.zeros_like(p) for p in self.params]

    def zero_grad(self) -> None:
        """Forget the gradients of every parameter."""
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self) -> None:
        """One Adam update of every member."""
        b1, b2 = self.betas
        self.step_count += 1
        bc1 = 1 - b1 ** self.step_count
        bc2 = 1 - b2 ** self.step_count
        for p, m, v in zip(self.params, self.exp_avg, self.exp_avg_sq):
            if p.grad is None:
                continue
            shape = (-1,) + (1,) * (p.dim() - 1)
            m.mul_(b1).add_(p.grad, alpha=1 - b1)
            v.mul_(b2).addcmul_(p.grad, p.grad, value=1 - b2)
            denom = (v / bc2.view(shape)).sqrt_().add_(self.eps)
            p.addcdiv_(m * (self.lr / bc1).view(shape), denom, value=-1.0)

    def state_dict(self) -> dict:
        """Tensors that restore the optimizer exactly."""
        return {"lr": self.lr.clone(), "step_count": self.step_count.clone(),
                "exp_avg": [t.clone() for t in self.exp_avg], "exp_avg_sq": [t.clone() for t in self.exp_avg_sq]}

    def load_state_dict(self, state: dict) -> None:
        """Restore what :meth:`state_dict` saved."""
        self.lr.copy_(state["lr"])
        self.step_count.copy_(state["step_count"])
        for dst, src in zip(self.exp_avg + self.exp_avg_sq, state["exp_avg"] + state["exp_avg_sq"]):
            dst.copy_(src)

    def copy_member(self, src: int, dst: int) -> None:
        """Copy member ``src``'s moments, step count and learning rate onto member ``dst``."""
        for t in self.exp_avg + self.exp_avg_sq:
            t[dst] = t[src]
        self.step_count[dst] = self.step_count[src]
        self.lr[dst] = self.lr[src]
