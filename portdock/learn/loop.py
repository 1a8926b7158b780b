"""The training loop of every learner: evaluations, callbacks, checkpoints, Ctrl-C.

One loop for every :class:`portdock.learn.learner.Learner`: tabular Q-learning, DQN and a
PBT population. :func:`run` alternates the agent's ``collect()`` (one step of every
learner's episodes) and ``learn()`` (eq. (1) on that batch, DQN's gradient steps, or those
and a PBT round),
scores the greedy policies exactly every ``eval_every`` env steps and once more at the end
of the budget (:func:`evaluate`, into the one history format of :data:`HISTORY_KEYS`),
asks a callback after every iteration (Population Based Training hooks in here) and a
stopping rule after every evaluation, saves checkpoints and turns a Ctrl-C (or SIGTERM)
into a saved checkpoint and a :class:`portdock.learn.runs.Interrupted` between two
iterations (the one signal guard, :func:`portdock.learn.runs.signal_guard`), so an
interrupt loses no run.

What an agent must have is the protocol of :class:`portdock.learn.learner.Learner`; this
module imports no learner.

Introduced in chapter 2, *Tabular Q-learning*, and used from chapter 3, *DQN*, on.
"""

from __future__ import annotations

import time

import numpy as np
from tqdm.auto import tqdm

from ..exact.evaluation import first_near_optimal
from .runs import Interrupted, signal_guard

__all__ = ["HISTORY_KEYS", "new_history", "evaluate", "run"]

#: The entries of a learner's history, the same for every learner: per finished episode
#: (``charts/episodic_return``, ``charts/episode_step``) and per evaluation (all the others).
HISTORY_KEYS = ("charts/episodic_return", "charts/episode_step", "eval/step", "eval/updates", "eval/seconds",
                "eval/score", "eval/success", "eval/near_optimal", "eval/q_start", "charts/epsilon",
                "charts/learning_rate", "losses/td_loss", "charts/SPS")


def new_history() -> dict:
    """An empty history: a list per :data:`HISTORY_KEYS` entry."""
    return {k: [] for k in HISTORY_KEYS}


def evaluate(agent, sps: float) -> None:
    """Score every learner's greedy policy exactly and append to its history."""
    q_all = agent.action_values()
    starts = agent.model.start_states()
    scores = agent.score_policies(q_all.argmax(axis=-1))
    rates, losses = agent.learning_rates(), agent.take_losses()
    for m, (h, s) in enumerate(zip(agent.histories, scores)):
        h["eval/step"].append(agent.step)
        h["eval/updates"].append(agent.updates)
        h["eval/seconds"].append(round(agent.seconds, 3))
        h["eval/score"].append(s.score.tolist())
        h["eval/success"].append(s.success.tolist())
        h["eval/near_optimal"].append(s.near_optimal)
        # the net learns Q* - Φ; adding Φ back puts its estimate on the env's own scale
        h["eval/q_start"].append((q_all[m, starts].max(axis=-1) + agent.potential[starts]).tolist())
        h["charts/epsilon"].append(float(agent.epsilon(agent.step)))
        h["charts/learning_rate"].append(rates[m])
        h["losses/td_loss"].append(losses[m])
        h["charts/SPS"].append(round(sps, 1))


def _check_every(checkpoint_every) -> None:
    if checkpoint_every is not None and (isinstance(checkpoint_every, bool) or
                                         not isinstance(checkpoint_every, (int, np.integer)) or checkpoint_every < 1):
        raise ValueError(f"checkpoint_every must be a positive number of env steps (or None: only at the end), "
                         f"got {checkpoint_every!r}")


def _iterate(agent, callback) -> bool:
    """One iteration: collect, learn, ask the callback; True: stop."""
    tick = time.perf_counter()
    agent.collect()
    agent.learn()
    stop = callback is not None and bool(callback(agent))
    agent.seconds += time.perf_counter() - tick
    return stop


def run(agent, until: int | None = None, progress: bool = True, stop_when_near_optimal: bool = False,
        checkpoint_path=None, checkpoint_every: int | None = None, callback=None, saver=None,
        stop=None) -> list[dict]:
    """Train ``agent`` until ``until`` env steps per learner (default ``total_steps``).

    Evaluates every ``eval_every`` steps, and once more when a run ends at or past the
    budget (``total_steps``) between two evaluations, so the last entry of each history
    scores the final weights (a run extended past the budget later keeps that entry);
    with ``stop_when_near_optimal`` stops once every learner counts as near-optimal
    (:func:`first_near_optimal`). ``stop(agent)`` is asked right after every evaluation, and
    a true answer ends training with the weights just evaluated (so a run stopped once it
    counts as near-optimal keeps the policy that counted). With ``checkpoint_path`` saves a
    checkpoint every ``checkpoint_every`` steps and at the end (``saver(path)`` writes it
    where given; default the agent's ``save``). ``callback(agent)`` runs after every
    iteration; a true return value stops training there. A Ctrl-C or SIGTERM
    (:func:`portdock.learn.runs.signal_guard`) stops training after the iteration under way,
    saves the checkpoint (with ``checkpoint_path``) and raises
    :class:`portdock.learn.runs.Interrupted` (a :class:`KeyboardInterrupt`); one that
    arrives in the iteration that reaches ``until`` lets the run finish.
    Returns the histories, one per learner.
    """
    cfg = agent.config
    until = cfg.total_steps if until is None else int(until)
    saver = agent.save if saver is None else saver
    _check_every(checkpoint_every)
    bar = tqdm(total=until, initial=agent.step, disable=not progress, unit="step", desc=agent.label)
    next_eval = (agent.step // cfg.eval_every + 1) * cfg.eval_every
    next_ckpt = None
    if checkpoint_path is not None and checkpoint_every:
        next_ckpt = (agent.step // checkpoint_every + 1) * checkpoint_every
    t0, s0 = time.perf_counter(), agent.step

    def sps() -> float:
        return (agent.step - s0) * agent.members / max(time.perf_counter() - t0, 1e-9)

    with signal_guard() as guard:
        while agent.step < until:
            stopped = _iterate(agent, callback)
            bar.update(cfg.n_envs)
            if guard.signal is not None and agent.step < until:  # Ctrl-C: finish the iteration, save, stop
                bar.close()
                if checkpoint_path is not None:
                    saver(checkpoint_path)
                raise Interrupted(agent, checkpoint_path)
            if stopped:
                break
            if agent.step >= next_eval:
                agent.evaluate(sps())
                next_eval += cfg.eval_every
                bar.set_postfix(score=f"{np.mean([h['eval/score'][-1] for h in agent.histories]):.3f}")
                if stop_when_near_optimal and all(first_near_optimal(h) for h in agent.histories):
                    break
                if stop is not None and stop(agent):
                    break
            if next_ckpt is not None and agent.step >= next_ckpt:
                saver(checkpoint_path)
                next_ckpt += checkpoint_every
    if agent.step >= cfg.total_steps and agent.histories[0]["eval/step"][-1:] != [agent.step]:
        agent.evaluate(sps())  # the budget ran out between evaluations: score the final weights too
    bar.close()
    if checkpoint_path is not None:
        saver(checkpoint_path)
    return agent.histories

