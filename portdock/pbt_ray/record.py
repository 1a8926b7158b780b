"""The record of a Ray population, in the format of the in-process :class:`portdock.learn.pbt.PBT`.

Introduced in chapter 7, *Population Based Training*.
"""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np

from ..learn.config import DQNConfig
from ..learn.pbt import PBT, PBTConfig


def initial_rates(pbt: PBTConfig) -> np.ndarray:
    """Step 1: the members' initial rates, the very draw :class:`PBT` makes (its seeds: ``seed * 1000 + m``)."""
    rng = np.random.default_rng([pbt.seed, 7])
    return np.exp(rng.uniform(np.log(pbt.lr_range[0]), np.log(pbt.lr_range[1]), size=pbt.members))


class RayPBT(PBT):
    """A finished Ray population as a :class:`PBT` record (no learners are held).

    ``lineage``, ``lr_history``, ``eval_history`` and ``histories`` have the
    in-process format, so :meth:`PBT.schedule_of`, :meth:`PBT.best_member` and
    :func:`portdock.learn.pbt.late_moments` apply. :meth:`to_json` / :meth:`from_json` store it.
    """

    def __init__(self, pbt: PBTConfig, config: DQNConfig, reports: dict):
        self.pbt, self.config = pbt, config
        metric = "score" if pbt.ranking == "exact" else "eval"
        kept = {m: without_rollbacks(reports.get(m, [])) for m in range(pbt.members)}
        rounds = sorted(set.intersection(*[{r["updates"] for r in rs if r["at_round"] and not r["done"]}
                                           for rs in kept.values()]))
        at = {(m, r["updates"]): r for m, rs in kept.items() for r in rs}
        self.lineage, rates = [], [initial_rates(pbt).tolist()]
        self.eval_history = {"updates": rounds, "eval": [], "score": [], "near_optimal": []}
        for u in rounds:
            row = [at[m, u] for m in range(pbt.members)]
            for key, name in (("eval", metric), ("score", "score"), ("near_optimal", "near_optimal")):
                self.eval_history[key].append([r[name] for r in row])
            rates.append(list(rates[-1]))
            for m, rs in kept.items():  # a copy made at round u shows in the member's next report
                for r in rs:
                    if r["copied"] and r["copied"]["updates"] == u:
                        d = r["copied"]
                        self.lineage.append({"updates": u, "step": d["step"], "member": m, "donor": d["donor"],
                                             "factor": d["factor"], "lr": d["lr"], "eval": at[m, u][metric],
                                             "donor_eval": at[d["donor"], u][metric]})
                        rates[-1][m] = d["lr"]
        self.lr_history = {"updates": [0] + rounds, "lr": rates}
        histories = [{} for _ in range(pbt.members)]
        for m, rs in kept.items():
            for r in rs:
                for k, v in r["history"].items():
                    histories[m].setdefault(k, []).extend(v)
        last = [rs[-1] for rs in kept.values() if rs]
        self.agent = SimpleNamespace(histories=histories, members=pbt.members, updates=max(r["updates"] for r in last),
                                     step=max(r["step"] for r in last))
        self.reports = kept

    def to_json(self, drop=()) -> str:
        """The record as JSON: the members' reports it is made of, and the configs.

        ``drop`` names history keys left out (``"charts/episodic_return"``, say, for a
        smaller file); a record rebuilt from it has none of those entries.
        """
        reports = {str(m): [{**r, "history": {k: v for k, v in r["history"].items() if k not in drop}} for r in rs]
                   for m, rs in self.reports.items()}
        return json.dumps({"pbt": {**vars(self.pbt)}, "config": self.config.to_json(), "reports": reports})

    @classmethod
    def from_json(cls, text: str) -> "RayPBT":
        """Rebuild a record from :meth:`to_json`."""
        data = json.loads(text)
        pbt = PBTConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in data["pbt"].items()})
        return cls(pbt, DQNConfig.from_json(data["config"]), {int(m): rs for m, rs in data["reports"].items()})


def without_rollbacks(reports: list) -> list:
    """A member's reports in order, minus those undone by a restore to an earlier checkpoint."""
    kept = []
    for r in reports:
        while kept and kept[-1]["updates"] >= r["updates"]:
            kept.pop()  # the member went back to an earlier checkpoint: what followed it never happened
        kept.append(r)
    return kept
