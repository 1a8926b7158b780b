"""The DQN agent: ``M`` learners that act, store transitions and learn side by side.

One :class:`DQN` object trains ``M`` independent learners (one per seed, or one per
Population Based Training member): their environments are one
:class:`portdock.BatchedPortEnv`, their networks one :class:`StackedQNetwork` (with one
stacked optimizer, :mod:`portdock.learn.optimizer`), their replay memories one
:class:`portdock.learn.prioritized.PrioritizedReplayBuffer` with a member axis, so a step of every
learner is one batched call of each. Each learner still has its own weights, memory and
random streams, and its history does not depend on which other learners are stacked
with it. Acting and learning compute in numpy on the networks' own memory
(:class:`portdock.learn.networks.NumpyQNetwork`). This is the paper's Algorithm 1:

- act ε-greedily in ``n_envs`` episodes per learner and store every transition with the
  maximal priority (line 5, :meth:`DQN.collect`);
- every iteration, sample a minibatch ``j ~ P(j)`` (line 8), weight it by
  ``w_j = (N P(j))^-β / max w`` (line 9), compute the TD error with the target of
  :attr:`DQNConfig.target` (line 10, eqs. (2)-(4)), update the priorities with ``|δ|``
  (line 11) and take a gradient step on the weighted Huber loss (lines 12-14), all in
  :meth:`DQN.update`; copy the weights into the target network every
  ``target_update_period`` updates (line 15).

The loop, its evaluations, callbacks and checkpoints come from the learner protocol
(:class:`portdock.learn.learner.Learner`, :mod:`portdock.learn.loop`); the bootstrapped
targets of eqs. (2)-(4) are :func:`portdock.learn.targets.bootstrapped_target`; the saved
state is :mod:`portdock.learn.state`.

Introduced in chapter 3, *DQN*; Double DQN in chapter 4, prioritized replay in chapter 5.
"""

from __future__ import annotations

import copy

import numpy as np
import torch

from ..exact.evaluation import Scorer
from ..world.vector import BatchedPortEnv
from . import loop, state
from .config import DQNConfig
from .learner import Learner
from .networks import NumpyQNetwork, StackedQNetwork, state_features
from .optimizer import flush_denormals, make_optimizer
from .prioritized import PrioritizedReplayBuffer
from .replay import ReplayBuffer
from .shaping import shaping_terms
from .starts import training_starts
from .tablestep import table_sgd_update
from .targets import bootstrapped_target

__all__ = ["DQN", "train_dqn", "duplicates"]



def duplicates(states: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """``(M, B)``: how many entries of row ``m`` of the minibatch share each entry's state and action."""
    key = states.astype(np.int64) * 8 + actions  # at most 8 actions
    return (key[:, :, None] == key[:, None, :]).sum(axis=-1)

class DQN(Learner):
    """``M`` DQN / Double DQN learners trained side by side, one per seed.

    Args:
        env: a :class:`portdock.PortDockingEnv` (wrapped or not); its map, wind, expansion
            and reward define the task.
        config: a :class:`DQNConfig`.
        seeds: one learner per seed; the same seeds give the identical histories.
        learning_rates: optional learning rate per learner (PBT); default the config's.
        scorer: what scores the greedy policies: default a
            :class:`portdock.exact.evaluation.Scorer` of ``env`` under ``max_episode_steps``; any
            object with its ``many(policies)``, or a function of one policy.
    """

    #: the progress bar's label
    label = "DQN"

    def __init__(self, env, config: DQNConfig, seeds=(0,), learning_rates=None, scorer=None):
        self.env = env.unwrapped
        self.config = cfg = config
        self.seeds = [int(s) for s in seeds]
        if not self.seeds:
            raise ValueError("give at least one seed")
        M, n = len(self.seeds), cfg.n_envs
        self.members = M
        self.model = model = self.env.model
        self.scorer = Scorer(self.env, horizon=cfg.max_episode_steps) if scorer is None else scorer
        self.envs = BatchedPortEnv(model, M * n, cfg.train_episode_steps or cfg.max_episode_steps,
                                   start_states=training_starts(model, cfg.exploring_starts, cfg.start_share))
        env_seeds = [int(np.random.SeedSequence([s, 0, i]).generate_state(1)[0]) for s in self.seeds for i in range(n)]
        self.states = self.envs.reset(seed=env_seeds).reshape(M, n)
        self.rngs = [np.random.default_rng([s, 1]) for s in self.seeds]
        # every learner's replay memory in one (row m is learner m's), each with its own generator
        replay_rngs = [np.random.default_rng([s, 2]) for s in self.seeds]
        self.replay = PrioritizedReplayBuffer(cfg.buffer_size, alpha=cfg.alpha, eps=cfg.priority_eps,
                                              rngs=replay_rngs) if cfg.prioritized else \
            ReplayBuffer(cfg.buffer_size, rngs=replay_rngs)
        self._build_networks(model, learning_rates)
        # shaping: a state potential Φ(s) shapes the training reward; action values Φ(s, a)
        # ("chart_q") are added to the network's output instead (see portdock.learn.shaping)
        self.potential, self.advice = shaping_terms(model, cfg)
        self.epsilon = cfg.epsilon_schedule()
        self.step = 0  # env steps per learner
        self.updates = 0
        self.seconds = 0.0
        self._loss_sum = np.zeros(M)
        self._loss_count = 0
        self.histories = [loop.new_history() for _ in self.seeds]

    def _build_networks(self, model, learning_rates) -> None:
        """The online and target networks, their optimizer and the numpy views training computes on."""
        cfg, M = self.config, self.members
        table = cfg.network == "table"
        features = np.zeros((model.n_states, 0), np.float32) if table else state_features(model, cfg.features)
        self.online = StackedQNetwork(features, self.seeds, cfg.hidden, table=table)
        self.target = copy.deepcopy(self.online)
        # the target net is frozen between copies (line 15): on small state spaces its values at
        # every state are one table per copy, cheaper than evaluating it on every minibatch
        period = 1 if cfg.target_tau is not None else cfg.target_update_period  # updates between changes
        self.tabulate_target = model.n_states <= period * cfg.batch_size
        self._target_table, self._target_version = None, None
        lr = cfg.learning_rate
        if learning_rates is not None:
            lr = torch.as_tensor(learning_rates, dtype=torch.float32).reshape(-1)
            if lr.numel() != M or not bool(torch.all(torch.isfinite(lr) & (lr > 0))):
                raise ValueError(f"learning_rates must be {M} positive numbers, one per seed, got "
                                 f"{lr.tolist()}")
        self.optimizer = make_optimizer(cfg.optimizer, self.online.parameters(), lr)
        # the training loop's arithmetic in numpy, on the same memory as the torch modules
        # (made after the optimizer, whose flat tensor now holds the online weights)
        self.net, self.target_net = NumpyQNetwork(self.online), NumpyQNetwork(self.target)
        self._target_params = list(self.target.parameters())  # copies write into these in place
        self._grads = self.optimizer.numpy_grads()
        self._rows = np.arange(M)[:, None]  # (M, 1): learner m's row in every (M, B) array
        self._all_states = np.broadcast_to(np.arange(model.n_states), (M, model.n_states))  # for the tables
        # the table network under SGD takes its update in one compiled pass (portdock.learn.tablestep)
        self.compiled_update = table and cfg.optimizer == "sgd"

    @property
    def buffers(self) -> list:
        """Each learner's replay memory as a single :mod:`portdock.learn.replay` buffer (copies).

        Training keeps them in one :attr:`replay`; these are snapshots to inspect or sample
        from, with copies of the generators, so using them leaves training untouched.
        """
        return [self.replay.member(m) for m in range(self.members)]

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
        terminated, truncated = terminated.reshape(M, n), truncated.reshape(M, n)
        rewards = rewards.reshape(M, n)
        # potential-based shaping, F = γ Φ(s') - Φ(s) with Φ = 0 after termination
        train_r = rewards + cfg.gamma * self.potential[final] * ~terminated - self.potential[self.states]
        self.replay.add(self.states, actions, train_r, final, terminated, terminated | truncated)  # line 5, every learner at once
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
            self._target_table = self.target_net.q_values(self._all_states)
            self._target_version = version
        return self._target_table

    def td_targets(self, rewards, next_states, terminated, q_next_online=None, gamma=None) -> np.ndarray:
        """Bootstrapped targets ``(M, B)`` of :attr:`DQNConfig.target`: eq. (2), (3) or (4).

        Looks up the next-state values the target needs and hands them to
        :func:`portdock.learn.targets.bootstrapped_target`. ``rewards``, ``next_states``
        and ``terminated`` are ``(M, B)`` arrays; ``q_next_online`` the online net's
        Q-values at ``next_states`` if already computed (:meth:`update` gets them in the
        same forward pass as the sampled states); ``gamma`` the discount of each bootstrap,
        ``(M, B)`` for multi-step returns (default the config's γ).
        """
        cfg, target = self.config, self.config.target
        gamma = cfg.gamma if gamma is None else gamma
        if q_next_online is None and target != "dqn":
            q_next_online = self.net.q_values(next_states)
        if target == "none":
            q_next_target = None
        elif self.tabulate_target:
            q_next_target = self.target_values()[self._rows, next_states]  # (M, B, A)
        else:
            q_next_target = self.target_net.q_values(next_states)
        if self.advice is not None:  # the learner's action values are the net's plus the advice
            a_next = self.advice[next_states]
            q_next_online = None if q_next_online is None else q_next_online + a_next
            q_next_target = None if q_next_target is None else q_next_target + a_next
        return bootstrapped_target(target, rewards, terminated, gamma, q_next_online, q_next_target)

    def learn(self) -> None:
        """``updates_per_iteration`` gradient steps, once ``learning_starts`` env steps are taken."""
        cfg = self.config
        if self.step >= cfg.learning_starts:
            for _ in range(cfg.updates_per_iteration):
                self.update()

    @flush_denormals()  # decaying Adam moments go denormal, and slow
    def update(self) -> None:
        """One gradient step for every learner (Algorithm 1, lines 7-15).

        The loss of learner ``m`` is its minibatch mean of ``w_j huber(δ_j)``, with
        ``δ_j = Q(s_j, a_j) - y_j``: its gradient by ``Q(s_j, a_j)`` is
        ``w_j clip(δ_j, ±huber_delta) / B``, and :meth:`NumpyQNetwork.backward` carries it
        to the weights (what ``loss.backward()`` would compute; a test checks they agree).
        On the table network each of these is divided by how often its state-action is in
        the minibatch (:func:`duplicates`): a value drawn ``k`` times moves by the step size
        times the *mean* of its ``k`` errors, as eq. (1) would, not ``k`` times (with
        prioritized replay on a small port one transition can fill a minibatch, and ``k``
        steps of α = 0.5 overshoot its target).
        """
        cfg = self.config
        B, delta = cfg.batch_size, cfg.huber_delta
        s = self.replay.sample(B, self.beta())  # lines 8-9: (M, B) arrays, row m from learner m's memory
        rewards, next_obs, terminated, gamma = s.rewards, s.next_obs, s.terminated, None
        if cfg.n_step > 1:  # the n-step return and the state it bootstraps from
            rewards, next_obs, terminated, gamma = self.replay.n_step(s.indices, cfg.n_step, cfg.gamma, cfg.n_envs)
        if self.compiled_update:  # lines 10-14 in one pass over the entries drawn (the same arithmetic)
            td, loss = table_sgd_update(self.net.weights[0], self.target_net.weights[0],
                                        self.advice, s.obs, s.actions, rewards, next_obs, terminated,
                                        np.broadcast_to(np.float32(cfg.gamma), s.rewards.shape) if gamma is None
                                        else gamma, s.weights, self.optimizer.lr.numpy(), delta, cfg.max_grad_norm,
                                        cfg.target)
            self.optimizer.step_count += 1
            self._after_update(s.indices, td, loss)
            return
        # one forward pass of the online net through the sampled states, and through their
        # successors too where the target needs the online net there (eq. (4), or eq. (2))
        online_next = cfg.target != "dqn"
        outputs = self.net.forward(np.concatenate([s.obs, next_obs], axis=1) if online_next else s.obs)
        q_all = outputs[-1]
        batch = np.arange(B)
        q = q_all[self._rows, batch, s.actions]  # Q(s_j, a_j), (M, B)
        if self.advice is not None:
            q = q + self.advice[s.obs, s.actions]
        y = self.td_targets(rewards, next_obs, terminated, q_all[:, B:] if online_next else None, gamma)  # line 10
        td = q - y
        grad_q = np.zeros((self.members, B, q_all.shape[-1]), dtype=np.float32)
        step = s.weights * np.clip(td, -delta, delta) / B  # importance-weighted
        if cfg.network == "table":
            step = step / duplicates(s.obs, s.actions)
        grad_q[self._rows, batch, s.actions] = step
        self.net.backward(outputs, grad_q, self._grads)  # lines 12-13
        self.optimizer.clip_grad_norm_(cfg.max_grad_norm)  # per learner
        self.optimizer.step()  # line 14
        abs_td = np.abs(td)
        huber = np.where(abs_td <= delta, 0.5 * td * td, delta * (abs_td - 0.5 * delta))
        self._after_update(s.indices, td, (s.weights * huber).mean(axis=1))

    def _after_update(self, indices, td, loss) -> None:
        """Priorities (line 11), the loss record, the update count and the target network (line 15)."""
        cfg = self.config
        self.replay.update_priorities(indices, np.abs(td))  # line 11: |delta|
        self._loss_sum += loss
        self._loss_count += 1
        self.updates += 1
        if cfg.target == "none":
            return
        if cfg.target_tau is not None:  # soft update: θ' <- τ θ + (1 - τ) θ'
            with torch.no_grad():
                for t, o in zip(self._target_params, self.online.parameters()):
                    t.mul_(1.0 - cfg.target_tau).add_(o, alpha=cfg.target_tau)
        elif self.updates % cfg.target_update_period == 0:
            self.target.load_state_dict(self.online.state_dict())  # line 15

    # -- values and scores -----------------------------------------------------------
    def action_values(self) -> np.ndarray:
        """``(M, S, A)`` every learner's action values at every state (the advice included)."""
        q = self.net.q_values(self._all_states)
        return q if self.advice is None else q + self.advice

    def learning_rates(self) -> list[float]:
        """Each learner's learning rate now."""
        return [float(lr) for lr in self.optimizer.lr]

    def take_losses(self) -> list[float]:
        """Each learner's mean weighted Huber loss per update since the last call, and start afresh."""
        losses = [float(self._loss_sum[m] / max(self._loss_count, 1)) for m in range(self.members)]
        self._loss_sum[:] = 0.0
        self._loss_count = 0
        return losses

    # -- checkpoints (portdock.learn.state); the loop is the Learner base's ----------
    def save(self, path):
        """Write a checkpoint atomically: the previous file survives any failure."""
        return state.save(self, path)

    def state_dict(self) -> dict:
        """Everything :meth:`load` needs to continue training exactly (tensors, numbers, text)."""
        return state.state_dict(self)

    @classmethod
    def load(cls, path, env) -> "DQN":
        """Rebuild a :class:`DQN` from :meth:`save`'s file, for the same task ``env``."""
        return state.load(cls, path, env)

    @classmethod
    def from_state_dict(cls, saved: dict, env) -> "DQN":
        """Rebuild a :class:`DQN` from :meth:`state_dict` (checked by the caller to be for ``env``)."""
        return state.from_state_dict(cls, saved, env)


def train_dqn(env, config, seeds=(0,), progress: bool = True, **run_kwargs) -> list[dict]:
    """Train one learner per seed side by side and return their histories."""
    return DQN(env, config, seeds).run(progress=progress, **run_kwargs)
