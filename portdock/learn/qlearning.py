"""Tabular Q-learning, paper eq. (1), on a batch of docking episodes.

    Q(s, a) <- Q(s, a) + alpha [r + gamma max_a' Q(s', a') - Q(s, a)]

:func:`portdock.learn.qlearner.train_q_learning` runs ``n_envs`` episodes side by side in a
:class:`portdock.BatchedPortEnv`; one iteration is an epsilon-greedy action for every
env, one batched env step and one batched update of the table, each a handful of numpy
calls on arrays of ``n_envs``. The learner (:class:`portdock.learn.qlearner.QLearner`)
trains in the same loop as DQN (:func:`portdock.learn.loop.run`): every ``eval_every`` env
steps the greedy policy of the table is scored exactly by
:class:`portdock.exact.evaluation.Scorer`, from the map's real starts on the env's own reward,
so the learning curve carries no sampling noise, into the same history as DQN's
(:data:`portdock.learn.loop.HISTORY_KEYS`); callbacks, checkpoints and Ctrl-C work the same
way. Its hyperparameters follow :class:`portdock.learn.config.DQNConfig`'s conventions: ε is a named
schedule with ``epsilon_start``, ``epsilon_end`` and ``epsilon_fraction``, and the fields are
checked when the config is made.

Two details make the batched update a correct Q-learning update:

- **Terminal vs truncated.** A step that docks or collides (``terminated``) has target
  ``r``: the episode is over, there is nothing to bootstrap. A step cut by the time
  limit (``truncated`` only) bootstraps, ``r + gamma max Q(s', .)``: the clock is not
  part of the state, and the vessel could have sailed on.
- **Duplicate pairs.** Several envs of one batch may visit the same ``(s, a)``. Their
  targets ``y_1 .. y_m`` (all computed from the table before the batch) are averaged,
  and ``Q(s, a)`` moves once, ``Q += alpha (mean(y) - Q)``. The mean of ``m``
  independent samples of the Bellman target is again an unbiased sample of it, with
  ``m`` times less variance, so this is eq. (1) with a less noisy target; with one
  env, or no duplicates, it is eq. (1) exactly. (Applying the ``m`` updates one after
  another instead would move ``Q(s, a)`` by ``1 - (1 - alpha)**m`` of the way, a
  learning rate that depends on how many envs happened to collide.)

Exploring starts (``QLearningConfig.exploring_starts``) start every episode on a
uniformly drawn water cell with a water route to the berth instead of the map's starts.
The optimal policy does not depend on where episodes start, so this changes how fast
the table is filled in, not what it converges to; the score still comes from the real
starts.

Introduced in chapter 2, *Tabular Q-learning*.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass

import numpy as np

from ..exact.evaluation import CONSECUTIVE, first_near_optimal
from ..validate import check_fields
from ..world.env import DEFAULT_MAX_EPISODE_STEPS
from .schedules import ConstantSchedule, LinearSchedule, epsilon_checks, epsilon_schedule

__all__ = ["QLearningConfig", "td_update", "epsilon_greedy", "steps_to_near_optimal"]

_INTEGERS = {"n_envs": 1, "total_steps": 1, "eval_every": 1, "max_episode_steps": 1}
_NUMBERS = ("alpha", "alpha_end", "alpha_fraction", "gamma", "epsilon_start", "epsilon_end", "epsilon_fraction",
            "q_init")


@dataclass(frozen=True)
class QLearningConfig:
    """Hyperparameters of :func:`portdock.learn.qlearner.train_q_learning`; vary with ``dataclasses.replace``.

    Checked when made (one line naming the field), with the conventions of
    :class:`portdock.learn.config.DQNConfig`: ε is named (``epsilon``) and shaped by
    ``epsilon_start``, ``epsilon_end`` and ``epsilon_fraction``, a constant ε is a linear
    one whose start equals its end, and every field is a number or a name, so a config
    is stored in a checkpoint as JSON.
    """

    n_envs: int = 32
    """the number of episodes run side by side (one batched update per env step)"""
    total_steps: int = 2_000_000
    """env steps to train for, summed over all envs"""
    alpha: float = 0.5
    """the learning rate of eq. (1) (at the start, if ``alpha_end`` is given)"""
    alpha_end: float | None = None
    """fall linearly from ``alpha`` to this rate over ``alpha_fraction * total_steps``, then
    stay there (None: ``alpha`` throughout)"""
    alpha_fraction: float = 1.0
    """the share of ``total_steps`` over which the rate falls to ``alpha_end``"""
    gamma: float = 0.99
    """the discount factor. Not the paper's 0.9 (Table II): on the bundled port under
    medium wind the optimal policy for gamma = 0.9 never docks. The berth is 72 and 109
    steps from the starts; discounted, its +10 is worth 3e-3 (east start) and 3e-5
    (south-west start), less than the discounted expansion penalties met on the way in
    (0.15 and 1.4e-3), so the optimum loiters in open water forever (value
    -0.1 / (1 - 0.9) = -1, score 0.06 and -1.48, success 0). Every gamma <= 0.965 does
    the same; 0.97 docks, and the optimum for 0.99 scores 0.998 and 0.996"""
    epsilon: str = "linear"
    """the ε schedule over global env steps: "linear", "exponential" or "paper" (eq. (7)), as
    in :class:`portdock.learn.config.DQNConfig` (:func:`portdock.learn.schedules.epsilon_schedule`)"""
    epsilon_start: float = 1.0
    """the exploration rate at step 0"""
    epsilon_end: float = 0.05
    """the exploration rate at the end of the fall (equal to ``epsilon_start``: a constant ε)"""
    epsilon_fraction: float = 0.5
    """the share of ``total_steps`` over which ε falls"""
    q_init: float = 0.0
    """the initial value of every Q(s, a). Initialising above the true values
    (*optimism*) is a principled exploration aid: an untried action looks better than
    the tried ones, so the greedy policy seeks it out, and since a visited pair is
    corrected towards its true value the optimum is unchanged. Each step costs at least
    0.1 and only the berth pays, so 0 is already optimistic where V* < 0: on the bundled
    port (gamma 0.99) 62% of the water, everything more than 22 to 51 steps from the
    berth. +10 (the berth reward) is optimistic everywhere; -10 (the value of loitering
    forever, below every V*, which is at least -9.05) is pessimistic everywhere and leaves only epsilon's
    dithering to find the berth"""
    exploring_starts: bool = False
    """start episodes on uniformly drawn water cells that reach the berth instead of the
    map's starts (the optimum does not change; the score still uses the real starts)"""
    eval_every: int = 50_000
    """env steps between two exact evaluations of the greedy policy"""
    stop_when_near_optimal: bool = False
    """end training once the greedy policy counts as near-optimal: near-optimal at
    :data:`portdock.exact.evaluation.CONSECUTIVE` (3) evaluations in a row"""
    max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS
    """the time limit of a training episode (its end is a truncation, not a terminal)"""

    def __post_init__(self):
        for name in ("alpha", "epsilon"):
            if callable(getattr(self, name)):
                raise ValueError(f"{name} is given by numbers, not a schedule object: " + (
                    "alpha (and alpha_end, alpha_fraction for a linear fall)" if name == "alpha" else
                    "epsilon names the schedule ('linear', 'exponential' or 'paper'); give epsilon_start, "
                    "epsilon_end and epsilon_fraction (a constant ε: epsilon_start = epsilon_end)"))
        check_fields(self, _INTEGERS, _NUMBERS, optional=("alpha_end",),
                     booleans=("exploring_starts", "stop_when_near_optimal"))
        checks = [(0.0 < self.alpha <= 1.0, f"alpha must be in (0, 1], got {self.alpha}"),
                  (self.alpha_end is None or 0.0 < self.alpha_end <= 1.0,
                   f"alpha_end must be in (0, 1] or None, got {self.alpha_end}"),
                  (self.alpha_fraction > 0, f"alpha_fraction must be positive, got {self.alpha_fraction}"),
                  (0.0 <= self.gamma <= 1.0, f"gamma must be in [0, 1], got {self.gamma}"),
                  *epsilon_checks(self.epsilon, self.epsilon_start, self.epsilon_end, self.epsilon_fraction)]
        for holds, message in checks:
            if not holds:
                raise ValueError(message)

    def alpha_schedule(self):
        """The learning rate as a schedule of the global env step."""
        if self.alpha_end is None:
            return ConstantSchedule(self.alpha)
        return LinearSchedule(self.alpha, self.alpha_end, self.alpha_fraction * self.total_steps)

    def epsilon_schedule(self):
        """The ε schedule over global env steps (:func:`portdock.learn.schedules.epsilon_schedule`, as DQN's)."""
        return epsilon_schedule(self.epsilon, self.epsilon_start, self.epsilon_end, self.epsilon_fraction,
                                self.total_steps)

    def to_json(self) -> str:
        """The config as JSON (checkpoints store it)."""
        return json.dumps(dataclasses.asdict(self))

    @classmethod
    def from_json(cls, text: str) -> "QLearningConfig":
        """Rebuild a config from :meth:`to_json`."""
        return cls(**json.loads(text))


def td_update(q, states, actions, rewards, next_states, terminated, alpha, gamma):
    """Eq. (1) for a batch of transitions, in place on the table ``q`` ``(S, 4)``.

    ``Q(s, a) += alpha (y - Q(s, a))`` with the TD target ``y = r + gamma max_a' Q(s', a')``,
    or ``y = r`` where the transition ``terminated`` (a truncated one bootstraps: pass
    ``terminated``, not ``terminated | truncated``). Every target is computed from the
    table as it was before the batch. A pair that occurs ``m`` times in the batch moves
    once, towards the mean of its ``m`` targets. Returns the TD errors ``y - Q(s, a)``.
    """
    if not q.flags.c_contiguous:
        raise ValueError("td_update writes q in place and needs a C-contiguous table")
    target = rewards + gamma * np.where(terminated, 0.0, q[next_states].max(axis=1))
    q_flat = q.reshape(-1)  # a view: writing through it writes q
    sa = states * 4 + actions
    count = np.bincount(sa, minlength=q_flat.size)[sa]
    target_mean = np.bincount(sa, weights=target, minlength=q_flat.size)[sa] / count
    td_error = target - q_flat[sa]
    # duplicates write the same value, so the fancy-index assignment is well defined
    q_flat[sa] += alpha * (target_mean - q_flat[sa])
    return td_error


def epsilon_greedy(q, states, epsilon: float, rng) -> np.ndarray:
    """ε-greedy actions of the table ``q`` in ``states``, ties between greedy actions broken at random.

    Six uniforms per state: explore or not, the random action, and four to break ties
    between equally valued greedy actions.
    """
    u = rng.random((len(states), 6))
    q_s = q[states]
    best = q_s == q_s.max(axis=1, keepdims=True)
    greedy = np.where(best, u[:, 2:], -1.0).argmax(axis=1)
    return np.where(u[:, 0] < epsilon, (u[:, 1] * 4).astype(np.int64), greedy)


def steps_to_near_optimal(history, consecutive: int = CONSECUTIVE) -> int | None:
    """The ``eval/step`` at which the run counts as near-optimal, else ``None``.

    As :func:`portdock.exact.evaluation.first_near_optimal`: the last of the first
    ``consecutive`` near-optimal evaluations in a row.
    """
    hit = first_near_optimal(history, consecutive)
    return None if hit is None else int(hit["step"])
