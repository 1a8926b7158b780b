"""Beyond the paper: one network that reads the chart, tried zero-shot on the 20 unseen ports.

A :class:`portdock.learn.mapnet.MapQNet` (value iteration with learned local rules, the same
weights on every port) is fitted by regression to the exact action values of generated
*training* ports (seeds 20 000 and up, never among the unseen ones; help from solved models
of those ports, and only of those). Then, with no training of any kind on them, its greedy
policy, at the discount :func:`portdock.learn.improved.choose_gamma` picks for the port (as
``plan`` does; the network takes γ as an input, since its layers are value iteration), is
scored exactly on each of the 20 ports of ``benchmarks/unseen_ports.py`` (seeds
10 000 to 10 019, the paper task of :func:`portdock.learn.improved.paper_task` on each).
Printed: the fit on the training ports, then per unseen port its score from both starts and
whether it counts as near-optimal, and the share that does::

    python benchmarks/zero_shot.py                  # 16 training ports, 1 500 steps: about 10 minutes
    python benchmarks/zero_shot.py --quick          # smoke run: 2 training ports, 50 steps, 3 unseen ports

The figures go to ``benchmarks/results/zero_shot.json`` with the hash of the network's module
beside the learning code's, and the book's page *Benchmarks*. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import torch

from bench import Record, header
from portdock import exact, world
from portdock.exact.evaluation import Scorer
from portdock.learn import improved
from portdock.learn.mapnet import MapNetConfig, chart_channels, fit_ports
from portdock.provenance import source_hash
from unseen_ports import port_list

GAMMA = 0.99
TRAIN_SIZES = [(20, 28), (32, 45)]
FIRST_TRAIN_SEED = 20_000


def task(seed: int, h: int, w: int):
    """The paper task on generated port ``seed`` of ``h x w`` cells, and its model."""
    env = improved.paper_task(world.generate(seed, h, w))
    return env, env.unwrapped.model


def greedy_score(net, model, env, gamma: float = GAMMA):
    """The exact score of ``net``'s greedy policy on ``model`` at discount ``gamma`` (a Scorer result)."""
    h, w = model.shape
    with torch.no_grad():
        q = net(torch.as_tensor(chart_channels(model)), gamma, 2 * (h + w)).reshape(4, -1).T.numpy()
    return Scorer(env.unwrapped, horizon=400)(q.argmax(axis=1))


def main(argv=None) -> None:
    """Fit on the training ports, score zero-shot on the unseen ones, print and keep the table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--train-ports", type=int, default=16, help="generated training ports (default 16)")
    p.add_argument("--steps", type=int, default=MapNetConfig.steps, help="regression steps (default 1 500)")
    p.add_argument("--ports", type=int, default=20, help="unseen ports scored (default 20)")
    p.add_argument("--quick", action="store_true", help="smoke run: 2 training ports, 50 steps, 3 unseen ports")
    p.add_argument("--out", help="results file (default benchmarks/results/zero_shot[_quick].json)")
    args = p.parse_args(argv)
    n_train, steps, n_unseen = (2, 50, 3) if args.quick else (args.train_ports, args.steps, args.ports)
    if n_train < 1 or steps < 1 or n_unseen < 1:
        raise SystemExit("give --train-ports, --steps and --ports as positive whole numbers")
    torch.set_num_threads(1)
    record = Record(__file__, argv, variant="quick" if args.quick else "", out=args.out)
    record.data["mapnet_hash"] = source_hash(("learn/mapnet",))
    print(header())
    config = MapNetConfig(steps=steps)
    print(record.setting("network", f"MapQNet, hidden {config.hidden}, Adam {config.learning_rate:g}, "
                                    f"{steps:,} steps, advantage weight {config.advantage_weight:g} clipped at "
                                    f"-{config.advantage_clip:g}, γ = {GAMMA}"))
    train = [(FIRST_TRAIN_SEED + i, *TRAIN_SIZES[i % len(TRAIN_SIZES)]) for i in range(n_train)]
    print(record.setting("training", f"{n_train} generated ports, seeds {train[0][0]}..{train[-1][0]}, "
                                     f"{' and '.join(f'{h} x {w}' for h, w in TRAIN_SIZES)}; regression to their "
                                     "exact Q* (help from solved models of the training ports only)"))
    t0 = time.perf_counter()
    tasks, envs = [], []
    for seed, h, w in train:
        env, model = task(seed, h, w)
        q_star = exact.q_value_iteration(env.unwrapped, GAMMA)
        tasks.append((chart_channels(model), q_star, model.water_states()))
        envs.append((env, model))
    net, losses = fit_ports(tasks, config, GAMMA, progress=True)
    fit_seconds = time.perf_counter() - t0
    trained = [greedy_score(net, model, env) for env, model in envs]
    print(record.setting("fit", f"{fit_seconds:.0f} s; final loss {np.mean(losses[-50:]):.4f}; greedy policy "
                                f"near-optimal on {sum(s.near_optimal for s in trained)} of {n_train} training ports"))
    rows = []
    for seed, h, w in port_list(20)[:n_unseen]:
        env, model = task(seed, h, w)
        gamma = improved.choose_gamma(env)  # the discount `plan` would train with on this port
        s = greedy_score(net, model, env, gamma)
        rows.append((f"generated-{seed}", f"{h} x {w}", int(model.port_map.water.sum()), gamma, float(s.score[0]),
                     float(s.score[1]), "yes" if s.near_optimal else "no"))
        print(f"generated-{seed} {h}x{w}: γ {gamma}, scores {np.round(s.score, 3).tolist()}, "
              f"near-optimal {s.near_optimal}", flush=True)
    share = np.mean([r[-1] == "yes" for r in rows])
    print(record.table(rows, ["port", "size", "water", "γ", "score S1", "score S2", "near-optimal"],
                       ["", "", "d", ".3f", ".3f", ".3f", ""], title="Zero-shot on the unseen ports: no training on them",
                       notes=[f"{sum(r[-1] == 'yes' for r in rows)} of {len(rows)} near-optimal ({share:.0%}); "
                              f"fitted on {n_train} other generated ports by regression to their exact Q*"]))
    print(f"\nwritten to {record.save()}")


if __name__ == "__main__":
    sys.exit(main())
