"""Tabular Q-learning, paper eq. (1), on a batch of docking episodes.

    Q(s, a) <- Q(s, a) + alpha [r + gamma max_a' Q(s', a') - Q(s, a)]

:func:`train_q_learning` runs ``n_envs`` episodes side by side in a
:class:`portdock.BatchedPortEnv`; one iteration is an epsilon-greedy action for every
env, one batched env step and one batched update of the table, each a handful of numpy
calls on arrays of ``n_envs``. Every ``eval_every`` env steps the greedy policy of the
table is scored exactly by :class:`portdock.evaluation.Scorer`, from the map's real
starts on the env's own reward, so the learning curve carries no sampling noise.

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

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
from tqdm.auto import tqdm

from ..world.env import DEFAULT_MAX_EPISODE_STEPS
from ..exact.evaluation import CONSECUTIVE, Scorer, first_near_optimal, greedy_policy
from ..validate import as_model
from .schedules import ConstantSchedule, LinearSchedule
from ..world.vector import BatchedPortEnv

__all__ = ["QLearningConfig", "train_q_learning", "td_update", "epsilon_greedy", "steps_to_near_optimal",
           "exploring_start_states"]


@dataclass(frozen=True)
class QLearningConfig:
    """Hyperparameters of :func:`train_q_learning`; vary with ``dataclasses.replace``."""

    n_envs: int = 32
    """the number of episodes run side by side (one batched update per env step)"""
    total_steps: int = 2_000_000
    """env steps to train for, summed over all envs"""
    alpha: float | Callable = 0.5
    """the learning rate of eq. (1): a number, or a schedule of the global env step"""
    gamma: float = 0.99
    """the discount factor. Not the paper's 0.9 (Table II): on the bundled port under
    medium wind the optimal policy for gamma = 0.9 never docks. The berth is 72 and 109
    steps from the starts; discounted, its +10 is worth 3e-3 (east start) and 3e-5
    (south-west start), less than the discounted expansion penalties met on the way in
    (0.15 and 1.4e-3), so the optimum loiters in open water forever (value
    -0.1 / (1 - 0.9) = -1, score 0.06 and -1.48, success 0). Every gamma <= 0.965 does
    the same; 0.97 docks, and the optimum for 0.99 scores 0.998 and 0.996"""
    epsilon: Callable | None = None
    """the exploration rate as a schedule of the global env step (see
    :mod:`portdock.schedules`); None is ``LinearSchedule(1.0, 0.05,
    exploration_fraction * total_steps)``"""
    exploration_fraction: float = 0.5
    """the fraction of ``total_steps`` over which the default epsilon falls to 0.05"""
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
    :data:`portdock.evaluation.CONSECUTIVE` (3) evaluations in a row"""
    max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS
    """the time limit of a training episode (its end is a truncation, not a terminal)"""

    def __post_init__(self):
        if self.n_envs < 1 or self.total_steps < 1 or self.eval_every < 1:
            raise ValueError("n_envs, total_steps and eval_every must be positive")
        if not 0.0 < self.alpha_schedule()(0) <= 1.0 or not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"need 0 < alpha <= 1 and 0 <= gamma <= 1, got {self.alpha}, {self.gamma}")

    def alpha_schedule(self) -> Callable:
        """The learning rate as a schedule of the global env step."""
        return self.alpha if callable(self.alpha) else ConstantSchedule(self.alpha)

    def epsilon_schedule(self) -> Callable:
        """The exploration rate as a schedule of the global env step (``epsilon``, or its default)."""
        if self.epsilon is not None:
            return self.epsilon
        return LinearSchedule(1.0, 0.05, self.exploration_fraction * self.total_steps)


def exploring_start_states(model) -> np.ndarray:
    """States an exploring start may draw: water connected to the berth, minus the berth."""
    reach = model.port_map.reachable().copy()
    reach[model.port_map.goal] = False
    return np.flatnonzero(reach.ravel())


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


def train_q_learning(env, config: QLearningConfig = QLearningConfig(), seed: int = 0,
                     progress: bool = True, *, scorer: Scorer | None = None):
    """Tabular Q-learning, eq. (1), on ``config.n_envs`` copies of ``env``.

    Args:
        env: a :class:`portdock.PortDockingEnv` (wrapped or not) or its ``PortModel``.
        config: the hyperparameters, :class:`QLearningConfig`.
        seed: seeds ``np.random.default_rng(seed)``, which draws the agent's actions and
            exploring starts and the seeds of the batched envs. The same seed gives the
            same history (all but ``charts/SPS``, a wall-clock measurement).
        progress: show a ``tqdm.auto`` progress bar.
        scorer: a :class:`portdock.evaluation.Scorer` of ``env`` to reuse across runs
            (building one runs value iteration); ``None`` builds it.

    Returns:
        ``(Q, history)``: the table ``(S, 4)`` (states ``row * W + col``) and a dict of
        numpy arrays. Per finished episode: ``charts/episodic_return`` (from wherever
        the episode started) and ``charts/episode_step`` (the global env step, summed
        over envs, at which the batch step that ended it finished). Per evaluation: ``eval/step``,
        ``eval/score`` and ``eval/success`` (``(n_evals, n_starts)``, from the Scorer
        on the greedy policy), ``eval/near_optimal``, ``charts/epsilon`` and
        ``charts/SPS`` (env steps per second since the start, evaluations included).
    """
    cfg = config
    alpha, epsilon = cfg.alpha_schedule(), cfg.epsilon_schedule()
    model = as_model(env)
    scorer = Scorer(env) if scorer is None else scorer
    rng = np.random.default_rng(seed)
    n = cfg.n_envs
    venv, states = _batched_envs(model, cfg, rng)

    q = np.full((model.n_states, 4), float(cfg.q_init))
    hist = {k: [] for k in _HISTORY_KEYS}
    start_time = time.perf_counter()
    step, next_eval = 0, 0
    n_iters = -(-cfg.total_steps // n)
    bar = tqdm(total=n_iters * n, disable=not progress, desc="Q-learning", unit="step")

    def evaluate():
        """Score the greedy policy; True once the run counts as near-optimal (3 in a row)."""
        return _evaluate(q, scorer, hist, step, epsilon, start_time, bar)

    for _ in range(n_iters):
        if step >= next_eval:
            next_eval += cfg.eval_every
            if evaluate() and cfg.stop_when_near_optimal:
                break
        actions = epsilon_greedy(q, states, epsilon(step), rng)

        states_next, rewards, terminated, truncated, info = venv.step(actions)
        # eq. (1) on the whole batch; info["final_state"] is s' (before any autoreset)
        td_update(q, states, actions, rewards, info["final_state"], terminated,
                  alpha(step), cfg.gamma)

        step += n
        _record_episodes(hist, info, terminated | truncated, step)
        states = states_next
        bar.update(n)
    if hist["eval/step"][-1] != step:  # the final table, unless just evaluated
        evaluate()
    bar.close()
    history = {k: np.asarray(v) for k, v in hist.items()}
    return q, history


# the keys of train_q_learning's history
_HISTORY_KEYS = ("charts/episodic_return", "charts/episode_step", "eval/step", "eval/score", "eval/success",
                "eval/near_optimal", "charts/epsilon", "charts/SPS")


def _batched_envs(model, cfg: QLearningConfig, rng):
    """``cfg.n_envs`` copies of ``model`` (exploring starts if asked), reset with seeds drawn from ``rng``."""
    n = cfg.n_envs
    pool = exploring_start_states(model) if cfg.exploring_starts else None  # None: the map's starts
    venv = BatchedPortEnv(model, n, max_episode_steps=cfg.max_episode_steps, start_states=pool)
    states = venv.reset(seed=[int(x) for x in rng.integers(2**32, size=n)])
    return venv, states


def _evaluate(q, scorer, hist: dict, step: int, epsilon, start_time: float, bar) -> bool:
    """Score ``q``'s greedy policy into ``hist`` (with ε at ``step`` and the env steps per second since
    ``start_time``); True once the run counts as near-optimal (3 in a row)."""
    result = scorer(greedy_policy(q))
    hist["eval/step"].append(step)
    hist["eval/score"].append(result.score)
    hist["eval/success"].append(result.success)
    hist["eval/near_optimal"].append(result.near_optimal)
    hist["charts/epsilon"].append(epsilon(step))
    hist["charts/SPS"].append(step / max(time.perf_counter() - start_time, 1e-9))
    bar.set_postfix(score=np.round(result.score, 3).tolist(), refresh=False)
    return first_near_optimal(hist, CONSECUTIVE) is not None


def _record_episodes(hist: dict, info: dict, done: np.ndarray, step: int) -> None:
    """Append the return of every episode that ``done`` marks finished, at global env step ``step``."""
    if done.any():
        rows = np.flatnonzero(done)
        hist["charts/episodic_return"].extend(info["episode_return"][rows].tolist())
        hist["charts/episode_step"].extend([step] * len(rows))


def steps_to_near_optimal(history, consecutive: int = CONSECUTIVE) -> int | None:
    """The ``eval/step`` at which the run counts as near-optimal, else ``None``.

    As :func:`portdock.evaluation.first_near_optimal`: the last of the first
    ``consecutive`` near-optimal evaluations in a row.
    """
    hit = first_near_optimal(history, consecutive)
    return None if hit is None else int(hit["step"])
