"""The paper task from the environment's reward alone: which learning levers help the table learner.

Every row trains the same seeds, stacked in one :class:`portdock.learn.dqn.DQN` object, on the
paper task (:func:`portdock.learn.improved.paper_task`: the bundled marina, medium wind, zones
drawn with ``wind_seed=0``, collision -50) with no help of any kind: no shaping, no chart
values, episodes from the map's own starts; only the last two rows, named ``help_...``, are
labelled conditions with help, for scale. The base row is
:func:`portdock.learn.presets.reward_alone_config` (Double DQN + PER on the table network,
plain SGD at α = 0.5, squared error, ε from 1 to 0.1 over the first 5 %, 8 updates of 64 per step of the 16 episodes, a
target copy every 50 updates); every other row changes one lever (``--variants`` picks
them). A run counts as near-optimal once its greedy policy is near-optimal at 3 evaluations
in a row (score >= 0.98 and docking >= 0.99 from both starts, on the environment's own
reward); its steps are those of the third. Training stops once every seed counts::

    python benchmarks/reward_alone.py                     # every lever, 3 seeds: about an hour on 2 cores
    python benchmarks/reward_alone.py --variants base,alpha_02 --seeds 2
    python benchmarks/reward_alone.py --quick             # smoke run, about a minute

The reward scale (every reward multiplied by 0.1 or 10; the exact scores are unchanged by it)
goes to a file of its own too::

    python benchmarks/reward_alone.py --variants reward_x01,reward_x10 --out benchmarks/results/reward_alone_scale.json

The baselines' learning rates (DQN and Double DQN at the ends of PBT's range) go to a file
of their own, so that the two halves can run side by side::

    python benchmarks/reward_alone.py --variants dqn,dqn_alpha_025,dqn_alpha_075,uniform_alpha_025,uniform_alpha_075 \
        --out benchmarks/results/reward_alone_baselines.json

Medians count a seed that never got there as slower than every seed that did (``n.r.``:
the median is not reached). The rows run one after another, each alone, so their seconds
are their own. The table goes to ``benchmarks/results/reward_alone.json`` and the book's
page *Benchmarks*.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from bench import Record, censored_summary, header
from portdock.exact.evaluation import first_near_optimal
from portdock.learn.dqn import DQN
from portdock.learn.improved import ARM_CHANGES, paper_task
from portdock.learn.presets import reward_alone_config

#: Each row: what it changes in reward_alone_config(), and why it is tried.
VARIANTS = {
    "base": ({}, "reward_alone_config()"),
    "alpha_02": ({"learning_rate": 0.2 * 64}, "SGD at α = 0.2 instead of 0.5"),
    "alpha_075": ({"learning_rate": 0.75 * 64}, "SGD at α = 0.75, the top of PBT's range"),
    "replay_4": ({"updates_per_iteration": 4}, "half the replay ratio: 4 updates per step"),
    "replay_2": ({"updates_per_iteration": 2}, "a quarter of it: 2 updates per step (the book's DQNs)"),
    "replay_16": ({"updates_per_iteration": 16}, "twice the replay ratio: 16 updates per step"),
    "huber_1": ({"huber_delta": 1.0}, "the Huber loss at δ = 1 (collisions clipped)"),
    "target_250": ({"target_update_period": 250}, "a target copy every 250 updates (5 times less often)"),
    "target_1000": ({"target_update_period": 1_000}, "a target copy every 1 000 updates"),
    "target_soft": ({"target_tau": 0.02}, "soft target updates, τ = 0.02 after every update (the time constant of a copy every 50)"),
    "target_soft_0004": ({"target_tau": 1 / 250}, "soft target updates, τ = 0.004 (the time constant of a copy every 250)"),
    "n_step_3": ({"n_step": 3}, "3-step returns (cut at termination, bootstrapped at the time limit)"),
    "n_step_10": ({"n_step": 10}, "10-step returns"),
    "epsilon_constant": ({"epsilon_start": 0.1, "epsilon_end": 0.1}, "a constant ε = 0.1 (no falling ε)"),
    "exploring_starts": ({"exploring_starts": True, "start_share": 0.5, "train_episode_steps": 100},
                         "half the episodes at random water cells, 100-step episodes"),
    "uniform": ({"prioritized": False}, "uniform replay (Double DQN)"),
    "adam": ({"optimizer": "adam", "learning_rate": 1e-2}, "Adam at 1e-2 instead of SGD"),
    # the baselines' learning rate: DQN and Double DQN (uniform replay) at the ends of PBT's range
    "dqn": ({"target": "dqn", "prioritized": False}, "DQN (the target of eq. (3), uniform replay)"),
    "dqn_alpha_025": ({"target": "dqn", "prioritized": False, "learning_rate": 0.25 * 64}, "DQN at α = 0.25"),
    "dqn_alpha_075": ({"target": "dqn", "prioritized": False, "learning_rate": 0.75 * 64}, "DQN at α = 0.75"),
    "uniform_alpha_025": ({"prioritized": False, "learning_rate": 0.25 * 64}, "Double DQN at α = 0.25"),
    "uniform_alpha_075": ({"prioritized": False, "learning_rate": 0.75 * 64}, "Double DQN at α = 0.75"),
    # the reward scale: every reward of the task multiplied by a constant (see REWARD_SCALES)
    "reward_x01": ({}, "every reward x 0.1 (berth +1, collision -5, step -0.01): values and gaps 10 x smaller"),
    "reward_x10": ({}, "every reward x 10 (berth +100, collision -500): the Huber threshold of 100 then clips"),
    # not the reward alone: labelled conditions with help, for scale
    "help_distance": ({"shaping": 1.0, "potential": "distance"},
                      "HELP from the map's geometry: shaping by the water distance to the berth"),
    "help_chart_q": ({"shaping": 1.0, "potential": "chart_q"},
                     "HELP from a solved model: residual on the windless plan's action values"),
}


#: The rows that train on the task with every reward (berth, step, collision, expansion layers)
#: multiplied by a constant. The optimal policy is the same, and so is every exact score:
#: ``(G_pi - G_rand) / (G_star - G_rand)`` does not change when all returns are multiplied by
#: the same positive number (a test checks it), so these rows are scored on their own reward
#: exactly as the others are on theirs. What changes is the learner's arithmetic: the size of
#: the errors against the Huber threshold and the gradient clipping, and of the values
#: against the table's start near 0.
REWARD_SCALES = {"reward_x01": 0.1, "reward_x10": 10.0}


def task_of(env, name: str):
    """The task row ``name`` trains on: ``env``, or ``env`` with every reward scaled (:data:`REWARD_SCALES`)."""
    if name not in REWARD_SCALES:
        return env
    import dataclasses

    from portdock.world.env import PortDockingEnv

    u, c = env.unwrapped, REWARD_SCALES[name]
    rewards = u.model.rewards
    scaled = dataclasses.replace(rewards, **{f.name: c * getattr(rewards, f.name) for f in dataclasses.fields(rewards)})
    return PortDockingEnv(u.port_map, wind=u.wind, expansion_depth=u.expansion_depth, rewards=scaled)


def run_variant(env, name: str, seeds: list[int], budget: int) -> tuple:
    """Train ``seeds`` with variant ``name``; return (hits, best worst-start scores, wall seconds)."""
    changes = {**ARM_CHANGES["ddqn_per"], "total_steps": budget, **VARIANTS[name][0]}
    cfg = reward_alone_config(**changes)
    env = task_of(env, name)
    t0 = time.perf_counter()
    agent = DQN(env, cfg, seeds=seeds)
    agent.run(progress=False, stop_when_near_optimal=True)
    seconds = time.perf_counter() - t0
    hits = [first_near_optimal(h) for h in agent.histories]
    best = [max(min(s) for s in h["eval/score"]) for h in agent.histories]
    return [None if h is None else int(h["step"]) for h in hits], best, seconds


def main(argv=None) -> None:
    """Run the rows named by ``--variants`` one after another and print (and keep) their figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", default=",".join(VARIANTS), help=f"rows to run, from {', '.join(VARIANTS)}")
    parser.add_argument("--seeds", type=int, default=3, help="seeds per row (default 3)")
    parser.add_argument("--budget", type=int, default=500_000, help="env steps per learner (default 500 000)")
    parser.add_argument("--quick", action="store_true", help="a smoke run: base only, 2 seeds, 20 000 steps")
    parser.add_argument("--out", help="results file (default benchmarks/results/reward_alone[_quick].json)")
    args = parser.parse_args(argv)
    names = ["base"] if args.quick else [v for v in args.variants.split(",") if v]
    unknown = [v for v in names if v not in VARIANTS]
    if unknown:
        raise SystemExit(f"unknown variant {unknown[0]!r}; choose from {', '.join(VARIANTS)}")
    if args.seeds < 1 or args.budget < 10_000:
        raise SystemExit("give --seeds >= 1 and --budget >= 10000")
    seeds = list(range(2 if args.quick else args.seeds))
    budget = 20_000 if args.quick else args.budget
    record = Record(__file__, argv, variant="quick" if args.quick else "", out=args.out)
    env = paper_task()
    print(header())
    print(record.setting("task", "paper_task(): the bundled marina, medium wind, wind_seed 0, collision -50; "
                                 "no shaping, no chart values, the map's own starts"))
    print(record.setting("budget", f"{budget:,} env steps per learner, seeds {seeds}, stopped once all count"))
    rows = []
    record.data["runs"] = {}  # each row's seeds: env steps to near-optimal (None: not reached), best score
    for name in names:
        hits, best, seconds = run_variant(env, name, seeds, budget)
        record.data["runs"][name] = {"seeds": seeds, "steps": hits, "best_score": [round(b, 4) for b in best]}
        rows.append((name, VARIANTS[name][1], f"{sum(h is not None for h in hits)} of {len(seeds)}",
                     censored_summary(hits), float(np.median(best)), seconds))
        print(f"{name}: hits {hits}, best worst-start scores {np.round(best, 3).tolist()}, {seconds:.0f} s",
              flush=True)
    print(record.table(rows, ["variant", "change", "near-optimal", "env steps", "median best score", "wall s"],
                       ["", "", "", "", ".3f", ".0f"], title="Double DQN + PER on the table, reward alone",
                       notes=["env steps: median [min-max] to near-optimal at 3 evaluations in a row; "
                              "n.r. = not reached within the budget"]))
    print(f"\nwritten to {record.save()}")


if __name__ == "__main__":
    sys.exit(main())
