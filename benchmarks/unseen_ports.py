"""The improved learner with the command line's defaults on ports nobody tuned it for.

Generated ports (:func:`portdock.world.generator.generate`) from seeds never used while tuning
(10 000 and up), of three sizes from the smallest the generator draws to the marina's:
20 x 28, 32 x 45 and 50 x 70 cells. Each port gets the paper's task
(:func:`portdock.learn.improved.paper_task`: medium wind with zones from ``wind_seed=0``, the
rule's expansion depth, collision -50) and the improved learner exactly as
``python -m portdock plan --learner improved`` trains it, from the environment's reward
alone (no help): one population of 10 members, trained until its best member counts as
near-optimal on the exact score (3 evaluations in a row), up to the port's budget
(:func:`portdock.learn.improved.default_budget`, which grows with the water cells), with the
discount :func:`portdock.learn.improved.choose_gamma` picks for the port before training.
Printed per port: water cells, the discount, whether it got there, env steps per member,
seconds, the best member's final worst-start score and the *gamma-optimum*: the exact score
of the optimum of the learner's own discounted objective, the most a learner with that
discount can reach; then the share that got there (target: at least 90 %)::

    python benchmarks/unseen_ports.py                 # 20 ports (7 + 7 + 6), resumable
    python benchmarks/unseen_ports.py --ports 6       # 2 per size

Results go to ``results/unseen_ports.json`` (``--out``) with the provenance, one port
at a time, so an interrupted run continues with the next port. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

from portdock import world, exact, stats
from portdock.learn import improved
from portdock.learn.config import help_of
from portdock.exact.evaluation import Scorer
from portdock.files import atomic_write_text, task_fingerprint
from portdock.provenance import ProvenanceError, provenance

SIZES = [(20, 28), (32, 45), (50, 70)]
FIRST_SEED = 10_000
TARGET = 0.9


def port_list(n: int) -> list[tuple[int, int, int]]:
    """``(seed, height, width)`` of ``n`` ports, spread over :data:`SIZES` (small ones first)."""
    per = [n // len(SIZES) + (i < n % len(SIZES)) for i in range(len(SIZES))]
    out, seed = [], FIRST_SEED
    for (h, w), k in zip(SIZES, per):
        for _ in range(k):
            out.append((seed, h, w))
            seed += 1
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--ports", type=int, default=20, help="number of generated ports (default 20)")
    p.add_argument("--out", type=Path, default=Path("results") / "unseen_ports.json")
    p.add_argument("--fresh", action="store_true", help="start over instead of continuing --out")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    try:
        prov = provenance(["python benchmarks/unseen_ports.py", *(sys.argv[1:] if argv is None else argv)],
                          out=args.out)
    except ProvenanceError as err:
        print(err, file=sys.stderr)
        return 2
    data = {"benchmark": "unseen_ports", "ports": {}, "provenance": prov}
    if args.out.exists() and not args.fresh:
        data = json.loads(args.out.read_text())
        if data["provenance"]["source_hash"] != prov["source_hash"]:
            print(f"{args.out} was computed by other learning code; pass --fresh", file=sys.stderr)
            return 2
    print(f"{'port':>14s} {'size':>7s} {'water':>6s} {'budget':>7s} {'gamma':>6s} {'reached':>8s} {'steps':>8s} "
          f"{'seconds':>8s} {'worst score':>11s} {'gamma-optimum':>13s}")
    for seed, h, w in port_list(args.ports):
        name = f"generated-{seed}"
        if name not in data["ports"]:
            pm = world.generate(seed, h, w)
            env = improved.paper_task(pm)
            t0 = time.perf_counter()
            trained = improved.train(env, "improved", [0], stop="best", progress=False)
            steps, reached = stats.steps_to_threshold(trained.histories)
            cfg = trained.agent.config
            best = trained.histories[trained.best]
            data["ports"][name] = {
                "seed": seed, "shape": [h, w], "water": int(pm.water.sum()), "task": task_fingerprint(env.unwrapped.model),
                "budget": improved.default_budget(pm), "gamma": cfg.gamma, "help": help_of(cfg),
                "reached": bool(reached.any()),
                "steps": int(steps.min()) if reached.any() else None,
                "end_step": int(trained.agent.agent.step), "seconds": round(time.perf_counter() - t0, 1),
                "worst_score": float(min(best["eval/score"][-1]))}
            data["provenance"]["command"] = prov["command"]
            atomic_write_text(args.out, json.dumps(data, indent=1))
        r = data["ports"][name]
        # what the learner can reach at best: the exact score of the optimum of its own, discounted
        # objective (gamma of the config); below 0.98 no learner with that gamma can count
        env = improved.paper_task(world.generate(seed, h, w))
        gamma = r["gamma"]
        best = Scorer(env.unwrapped, horizon=400)(exact.q_value_iteration(env.unwrapped, gamma).argmax(axis=1))
        print(f"{name:>14s} {h:>3d}x{w:<3d} {r['water']:6d} {r['budget']:7d} {gamma:6.3f} {str(r['reached']):>8s} "
              f"{(r['steps'] or 0):8d} {r['seconds']:8.1f} {r['worst_score']:11.3f} {best.score.min():13.3f}",
              flush=True)
    runs = [data["ports"][f"generated-{s}"] for s, _, _ in port_list(args.ports)]
    share = np.mean([r["reached"] for r in runs])
    print(f"\n{sum(r['reached'] for r in runs)} of {len(runs)} ports reached near-optimal ({share:.0%}); "
          f"target {TARGET:.0%}: {'met' if share >= TARGET else 'not met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
