"""Population Based Training: what a population costs, and what it reaches against a grid.

Two figures, on the training harbour (``portdock.world.ports.training_harbour()``) under medium
wind with the book's settings (:func:`portdock.learn.presets.book_config`, ``--steps`` env steps
per member):

1. **Cost.** Wall and CPU seconds of a ``--members`` population (:class:`portdock.learn.pbt.PBT`,
   all members in one batched :class:`portdock.learn.dqn.DQN`) against one agent trained for
   the same number of env steps and gradient updates, after an untimed warm-up run; the
   fastest of ``--repeats`` runs of each is shown (one run can be slowed by the machine).
   The target: the population at most 3x one agent's wall time on these 2 cores.
2. **Reach.** For each of ``--seeds`` independent populations, the members' *late score*
   for PBT ranked as in the paper (mean of the last 10 episode returns), PBT ranked by
   the exact score (``ranking="exact"``), and a grid of fixed learning rates spaced
   evenly in log over PBT's initial range, with the same members, steps and updates.
   A member is looked at at five late moments: the last four PBT rounds, *before*
   anything is copied, and the end of training; the grid after the same numbers of
   updates (:func:`portdock.learn.pbt.late_moments`). Its late score is the median of its five exact
   scores (worse start: 1 optimal, 0 uniform-random); printed are the best, median and
   worst member and the share of (member, moment) pairs that are near-optimal (chapter 7
   uses the same measures).

::

    python benchmarks/pbt.py              # 10 members, 3 populations, 20 000 steps: about 2 minutes
    python benchmarks/pbt.py --quick      # 4 members, 1 population, 4 000 steps
    python benchmarks/pbt.py --port bundled --cost-only --steps 20000 --repeats 1   # the marina

Torch runs on one thread. Nothing is asserted, since timings depend on the machine. The
figures go to ``benchmarks/results/pbt.json`` (``pbt_quick.json``, ``pbt_bundled_cost.json``,
... for ``--quick``, ``--port bundled`` and ``--cost-only``; ``--out`` for another file) and
the book's page *Benchmarks*.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

import bench
from portdock import PortDockingEnv, world
from portdock.learn import improved
from portdock.learn.dqn import DQN
from portdock.learn.presets import book_config
from portdock.learn.pbt import PBT, PBTConfig, late_moments

TARGET = 3.0  # the population's wall time over one agent's (the target set; not checked)
ROUNDS = 4  # the late PBT rounds looked at, besides the end of training


def timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, default=10)
    parser.add_argument("--seeds", type=int, default=3, help="independent populations (and grids)")
    parser.add_argument("--steps", type=int, default=20_000, help="env steps per member")
    parser.add_argument("--interval", type=int, default=250, help="gradient updates between exploit steps")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs of the cost figure (fastest kept)")
    parser.add_argument("--quick", action="store_true", help="4 members, 1 population, 4 000 steps")
    parser.add_argument("--port", choices=("harbour", "bundled"), default="harbour",
                        help="'bundled': the paper's task on the marina with the improved learner's settings "
                             "(portdock.learn.improved) instead of the book's on the training harbour")
    parser.add_argument("--cost-only", action="store_true", help="print the cost figure only")
    parser.add_argument("--out", help="results file (default benchmarks/results/pbt[_quick][_bundled][_cost].json)")
    args = parser.parse_args(argv)
    variant = "_".join(v for v, on in (("quick", args.quick), ("bundled", args.port == "bundled"),
                                       ("cost", args.cost_only)) if on)
    record = bench.Record(__file__, argv, variant=variant, out=args.out)
    if args.quick:
        args.members, args.seeds, args.steps, args.repeats = 4, 1, 4_000, 1
    torch.set_num_threads(1)
    if args.port == "bundled":
        env = improved.paper_task()
        config = improved.learner_config("improved", env.unwrapped.port_map, total_steps=args.steps)
        where = "the marina (the paper's task, the improved learner's settings)"
    else:
        env = PortDockingEnv(world.training_harbour(), wind="medium")
        config = book_config(total_steps=args.steps)
        where = "training harbour"
    print(bench.header())
    print(record.setting("task", f"{where}, medium wind, {args.steps:,} env steps per member, interval "
                                 f"{args.interval} updates"))
    print()

    # 1. cost: one agent, then the population, the same steps and updates per member; after
    # an untimed warm-up run, the fastest of --repeats runs of each (fresh objects each time)
    DQN(env, config, seeds=[0]).run(until=2_000, progress=False)
    ones, pops, w1, c1, wp, cp = [], [], [], [], [], []
    for _ in range(args.repeats):
        ones.append(DQN(env, config, seeds=[0]))
        _, w, c = timed(lambda: ones[-1].run(progress=False))
        w1.append(w), c1.append(c)
        pops.append(PBT(env, config, PBTConfig(members=args.members, interval=args.interval, seed=0)))
        _, w, c = timed(lambda: pops[-1].run(progress=False))
        wp.append(w), cp.append(c)
    one, pop = ones[0], pops[0]
    assert pop.agent.updates == one.updates
    w1, c1, wp, cp = min(w1), min(c1), min(wp), min(cp)
    print(record.table(
        [("one agent", w1, c1, "1.00x", "1.00x", ""),
         (f"{args.members} members (PBT)", wp, cp, f"{wp / w1:.2f}x", f"{cp / c1:.2f}x", f"<= {TARGET:g}x")],
        ["run", "wall s", "CPU s", "wall vs one", "CPU vs one", "target"], [None, ".1f", ".1f", None, None, None],
        title=f"Cost: {one.updates} updates per member, fastest of {args.repeats} runs each",
        notes=[f"{args.members} members are {args.members * w1 / wp:.1f}x faster than {args.members} agents "
               "one after another."]))
    print(f"{args.members * w1 / wp:.1f}x faster than {args.members} agents one after another\n")
    if args.cost_only:
        print(f"written to {record.save()}")
        return

    # 2. reach: PBT (paper's ranking), PBT (exact ranking) and the fixed-rate grid
    rates = np.geomspace(*PBTConfig().lr_range, args.members)
    rows = {"PBT, paper": [], "PBT, exact": [], "grid": []}
    for seed in range(args.seeds):
        for arm, ranking in [("PBT, paper", "returns"), ("PBT, exact", "exact")]:
            p = PBT(env, config, PBTConfig(members=args.members, interval=args.interval, seed=seed, ranking=ranking))
            p.run(progress=False)
            rows[arm].append(p)
        grid = DQN(env, config, seeds=[seed * 1000 + i for i in range(args.members)],
                   learning_rates=torch.tensor(rates, dtype=torch.float32))
        grid.run(progress=False)
        rows["grid"].append(grid)
    reach = []
    for arm, runs in rows.items():
        views = [late_moments(r, rows["PBT, exact"][i].eval_history["updates"][-ROUNDS:]) for i, r in enumerate(runs)]
        for seed, (scores, flags) in enumerate(views):
            s = np.median(scores, axis=1)
            reach.append((arm, str(seed), s.max(), np.median(s), s.min(), f"{flags.mean():.0%}"))
        all_s = np.concatenate([np.median(v[0], axis=1) for v in views])
        reach.append((arm, "all", all_s.max(), np.median(all_s), all_s.min(),
                      f"{np.mean([v[1].mean() for v in views]):.0%}"))
    print(record.table(reach, ["arm", "population", "best", "median", "worst", "near-optimal, late"],
                       [None, None, ".3f", ".3f", ".3f", None],
                       title=f"Reach: late score of the members (median over {ROUNDS} late rounds, before copies, "
                             f"and the end; worse start), {args.members} members per arm",
                       notes=[f"Grid rates: {np.array2string(rates, precision=5)}."]))
    print(f"\ngrid rates: {np.array2string(rates, precision=5)}")
    print(f"\nwritten to {record.save()}")


if __name__ == "__main__":
    main()
