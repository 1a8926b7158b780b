"""Env steps, gradient updates and seconds until each learner's greedy policy counts as near-optimal.

Everything runs on the bundled marina (``portdock.world.ports.bundled()``, 2 539 water cells)
under medium wind. The learners:

- ``q``: tabular Q-learning (:func:`portdock.learn.qlearner.train_q_learning`), 128 episodes
  side by side, ``alpha`` from 0.5 to 0.05 over 2e6 env steps, ``epsilon = 0.1``, ``Q0 = 0``;
- ``dqn``: DQN, ``book_config(target="dqn", prioritized=False)``;
- ``ddqn``: Double DQN, ``book_config(prioritized=False)``;
- ``ddqn_per``: Double DQN with prioritized replay, ``book_config()``;
- ``ddqn_per_large``: the same with :func:`portdock.learn.presets.large_port_config`'s changes
  (:data:`portdock.learn.presets.LARGE_PORT`: a (128, 128) network, minibatches of 256, a replay
  memory of 100 000, 4 updates per step of the 16 episodes, ε falling over the first 5 %
  of the budget), a change to the book's settings found to let Double DQN + PER get
  there on this port.

The DQN learners use the book's settings (:func:`portdock.learn.presets.book_config`) with
``total_steps`` set to the budget (``--max-steps``, default 300 000) and ``eval_every``
2 500; ``--set`` changes any other field for all of them (``--set hidden=256,256``). A run
*counts* as near-optimal once its greedy policy has been near-optimal
(:class:`portdock.exact.evaluation.Scorer`: score >= 0.98 and docking probability >= 0.99 from
every start) at 3 evaluations in a row (:func:`portdock.stats.steps_to_threshold`); the
figures are those of the third. Every seed is trained alone, so its seconds are its own;
then all seeds of ``--stacked`` are trained once more stacked in one
:class:`portdock.learn.dqn.DQN` object, to show what ``M`` seeds cost together against one::

    python benchmarks/convergence.py            # full run, about 15 minutes on 2 cores
    python benchmarks/convergence.py --quick    # smoke run, under 2 minutes
    python benchmarks/convergence.py --learners ddqn_per_large --stacked ""   # the target row, about 5 minutes

Seconds are given three ways: ``train s``, the wall clock of collecting and learning
only (``history["eval/seconds"]``; evaluations excluded), ``wall s``, everything since
the start of training, evaluations included, and ``CPU s``, the process's CPU time over
the same span (less sensitive to other programs sharing the cores). Medians treat a seed
that did not get there as slower than every seed that did (a censored sample); a median
that falls on such a seed is "not reached". Torch runs on ``--threads`` threads (default
1: on a loaded 2-core machine, two threads spin against each other and the same run takes
tens of times longer). Nothing is asserted, since timings depend on the machine. The
table goes to ``benchmarks/results/convergence.json`` (``convergence_quick.json`` with
``--quick``; ``--out`` for another file) and the book's page *Benchmarks*.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
import torch

import portdock
from bench import Record, TimedScorer, censored_median, censored_summary, header, load
from bench import run_outcome as outcome
from portdock import world
from portdock.learn.dqn import DQN
from portdock.learn.presets import LARGE_PORT, book_config
from portdock.learn.config import DQNConfig
from portdock.exact.evaluation import CONSECUTIVE, Scorer  # CONSECUTIVE: 3 evaluations in a row
from portdock.learn.qlearner import train_q_learning
from portdock.learn.qlearning import QLearningConfig

WIND = "medium"

#: The learners: name -> (label, changes to book_config, or None for tabular Q-learning)
LEARNERS = {
    "q": ("tabular Q-learning", None),
    "dqn": ("DQN", {"target": "dqn", "prioritized": False}),
    "ddqn": ("Double DQN", {"target": "double", "prioritized": False}),
    "ddqn_per": ("Double DQN + PER", {"target": "double", "prioritized": True}),
    "ddqn_per_large": ("DDQN + PER, large", {"target": "double", "prioritized": True, **LARGE_PORT}),
}
#: The target set for Double DQN + PER (printed, not checked).
TARGET_SECONDS, TARGET_STEPS = 60.0, 200_000


# -- the learners ------------------------------------------------------------------
def run_q_learning(env, scorer: Scorer, seed: int, budget: int, eval_every: int) -> dict:
    """Tabular Q-learning with the recommended settings, stopped once it counts."""
    cfg = QLearningConfig(n_envs=128, total_steps=budget, alpha=0.5, alpha_end=0.05, alpha_fraction=2e6 / budget,
                          epsilon_start=0.1, epsilon_end=0.1, q_init=0.0, eval_every=eval_every,
                          stop_when_near_optimal=True)
    timed = TimedScorer(scorer)  # stop_when_near_optimal stops where the run counts (3 in a row)
    _, h = train_q_learning(env, cfg, seed=seed, progress=False, scorer=timed)
    steps, updates = h["eval/step"], h["eval/updates"]  # one batched table update per step of the 128 episodes
    train = [m[0] - m[2] for m in timed.marks]  # wall clock minus the evaluations so far
    return outcome(steps, updates, h["eval/score"], h["eval/near_optimal"], timed.marks, train, steps[-1])


def dqn_config(learner: str, budget: int, eval_every: int, overrides: dict) -> DQNConfig:
    """The book's settings for ``learner`` with the budget, the eval period and ``--set``."""
    changes = {**LEARNERS[learner][1], "total_steps": budget, "eval_every": eval_every, **overrides}
    return book_config(**changes)


def run_dqn(env, cfg: DQNConfig, seeds: list[int]) -> tuple[list[dict], dict]:
    """Train ``seeds`` in one :class:`DQN` object until all count or the budget ends."""
    w, c = time.perf_counter(), time.process_time()
    timed = TimedScorer(Scorer(env, horizon=cfg.max_episode_steps))
    agent = DQN(env, cfg, seeds=seeds, scorer=timed)
    setup = time.perf_counter() - w, time.process_time() - c
    timed.start()
    agent.run(progress=False, stop_when_near_optimal=True)
    total = {"wall_s": time.perf_counter() - timed.w0, "cpu_s": time.process_time() - timed.c0,
             "train_s": agent.seconds, "steps": agent.step, "updates": agent.updates, "setup_s": setup[0],
             "load": load()}
    M, results = len(seeds), []
    for m, h in enumerate(agent.histories):
        marks = timed.marks[m::M]  # one mark per member per evaluation (all at the end of the one call)
        results.append(outcome(h["eval/step"], h["eval/updates"], h["eval/score"], h["eval/near_optimal"],
                               marks, h["eval/seconds"], agent.step))
    return results, total


# -- the report --------------------------------------------------------------------
def summary_cells(runs: list[dict], key: str, kind: str) -> str:
    """``median [min-max]`` of ``key`` over the runs that got there (the others count as longest)."""
    return censored_summary([r[key] if r["reached"] else None for r in runs], kind)


def print_seed(label: str, seed: int, r: dict) -> None:
    if r["reached"]:
        what = (f"near-optimal at {r['step']:>9,} steps, {r['updates']:>7,} updates, train {r['train_s']:7.1f} s, "
                f"wall {r['wall_s']:7.1f} s, CPU {r['cpu_s']:7.1f} s")
    else:
        what = (f"not reached within {r['end_step']:,} steps (wall {r['end_wall']:.1f} s); best worst-start score "
                f"{r['best']:.3f} {r['best_scores']} at step {r['best_step']:,}")
    print(f"  {label:<20} seed {seed}: {what}  [load {r['load']}]", flush=True)


def parse_overrides(items: list[str]) -> dict:
    """``--set key=value`` pairs as DQNConfig changes, each value cast to its field's type."""
    fields = {f.name: f for f in dataclasses.fields(DQNConfig)}
    base = book_config()
    out = {}
    for item in items:
        key, _, text = item.partition("=")
        if key not in fields:
            raise SystemExit(f"--set: DQNConfig has no field {key!r}")
        default = getattr(base, key)
        if key == "hidden":
            value = tuple(int(v) for v in text.split(",") if v)
        elif isinstance(default, bool):
            value = text.lower() in ("1", "true", "yes")
        elif isinstance(default, (int, float)) and text.lower() != "none":
            value = type(default)(float(text)) if isinstance(default, int) else float(text)
        elif text.lower() == "none":
            value = None
        else:
            value = text
        out[key] = value
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a smoke run: 2 seeds, small budgets")
    parser.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 per learner (default 5)")
    parser.add_argument("--learners", default=",".join(LEARNERS), help=f"comma-separated subset of {','.join(LEARNERS)}")
    parser.add_argument("--max-steps", type=int, default=None,
                        help="env-step budget of each DQN learner per seed (default 100 000; quick 10 000)")
    parser.add_argument("--q-max-steps", type=int, default=None,
                        help="env-step budget of tabular Q-learning (default 3 000 000; quick 2 000 000)")
    parser.add_argument("--eval-every", type=int, default=2_500, help="DQN env steps between evaluations")
    parser.add_argument("--q-eval-every", type=int, default=25_000, help="Q-learning env steps between evaluations")
    parser.add_argument("--stacked", default="ddqn_per",
                        help="learners whose seeds are also run stacked in one DQN object ('' for none)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="change a DQNConfig field for every DQN learner, e.g. hidden=256,256 (repeatable)")
    parser.add_argument("--threads", type=int, default=1, help="torch.set_num_threads (default 1)")
    parser.add_argument("--out", help="results file (default benchmarks/results/convergence[_quick].json)")
    args = parser.parse_args(argv)
    record = Record(__file__, argv, variant="quick" if args.quick else "", out=args.out)
    learners = [x for x in args.learners.split(",") if x]
    for x in learners:
        if x not in LEARNERS:
            raise SystemExit(f"unknown learner {x!r}; choose from {', '.join(LEARNERS)}")
    n_seeds = 2 if args.quick and args.seeds == 5 else args.seeds
    budget = args.max_steps or (10_000 if args.quick else 300_000)
    q_budget = args.q_max_steps or (2_000_000 if args.quick else 3_000_000)
    stacked = [x for x in args.stacked.split(",") if x and x in learners and x != "q"] if n_seeds > 1 else []
    stack_seeds = list(range(n_seeds))
    overrides = parse_overrides(args.set)
    torch.set_num_threads(args.threads)

    env = portdock.PortDockingEnv(world.bundled(), wind=WIND)
    model = env.model
    print(header())
    print(record.setting("map", f"{model.port_map.name} {model.shape[0]}x{model.shape[1]}, "
                                f"{len(model.water_states())} water cells, wind {WIND}, expansion depth {model.depth}, "
                                f"starts {model.port_map.starts}"))
    base = dqn_config("ddqn_per", budget, args.eval_every, overrides)
    print(record.setting("DQN", f"book_config(total_steps={budget:,}, eval_every={args.eval_every:,}"
                                + "".join(f", {k}={v!r}" for k, v in overrides.items()) + ")"))
    print(f"          hidden {base.hidden}, lr {base.learning_rate}, batch {base.batch_size}, buffer "
          f"{base.buffer_size:,}, n_envs {base.n_envs}, {base.updates_per_iteration} updates per step of the "
          f"n_envs episodes, target period {base.target_update_period}, shaping {base.shaping} "
          f"({base.potential}), exploring starts {base.exploring_starts}, train episodes "
          f"{base.train_episode_steps}, epsilon {base.epsilon_start}->{base.epsilon_end} over "
          f"{base.epsilon_fraction:.0%} of the budget")
    print(record.setting("Q-learn", f"n_envs 128, alpha 0.5 -> 0.05 over 2e6 steps, epsilon 0.1, Q0 0, budget "
                                    f"{q_budget:,}, eval every {args.q_eval_every:,}"))
    print(f"counts  : near-optimal at {CONSECUTIVE} evaluations in a row; seeds {list(range(n_seeds))}, each alone\n",
          flush=True)

    scorer = Scorer(env)  # value iteration once; tabular runs reuse it
    table = {}
    for name in learners:
        label = LEARNERS[name][0]
        runs = []
        for seed in range(n_seeds):
            if name == "q":
                r = run_q_learning(env, scorer, seed, q_budget, args.q_eval_every)
            else:
                (r,), total = run_dqn(env, dqn_config(name, budget, args.eval_every, overrides), [seed])
                r["total"] = total
            print_seed(label, seed, r)
            runs.append(r)
        table[name] = runs

    stack_rows = []
    for name in stacked:
        cfg = dqn_config(name, budget, args.eval_every, overrides)
        results, total = run_dqn(env, cfg, stack_seeds)
        for seed, r in zip(stack_seeds, results):
            print_seed(f"{LEARNERS[name][0]} (stacked)", seed, r)
        stack_rows.append((name, results, total))

    # -- the table ---------------------------------------------------------------
    print(f"\nUntil the greedy policy counts as near-optimal ({CONSECUTIVE} evaluations in a row), median "
          f"[min-max] over {n_seeds} seed(s), each alone; n.r. = not reached:")
    rows = []
    for name, runs in table.items():
        missed = [r for r in runs if not r["reached"]]
        best = ""
        if missed:
            b = max(missed, key=lambda r: (r["best"], r["best_mean"]))
            best = f"{b['best']:.3f} @ {b['best_step']:,} (of {b['end_step']:,})"
        loads = sorted({r["load"] for r in runs}, key=float)
        rows.append((LEARNERS[name][0], f"{len(runs) - len(missed)}/{len(runs)}",
                     *(summary_cells(runs, key, kind) for key, kind in (("step", "int"), ("updates", "int"),
                                                                        ("train_s", "s"), ("wall_s", "s"), ("cpu_s", "s"))),
                     best, f"{loads[0]}-{loads[-1]}"))
    notes = []
    for name, runs in table.items():
        if all(not r["reached"] for r in runs):
            b = max(runs, key=lambda r: (r["best"], r["best_mean"]))
            notes.append(f"{LEARNERS[name][0]}: not reached within {b['end_step']:,} steps by any seed; best "
                         f"worst-start score {b['best']:.3f} {b['best_scores']} at step {b['best_step']:,}")
    for name in ("ddqn_per", "ddqn_per_large"):
        if name not in table:
            continue
        runs = table[name]
        med_s = censored_median([r["wall_s"] if r["reached"] else None for r in runs])
        med_n = censored_median([r["step"] if r["reached"] else None for r in runs])
        verdict = "met" if med_s <= TARGET_SECONDS and med_n <= TARGET_STEPS else "NOT met"
        notes.append(f"target: {LEARNERS[name][0]} median <= {TARGET_SECONDS:.0f} s and <= {TARGET_STEPS:,} env "
                     f"steps: {verdict} (median {censored_summary([med_s], 's')} s wall, "
                     f"{censored_summary([med_n])} steps)")
    print(record.table(rows, ["learner", "reached", "env steps", "updates", "train s", "wall s", "CPU s",
                              "best worst-start score @ step (n.r. seeds)", "load"],
                       title=f"Until the greedy policy counts as near-optimal ({CONSECUTIVE} evaluations in a row), "
                             f"median [min-max] over {n_seeds} seed(s), each alone; n.r. = not reached",
                       notes=notes))
    for note in notes:
        print(note)

    # -- stacked vs alone --------------------------------------------------------------
    for name, results, total in stack_rows:
        M = len(stack_seeds)
        solo = table[name][:M]
        print(f"\n{LEARNERS[name][0]}: seeds {stack_seeds} stacked in one DQN object vs each alone (the stacked "
              f"run stops once all {M} count, or at the budget):")
        print(f"  stacked : {total['steps']:,} env steps per seed, {total['updates']:,} updates, train "
              f"{total['train_s']:.1f} s, wall {total['wall_s']:.1f} s, CPU {total['cpu_s']:.1f} s, "
              f"+ {total['setup_s']:.1f} s setup  [load {total['load']}]")
        walls = [r["total"]["wall_s"] for r in solo]
        print(f"  alone   : {M} runs one after another: wall {sum(walls):.1f} s in all, CPU "
              f"{sum(r['total']['cpu_s'] for r in solo):.1f} s (median run {np.median(walls):.1f} s wall)")
        per_k_stacked = 1000 * total["train_s"] / total["steps"]
        per_k_alone = np.median([1000 * r["total"]["train_s"] / r["total"]["steps"] for r in solo])
        print(f"  train s per 1 000 env steps of every seed: stacked {per_k_stacked:.2f} s for {M} seeds, alone "
              f"{per_k_alone:.2f} s for one (median): {M} seeds stacked cost {per_k_stacked / per_k_alone:.2f}x "
              f"one seed, {M * per_k_alone / per_k_stacked:.1f}x less than {M} runs alone")
        cpu_k_stacked = 1000 * total["cpu_s"] / total["steps"]
        cpu_k_alone = np.median([1000 * r["total"]["cpu_s"] / r["total"]["steps"] for r in solo])
        print(f"  CPU s per 1 000 env steps of every seed (evaluations included): stacked {cpu_k_stacked:.2f} s for "
              f"{M} seeds, alone {cpu_k_alone:.2f} s for one (median): {cpu_k_stacked / cpu_k_alone:.2f}x one seed")
        same = sum(a["reached"] == b["reached"] and a.get("step") == b.get("step") for a, b in zip(results, solo))
        print(f"  members that count at the same step as when trained alone (or miss alike): {same}/{M}")
    print(f"\nwritten to {record.save()}")

if __name__ == "__main__":
    main()
