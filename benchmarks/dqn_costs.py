"""CPU milliseconds of one :meth:`portdock.learn.dqn.DQN.collect` and one :meth:`~portdock.learn.dqn.DQN.update`.

The book's settings (:func:`portdock.learn.presets.book_config`: MLP (64, 64), batch 64, 16 envs
per learner, 2 updates per iteration), medium wind, for ``M`` learners stacked in one
:class:`portdock.learn.dqn.DQN`. Each learner first runs 11 000 env steps, so its replay
memory (10 000) is full and wrapping; then ``--iters`` collects and ``--iters`` updates
are timed by the process's CPU time (``time.process_time``, less sensitive than the
wall clock to other programs on the cores), best of ``--repeats``::

    python benchmarks/dqn_costs.py                       # Double DQN + PER, M = 1 and 5
    python benchmarks/dqn_costs.py --plain --members 1 5 # DQN with uniform replay
    python benchmarks/dqn_costs.py --port bundled --members 1

An iteration is one collect (16 env steps per learner) and two updates. Also timed: the
Q-values of every state for every learner (``DQN.action_values``), the table that each
evaluation scores and each copy into the target network refreshes. Torch runs on one
thread. Nothing is asserted, since timings depend on the machine. The figures go to
``benchmarks/results/dqn_costs.json`` (``dqn_costs_bundled.json``, ``dqn_costs_plain.json``, ...
for ``--port bundled`` and ``--plain``; ``--out`` for another file) and the book's page
*Benchmarks*.
"""

from __future__ import annotations

import argparse
import time

import torch

import bench
import portdock
from portdock import world
from portdock.learn.dqn import DQN
from portdock.learn.presets import book_config


def costs(env, cfg, members: int, iters: int, repeats: int) -> tuple[float, float, float]:
    """Best-of-``repeats`` CPU ms of one collect, one update and one all-state table, for ``members`` learners."""
    agent = DQN(env, cfg, seeds=list(range(members)))
    agent.run(until=11_000, progress=False)
    collect, update = [], []
    for _ in range(repeats):
        c = time.process_time()
        for _ in range(iters):
            agent.collect()
        collect.append((time.process_time() - c) / iters * 1e3)
        c = time.process_time()
        for _ in range(iters):
            agent.update()
        update.append((time.process_time() - c) / iters * 1e3)
    tables = []
    for _ in range(repeats):
        c = time.process_time()
        for _ in range(max(1, iters // 10)):
            agent.action_values()
        tables.append((time.process_time() - c) / max(1, iters // 10) * 1e3)
    return min(collect), min(update), min(tables)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, nargs="+", default=[1, 5], help="learners stacked (default 1 5)")
    parser.add_argument("--port", choices=("harbour", "bundled"), default="harbour")
    parser.add_argument("--plain", action="store_true", help="DQN with uniform replay instead of Double DQN + PER")
    parser.add_argument("--iters", type=int, default=300, help="calls timed per repeat (default 300)")
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats, the best is shown (default 5)")
    parser.add_argument("--out", help="results file (default benchmarks/results/dqn_costs[_PORT][_plain].json)")
    args = parser.parse_args(argv)
    variant = "_".join(v for v in ("bundled" if args.port == "bundled" else "", "plain" if args.plain else "") if v)
    record = bench.Record(__file__, argv, variant=variant, out=args.out)
    torch.set_num_threads(1)
    port_map = world.training_harbour() if args.port == "harbour" else world.bundled()
    env = portdock.PortDockingEnv(port_map, wind="medium")
    changes = {"target": "dqn", "prioritized": False} if args.plain else {}
    cfg = book_config(total_steps=100_000, **changes)
    name = "DQN" if args.plain else "Double DQN + PER"
    print(bench.header())
    print(record.setting("run", f"{name}, {args.port}, {args.iters} calls timed per repeat, best of {args.repeats} "
                                "by CPU time"))
    rows = []
    for m in args.members:
        c, u, t = costs(env, cfg, m, args.iters, args.repeats)
        it = c + cfg.updates_per_iteration * u
        print(f"{name}, {args.port}, M={m}: collect {c:.3f} ms, update {u:.3f} ms, iteration {it:.3f} ms "
              f"({it / m:.3f} ms per learner); all-state table {t:.3f} ms", flush=True)
        rows.append((name, args.port, m, c, u, it, it / m, t))
    print()
    print(record.table(rows, ["learner", "port", "M", "collect ms", "update ms", "iteration ms", "per learner ms",
                              "all-state table ms"], [None, None, "d", ".3f", ".3f", ".3f", ".3f", ".3f"],
                       title=f"CPU ms per call ({cfg.updates_per_iteration} updates per iteration)"))
    print(f"\nwritten to {record.save()}")


if __name__ == "__main__":
    main()
