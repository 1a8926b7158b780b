"""Can a Q-network represent the task's answer? Supervised regression to Q*, before any RL.

Reinforcement learning cannot do better than regression to the answer: if a network fitted
by plain supervised learning to the exact optimal action values Q* (value iteration,
:func:`portdock.exact.values.q_value_iteration`) has a greedy policy that does not dock,
no amount of exploration or target tricks will make the same network dock. So before a
network is trained on a task, :func:`fit_q_star` fits it to Q* of that task and
:func:`representability` scores the fitted network's greedy policy exactly.

The fit uses the package's one implementation of the networks and optimizers
(:class:`portdock.learn.networks.StackedQNetwork`, its numpy pass
:class:`portdock.learn.networks.NumpyQNetwork`, :mod:`portdock.learn.optimizer`): minibatches
of water states drawn uniformly, every action's value regressed at once, the Huber loss
(or the squared error), ``M`` networks side by side, one per seed.

On the marina the decisive action gaps are about 0.2 against values from -50 to +10, and a
greedy policy must rank them right along paths of about 110 moves: chapter 3 shows that
the (128, 128) MLP on the Fourier features fails this test while the table network passes.

Introduced in chapter 3, *DQN*.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..exact.evaluation import Scorer
from ..exact.values import q_value_iteration
from ..validate import as_model, check_fields

__all__ = ["RegressionConfig", "fit_q_star", "representability", "Representability"]


@dataclass(frozen=True)
class RegressionConfig:
    """How :func:`fit_q_star` fits a network to Q*: the network, the optimizer and the steps."""

    network: str = "mlp"
    """"mlp" (``features`` and ``hidden``) or "table" (one value per state and action)"""
    features: str = "fourier"
    """the MLP's state features (:func:`portdock.learn.networks.state_features`)"""
    hidden: tuple[int, ...] = (128, 128)
    """the MLP's hidden widths (``()`` for the table)"""
    optimizer: str = "adam"
    """"adam" or "sgd" (:mod:`portdock.learn.optimizer`)"""
    learning_rate: float = 1e-3
    """the optimizer's rate (SGD on the table with the squared error: ``α * batch_size``
    moves a state drawn once the share α of the way to its target, ``k α`` if drawn ``k`` times)"""
    steps: int = 20_000
    """gradient steps"""
    batch_size: int = 256
    """water states per step"""
    huber_delta: float | None = 1.0
    """the Huber loss threshold; None for the squared error"""

    def __post_init__(self):
        if isinstance(self.hidden, list):
            object.__setattr__(self, "hidden", tuple(self.hidden))
        check_fields(self, {"steps": 1, "batch_size": 1}, ("learning_rate", "huber_delta"), optional=("huber_delta",))
        if self.network not in ("mlp", "table"):
            raise ValueError(f"network must be 'mlp' or 'table', got {self.network!r}")
        if self.network == "table" and self.hidden:
            raise ValueError(f"the table network has no hidden layers: give hidden=(), got {self.hidden!r}")
        if self.optimizer not in ("adam", "sgd"):
            raise ValueError(f"optimizer must be 'adam' or 'sgd', got {self.optimizer!r}")
        if self.learning_rate <= 0 or (self.huber_delta is not None and self.huber_delta <= 0):
            raise ValueError("learning_rate and huber_delta must be positive")


def fit_q_star(env, q_star: np.ndarray, config: RegressionConfig = RegressionConfig(), seeds=(0,)) -> np.ndarray:
    """Fit one network per seed to ``q_star`` ``(S, 4)`` by supervised regression; return ``(M, S, 4)``.

    Every step draws ``batch_size`` water states uniformly (each seed its own generator,
    ``np.random.default_rng([seed, 3])``) and takes one optimizer step on the mean over the
    batch of the loss summed over the four actions: Huber with ``huber_delta`` (gradient
    ``clip(q - y, ±δ) / B``) or squared error (``(q - y) / B``).
    """
    import torch

    from .networks import NumpyQNetwork, StackedQNetwork, state_features
    from .optimizer import make_optimizer

    model = as_model(env)
    q_star = np.asarray(q_star, dtype=np.float32)
    if q_star.shape != (model.n_states, 4):
        raise ValueError(f"q_star must be (n_states, 4) = ({model.n_states}, 4), got {q_star.shape}")
    seeds = [int(s) for s in seeds]
    table = config.network == "table"
    features = np.zeros((model.n_states, 0), np.float32) if table else state_features(model, config.features)
    online = StackedQNetwork(features, seeds, config.hidden, table=table)
    opt = make_optimizer(config.optimizer, online.parameters(), config.learning_rate)
    net, grads = NumpyQNetwork(online), opt.numpy_grads()
    water = model.water_states()
    rngs = [np.random.default_rng([s, 3]) for s in seeds]
    B = config.batch_size
    with torch.no_grad():
        for _ in range(config.steps):
            states = np.stack([water[rng.integers(len(water), size=B)] for rng in rngs])  # (M, B)
            outputs = net.forward(states)
            err = outputs[-1] - q_star[states]
            if config.huber_delta is not None:
                np.clip(err, -config.huber_delta, config.huber_delta, out=err)
            net.backward(outputs, (err / B).astype(np.float32), grads)
            opt.step()
    return online.all_q_values()


class Representability(NamedTuple):
    """What :func:`representability` found for one network, per seed."""

    near_optimal: list
    """whether each fitted network's greedy policy is near-optimal (score and docking)"""
    scores: list
    """each seed's exact score from every start"""
    success: list
    """each seed's docking probability from every start"""
    agreement: list
    """the share of water states where the fitted greedy action is one of Q*'s best"""


def representability(env, config: RegressionConfig = RegressionConfig(), seeds=(0,), gamma: float = 0.99,
                     scorer=None) -> Representability:
    """Fit ``config``'s network to the task's Q* (:func:`fit_q_star`) and score the greedy policies exactly.

    ``scorer`` (a :class:`portdock.exact.evaluation.Scorer` of ``env``) can be reused across
    calls; Q* is the γ-discounted optimum of ``env``'s own model.
    """
    model = as_model(env)
    q_star = q_value_iteration(model, gamma)
    fitted = fit_q_star(model, q_star, config, seeds)
    scorer = Scorer(env) if scorer is None else scorer
    found = scorer.many(fitted.argmax(axis=-1))
    water = model.water_states()
    best = q_star[water] >= q_star[water].max(axis=1, keepdims=True) - 1e-9
    agreement = [float(best[np.arange(len(water)), q[water].argmax(axis=1)].mean()) for q in fitted]
    return Representability([bool(s.near_optimal) for s in found], [np.asarray(s.score).tolist() for s in found],
                            [np.asarray(s.success).tolist() for s in found], agreement)
