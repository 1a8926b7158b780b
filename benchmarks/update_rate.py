"""The update's cost on the paper task: the table learner's, and an MLP's arithmetic rate against a matrix product's.

Times :meth:`portdock.learn.dqn.DQN.update` (one minibatch per learner: targets, TD errors,
gradient, step, priorities) and :meth:`~portdock.learn.dqn.DQN.collect` (one step of the 16
episodes per learner) on the paper task (:func:`portdock.learn.improved.paper_task`) for
``M`` learners stacked in one :class:`~portdock.learn.dqn.DQN`, after 20 000 env steps per
learner, by CPU time (``time.process_time``), best of ``--repeats``; torch on one thread.
Two networks:

- the **table** of the reward-alone learner (:func:`portdock.learn.improved.learner_config`,
  Double DQN + PER, 8 updates of 64 per step of the 16 episodes), through the compiled pass
  the learner takes (:mod:`portdock.learn.tablestep`) and through the general path of
  forward, targets, backward, clipping and SGD that it replaces. Its update is a gather and
  a scatter-add, no matrix product, so it has no arithmetic rate to speak of: what it costs
  is shown as replayed transitions per CPU second and as CPU microseconds per env step of
  training (one collect and 8 updates per 16 env steps);
- an **MLP** on the Fourier features (``--hidden``, default (128, 128), Adam), whose update
  is matrix products: its rate in GFLOP/s counts ``10 B W`` floating-point operations per
  learner and update (``W`` weights: forward passes over the ``B`` states, their ``B``
  successors for Double DQN's choice and the target network's ``B`` successors, ``2 W`` each
  per row, and the backward pass, about ``4 W`` per row), against the rate of a
  1024 x 1024 float32 matrix product on one thread, measured in the same run.

::

    python benchmarks/update_rate.py                 # M = 1 and 10, about two minutes
    python benchmarks/update_rate.py --members 1 --repeats 2

The figures go to ``benchmarks/results/update_rate.json`` and the book's page *Benchmarks*.
Nothing is asserted, since timings depend on the machine.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

import bench
from portdock.learn import improved
from portdock.learn.dqn import DQN

WARM_STEPS = 20_000


def matmul_rate(n: int = 1024, repeats: int = 5) -> float:
    """GFLOP/s of one float32 ``n x n`` matrix product on this thread (best of ``repeats``)."""
    rng = np.random.default_rng(0)
    a, b = (rng.standard_normal((n, n), dtype=np.float32) for _ in range(2))
    a @ b
    best = min(_cpu(lambda: a @ b, 3) for _ in range(repeats))
    return 2 * n ** 3 / best / 1e9


def _cpu(fn, calls: int) -> float:
    """CPU seconds per call of ``fn`` over ``calls`` calls."""
    c = time.process_time()
    for _ in range(calls):
        fn()
    return (time.process_time() - c) / calls


def costs(env, cfg, members: int, calls: int, repeats: int, compiled: bool = True) -> tuple[float, float, int]:
    """Best-of-``repeats`` CPU seconds of one collect and one update, for ``members`` stacked learners,
    and the width of the network's input (its state features). ``compiled=False`` times the
    table's update through the general path (forward, targets, backward, clipping, SGD)
    instead of :mod:`portdock.learn.tablestep`'s compiled pass."""
    agent = DQN(env, cfg, seeds=list(range(members)))
    agent.compiled_update = agent.compiled_update and compiled
    agent.run(until=WARM_STEPS, progress=False)
    collect = min(_cpu(agent.collect, calls) for _ in range(repeats))
    update = min(_cpu(agent.update, calls) for _ in range(repeats))
    return collect, update, agent.online.features.shape[1]


def weights(cfg, n_features: int) -> int:
    """Weights of one learner's MLP: ``n_features -> hidden... -> 4``."""
    sizes = [n_features, *cfg.hidden, 4]
    return sum(a * b for a, b in zip(sizes[:-1], sizes[1:]))


def main(argv=None) -> None:
    """Time both networks for each ``--members`` and print (and keep) the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, nargs="+", default=[1, 10], help="learners stacked (default 1 10)")
    parser.add_argument("--hidden", type=int, nargs="+", default=[128, 128], help="the MLP's layers (default 128 128)")
    parser.add_argument("--calls", type=int, default=200, help="calls timed per repeat (default 200)")
    parser.add_argument("--repeats", type=int, default=3, help="timed repeats, the best is shown (default 3)")
    parser.add_argument("--out", help="results file (default benchmarks/results/update_rate.json)")
    args = parser.parse_args(argv)
    if min(args.members) < 1 or args.calls < 1 or args.repeats < 1 or min(args.hidden) < 1:
        raise SystemExit("give --members, --hidden, --calls and --repeats as positive whole numbers")
    torch.set_num_threads(1)
    record = bench.Record(__file__, argv, out=args.out)
    env = improved.paper_task()
    table = improved.learner_config("ddqn_per", env.unwrapped.port_map, total_steps=100_000)
    mlp = improved.learner_config("ddqn_per", env.unwrapped.port_map, total_steps=100_000, network="mlp",
                                  hidden=tuple(args.hidden), optimizer="adam", learning_rate=1e-3)
    print(bench.header())
    print(record.setting("run", f"the paper task, after {WARM_STEPS:,} env steps per learner; {args.calls} calls "
                                f"timed per repeat, best of {args.repeats} by CPU time; torch on 1 thread"))
    peak = matmul_rate()
    print(record.setting("matmul", f"{peak:.1f} GFLOP/s: a 1024 x 1024 float32 product (numpy, 1 thread)"))
    rows = []
    for name, cfg, compiled in (("table, compiled update", table, True), ("table, general update", table, False),
                                (f"MLP {tuple(args.hidden)}, {mlp.features}", mlp, True)):
        for m in args.members:
            collect, update, n_features = costs(env, cfg, m, args.calls, args.repeats, compiled)
            per_step = (collect + cfg.updates_per_iteration * update) / (cfg.n_envs * m) * 1e6
            replayed = m * cfg.batch_size / update
            if cfg.network == "table":
                gflops, share = "-", "-"
            else:
                rate = 10 * cfg.batch_size * weights(cfg, n_features) * m / update / 1e9
                gflops, share = f"{rate:.2f}", f"{rate / peak:.0%}"
            print(f"{name}, M={m}: update {update * 1e3:.3f} ms, collect {collect * 1e3:.3f} ms, "
                  f"{replayed:,.0f} replayed transitions per CPU s, {per_step:.1f} CPU us per env step; "
                  f"{gflops} GFLOP/s ({share} of the product's)", flush=True)
            rows.append((name, m, update * 1e3, collect * 1e3, f"{replayed:,.0f}", per_step, gflops, share))
    print()
    print(record.table(rows, ["network", "M", "update ms", "collect ms", "replayed per CPU s", "CPU us per env step",
                              "GFLOP/s", "of the matmul's"], [None, "d", ".3f", ".3f", None, ".1f", None, None],
                       title="One update and one collect on the paper task, CPU time",
                       notes=[f"matmul: {peak:.1f} GFLOP/s; GFLOP/s counts 10 B W per learner and update "
                              "(the table has no matrix product); per env step: one collect and "
                              "updates_per_iteration updates per n_envs env steps of each learner"]))
    print(f"\nwritten to {record.save()}")


if __name__ == "__main__":
    main()
