"""Tabular Q-learning as a learner of the shared training loop (:mod:`portdock.learn.loop`).

:class:`QLearner` holds the table, its batch of ``n_envs`` episodes and its generator, and
is a :class:`portdock.learn.learner.Learner`, the same as :class:`portdock.learn.dqn.DQN`:
:meth:`collect` steps every episode once with ε-greedy actions, :meth:`learn` applies eq. (1)
to that batch (:func:`portdock.learn.qlearning.td_update`), the base's ``run`` and
``evaluate`` train it in the shared loop and score the greedy policy exactly into the
shared history, and :meth:`save` / :meth:`load` checkpoint it so
that a run continues exactly. It is one learner (``members == 1``); the book runs seeds
one after another, since a table update is a handful of numpy calls.

Introduced in chapter 2, *Tabular Q-learning*.
"""

from __future__ import annotations

import json

import numpy as np

from ..exact.evaluation import Scorer
from ..files import task_fingerprint
from ..validate import as_model
from ..world.vector import BatchedPortEnv
from . import checkpoint as ckpt
from . import loop
from .learner import Learner
from .qlearning import QLearningConfig, epsilon_greedy, td_update
from .starts import training_starts

__all__ = ["QLearner", "QLEARNER_CHECKPOINT_KEYS", "train_q_learning"]

#: The entries of a :meth:`QLearner.save` checkpoint.
QLEARNER_CHECKPOINT_KEYS = ("config", "seed", "counters", "seconds", "q", "rng", "envs", "states", "loss",
                            "histories")


class QLearner(Learner):
    """One tabular Q-learner on ``config.n_envs`` copies of ``env`` (see :func:`train_q_learning`).

    Args:
        env: a :class:`portdock.PortDockingEnv` (wrapped or not) or its ``PortModel``.
        config: a :class:`portdock.learn.qlearning.QLearningConfig`.
        seed: seeds the generator of the actions, the exploring starts and the envs' seeds.
        scorer: scores the greedy policy: default a :class:`portdock.exact.evaluation.Scorer` of ``env``.
    """

    #: the progress bar's label
    label = "Q-learning"

    def __init__(self, env, config: QLearningConfig = QLearningConfig(), seed: int = 0, scorer=None):
        if not isinstance(config, QLearningConfig):
            raise TypeError(f"config must be a QLearningConfig, got {type(config).__name__}")
        self.config = cfg = config
        self.model = model = as_model(env)
        self.scorer = Scorer(env) if scorer is None else scorer
        self.seed = int(seed)
        self.members = 1
        self.rng = np.random.default_rng(seed)
        self.envs = BatchedPortEnv(model, cfg.n_envs, max_episode_steps=cfg.max_episode_steps,
                                   start_states=training_starts(model, cfg.exploring_starts))
        self.states = self.envs.reset(seed=[int(x) for x in self.rng.integers(2**32, size=cfg.n_envs)])
        self.q = np.full((model.n_states, 4), float(cfg.q_init))
        self.alpha, self.epsilon = cfg.alpha_schedule(), cfg.epsilon_schedule()
        self.potential = np.zeros(model.n_states)  # no shaping: the table is on the env's own scale
        self.step = 0  # global env steps, summed over the envs
        self.updates = 0
        self.seconds = 0.0
        self._batch = None
        self._loss_sum, self._loss_count = 0.0, 0
        self.histories = [loop.new_history()]

    # -- what the loop drives ----------------------------------------------------------
    def collect(self) -> None:
        """Step every episode once with ε-greedy actions of the table; keep the batch for :meth:`learn`."""
        actions = epsilon_greedy(self.q, self.states, self.epsilon(self.step), self.rng)
        next_states, rewards, terminated, truncated, info = self.envs.step(actions)
        # info["final_state"] is s' (before any autoreset)
        self._batch = (self.states, actions, rewards, info["final_state"], terminated, self.step)
        self.step += self.config.n_envs
        done = terminated | truncated
        if done.any():
            rows = np.flatnonzero(done)
            h = self.histories[0]
            h["charts/episodic_return"].extend(info["episode_return"][rows].tolist())
            h["charts/episode_step"].extend([self.step] * len(rows))
        self.states = next_states

    def learn(self) -> None:
        """Eq. (1) on the batch :meth:`collect` just took, with α at the step it was taken."""
        states, actions, rewards, final, terminated, step = self._batch
        td = td_update(self.q, states, actions, rewards, final, terminated, self.alpha(step), self.config.gamma)
        self._loss_sum += 0.5 * float(np.mean(td * td))
        self._loss_count += 1
        self.updates += 1

    def action_values(self) -> np.ndarray:
        """``(1, S, 4)``: the table, as the one learner's action values."""
        return self.q[None]

    def learning_rates(self) -> list[float]:
        """``[α]`` at the current step."""
        return [float(self.alpha(self.step))]

    def take_losses(self) -> list[float]:
        """The mean ``½ δ²`` of the TD errors per update since the last call, and start afresh."""
        mean = self._loss_sum / max(self._loss_count, 1)
        self._loss_sum, self._loss_count = 0.0, 0
        return [float(mean)]

    # -- checkpoints -------------------------------------------------------------------
    def state_dict(self) -> dict:
        """Everything :meth:`load` needs to continue training exactly (tensors, numbers, text)."""
        import torch  # only to checkpoint: training the table needs no torch

        return {"kind": "portdock.learn.qlearning", "config": self.config.to_json(), "seed": self.seed,
                "task": task_fingerprint(self.model), "counters": torch.tensor([self.step, self.updates]),
                "seconds": self.seconds, "q": torch.from_numpy(self.q.copy()),
                "rng": json.dumps(self.rng.bit_generator.state), "envs": self.envs.state_dict(),
                "states": torch.as_tensor(self.states), "loss": [self._loss_sum, self._loss_count],
                "histories": json.dumps(self.histories)}

    def save(self, path):
        """Write a checkpoint atomically: the previous file survives any failure."""
        return ckpt.save(self.state_dict(), path)

    @classmethod
    def load(cls, path, env, scorer=None) -> "QLearner":
        """Rebuild a :class:`QLearner` from :meth:`save`'s file, for the same task ``env``."""
        state = ckpt.load(path, kind="portdock.learn.qlearning", task=task_fingerprint(as_model(env)),
                          keys=QLEARNER_CHECKPOINT_KEYS)
        self = cls(env, QLearningConfig.from_json(state["config"]), seed=int(state["seed"]), scorer=scorer)
        self.step, self.updates = (int(v) for v in state["counters"])
        self.seconds = float(state["seconds"])
        self.q[:] = state["q"].numpy()
        self.rng.bit_generator.state = json.loads(state["rng"])
        self.envs.load_state_dict(state["envs"])
        self.states = state["states"].numpy().copy()
        self._loss_sum, self._loss_count = float(state["loss"][0]), int(state["loss"][1])
        self.histories = json.loads(state["histories"])
        return self


def train_q_learning(env, config: QLearningConfig = QLearningConfig(), seed: int = 0,
                     progress: bool = True, *, scorer=None, **run_kwargs):
    """Tabular Q-learning, eq. (1), on ``config.n_envs`` copies of ``env``.

    Args:
        env: a :class:`portdock.PortDockingEnv` (wrapped or not) or its ``PortModel``.
        config: the hyperparameters, :class:`QLearningConfig`.
        seed: seeds ``np.random.default_rng(seed)``, which draws the agent's actions and
            exploring starts and the seeds of the batched envs. The same seed gives the
            same history (all but the wall-clock entries ``charts/SPS`` and ``eval/seconds``).
        progress: show a ``tqdm.auto`` progress bar.
        scorer: a :class:`portdock.exact.evaluation.Scorer` of ``env`` to reuse across runs
            (building one runs value iteration); ``None`` builds it.
        run_kwargs: passed to :func:`portdock.learn.loop.run` (``callback``,
            ``checkpoint_path``, ``checkpoint_every``, ``stop``).

    Returns:
        ``(Q, history)``: the table ``(S, 4)`` (states ``row * W + col``) and the history
        of :data:`portdock.learn.loop.HISTORY_KEYS`, the format DQN's histories have.
        Per finished episode: ``charts/episodic_return`` (from wherever the episode
        started) and ``charts/episode_step`` (the global env step at which the batch step
        that ended it finished). Per evaluation (every ``eval_every`` env steps and at the
        end): ``eval/step``, ``eval/score`` and ``eval/success`` (one entry per start, from
        the Scorer on the greedy policy), ``eval/near_optimal``, ``eval/q_start`` (the
        table's value of each start), ``charts/epsilon``, ``charts/learning_rate`` (α),
        ``losses/td_loss`` and the wall-clock ``eval/seconds`` and ``charts/SPS``.
    """
    agent = QLearner(env, config, seed=seed, scorer=scorer)
    agent.run(progress=progress, stop_when_near_optimal=config.stop_when_near_optimal, **run_kwargs)
    return agent.q, agent.histories[0]
