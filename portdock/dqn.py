"""DQN, Double DQN and prioritized replay, for several seeds at once.

One :class:`DQN` object trains ``M`` independent learners (one per seed, or one per
Population Based Training member) side by side: their environments are one
:class:`portdock.BatchedPortEnv`, their networks one :class:`StackedQNetwork` (with one
:class:`StackedAdam`), their replay memories one
:class:`portdock.stacked_replay.StackedPrioritizedReplayBuffer`, so a step of every
learner is one batched call of each, not a loop over learners. Each learner still has its
own weights, memory and random streams, and its history does not depend on which other
learners are stacked with it. Acting and learning compute in numpy on the networks' own
memory (:class:`portdock.networks.NumpyQNetwork`: the forward pass and the backward pass
written out, checked against torch's autograd by the tests). The algorithm is the
paper's Algorithm 1:

- act ε-greedily in ``n_envs`` episodes per learner and store every transition with the
  maximal priority (line 5);
- every iteration, sample a minibatch ``j ~ P(j) = p_j^α / Σ p^α`` (line 8), weight it by
  ``w_j = (N P(j))^-β / max w`` (line 9), compute the TD error with the Double DQN target
  (line 10, eq. 4), update the priorities with ``|δ|`` (line 11) and take a gradient step
  on the weighted Huber loss (lines 12-14);
- copy the weights into the target network every ``target_update_period`` updates
  (line 15).

``double=False`` gives the DQN target of eq. (3), ``prioritized=False`` uniform replay,
``target_network=False`` bootstraps from the online network itself (eq. 2).

Two exploration aids keep the optimal policy unchanged and are off by default:
*potential-based shaping* (Ng, Harada & Russell, 1999) adds
``F = γ Φ(s') - Φ(s)`` to the training reward, with ``Φ = shaping *``
:func:`distance_potential` (the value of sailing straight to the berth), and *exploring starts* begin episodes at random water cells. Scores are always
taken on the environment's own reward from the map's own starts
(:class:`portdock.evaluation.Scorer`).

Introduced in chapter 3, *DQN*; Double DQN in chapter 4, prioritized replay in chapter 5.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import json
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np
import torch
from tqdm.auto import tqdm

from . import checkpoint as ckpt
from .evaluation import Scorer, first_near_optimal  # first_near_optimal: re-exported
from .networks import NumpyQNetwork, StackedAdam, StackedQNetwork, flush_denormals, state_features
from .stacked_replay import StackedPrioritizedReplayBuffer, StackedReplayBuffer
from .schedules import ExponentialSchedule, LinearSchedule, PaperEpsilon
from .vector import BatchedPortEnv

__all__ = ["DQNConfig", "DQN", "train_dqn", "book_config", "large_port_config", "LARGE_PORT",
           "first_near_optimal", "distance_potential", "chart_potential", "chart_action_values", "POTENTIALS"]


#: The entries of a :meth:`DQN.save` checkpoint (:meth:`DQN.load` names a missing one).
CHECKPOINT_KEYS = ("config", "seeds", "counters", "seconds", "online", "target", "optimizer", "replay", "rngs",
                   "envs", "states", "loss", "loss_count", "histories")

#: The shaping potentials :class:`DQNConfig` knows (its ``potential`` field).
POTENTIALS = ("distance", "chart", "chart_q")


@dataclass(frozen=True)
class DQNConfig:
    """Hyperparameters of :class:`DQN`.

    The fields in the first group default to the paper's Table II; the others are this
    package's choices (Table II's "iterations in model update, 10^4" is read as the PBT
    interval, see :mod:`portdock.pbt`). The defaults are Double DQN with prioritized
    replay, the paper's learner; ``double=False, prioritized=False`` is plain DQN.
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
    double: bool = True
    """Double DQN target, eq. (4); False gives the DQN target of eq. (3)"""
    prioritized: bool = True
    """prioritized replay (eqs. 5-6); False samples uniformly"""
    target_network: bool = True
    """bootstrap from a periodically copied target network; False uses the online net (eq. 2)"""
    target_update_period: int = 500
    """gradient updates between hard copies into the target network (Algorithm 1, line 15)"""
    beta_end: float | None = None
    """anneal β linearly to this value over ``total_steps`` (None: keep β fixed)"""
    priority_eps: float = 1e-3
    """ε of eq. (6), ``p = |δ| + ε``, so no transition has zero priority"""
    # -- exploration -------------------------------------------------------------------
    epsilon: str = "linear"
    """ε schedule over env steps: "linear", "exponential" or "paper" (eq. 7)"""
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
        if self.potential not in POTENTIALS:
            raise ValueError(f"potential must be one of {', '.join(map(repr, POTENTIALS))}, got {self.potential!r}")
        if self.epsilon not in ("linear", "exponential", "paper"):
            raise ValueError(f"epsilon must be 'linear', 'exponential' or 'paper', got {self.epsilon!r}")
        if self.features not in ("fourier", "local", "coords", "onehot"):
            raise ValueError(f"features must be 'fourier', 'local', 'coords' or 'onehot', got {self.features!r}")
        for name in ("double", "prioritized", "target_network", "exploring_starts"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        for name in ("batch_size", "buffer_size", "total_steps", "n_envs", "eval_every", "target_update_period",
                     "updates_per_iteration", "max_episode_steps", "learning_starts", "train_episode_steps"):
            value, least = getattr(self, name), 0 if name == "learning_starts" else 1
            if value is None and name == "train_episode_steps":
                continue
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
                raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
        if not (isinstance(self.hidden, tuple) and all(
                isinstance(h, (int, np.integer)) and not isinstance(h, bool) and h >= 1 for h in self.hidden)):
            raise ValueError(f"hidden must be a tuple of positive layer widths such as (64, 64), got {self.hidden!r}")
        numbers = {k: getattr(self, k) for k in ("gamma", "learning_rate", "epsilon_start", "epsilon_end",
                                                 "epsilon_fraction", "start_share", "alpha", "beta", "priority_eps", "shaping",
                                                 "huber_delta", "max_grad_norm")}
        if self.beta_end is not None:
            numbers["beta_end"] = self.beta_end
        for name, value in numbers.items():
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                    or not np.isfinite(value):
                raise ValueError(f"{name} must be a finite number, got {value!r}")
        checks = [  # (holds, what it should be)
            (0.0 <= self.gamma <= 1.0, f"gamma must be in [0, 1], got {self.gamma}"),
            (self.learning_rate > 0, f"learning_rate must be positive, got {self.learning_rate}"),
            (0.0 < self.epsilon_start <= 1.0, f"epsilon_start must be in (0, 1], got {self.epsilon_start}"),
            (0.0 <= self.epsilon_end <= self.epsilon_start,
             f"epsilon_end must be in [0, epsilon_start] = [0, {self.epsilon_start}], got {self.epsilon_end}"),
            (0.0 < self.epsilon_fraction <= 1.0, f"epsilon_fraction must be in (0, 1], got {self.epsilon_fraction}"),
            (0.0 <= self.start_share < 1.0, f"start_share must be in [0, 1), got {self.start_share}"),
            (self.alpha >= 0 and self.beta >= 0, f"alpha and beta must be >= 0, got {self.alpha}, {self.beta}"),
            (self.beta_end is None or self.beta_end >= 0, f"beta_end must be >= 0 or None, got {self.beta_end}"),
            (self.priority_eps >= 0, f"priority_eps must be >= 0, got {self.priority_eps}"),
            (self.huber_delta > 0, f"huber_delta must be positive, got {self.huber_delta}"),
            (self.max_grad_norm > 0, f"max_grad_norm must be positive, got {self.max_grad_norm}"),
        ]
        for holds, message in checks:
            if not holds:
                raise ValueError(message)
        if self.epsilon in ("paper", "exponential") and not 0 < self.epsilon_end < self.epsilon_start:
            raise ValueError(f"the {self.epsilon} schedule never reaches 0 and must fall: give "
                             f"0 < epsilon_end < epsilon_start, got {self.epsilon_end} and {self.epsilon_start}")

    def epsilon_schedule(self):
        """The ε schedule (a callable of the env step) this config describes."""
        duration = max(1, int(self.epsilon_fraction * self.total_steps))
        if self.epsilon == "linear":
            return LinearSchedule(self.epsilon_start, self.epsilon_end, duration)
        if self.epsilon == "exponential":
            decay = (self.epsilon_end / self.epsilon_start) ** (1.0 / duration) if self.epsilon_end > 0 else 0.0
            return ExponentialSchedule(self.epsilon_start, 0.0, decay)
        return PaperEpsilon.fitted(duration, eps_min=self.epsilon_end, eps_start=self.epsilon_start)

    def to_json(self) -> str:
        """The config as JSON (checkpoints store it)."""
        return json.dumps(dataclasses.asdict(self))

    @classmethod
    def from_json(cls, text: str) -> "DQNConfig":
        """Rebuild a config from :meth:`to_json`."""
        data = json.loads(text)
        data["hidden"] = tuple(data["hidden"])
        return cls(**data)


def distance_potential(model, gamma: float) -> np.ndarray:
    """``(S,)`` the value of sailing straight to the berth along the shortest water path.

    With ``d`` the water distance of a state, ``Φ(s) = Σ_{t<d-1} γ^t r_step +
    γ^(d-1) (r_step + r_goal)``: what the vessel would earn with no wind and no expansion.
    As a shaping potential it is policy-invariant like any other, and it makes the shaped
    values ``Q* - Φ`` small and smooth, which a network fits more easily than ``Q*``.
    Cells cut off from the berth get the value of the farthest reachable cell.
    """
    rw = model.rewards
    dist = model.port_map.water_distance().ravel()
    far = dist[np.isfinite(dist)].max()
    d = np.where(np.isfinite(dist), dist, far)
    if gamma < 1:
        steps = rw.step * (1 - gamma ** np.maximum(d - 1, 0)) / (1 - gamma)
    else:
        steps = rw.step * np.maximum(d - 1, 0)
    phi = steps + gamma ** np.maximum(d - 1, 0) * (rw.step + rw.goal)
    return np.where(d == 0, 0.0, phi)


def chart_potential(model, gamma: float) -> np.ndarray:
    """``(S,)`` the optimal values on the known chart *without wind*.

    The vessel knows its chart: land, berth and expansion penalties. What it does not
    know is the wind. Value iteration on the windless port gives a potential whose shaped
    values ``Q* - Φ`` are just the wind's correction. Policy-invariant like any
    potential; the learner still has to find out what the wind does.
    """
    from . import planning
    from .env import PortDockingEnv

    calm = PortDockingEnv(model.port_map, wind="none", expansion_depth=model.depth, rewards=model.rewards)
    values, _ = planning.value_iteration(calm, gamma)
    return values


def chart_action_values(model, gamma: float) -> np.ndarray:
    """``(S, 4)`` the optimal *action* values on the known chart *without wind*.

    The action-value version of :func:`chart_potential`, used as *look-ahead advice*
    (Wiewiora, Cottrell & Elkan, 2003): the learner's action values are
    ``Q(s, a) = Q_net(s, a) + Φ(s, a)`` and the network learns only the wind's correction
    ``Q* - Φ``. It is a change of variables, not of the reward: the targets are the same
    Bellman targets of the environment's own reward, written for ``Q_net``, so the optimal
    policy is unchanged. Unlike a state potential it also ranks the actions from the
    start, so the untrained learner sails the windless optimum instead of a random walk.
    """
    from . import planning
    from .env import PortDockingEnv

    calm = PortDockingEnv(model.port_map, wind="none", expansion_depth=model.depth, rewards=model.rewards)
    return planning.q_value_iteration(calm, gamma)


def book_config(**changes) -> DQNConfig:
    """The settings the book's chapters use, with ``changes`` applied.

    Deviations from Table II, each shown in a chapter: ``gamma=0.99`` (with 0.9 the
    optimal discounted policy never docks, chapter 3), ``learning_rate=1e-3`` (1e-4 is
    ten times slower to converge at this scale), exploring starts with 100-step training
    episodes and shaping by the chart potential (plain ε-greedy from the map's starts does
    not find the berth, chapter 3), a small MLP (64, 64) and 16 episodes per learner.
    """
    base = DQNConfig(gamma=0.99, learning_rate=1e-3, n_envs=16, batch_size=64, updates_per_iteration=2,
                     hidden=(64, 64), target_update_period=250, exploring_starts=True, shaping=1.0,
                     potential="chart", train_episode_steps=100, epsilon_fraction=0.3,
                     total_steps=40_000, eval_every=1_000)
    return dataclasses.replace(base, **changes)


#: What :func:`large_port_config` changes in :func:`book_config` (read-only).
LARGE_PORT = MappingProxyType({"hidden": (128, 128), "batch_size": 256, "buffer_size": 100_000,
                               "updates_per_iteration": 4, "epsilon_fraction": 0.05, "total_steps": 300_000,
                               "eval_every": 2_500})


def large_port_config(**changes) -> DQNConfig:
    """The book's settings for a port the size of the bundled marina, with ``changes`` applied.

    :func:`book_config` is sized for the 12 x 18 training harbour. On the 50 x 70 marina
    (2 539 water cells), in our runs, Double DQN + PER with the book's settings did not
    become near-optimal within 100 000 steps, and with a (128, 128) network and
    minibatches of 256 but 2 updates per step of the 16 episodes, two of three seeds did
    not within 300 000. :data:`LARGE_PORT` is a change found to work
    (``benchmarks/convergence.py``, row ``ddqn_per_large``; figures in the README): a
    (128, 128) network, minibatches of 256, a replay memory of 100 000 and 4 updates per
    step of the episodes, for a budget of 300 000 env steps, with ε falling from 1 to
    0.05 over the first 5 % of it (15 000 steps) instead of 30 %. Exploring starts
    already spread the data over the port; a likely reason is that the sooner ε is
    small, the sooner the data are the greedy policy's own voyages. ε changes no optimal
    policy. In a sweep of five seeds per setting (run before the Adam step moved to
    torch's fused kernel, which rounds differently), 5 % brought 5 of 5 seeds to
    near-optimal (median 150 000 steps) and 30 % 4 of 5 (median 257 504); 2 %, 10 %,
    (96, 96) units and 3 updates per step did worse. With this package as it is, 10 of
    10 seeds get there, in a median of 155 008 env steps (the README gives the benchmark).
    """
    return book_config(**{**LARGE_PORT, **changes})


class DQN:
    """``M`` DQN / Double DQN learners trained side by side, one per seed.

    Args:
        env: a :class:`portdock.PortDockingEnv` (wrapped or not); its map, wind, expansion
            and reward define the task.
        config: a :class:`DQNConfig`.
        seeds: one learner per seed; the same seeds give the identical histories.
        learning_rates: optional learning rate per learner (PBT); default the config's.
    """

    def __init__(self, env, config: DQNConfig, seeds=(0,), learning_rates=None):
        self.env = env.unwrapped
        self.config = cfg = config
        self.seeds = [int(s) for s in seeds]
        if not self.seeds:
            raise ValueError("give at least one seed")
        M, n = len(self.seeds), cfg.n_envs
        self.members = M
        model = self.env.model
        self.scorer = Scorer(self.env, horizon=cfg.max_episode_steps)
        starts = model.water_states() if cfg.exploring_starts else None
        if cfg.exploring_starts and cfg.start_share > 0:
            # the map's starts repeated so that a uniform draw from the list picks one of them
            # with probability start_share
            own = model.start_states()
            copies = int(round(cfg.start_share / (1 - cfg.start_share) * len(starts) / len(own)))
            starts = np.concatenate([starts, np.repeat(own, max(1, copies))])
        self.envs = BatchedPortEnv(model, M * n, cfg.train_episode_steps or cfg.max_episode_steps,
                                   start_states=starts)
        env_seeds = [int(np.random.SeedSequence([s, 0, i]).generate_state(1)[0]) for s in self.seeds for i in range(n)]
        self.states = self.envs.reset(seed=env_seeds).reshape(M, n)
        self.rngs = [np.random.default_rng([s, 1]) for s in self.seeds]
        # every learner's replay memory in one (row m is learner m's), each with its own generator
        replay_rngs = [np.random.default_rng([s, 2]) for s in self.seeds]
        if cfg.prioritized:
            self.replay = StackedPrioritizedReplayBuffer(replay_rngs, cfg.buffer_size, alpha=cfg.alpha,
                                                         eps=cfg.priority_eps)
        else:
            self.replay = StackedReplayBuffer(replay_rngs, cfg.buffer_size)
        features = state_features(model, cfg.features)
        self.online = StackedQNetwork(features, self.seeds, cfg.hidden)
        self.target = copy.deepcopy(self.online)
        # the target net is frozen between copies (line 15): on small state spaces its values at
        # every state are one table per copy, cheaper than evaluating it on every minibatch
        self.tabulate_target = model.n_states <= cfg.target_update_period * cfg.batch_size
        self._target_table, self._target_version = None, None
        lr = cfg.learning_rate
        if learning_rates is not None:
            lr = torch.as_tensor(learning_rates, dtype=torch.float32).reshape(-1)
            if lr.numel() != M or not bool(torch.all(torch.isfinite(lr) & (lr > 0))):
                raise ValueError(f"learning_rates must be {M} positive numbers, one per seed, got "
                                 f"{lr.tolist()}")
        self.optimizer = StackedAdam(self.online.parameters(), lr)
        # the training loop's arithmetic in numpy, on the same memory as the torch modules
        # (made after the optimizer, whose flat tensor now holds the online weights)
        self.net, self.target_net = NumpyQNetwork(self.online), NumpyQNetwork(self.target)
        self._target_params = list(self.target.parameters())  # copies write into these in place
        self._grads = self.optimizer.numpy_grads()
        self._rows = np.arange(M)[:, None]  # (M, 1): learner m's row in every (M, B) array
        # shaping: a state potential Φ(s) shapes the training reward; action values Φ(s, a)
        # ("chart_q") are added to the network's output instead (see chart_action_values)
        self.potential = np.zeros(model.n_states)
        self.advice = None
        if cfg.shaping and cfg.potential == "chart_q":
            self.advice = (cfg.shaping * chart_action_values(model, cfg.gamma)).astype(np.float32)
        elif cfg.shaping:
            potential = chart_potential if cfg.potential == "chart" else distance_potential
            self.potential = cfg.shaping * potential(model, cfg.gamma)
        self.epsilon = cfg.epsilon_schedule()
        self.step = 0  # env steps per learner
        self.updates = 0
        self.seconds = 0.0
        self._loss_sum = np.zeros(M)
        self._loss_count = 0
        self.histories = [self._new_history() for _ in self.seeds]

    @property
    def buffers(self) -> list:
        """Each learner's replay memory as a single :mod:`portdock.replay` buffer (copies).

        Training keeps them in one :attr:`replay`; these are snapshots to inspect or sample
        from, with copies of the generators, so using them leaves training untouched.
        """
        return [self.replay.member(m) for m in range(self.members)]

    @staticmethod
    def _new_history() -> dict:
        keys = ["charts/episodic_return", "charts/episode_step", "eval/step", "eval/updates",
                "eval/seconds", "eval/score", "eval/success", "eval/near_optimal",
                "eval/q_start", "charts/epsilon", "charts/learning_rate", "losses/td_loss", "charts/SPS"]
        return {k: [] for k in keys}

    # -- acting ----------------------------------------------------------------------
    def act(self, states: np.ndarray, epsilon: float) -> np.ndarray:
        """ε-greedy actions ``(M, n)`` for states ``(M, n)``, one batched network call."""
        q = self.net.q_values(states)
        actions = (q if self.advice is None else q + self.advice[states]).argmax(axis=-1)
        # one draw per learner from its own generator: u[0] < ε explores, with action floor(4 u[1])
        u = np.stack([rng.random((2, states.shape[1])) for rng in self.rngs], axis=1)  # (2, M, n)
        return np.where(u[0] < epsilon, (4 * u[1]).astype(np.int64), actions)

    def collect(self) -> None:
        """Step every learner's ``n_envs`` episodes once and store the transitions."""
        cfg = self.config
        M, n = self.states.shape
        actions = self.act(self.states, self.epsilon(self.step))
        next_states, rewards, terminated, truncated, info = self.envs.step(actions.ravel())
        final = info["final_state"].reshape(M, n)
        terminated = terminated.reshape(M, n)
        rewards = rewards.reshape(M, n)
        # potential-based shaping, F = γ Φ(s') - Φ(s) with Φ = 0 after termination
        train_r = rewards + cfg.gamma * self.potential[final] * ~terminated - self.potential[self.states]
        self.replay.add(self.states, actions, train_r, final, terminated)  # line 5, every learner at once
        self.step += n
        ended = (info["episode_length"] > 0).reshape(M, n)
        for m in np.flatnonzero(ended.any(axis=1)):
            h = self.histories[m]
            h["charts/episodic_return"].extend(info["episode_return"].reshape(M, n)[m, ended[m]].tolist())
            h["charts/episode_step"].extend([self.step] * int(ended[m].sum()))
        self.states = next_states.reshape(M, n)

    # -- learning --------------------------------------------------------------------
    def beta(self) -> float:
        """The importance-weight exponent at the current step."""
        cfg = self.config
        if cfg.beta_end is None:
            return cfg.beta
        frac = min(1.0, self.step / cfg.total_steps)
        return cfg.beta + frac * (cfg.beta_end - cfg.beta)

    def target_values(self) -> np.ndarray:
        """``(M, S, A)`` the target network's Q-values at every state, for every learner.

        The target network changes only when weights are copied into it (Algorithm 1,
        line 15, or a PBT exploit), so its values form a fixed table between copies:
        computed again, in one batched call over all states, only after its weights
        changed (any in-place write by torch bumps their version counters), and looked up
        per minibatch in :meth:`td_targets`.
        """
        version = tuple(p._version for p in self._target_params)
        if version != self._target_version:
            self._target_table = self.target.all_q_values().numpy()
            self._target_version = version
        return self._target_table

    def td_targets(self, rewards, next_states, terminated, q_next_online=None) -> np.ndarray:
        """Bootstrapped targets ``(M, B)``: DQN (eq. 3) or Double DQN (eq. 4).

        ``rewards``, ``next_states`` and ``terminated`` are ``(M, B)`` arrays;
        ``q_next_online`` the online net's Q-values at ``next_states`` if already computed
        (:meth:`update` gets them in the same forward pass as the sampled states).
        """
        cfg = self.config
        if q_next_online is None and (cfg.double or not cfg.target_network):
            q_next_online = self.net.q_values(next_states)
        if not cfg.target_network:
            q_next = q_next_online  # eq. (2): bootstrap from the online net itself
        elif self.tabulate_target:
            q_next = self.target_values()[self._rows, next_states]  # (M, B, A)
        else:
            q_next = self.target_net.q_values(next_states)
        if self.advice is not None:  # the learner's action values are the net's plus the advice
            a_next = self.advice[next_states]
            q_next = q_next + a_next
            q_next_online = None if q_next_online is None else q_next_online + a_next
        if cfg.double:
            # Double DQN (eq. 4 as the paper's text and Algorithm 1, line 10 read it, see
            # chapter 4): choose a* with the online net, evaluate it with the target net
            a_star = q_next_online.argmax(axis=-1)
            v_next = q_next[self._rows, np.arange(a_star.shape[1]), a_star]
        else:
            v_next = q_next.max(axis=-1)  # eq. (3): max over the target net
        return rewards + np.where(terminated, 0.0, cfg.gamma).astype(np.float32) * v_next  # r + γ (1 - done) v'

    @flush_denormals()  # decaying Adam moments go denormal, and slow
    def update(self) -> None:
        """One gradient step for every learner (Algorithm 1, lines 7-15).

        The loss of learner ``m`` is its minibatch mean of ``w_j huber(δ_j)``, with
        ``δ_j = Q(s_j, a_j) - y_j``: its gradient by ``Q(s_j, a_j)`` is
        ``w_j clip(δ_j, ±huber_delta) / B``, and :meth:`NumpyQNetwork.backward` carries it
        to the weights (what ``loss.backward()`` would compute; a test checks they agree).
        """
        cfg = self.config
        B, delta = cfg.batch_size, cfg.huber_delta
        s = self.replay.sample(B, self.beta())  # lines 8-9: (M, B) arrays, row m from learner m's memory
        # one forward pass of the online net through the sampled states, and through their
        # successors too where the target needs the online net there (eq. 4, or eq. 2)
        online_next = cfg.double or not cfg.target_network
        outputs = self.net.forward(np.concatenate([s.obs, s.next_obs], axis=1) if online_next else s.obs)
        q_all = outputs[-1]
        batch = np.arange(B)
        q = q_all[self._rows, batch, s.actions]  # Q(s_j, a_j), (M, B)
        if self.advice is not None:
            q = q + self.advice[s.obs, s.actions]
        y = self.td_targets(s.rewards, s.next_obs, s.terminated, q_all[:, B:] if online_next else None)  # line 10
        td = q - y
        grad_q = np.zeros((self.members, B, q_all.shape[-1]), dtype=np.float32)
        grad_q[self._rows, batch, s.actions] = s.weights * np.clip(td, -delta, delta) / B  # importance-weighted
        self.net.backward(outputs, grad_q, self._grads)  # lines 12-13
        self.optimizer.clip_grad_norm_(cfg.max_grad_norm)  # per learner
        self.optimizer.step()  # line 14
        abs_td = np.abs(td)
        self.replay.update_priorities(s.indices, abs_td)  # line 11: |delta|
        huber = np.where(abs_td <= delta, 0.5 * td * td, delta * (abs_td - 0.5 * delta))
        self._loss_sum += (s.weights * huber).mean(axis=1)
        self._loss_count += 1
        self.updates += 1
        if cfg.target_network and self.updates % cfg.target_update_period == 0:
            self.target.load_state_dict(self.online.state_dict())  # line 15

    # -- evaluation ------------------------------------------------------------------
    def greedy_policies(self) -> np.ndarray:
        """``(M, S)`` greedy action of every learner in every state."""
        return self.action_values().argmax(axis=-1)

    def action_values(self) -> np.ndarray:
        """``(M, S, A)`` every learner's action values at every state (the advice included)."""
        q = self.online.all_q_values().numpy()
        return q if self.advice is None else q + self.advice

    def score_policies(self, policies) -> list:
        """The exact :class:`portdock.evaluation.Score` of each policy (``(M, S)``, one per learner).

        All in one evaluation (:meth:`Scorer.many`); a stand-in ``scorer`` that is a plain
        function of one policy (benchmarks time it so) is called once per policy.
        """
        many = getattr(self.scorer, "many", None)
        return many(policies) if many is not None else [self.scorer(p) for p in policies]

    def evaluate(self, sps: float) -> None:
        """Score every learner's greedy policy exactly and append to its history."""
        q_all = self.action_values()
        starts = self.env.model.start_states()
        scores = self.score_policies(q_all.argmax(axis=-1))
        for m, (h, s) in enumerate(zip(self.histories, scores)):
            h["eval/step"].append(self.step)
            h["eval/updates"].append(self.updates)
            h["eval/seconds"].append(round(self.seconds, 3))
            h["eval/score"].append(s.score.tolist())
            h["eval/success"].append(s.success.tolist())
            h["eval/near_optimal"].append(s.near_optimal)
            # the net learns Q* - Φ; adding Φ back puts its estimate on the env's own scale
            h["eval/q_start"].append((q_all[m, starts].max(axis=-1) + self.potential[starts]).tolist())
            h["charts/epsilon"].append(float(self.epsilon(self.step)))
            h["charts/learning_rate"].append(float(self.optimizer.lr[m]))
            h["losses/td_loss"].append(float(self._loss_sum[m] / max(self._loss_count, 1)))
            h["charts/SPS"].append(round(sps, 1))
        self._loss_sum[:] = 0.0
        self._loss_count = 0

    # -- the loop --------------------------------------------------------------------
    def run(self, until: int | None = None, progress: bool = True, stop_when_near_optimal: bool = False,
            checkpoint_path=None, checkpoint_every: int | None = None, callback=None, saver=None) -> list[dict]:
        """Train until ``until`` env steps per learner (default ``total_steps``).

        Evaluates every ``eval_every`` steps, and once more when a run ends at or past the
        budget (``total_steps``) between two evaluations, so the last entry of each history
        scores the final weights (a run extended past the budget later keeps that entry);
        with ``stop_when_near_optimal`` stops once
        every learner counts as near-optimal (:func:`first_near_optimal`). With
        ``checkpoint_path`` saves a checkpoint every ``checkpoint_every`` steps and at the
        end (``saver(path)`` writes it where given; default :meth:`save`). ``callback(agent)`` runs after every iteration (Population Based Training
        hooks in here); a true return value stops training. A Ctrl-C stops training after
        the iteration under way, saves the checkpoint (with ``checkpoint_path``) and raises
        :class:`KeyboardInterrupt`, so an interrupt loses no run. Returns the histories, one
        per learner.
        """
        cfg = self.config
        until = cfg.total_steps if until is None else int(until)
        saver = self.save if saver is None else saver
        if checkpoint_every is not None and (isinstance(checkpoint_every, bool) or
                                             not isinstance(checkpoint_every, (int, np.integer)) or checkpoint_every < 1):
            raise ValueError(f"checkpoint_every must be a positive number of env steps (or None: only at the end), "
                             f"got {checkpoint_every!r}")
        bar = tqdm(total=until, initial=self.step, disable=not progress, unit="step", desc="DQN")
        next_eval = (self.step // cfg.eval_every + 1) * cfg.eval_every
        next_ckpt = None
        if checkpoint_path is not None and checkpoint_every:
            next_ckpt = (self.step // checkpoint_every + 1) * checkpoint_every
        t0, s0 = time.perf_counter(), self.step
        with _deferred_interrupt() as interrupted:
            while self.step < until:
                tick = time.perf_counter()
                self.collect()
                if self.step >= cfg.learning_starts:
                    for _ in range(cfg.updates_per_iteration):
                        self.update()
                stop = callback is not None and bool(callback(self))
                self.seconds += time.perf_counter() - tick
                bar.update(cfg.n_envs)
                if interrupted.is_set():  # Ctrl-C: finish the iteration, save, then stop
                    bar.close()
                    if checkpoint_path is not None:
                        saver(checkpoint_path)
                    raise KeyboardInterrupt(f"training interrupted at {self.step} env steps per learner" +
                                            (f"; checkpoint saved to {checkpoint_path}" if checkpoint_path else ""))
                if stop:
                    break
                if self.step >= next_eval:
                    sps = (self.step - s0) * self.members / max(time.perf_counter() - t0, 1e-9)
                    self.evaluate(sps)
                    next_eval += cfg.eval_every
                    best = np.mean([h["eval/score"][-1] for h in self.histories])
                    bar.set_postfix(score=f"{best:.3f}")
                    if stop_when_near_optimal and all(first_near_optimal(h) for h in self.histories):
                        break
                if next_ckpt is not None and self.step >= next_ckpt:
                    saver(checkpoint_path)
                    next_ckpt += checkpoint_every
        if self.step >= cfg.total_steps and self.histories[0]["eval/step"][-1:] != [self.step]:
            # the budget ran out between evaluations: score the final weights too
            self.evaluate((self.step - s0) * self.members / max(time.perf_counter() - t0, 1e-9))
        bar.close()
        if checkpoint_path is not None:
            saver(checkpoint_path)
        return self.histories

    # -- checkpoints -----------------------------------------------------------------
    def save(self, path) -> Path:
        """Write a checkpoint atomically: the previous file survives any failure."""
        return ckpt.save(self.state_dict(), path)

    def state_dict(self) -> dict:
        """Everything :meth:`load` needs to continue training exactly (tensors, numbers, text)."""
        return {
            "kind": "portdock.dqn",
            "config": self.config.to_json(),
            "seeds": torch.tensor(self.seeds),
            "task": ckpt.task_fingerprint(self.env.model),
            "counters": torch.tensor([self.step, self.updates]),
            "seconds": self.seconds,
            "online": self.online.state_dict(),
            "target": self.target.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "replay": self.replay.state_dict(),
            "rngs": json.dumps([r.bit_generator.state for r in self.rngs]),
            "envs": self.envs.state_dict(),
            "states": torch.as_tensor(self.states),
            "loss": torch.as_tensor(self._loss_sum), "loss_count": self._loss_count,
            "histories": json.dumps(self.histories),
        }

    @classmethod
    def load(cls, path, env) -> "DQN":
        """Rebuild a :class:`DQN` from :meth:`save`'s file, for the same task ``env``."""
        state = ckpt.load(path, kind="portdock.dqn", task=ckpt.task_fingerprint(env.unwrapped.model),
                          keys=CHECKPOINT_KEYS)
        return cls.from_state_dict(state, env)

    @classmethod
    def from_state_dict(cls, state: dict, env) -> "DQN":
        """Rebuild a :class:`DQN` from :meth:`state_dict` (checked by the caller to be for ``env``)."""
        config = DQNConfig.from_json(state["config"])
        agent = cls(env, config, state["seeds"].tolist())
        agent.step, agent.updates = (int(v) for v in state["counters"])
        agent.seconds = float(state["seconds"])
        agent.online.load_state_dict(state["online"])
        agent.target.load_state_dict(state["target"])
        agent.optimizer.load_state_dict(state["optimizer"])
        agent.replay.load_state_dict(state["replay"])
        for rng, s in zip(agent.rngs, json.loads(state["rngs"])):
            rng.bit_generator.state = s
        agent.envs.load_state_dict(state["envs"])
        agent.states = state["states"].numpy().copy()
        agent._loss_sum = state["loss"].numpy().copy()
        agent._loss_count = int(state["loss_count"])
        agent.histories = json.loads(state["histories"])
        return agent


@contextlib.contextmanager
def _deferred_interrupt():
    """Within the block, a first Ctrl-C (SIGINT) only sets the yielded event.

    :meth:`DQN.run` checks it after each iteration, so an interrupt never lands halfway
    through a step of the learners; a second Ctrl-C interrupts at once. Outside the main
    thread, or where SIGINT has a handler of its own, nothing is changed (the event never
    sets).
    """
    event = threading.Event()
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield event
        return

    def handler(signum, frame):
        if event.is_set():
            raise KeyboardInterrupt
        event.set()

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield event
    finally:
        signal.signal(signal.SIGINT, previous)


def train_dqn(env, config: DQNConfig, seeds=(0,), progress: bool = True, **run_kwargs) -> list[dict]:
    """Train one learner per seed side by side and return their histories."""
    return DQN(env, config, seeds).run(progress=progress, **run_kwargs)
