"""The hyperparameters of :class:`portdock.learn.dqn.DQN`: :class:`DQNConfig` (no torch needed).

One dataclass with a docstring per field, checked when it is made, so that a bad
``--config`` file or ``dataclasses.replace(config, ...)`` fails at once with one line
that names the field. Which bootstrapped target the learner uses is one field,
:attr:`DQNConfig.target` (``"double"``, ``"dqn"`` or ``"none"``; see
:data:`portdock.learn.targets.TARGETS`).

Introduced in chapter 3, *DQN*.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass

import numpy as np

from ..validate import check_fields
from .schedules import EPSILONS, epsilon_checks, epsilon_schedule
from .targets import TARGETS

__all__ = ["DQNConfig", "POTENTIALS", "FEATURES", "NETWORKS", "OPTIMIZERS", "HELP", "HELP_LABELS", "help_of"]

#: The shaping potentials :class:`DQNConfig` knows (its ``potential`` field).
POTENTIALS = ("distance", "chart", "chart_q")

#: The state features (the ε schedules, :data:`EPSILONS`, are shared with tabular Q-learning).
FEATURES = ("fourier", "local", "coords", "onehot")

#: The Q-networks: "mlp", the stacked MLP over the state features; "table", one learned value
#: per state and action (:class:`portdock.learn.networks.StackedQNetwork` with ``table=True``).
NETWORKS = ("mlp", "table")

#: The optimizers (:data:`portdock.learn.optimizer.OPTIMIZERS`).
OPTIMIZERS = ("adam", "sgd")

#: Integer fields and the least value each may take.
_INTEGERS = {"batch_size": 1, "buffer_size": 1, "total_steps": 1, "n_envs": 1, "eval_every": 1,
             "target_update_period": 1, "updates_per_iteration": 1, "max_episode_steps": 1, "learning_starts": 0,
             "train_episode_steps": 1, "n_step": 1}
#: Fields that must be finite numbers.
_NUMBERS = ("gamma", "learning_rate", "epsilon_start", "epsilon_end", "epsilon_fraction", "start_share", "alpha",
            "beta", "priority_eps", "shaping", "huber_delta", "max_grad_norm", "beta_end", "target_tau")


#: The conditions a learner can be trained under, by the help it gets: name -> changes to :func:`portdock.learn.improved.base_config`.
#: "none" is the default (the reward alone); "distance" shapes by the water distance to the berth
#: (help from the map's geometry); "chart" shapes by the windless chart's optimal state values and
#: "chart_q" adds its optimal action values to the network's output (help from a solved model).
HELP = {"none": {"shaping": 0.0},
        "distance": {"shaping": 1.0, "potential": "distance"},
        "chart": {"shaping": 1.0, "potential": "chart"},
        "chart_q": {"shaping": 1.0, "potential": "chart_q"}}

#: What each condition of :data:`HELP` is, in words, for ``--help``, stderr and the JSON records.
HELP_LABELS = {"none": "no help: the environment's reward alone",
               "distance": "help from the map's geometry: shaping by the water distance to the berth",
               "chart": "help from a solved model: shaping by the windless chart's optimal values",
               "chart_q": "help from a solved model: residual learning on the windless plan's action values"}


def help_of(config) -> str:
    """The :data:`HELP` condition ``config`` trains under ("none" when it has no shaping)."""
    return config.potential if config.shaping else "none"


@dataclass(frozen=True)
class DQNConfig:
    """Hyperparameters of :class:`DQN`.

    The fields in the first group default to the paper's Table II; the others are this
    package's choices (Table II's "iterations in model update, 10^4" is read as the PBT
    interval, see :mod:`portdock.learn.pbt`). The defaults are Double DQN with prioritized
    replay, the paper's learner; ``target="dqn", prioritized=False`` is plain DQN.
    Chapters vary them with ``dataclasses.replace(config, learning_rate=3e-4)`` or
    :func:`book_config`.
    """

    # -- the paper's Table II --------------------------------------------------------
    batch_size: int = 32
    """minibatch size per gradient step (Table II: 32)"""
    buffer_size: int = 10_000
    """replay memory size per learner (Table II: 10 000)"""
    gamma: float = 0.9
    """discount factor (Table II: 0.9; the book uses 0.99, see chapter 3)"""
    learning_rate: float = 1e-4
    """Adam learning rate (Table II: initial learning rate 1e-4)"""
    epsilon_start: float = 1.0
    """initial exploration rate (Table II: 1), where every schedule starts"""
    alpha: float = 0.5
    """priority exponent α of eq. (5) (Table II: 0.5)"""
    beta: float = 0.5
    """importance-weight exponent β (Table II: 0.5)"""
    # -- the algorithm ---------------------------------------------------------------
    target: str = "double"
    """the bootstrapped target (:data:`portdock.learn.targets.TARGETS`): "double", the Double
    DQN target of eq. (4); "dqn", the max over the target network of eq. (3); "none", no
    target network, the online net bootstraps from itself (eq. (2))"""
    prioritized: bool = True
    """prioritized replay (eqs. (5)-(6)); False samples uniformly"""
    target_update_period: int = 500
    """gradient updates between hard copies into the target network (Algorithm 1, line 15)"""
    target_tau: float | None = None
    """soft target updates instead of copies: after every update the target network moves the
    share ``target_tau`` of the way to the online one, ``θ' ← τ θ + (1 - τ) θ'`` (Lillicrap et
    al. 2016); None: hard copies every ``target_update_period`` updates (Algorithm 1, line 15)"""
    n_step: int = 1
    """multi-step returns: regress on ``r_t + ... + γ^(n-1) r_{t+n-1} + γ^n v(s_{t+n})`` over the
    next ``n`` moves of the same episode (cut where it terminated, bootstrapped where the time
    limit cut it; :meth:`portdock.learn.replay.ReplayBuffer.n_step`); 1: the paper's one-step target"""
    beta_end: float | None = None
    """anneal β linearly to this value over ``total_steps`` (None: keep β fixed)"""
    priority_eps: float = 1e-3
    """ε of eq. (6), ``p = |δ| + ε``, so no transition has zero priority"""
    # -- exploration -------------------------------------------------------------------
    epsilon: str = "linear"
    """ε schedule over env steps: "linear", "exponential" or "paper" (eq. (7))"""
    epsilon_end: float = 0.05
    """final exploration rate of the linear and paper schedules; the exponential schedule
    passes it at the end of ``epsilon_fraction`` and keeps decaying towards 0 (chapter 6)"""
    epsilon_fraction: float = 0.3
    """fraction of ``total_steps`` over which ε falls"""
    shaping: float = 0.0
    """potential-based shaping scale: Φ = shaping * potential (0 = no shaping)"""
    potential: str = "distance"
    """the shaping potential: "distance" (:func:`distance_potential`), "chart"
    (:func:`chart_potential`, the windless optimum on the known chart) or "chart_q"
    (:func:`chart_action_values`, the windless optimal *action* values, added to the
    network's output as look-ahead advice)"""
    exploring_starts: bool = False
    """start training episodes at uniformly random water cells instead of the map's starts"""
    start_share: float = 0.0
    """with exploring starts, the share of training episodes that start at the map's own
    starts instead (where the policy is scored); 0 = all at random water cells. Where
    episodes start changes no optimal policy."""
    # -- scale -------------------------------------------------------------------------
    total_steps: int = 200_000
    """environment steps per learner"""
    n_envs: int = 16
    """parallel episodes per learner"""
    learning_starts: int = 1_000
    """env steps per learner before the first gradient step"""
    updates_per_iteration: int = 1
    """gradient steps after each step of the ``n_envs`` episodes"""
    network: str = "mlp"
    """the Q-network (:data:`NETWORKS`): "mlp", the MLP over ``features`` with ``hidden``
    layers; "table", one learned value per state and action (no features, ``hidden=()``)"""
    optimizer: str = "adam"
    """the optimizer (:data:`OPTIMIZERS`): "adam", or "sgd", plain gradient descent, which on
    the table network with ``learning_rate = α * batch_size`` moves a value drawn once in
    a minibatch the share α of the way to its target, as eq. (1) (``k α`` if drawn ``k``
    times; :class:`portdock.learn.optimizer.StackedSGD`)"""
    hidden: tuple[int, ...] = (256, 256)
    """hidden layer widths of the MLP"""
    features: str = "fourier"
    """state features: "fourier", "local", "coords" or "onehot" (see networks.state_features)"""
    huber_delta: float = 1.0
    """Huber loss threshold"""
    max_grad_norm: float = 10.0
    """gradient clipping per learner (global L2 norm)"""
    max_episode_steps: int = 400
    """time limit under which policies are scored (the environment's)"""
    train_episode_steps: int | None = None
    """time limit of a training episode (None: ``max_episode_steps``); shorter episodes
    restart more often, which with exploring starts spreads the data over the port.
    Truncated transitions are bootstrapped, so this changes no optimal policy."""
    eval_every: int = 5_000
    """env steps per learner between exact evaluations of the greedy policy"""

    def __post_init__(self):
        if isinstance(self.hidden, list):  # accept a list (JSON, a --config file), store a tuple
            object.__setattr__(self, "hidden", tuple(self.hidden))
        for name, allowed in (("target", tuple(TARGETS)), ("potential", POTENTIALS), ("features", FEATURES),
                              ("network", NETWORKS), ("optimizer", OPTIMIZERS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {', '.join(map(repr, allowed))}, got {getattr(self, name)!r}")
        if self.epsilon not in EPSILONS:
            raise ValueError(epsilon_checks(self.epsilon, 1.0, 0.0, 1.0)[0][1])
        check_fields(self, _INTEGERS, _NUMBERS, optional=("train_episode_steps", "beta_end", "target_tau"),
                     booleans=("prioritized", "exploring_starts"))
        if not (isinstance(self.hidden, tuple) and all(
                isinstance(h, (int, np.integer)) and not isinstance(h, bool) and h >= 1 for h in self.hidden)):
            raise ValueError(f"hidden must be a tuple of positive layer widths such as (64, 64), got {self.hidden!r}")
        if self.network == "table" and self.hidden:
            raise ValueError(f"the table network has no hidden layers: give hidden=() with network='table' (or network='mlp'), "
                             f"got hidden={self.hidden!r}")
        for holds, message in self._range_checks():
            if not holds:
                raise ValueError(message)

    def _range_checks(self) -> list:
        """``(holds, what it should be)`` for every field whose range is limited."""
        return [
            (0.0 <= self.gamma <= 1.0, f"gamma must be in [0, 1], got {self.gamma}"),
            (self.learning_rate > 0, f"learning_rate must be positive, got {self.learning_rate}"),
            *epsilon_checks(self.epsilon, self.epsilon_start, self.epsilon_end, self.epsilon_fraction)[1:4],
            (0.0 <= self.start_share < 1.0, f"start_share must be in [0, 1), got {self.start_share}"),
            (self.alpha >= 0 and self.beta >= 0, f"alpha and beta must be >= 0, got {self.alpha}, {self.beta}"),
            (self.beta_end is None or self.beta_end >= 0, f"beta_end must be >= 0 or None, got {self.beta_end}"),
            (self.target_tau is None or 0 < self.target_tau <= 1,
             f"target_tau must be in (0, 1] (or None: hard copies), got {self.target_tau}"),
            (self.priority_eps >= 0, f"priority_eps must be >= 0, got {self.priority_eps}"),
            (self.huber_delta > 0, f"huber_delta must be positive, got {self.huber_delta}"),
            (self.max_grad_norm > 0, f"max_grad_norm must be positive, got {self.max_grad_norm}"),
            epsilon_checks(self.epsilon, self.epsilon_start, self.epsilon_end, self.epsilon_fraction)[4],
        ]

    def epsilon_schedule(self):
        """The ε schedule (a callable of the env step) this config describes (:func:`portdock.learn.schedules.epsilon_schedule`)."""
        return epsilon_schedule(self.epsilon, self.epsilon_start, self.epsilon_end, self.epsilon_fraction,
                                self.total_steps)

    def to_json(self) -> str:
        """The config as JSON (checkpoints store it)."""
        return json.dumps(dataclasses.asdict(self))

    @classmethod
    def from_json(cls, text: str) -> "DQNConfig":
        """Rebuild a config from :meth:`to_json`.

        Also reads the JSON of checkpoints and results files written before the target
        was one field (its booleans ``double`` and ``target_network``).
        """
        data = json.loads(text)
        data["hidden"] = tuple(data["hidden"])
        if "double" in data or "target_network" in data:  # the stored form before `target`
            double, network = data.pop("double", True), data.pop("target_network", True)
            data["target"] = ("double" if double else "dqn") if network else "none"
        return cls(**data)
