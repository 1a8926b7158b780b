"""Throughput of the port world: single env, batched env, value iteration, exact evaluation.

Everything runs on the bundled marina (``portdock.world.ports.bundled()``) under medium wind::

    python benchmarks/env_throughput.py           # full run (about a minute)
    python benchmarks/env_throughput.py --quick   # short run (a few seconds)

The figures go to ``benchmarks/results/env_throughput.json`` (``_quick`` with ``--quick``;
``--out`` for another file) and the book's page *Benchmarks*.

Each figure is the best of ``--repeats`` timed runs (``time.perf_counter``) after one
untimed warm-up. Actions are drawn up front so that only the environment is timed. The
targets are printed next to the figures for comparison; nothing is asserted, since
timings depend on the machine.
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym
import numpy as np

import bench
import portdock
from portdock import BatchedPortEnv
from portdock.exact.values import policy_statistics, value_iteration

WIND = "medium"
HORIZON = 400
GAMMA = 0.99

#: Targets, printed next to the figures (not checked).
TARGET_SINGLE = 30_000  # steps/s, single env
TARGET_BATCHED_64 = 1_000_000  # env steps/s, 64 batched envs
TARGET_VI = 1.0  # seconds, value iteration


def best_of(fn, repeats: int) -> float:
    """Seconds of the fastest of ``repeats`` calls of ``fn``, after one untimed warm-up."""
    return bench.best_of(fn, repeats)[0]


def make_env():
    """The benchmarked env: ``gym.make`` loads the bundled map and builds the model."""
    return gym.make(portdock.ENV_ID, wind=WIND)


def single_env_rate(env, n_steps: int, repeats: int) -> float:
    """Steps per second of ``env`` (wrapped or not) under random actions, with resets."""
    actions = [int(a) for a in np.random.default_rng(0).integers(0, 4, n_steps)]
    # an unwrapped env has no TimeLimit: end its episodes at the horizon by hand
    limit = HORIZON if env is env.unwrapped else None

    def run():
        env.reset(seed=0)
        t = 0
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            t += 1
            if terminated or truncated or t == limit:
                env.reset()
                t = 0

    return n_steps / best_of(run, repeats)


def batched_rate(env, n_envs: int, n_calls: int, repeats: int) -> float:
    """Env steps per second (``n_envs * calls``) of a :class:`BatchedPortEnv`."""
    venv = BatchedPortEnv(env.unwrapped, n_envs, max_episode_steps=HORIZON)
    actions = np.random.default_rng(0).integers(0, 4, (n_calls, n_envs))

    def run():
        venv.reset(seed=0)
        for a in actions:
            venv.step(a)

    return n_envs * n_calls / best_of(run, repeats)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a short run (fewer steps)")
    parser.add_argument("--repeats", type=int, default=3, help="timed repeats per figure (best is kept)")
    parser.add_argument("--out", help="results file (default benchmarks/results/env_throughput[_quick].json)")
    args = parser.parse_args(argv)
    record = bench.Record(__file__, argv, variant="quick" if args.quick else "", out=args.out)
    scale = 0.1 if args.quick else 1.0
    single_steps = int(200_000 * scale)
    batched_calls = int(20_000 * scale)

    env = make_env()
    model = env.unwrapped.model
    port_map = model.port_map  # port_map=None in gym.make: the bundled map
    print(bench.header(packages=f"gymnasium {gym.__version__}"))
    print(record.setting("map", f"{port_map.name} {model.shape[0]}x{model.shape[1]} ({model.n_states} states), "
                                f"wind {WIND}, expansion depth {model.depth}"))
    print(record.setting("run", f"{'quick' if args.quick else 'full'}, best of {args.repeats} after a warm-up"))
    print()

    rows = []  # (what, figure, unit, target)
    rate = single_env_rate(env, single_steps, args.repeats)
    rows.append(("single env, gym.make (TimeLimit-wrapped)", rate, "steps/s", f">= {TARGET_SINGLE:,}"))
    rate = single_env_rate(env.unwrapped, single_steps, args.repeats)
    rows.append(("single env, unwrapped", rate, "steps/s", f">= {TARGET_SINGLE:,}"))
    for n_envs in (16, 64, 256):
        calls = max(batched_calls * 64 // n_envs, 100)
        rate = batched_rate(env, n_envs, calls, args.repeats)
        target = f">= {TARGET_BATCHED_64:,}" if n_envs == 64 else ""
        rows.append((f"BatchedPortEnv, {n_envs} envs", rate, "env steps/s", target))

    seconds = best_of(lambda: value_iteration(make_env(), gamma=GAMMA), args.repeats)
    rows.append((f"value iteration (gamma {GAMMA}), incl. building env", seconds, "s", f"< {TARGET_VI:g}"))
    seconds = best_of(lambda: value_iteration(env, gamma=GAMMA), args.repeats)
    rows.append((f"value iteration (gamma {GAMMA}), env prebuilt", seconds, "s", f"< {TARGET_VI:g}"))
    seconds = best_of(lambda: make_env(), args.repeats)
    rows.append(("  of which gym.make (load map, build model)", seconds, "s", ""))

    _, policy = value_iteration(env, gamma=GAMMA)
    seconds = best_of(lambda: policy_statistics(env, policy, horizon=HORIZON), args.repeats)
    rows.append((f"policy_statistics (optimal policy, horizon {HORIZON})", seconds, "s", ""))

    cells = [(what, f"{value:,.0f}" if unit != "s" else f"{value:.3f}", unit, target) for what, value, unit, target in rows]
    print(record.table(cells, ["benchmark", "measured", "unit", "target"]))
    print(f"\nwritten to {record.save()}")


if __name__ == "__main__":
    main()
