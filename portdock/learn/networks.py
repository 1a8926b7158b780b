"""Q-networks for many independent learners at once: the stacked MLP and the table network.

Every comparison in the book trains several seeds, and Population Based Training trains
several members. Instead of a Python loop over networks, :class:`StackedQNetwork` holds
``M`` independent MLPs as one set of tensors with a leading member axis, and evaluates all
of them with one batched matrix product per layer (``np.matmul`` over the member axis), as PureJaxRL does
with ``vmap``. Member ``m`` only ever sees its own weights, its own gradients and its own
learning rate: the stacked optimizers of :mod:`portdock.learn.optimizer` (Adam, or plain
SGD) have a learning rate per member and clip each member's gradient on its own.

The input of a state is a fixed feature vector looked up from a table
(:func:`state_features`): Fourier features of the cell's coordinates, which let an MLP
resolve single cells of the grid, and the 5 x 5 window of obstacles and penalties around
it.

The *table network* (``table=True``, ``DQNConfig(network="table")``) has one learned value
per state and action and nothing else: one-hot features straight into the output layer,
without the bias every state would share, computed by looking its rows up. It is the one
network in the book that can be fitted to the marina's exact answer closely enough for its
greedy policy to dock (chapter 3 shows the regressions); it learns nothing about one cell
from another.

The network is computed in one place: :class:`NumpyQNetwork` is the stacked MLP's forward
pass and its backward pass written out in numpy, on the same memory as the torch
parameters, and everything that needs Q-values (acting, the TD targets, the target
network's table, the greedy policies that are scored) goes through it. The torch modules
only hold the parameters: they give ``state_dict`` checkpoints, copies into the target
network and the views the optimizer steps (:class:`~portdock.learn.optimizer.StackedAdam` with torch's fused Adam kernel). The tests
check the numpy pass against the same network written with torch and its autograd
(``tests/torch_reference.py``). At these sizes a torch call, with autograd's bookkeeping,
costs more than its arithmetic; the update of one learner takes a third of the time it
took through autograd (``benchmarks/dqn_costs.py``).

Introduced in chapter 3, *DQN*.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from ..world.env import encode
from ..world.model import PortModel

__all__ = ["state_features", "StackedLinear", "StackedQNetwork", "NumpyQNetwork"]


def state_features(model: PortModel, kind: str = "fourier", n_frequencies: int = 6) -> np.ndarray:
    """``(S, D)`` float32 input features of every state.

    - ``"coords"``: the scaled row and column.
    - ``"local"``: ``coords`` and the 5 x 5 obstacle / penalty window (see
      :func:`portdock.world.env.encode`).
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
    """The parameters of ``M`` independent linear layers, ``y[m] = x[m] @ W[m] + b[m]``.

    ``weight`` is ``(M, in_features, out_features)``, ``bias`` ``(M, 1, out_features)``;
    :meth:`NumpyQNetwork.forward` computes with them.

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


class StackedQNetwork(nn.Module):
    """The parameters of ``M`` MLP Q-networks over a fixed state-feature table.

    A torch module, so that its weights checkpoint (``state_dict``), copy into a target
    network and step with a stacked optimizer; its Q-values are computed by
    :class:`NumpyQNetwork`: :meth:`q_values` of integer states ``(M, B)`` are
    ``(M, B, n_actions)``, member ``m`` evaluating its own row of states.

    With ``table=True`` it is the table network: ``features`` is only read for its number of
    states (the buffer kept is ``(S, 0)``, no memory), the one layer maps a state's one-hot
    vector to its ``n_actions`` values (``weight`` ``(M, S, n_actions)``, started in
    ``+-1/sqrt(S)``, near 0) and its bias is 0 and never trained, so visiting one state
    moves no other state's values. ``hidden`` must then be empty.
    """

    def __init__(self, features: np.ndarray, seeds: list[int], hidden=(256, 256), n_actions: int = 4,
                 table: bool = False):
        super().__init__()
        features = torch.as_tensor(features, dtype=torch.float32)
        if table and tuple(hidden):
            raise ValueError(f"the table network has no hidden layers; got hidden={tuple(hidden)}")
        self.table = bool(table)
        self.register_buffer("features", features[:, :0].contiguous() if table else features)
        gens = [torch.Generator().manual_seed(int(s)) for s in seeds]
        sizes = [features.shape[0] if table else features.shape[1], *hidden, n_actions]
        self.layers = nn.ModuleList(StackedLinear(gens, a, b) for a, b in zip(sizes[:-1], sizes[1:]))
        if table:
            with torch.no_grad():
                self.layers[0].bias.zero_()
        self.members = len(seeds)

    def q_values(self, states: np.ndarray) -> np.ndarray:
        """Q-values ``(M, B, n_actions)`` of integer states ``(M, B)`` (:meth:`NumpyQNetwork.forward`)."""
        return NumpyQNetwork(self).q_values(np.asarray(states))

    def all_q_values(self) -> np.ndarray:
        """Q-values ``(M, S, n_actions)`` of every state, for every member."""
        n_states = self.features.shape[0]
        return self.q_values(np.broadcast_to(np.arange(n_states), (self.members, n_states)))


class NumpyQNetwork:
    """A :class:`StackedQNetwork` evaluated, and differentiated, by hand in numpy.

    Holds numpy views of the network's weights and biases (``Tensor.numpy()`` copies
    nothing), so it always computes with the network's current parameters, and whatever
    writes them (Adam, a target copy, a PBT exploit) is seen at once. It is the network's
    only forward pass: :class:`portdock.learn.dqn.DQN` acts, builds its targets and tables and
    scores its policies with it. Its minibatches are a few hundred rows through layers of
    64 to 256 units, where each torch call (and autograd's bookkeeping around it) costs
    more than its arithmetic. :meth:`backward` is the chain rule through :meth:`forward`
    written out; the tests check both against torch and its autograd.
    """

    def __init__(self, net: StackedQNetwork):
        self.features = net.features.numpy()
        self.weights = [layer.weight.detach().numpy() for layer in net.layers]  # (M, in, out) views
        self.biases = [layer.bias.detach().numpy() for layer in net.layers]  # (M, 1, out) views
        self.table = net.table
        self._rows = np.arange(self.weights[0].shape[0])[:, None]

    def forward(self, states: np.ndarray) -> list[np.ndarray]:
        """Every layer's output for integer states ``(M, B)``: ``[x, h_1, ..., q]``.

        ``x = features[states]`` is the input, ``h_k = relu(h_{k-1} W_k + b_k)`` the hidden
        layers and the last entry the Q-values ``(M, B, n_actions)``; :meth:`backward`
        needs them all.
        """
        if self.table:  # q = W[s], what one_hot(s) @ W computes
            return [states, self.weights[0][self._rows, states]]
        x = self.features[states]
        outputs = [x]
        last = len(self.weights) - 1
        for k, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = np.matmul(x, w)  # one batched product for all M members
            x += b
            if k < last:
                np.maximum(x, 0.0, out=x)  # ReLU
            outputs.append(x)
        return outputs

    def q_values(self, states: np.ndarray) -> np.ndarray:
        """Q-values ``(M, B, n_actions)`` of integer states ``(M, B)``."""
        return self.forward(states)[-1]

    def backward(self, outputs: list[np.ndarray], grad_q: np.ndarray, grads: list[np.ndarray]) -> None:
        """Write the gradient of ``sum(grad_q * q)`` by every parameter into ``grads``.

        ``outputs`` is :meth:`forward`'s list, ``grad_q`` the loss's gradient by the
        Q-values of its first ``B = grad_q.shape[1]`` rows (later rows, such as the
        successor states of a TD target, take no part), and ``grads`` arrays shaped like
        the parameters, in :meth:`StackedQNetwork.parameters` order ``[W_1, b_1, W_2,
        ...]`` (:meth:`StackedAdam.numpy_grads`). For the table network
        ``outputs[0]`` are the states and the gradient by ``W[s]`` is the sum of the rows'
        gradients at ``s``. Going down from the output, with
        ``d`` the gradient by layer ``k``'s pre-activation:
        ``dL/dW_k = h_{k-1}^T d``, ``dL/db_k = sum_rows d`` and the layer below gets
        ``d W_k^T``, times ``relu'``, which is 1 where ``h_{k-1} > 0`` and 0 elsewhere.
        """
        rows = grad_q.shape[1]
        d = grad_q
        if self.table:  # dL/dW[s] is the sum of d over the rows at s (a scatter-add); the bias stays 0
            grads[0][...] = 0.0
            np.add.at(grads[0], (self._rows, outputs[0][:, :rows]), d)
            grads[1][...] = 0.0
            return
        for k in range(len(self.weights) - 1, -1, -1):
            h = outputs[k][:, :rows]  # this layer's input
            np.matmul(h.transpose(0, 2, 1), d, out=grads[2 * k])  # dL/dW_k
            np.sum(d, axis=1, keepdims=True, out=grads[2 * k + 1])  # dL/db_k
            if k:
                d = np.matmul(d, self.weights[k].transpose(0, 2, 1))
                d *= h > 0  # through the ReLU
