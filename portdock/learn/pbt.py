"""Population Based Training of the learning rate (the paper's Section III.D, Fig. 3).

A population of Double DQN + PER members trains side by side in one :class:`DQN` object
(one batched network call for all members). Every ``interval`` gradient updates:

- **step 3, evaluate**: each member's *Eval* value is the mean of its last 10 episode
  returns (on the environment's own reward);
- **step 5, exploit (truncation selection)**: members in the bottom 20 % of the ranking
  copy the weights, the target network, the optimizer state and the learning rate of a
  member drawn uniformly from the top 20 %;
- **step 6, explore**: the copied learning rate is multiplied by a factor drawn from
  [0.8, 1.2] and written into the optimizer (the stacked optimizer's per-member rate, the
  very tensor its ``step`` reads, so a copy cannot keep a stale rate). The rates are drawn
  from ``PBTConfig.lr_range``, whatever the optimizer: its default is a range for Adam, so
  a population of SGD learners (the table network) needs a range of its own (``α B``).

The lineage (who copied whom, when) and every member's learning rate over time are
recorded; :meth:`PBT.schedule_of` extracts the learning-rate schedule the best member
inherited, and :func:`replay_schedule` trains fresh learners with it.

Introduced in chapter 7, *Population Based Training*.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass

import numpy as np
import torch

from . import checkpoint as ckpt
from ..files import task_fingerprint
from .config import DQNConfig
from .dqn import DQN
from .learner import Learner

__all__ = ["PBTConfig", "PBT", "truncation_selection", "replay_schedule", "late_moments"]


@dataclass(frozen=True)
class PBTConfig:
    """Hyperparameters of Population Based Training (defaults: the paper's)."""

    members: int = 10
    """population size (Table II: 10 parallel nodes; the paper uses 10-80)"""
    interval: int = 500
    """gradient updates between exploit/explore steps (the paper: 10^4; scaled to the book)"""
    truncation: float = 0.2
    """fraction of the ranking that is replaced (bottom) and copied from (top) (step 5)"""
    perturb: tuple[float, float] = (0.8, 1.2)
    """range of the factor the copied learning rate is multiplied by (step 6)"""
    lr_range: tuple[float, float] = (1e-4, 1e-2)
    """initial learning rates are drawn log-uniformly from this range (step 1)"""
    eval_episodes: int = 10
    """episodes averaged into a member's Eval value (step 3)"""
    ranking: str = "returns"
    """what step 3 ranks by: "returns", the mean of the last ``eval_episodes`` training
    episode returns (the paper), or "exact", the exact score of the member's greedy
    policy from the map's starts (worse start; noise-free, see chapter 7)"""
    seed: int = 0
    """seeds the initial rates, the donors and the perturbations (and the members' seeds)"""

    def __post_init__(self):
        if not 2 <= self.members <= 80:
            raise ValueError(f"a population needs 2 to 80 members, got {self.members}")
        if not 0 < self.truncation <= 0.5:
            raise ValueError(f"truncation must be in (0, 0.5], got {self.truncation}")
        if self.interval < 1:
            raise ValueError(f"interval must be at least 1 update, got {self.interval}")
        if self.ranking not in ("returns", "exact"):
            raise ValueError(f"ranking must be 'returns' or 'exact', got {self.ranking!r}")
        if isinstance(self.eval_episodes, bool) or not isinstance(self.eval_episodes, int) or self.eval_episodes < 1:
            raise ValueError(f"eval_episodes must be a positive integer, got {self.eval_episodes!r}")
        for name in ("perturb", "lr_range"):
            pair = getattr(self, name)
            if not (len(pair) == 2 and all(np.isfinite(x) and x > 0 for x in pair) and pair[0] <= pair[1]):
                raise ValueError(f"{name} must be a pair (low, high) with 0 < low <= high, got {pair!r}")


def truncation_selection(evals: np.ndarray, fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """``(bottom, top)``: member indices in the lowest and highest ``fraction`` of ``evals``.

    Each holds ``max(1, round(fraction * n))`` members, at most ``n // 2`` so that the two
    never overlap (no member copies itself or a member being replaced); ties are broken
    by index (stable).
    """
    evals = np.asarray(evals, dtype=float)
    if len(evals) < 2:
        raise ValueError(f"truncation selection needs at least 2 members, got {len(evals)}")
    k = min(max(1, int(round(fraction * len(evals)))), len(evals) // 2)
    order = np.argsort(evals, kind="stable")
    return np.sort(order[:k]), np.sort(order[-k:])


class PBT(Learner):
    """A population of learners whose learning rates evolve while they train.

    A :class:`portdock.learn.learner.Learner`: the members are one :class:`DQN`
    (:attr:`agent`); :meth:`collect` is theirs, :meth:`learn` is theirs followed by an
    exploit/explore round whenever one is due, and ``histories``, ``greedy_policies``,
    ``score_policies`` and ``evaluate`` are the members'.

    Args:
        env: the task (a :class:`portdock.PortDockingEnv`).
        config: the members' :class:`DQNConfig` (its ``learning_rate`` is ignored).
        pbt: a :class:`PBTConfig`.
    """

    #: the progress bar's label
    label = "PBT"

    def __init__(self, env, config: DQNConfig, pbt: PBTConfig = PBTConfig()):
        self.pbt = pbt
        self.config = config
        self.rng = np.random.default_rng([pbt.seed, 7])
        lo, hi = np.log(pbt.lr_range[0]), np.log(pbt.lr_range[1])
        lrs = np.exp(self.rng.uniform(lo, hi, size=pbt.members))  # step 1
        seeds = [pbt.seed * 1000 + i for i in range(pbt.members)]
        self.agent = DQN(env, config, seeds=seeds, learning_rates=torch.tensor(lrs, dtype=torch.float32))
        self.lineage: list[dict] = []
        self.lr_history = {"updates": [0], "lr": [lrs.astype(float).tolist()]}
        self.eval_history = {"updates": [], "eval": [], "score": [], "near_optimal": []}
        self._last = -1  # the update count of the last exploit/explore round

    # -- the learner protocol: the members' ------------------------------------------
    @property
    def histories(self) -> list[dict]:
        """The members' histories (one per member, see :class:`DQN`)."""
        return self.agent.histories

    @property
    def seeds(self) -> list[int]:
        """The members' seeds (``pbt.seed * 1000 + i``)."""
        return self.agent.seeds

    @property
    def scorer(self):
        """The members' exact scorer (:class:`portdock.exact.evaluation.Scorer`)."""
        return self.agent.scorer

    @property
    def members(self) -> int:
        """The population's size."""
        return self.agent.members

    @property
    def step(self) -> int:
        """Env steps per member."""
        return self.agent.step

    @property
    def updates(self) -> int:
        """Gradient updates per member."""
        return self.agent.updates

    @property
    def seconds(self) -> float:
        """Seconds spent training (the members' clock)."""
        return self.agent.seconds

    @seconds.setter
    def seconds(self, value: float) -> None:
        self.agent.seconds = value

    def collect(self) -> None:
        """Step every member's episodes once (:meth:`DQN.collect`)."""
        self.agent.collect()

    def learn(self) -> None:
        """The members' gradient steps (:meth:`DQN.learn`), then a PBT round when one is due."""
        self.agent.learn()
        self.after_iteration(self.agent)

    def action_values(self) -> np.ndarray:
        """``(M, S, A)`` every member's action values at every state."""
        return self.agent.action_values()

    def score_policies(self, policies) -> list:
        """The exact score of each policy, by the members' scorer (:meth:`DQN.score_policies`)."""
        return self.agent.score_policies(policies)

    def evaluate(self, sps: float) -> None:
        """Score every member's greedy policy exactly into its history (:meth:`DQN.evaluate`)."""
        self.agent.evaluate(sps)

    # -- steps 3, 5, 6 ---------------------------------------------------------------
    def member_evals(self) -> np.ndarray:
        """Step 3: each member's Eval, by ``PBTConfig.ranking``.

        ``"returns"``: the mean of its last ``eval_episodes`` episode returns (``-inf``
        before its first episode ends); ``"exact"``: the exact score of its greedy policy
        from the worse of the map's starts.
        """
        if self.pbt.ranking == "exact":
            return np.array([s.score.min() for s in self.agent.score_policies(self.agent.greedy_policies())])
        n = self.pbt.eval_episodes
        out = []
        for h in self.histories:
            returns = h["charts/episodic_return"][-n:]
            out.append(np.mean(returns) if returns else -np.inf)
        return np.array(out)

    def copy_member(self, src: int, dst: int) -> None:
        """Step 5: ``dst`` takes ``src``'s weights, target weights, optimizer state and rate."""
        with torch.no_grad():
            for net in (self.agent.online, self.agent.target):
                for p in net.parameters():
                    p[dst] = p[src]
        self.agent.optimizer.copy_member(src, dst)

    def exploit_and_explore(self) -> list[dict]:
        """One truncation selection (step 5) and perturbation (step 6); returns the copies.

        Before anything is copied, ``eval_history`` records the Eval values ranked and each
        member's exact score (worse start) and near-optimal flag at that moment, so the
        ranking can be checked against the truth (chapter 7).
        """
        truth = self.agent.score_policies(self.agent.greedy_policies())
        exact = np.array([t.score.min() for t in truth])
        evals = exact if self.pbt.ranking == "exact" else self.member_evals()  # step 3
        bottom, top = truncation_selection(evals, self.pbt.truncation)
        lr = self.agent.optimizer.lr
        events = []
        for b in bottom:
            donor = int(self.rng.choice(top))
            factor = float(self.rng.uniform(*self.pbt.perturb))
            self.copy_member(donor, int(b))
            lr[b] = lr[donor] * factor  # step 6, written where the optimizer's step reads it
            events.append({"updates": self.agent.updates, "step": self.agent.step, "member": int(b),
                           "donor": donor, "factor": factor, "lr": float(lr[b]),
                           "eval": float(evals[b]), "donor_eval": float(evals[donor])})
        self.lineage.extend(events)
        self.eval_history["updates"].append(self.agent.updates)
        self.eval_history["eval"].append(evals.tolist())
        self.eval_history["score"].append(exact.tolist())
        self.eval_history["near_optimal"].append([bool(t.near_optimal) for t in truth])
        self.lr_history["updates"].append(self.agent.updates)
        self.lr_history["lr"].append(lr.tolist())
        return events

    def after_iteration(self, agent: DQN) -> bool:
        """Run :meth:`exploit_and_explore` when ``agent`` has just passed a multiple of the PBT
        interval (in updates); :meth:`learn` calls it after every iteration. Returns False."""
        if agent.updates > 0 and agent.updates % self.pbt.interval < agent.config.updates_per_iteration \
                and agent.updates != self._last:
            self._last = agent.updates
            self.exploit_and_explore()
        return False

    def run(self, until: int | None = None, progress: bool = True, **kwargs) -> list[dict]:
        """Train the population; returns the members' histories (:func:`portdock.learn.loop.run`).

        ``stop(pbt)``, if given, is asked right after every evaluation and a true answer
        ends training with the weights just evaluated (say, once the best member counts as
        near-optimal). With ``checkpoint_path`` the whole population (with its lineage and
        the generator of its exploit/explore steps) is saved every ``checkpoint_every`` env
        steps, at the end and on Ctrl-C; :meth:`load` continues it exactly.
        """
        return super().run(until, progress, **kwargs)

    # -- checkpoints -----------------------------------------------------------------
    def state_dict(self) -> dict:
        """The population's state: its :class:`DQN`'s and PBT's own (config, generator, records)."""
        state = self.agent.state_dict()
        state.update(kind="portdock.learn.pbt", pbt=json.dumps(dataclasses.asdict(self.pbt)),
                     pbt_rng=json.dumps(self.rng.bit_generator.state), lineage=json.dumps(self.lineage),
                     lr_history=json.dumps(self.lr_history), eval_history=json.dumps(self.eval_history),
                     pbt_last=int(self._last))
        return state

    def save(self, path):
        """Write the population to ``path`` atomically (see :func:`portdock.learn.checkpoint.save`)."""
        return ckpt.save(self.state_dict(), path)

    @classmethod
    def load(cls, path, env) -> "PBT":
        """Rebuild a population from :meth:`save`'s file, for the same task ``env``."""
        from .state import CHECKPOINT_KEYS

        state = ckpt.load(path, kind="portdock.learn.pbt", task=task_fingerprint(env.unwrapped.model),
                          keys=CHECKPOINT_KEYS + ("pbt", "pbt_rng", "lineage", "lr_history", "eval_history",
                                                  "pbt_last"))
        fields = json.loads(state["pbt"])
        fields = {k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()}
        self = cls.__new__(cls)
        self.pbt = PBTConfig(**fields)
        self.rng = np.random.default_rng()
        self.rng.bit_generator.state = json.loads(state["pbt_rng"])
        self.agent = DQN.from_state_dict(state, env)
        self.config = self.agent.config
        self.lineage = json.loads(state["lineage"])
        self.lr_history = json.loads(state["lr_history"])
        self.eval_history = json.loads(state["eval_history"])
        self._last = int(state["pbt_last"])
        return self

    # -- what the population found -------------------------------------------------
    def best_member(self) -> int:
        """The member with the best final exact score (worst start)."""
        scores = [min(h["eval/score"][-1]) if h["eval/score"] else -np.inf for h in self.histories]
        return int(np.argmax(scores))

    def schedule_of(self, member: int) -> list[tuple[int, float]]:
        """The learning-rate schedule ``[(from_update, lr), ...]`` that ``member`` inherited.

        Walks the lineage backwards: after a copy, the member's past is its donor's past.
        """
        pieces = []
        current, until = member, None
        for ev in reversed(self.lineage):
            if until is not None and ev["updates"] > until:
                continue
            if ev["member"] == current:
                pieces.append((ev["updates"], ev["lr"]))
                current, until = ev["donor"], ev["updates"] - 1
        pieces.append((0, self.lr_history["lr"][0][current]))
        pieces.reverse()
        # a member's own rate is constant between copies, so these pieces are the schedule
        return pieces


def replay_schedule(env, config: DQNConfig, schedule, seeds=(0,), progress: bool = False):
    """Train learners whose learning rate follows ``schedule`` (from :meth:`PBT.schedule_of`).

    ``schedule`` is ``[(from_update, lr), ...]``; after every iteration each learner's
    rate is set to the last entry whose ``from_update`` it has reached. One learner per
    seed in ``seeds`` (an int is one seed), all side by side in one :class:`DQN`.
    Returns ``(agent, histories)``.
    """
    schedule = sorted((int(u), float(lr)) for u, lr in schedule)
    if not schedule or schedule[0][0] != 0:
        raise ValueError("a schedule starts at update 0: [(0, lr0), (u1, lr1), ...]")
    seeds = [seeds] if isinstance(seeds, (int, np.integer)) else list(seeds)
    agent = DQN(env, dataclasses.replace(config, learning_rate=schedule[0][1]), seeds=seeds)
    starts = np.array([u for u, _ in schedule])

    def follow(a: DQN) -> bool:
        a.optimizer.lr[:] = schedule[int(np.searchsorted(starts, a.updates, side="right")) - 1][1]
        return False

    return agent, agent.run(progress=progress, callback=follow)


def late_moments(learners, at) -> tuple[np.ndarray, np.ndarray]:
    """Each member's exact score (worse start) and near-optimal flag at late moments.

    The moments are the update counts ``at`` (PBT rounds, e.g. the last few of
    ``PBT.eval_history["updates"]``) and the end of training. For a :class:`PBT`,
    the scores it recorded at those rounds *before* copying (a member just replaced
    would otherwise be credited with its donor's weights); for a :class:`DQN` (a grid
    without rounds), its first evaluation at or after each update count. Returns
    ``(scores, flags)``, each ``(members, len(at) + 1)``.
    """
    at = [int(u) for u in at]
    if isinstance(learners, PBT):
        histories = learners.histories
        rounds = learners.eval_history["updates"]
        idx = [rounds.index(u) for u in at]
        scores = np.array([learners.eval_history["score"][i] for i in idx]).T.reshape(len(histories), len(at))
        flags = np.array([learners.eval_history["near_optimal"][i] for i in idx]).T.reshape(len(histories), len(at))
    else:
        histories = learners.histories
        idx = [[int(np.searchsorted(h["eval/updates"], u)) for u in at] for h in histories]
        scores = np.array([[min(h["eval/score"][i]) for i in ix] for h, ix in zip(histories, idx)]).reshape(-1, len(at))
        flags = np.array([[h["eval/near_optimal"][i] for i in ix] for h, ix in zip(histories, idx)]).reshape(-1, len(at))
    scores = np.c_[scores, [min(h["eval/score"][-1]) for h in histories]]
    flags = np.c_[flags, [h["eval/near_optimal"][-1] for h in histories]]
    return scores, flags
