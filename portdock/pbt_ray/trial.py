"""What runs on Ray: the member trainable, the scheduler and the driver's recorder.

Ray is imported inside the functions only, so importing :mod:`portdock.pbt_ray` never
imports it. Introduced in chapter 7, *Population Based Training*.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import torch

from ..files import atomic_write_text
from ..learn.dqn import DQN
from ..learn.config import DQNConfig
from ..learn.pbt import PBTConfig, truncation_selection

INSTALL = "pip install -e '.[ray]' (or pip install -r requirements-ray.txt)"


def import_tune():
    """``(tune, PopulationBasedTraining)``, or one clear line saying what to install."""
    try:
        from ray import tune
        from ray.tune.schedulers import PopulationBasedTraining
    except ImportError:
        raise ImportError(f"the Ray backend of PBT needs Ray Tune, which is not installed: {INSTALL}") from None
    return tune, PopulationBasedTraining


class PerturbLearningRate:
    """Step 6 as Ray's ``custom_explore_fn``: the copied rate times a factor from U[low, high]."""

    def __init__(self, perturb=(0.8, 1.2), seed: int = 0):
        self.low, self.high = perturb
        self.rng = np.random.default_rng([seed, 8])

    def __call__(self, config: dict) -> dict:
        factor = float(self.rng.uniform(self.low, self.high))
        return {**config, "lr": config["lr"] * factor, "factor": factor}

    def __repr__(self) -> str:
        return f"PerturbLearningRate(U[{self.low}, {self.high}])"


def scheduler(pbt: PBTConfig, metric: str):
    """Ray's PBT, synchronous, whose selection is :func:`truncation_selection` (ties by member)."""
    _, PopulationBasedTraining = import_tune()

    class TruncationPBT(PopulationBasedTraining):
        def _quantiles(self):
            trials = sorted((t for t, s in self._trial_state.items() if s.last_score is not None
                             and not np.isnan(s.last_score) and not t.is_finished()), key=lambda t: t.config["member"])
            if len(trials) < 2:
                return [], []
            bottom, top = truncation_selection([self._trial_state[t].last_score for t in trials], pbt.truncation)
            return [trials[i] for i in bottom], [trials[i] for i in top]

        def choose_trial_to_run(self, tune_controller):
            # after a resume Ray counts rounds from the first again, and once every member stands
            # at the current round it would wait for a round that never comes: set the next one
            live = [s.last_train_time for t, s in self._trial_state.items() if not t.is_finished()]
            if live and min(live) >= self._next_perturbation_sync:
                self._next_perturbation_sync = min(live) + self._perturbation_interval
            return super().choose_trial_to_run(tune_controller)

        def _get_new_config(self, trial, trial_to_clone):
            config, operations = super()._get_new_config(trial, trial_to_clone)
            # the copy keeps its own identity: member, seed and the record of its donor
            config.update(member=trial.config["member"], seed=trial.config["seed"],
                          donor=trial_to_clone.config["member"])
            return config, operations

    return TruncationPBT(time_attr="round_updates", metric=metric, mode="max", perturbation_interval=pbt.interval,
                         quantile_fraction=pbt.truncation, custom_explore_fn=PerturbLearningRate(pbt.perturb, pbt.seed),
                         synch=True, log_config=False)


_MEMBER = None


def new_agent(env, c: dict) -> DQN:
    """A fresh member's one-learner :class:`DQN`: the trial's config, seed and rate (step 1)."""
    return DQN(env, DQNConfig.from_json(c["dqn"]), seeds=[c["seed"]], learning_rates=[c["lr"]])


def train_round(agent: DQN, c: dict) -> bool:
    """Train ``agent`` up to the next multiple of ``c["interval"]`` updates (step 2); True if it got there.

    The trial's rate is written into the optimizer first, so it is the one Adam applies
    (Ray #62173); an evaluation that fell due at the round is made before training, after
    any copy, as :meth:`portdock.learn.pbt.PBT.run` makes it.
    """
    cfg = agent.config
    agent.optimizer.lr[0] = c["lr"]
    h = agent.histories[0]
    if agent.step // cfg.eval_every * cfg.eval_every > (h["eval/step"] or [0])[-1]:
        agent.evaluate(0.0)
    target = (agent.updates // c["interval"] + 1) * c["interval"]
    agent.run(progress=False, callback=lambda a: a.updates >= target)
    return agent.updates >= target


def last_eval(agent: DQN, episodes: int) -> float:
    """*Eval* of step 3: the mean of the member's last ``episodes`` episode returns (-inf before any)."""
    returns = agent.histories[0]["charts/episodic_return"][-episodes:]
    return float(np.mean(returns)) if returns else -np.inf


def report(agent: DQN, c: dict, at_round: bool, copied, reported: dict) -> dict:
    """A Tune step's result: *Eval*, the exact score of the greedy policy, the rate, any copy, the new history."""
    h = agent.histories[0]
    score = agent.score_policies(agent.greedy_policies())[0]
    return {"member": c["member"], "updates": agent.updates, "step": agent.step,
            "round_updates": agent.updates // c["interval"] * c["interval"], "at_round": at_round,
            "eval": last_eval(agent, c["eval_episodes"]), "score": float(score.score.min()),
            "near_optimal": bool(score.near_optimal), "lr": float(agent.optimizer.lr[0]),
            "copied": copied, "history": {k: v[reported[k]:] for k, v in h.items()},
            "done": agent.step >= agent.config.total_steps}


def adopt(agent: DQN, c: dict, meta: dict):
    """After a restore: a copy of another member (step 5) gets this member's own random streams.

    Returns the record of the copy (None if the checkpoint was the member's own). Either
    way the trial's (perturbed) rate replaces the one in the donor's optimizer state.
    """
    copied = None
    if meta["member"] != c["member"]:
        agent.rngs[0] = np.random.default_rng([c["seed"], 1, agent.updates])
        agent.replay.rngs[0] = np.random.default_rng([c["seed"], 2, agent.updates])
        agent.seeds = [c["seed"]]
        copied = {"donor": meta["member"], "updates": agent.updates, "step": agent.step,
                  "factor": c.get("factor"), "lr": c["lr"], "donor_eval": meta["eval"]}
    agent.optimizer.lr[0] = c["lr"]
    return copied


def member_class():
    """The Tune ``Trainable`` of one member (made on first use, as it needs Ray)."""
    global _MEMBER
    if _MEMBER is not None:
        return _MEMBER
    tune, _ = import_tune()

    class Member(tune.Trainable):
        """One PBT member: a one-learner :class:`DQN` trained ``interval`` updates per step."""

        def setup(self, config, env=None):
            torch.set_num_threads(1)
            self.env, self.agent, self.copied = env, None, None

        def reset_config(self, new_config):
            self.agent, self.copied = None, None  # a reused actor: rebuilt or restored before training
            return True

        def step(self):
            if self.agent is None:  # a fresh member (a restore fills the agent in)
                self.agent = new_agent(self.env, self.config)
                self.reported = {k: 0 for k in self.agent.histories[0]}
            at_round = train_round(self.agent, self.config)
            result = report(self.agent, self.config, at_round, self.copied, self.reported)
            self.reported = {k: len(v) for k, v in self.agent.histories[0].items()}
            self.copied = None
            return result

        def save_checkpoint(self, checkpoint_dir):
            self.agent.save(Path(checkpoint_dir) / "member.pt")
            meta = {"member": self.config["member"], "reported": self.reported,
                    "eval": last_eval(self.agent, self.config["eval_episodes"])}
            atomic_write_text(Path(checkpoint_dir) / "member.json", json.dumps(meta))

        def load_checkpoint(self, checkpoint_dir):
            meta = json.loads((Path(checkpoint_dir) / "member.json").read_text())
            self.agent = DQN.load(Path(checkpoint_dir) / "member.pt", self.env)
            self.reported = meta["reported"]  # what was reported before the save: report only what is new
            self.copied = adopt(self.agent, self.config, meta)

    _MEMBER = Member
    return Member


def recorder(file: Path):
    """A Tune callback that appends every member's report to ``file`` (on the driver, in order)."""
    from ray import tune

    keys = ("member", "updates", "step", "at_round", "eval", "score", "near_optimal", "lr", "copied", "history", "done")

    class Recorder(tune.Callback):
        def on_trial_result(self, iteration, trials, trial, result, **info):
            if result["member"] != trial.config["member"]:
                raise RuntimeError(f"trial of member {trial.config['member']} reported as member {result['member']}")
            with open(file, "ab+") as f:  # one line per report, flushed: a killed driver loses none
                f.seek(0, os.SEEK_END)
                if f.tell() and (f.seek(-1, os.SEEK_END), f.read(1))[1] != b"\n":
                    f.write(b"\n")  # a line cut short by a killed driver stays apart (and is skipped)
                f.write(json.dumps({k: result[k] for k in keys}).encode() + b"\n")

    return Recorder()


