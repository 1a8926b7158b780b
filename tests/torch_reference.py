"""The Q-network written with torch, the reference its numpy pass is checked against.

:class:`portdock.learn.networks.NumpyQNetwork` is the package's only forward pass; here is the
same computation in torch (``F.embedding`` for the feature lookup, ``torch.baddbmm`` for
every layer of every member at once), which autograd differentiates for the tests of the
hand-written backward pass and of a whole DQN update (``tests/test_networks.py``).
Imported by the tests, not collected.
"""

import torch
import torch.nn.functional as F

from portdock.learn.networks import StackedQNetwork


def torch_q_values(net: StackedQNetwork, states) -> torch.Tensor:
    """Q-values ``(M, B, n_actions)`` of integer states ``(M, B)`` through torch, differentiable."""
    x = F.embedding(torch.as_tensor(states), net.features)  # features[states], as one row lookup
    *hidden, last = net.layers
    for layer in hidden:
        x = torch.relu(torch.baddbmm(layer.bias, x, layer.weight))
    return torch.baddbmm(last.bias, x, last.weight)
