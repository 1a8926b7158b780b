"""Throughput of prioritized replay: one ``sample(32)`` + ``update_priorities(32)`` per call.

The setting of the paper's Table II: a full buffer of 10 000 transitions, minibatch 32,
alpha = beta = 0.5; observations of 52 float32 features. Compared are

- ``portdock.learn.prioritized.PrioritizedReplayBuffer`` (sum tree, ``O(log N)`` per draw),
- a naive ``O(N)`` sampler that recomputes ``P(i)`` over all priorities on every call and
  draws with ``numpy.random.Generator.choice(p=...)``,
- torchrl's ``PrioritizedReplayBuffer``, when torchrl imports and its C++ sum tree loads
  (it is not a dependency: see ``requirements-bench.txt``),
- and, for scale, the uniform ``portdock.learn.replay.ReplayBuffer``::

    python benchmarks/replay.py           # full run (about half a minute)
    python benchmarks/replay.py --quick   # short run (a few seconds)

The figures go to ``benchmarks/results/replay.json`` (``_quick`` with ``--quick``; ``--out``
for another file) and the book's page *Benchmarks*.

Each figure is the best of ``--repeats`` timed runs after one untimed warm-up, by the
wall clock (``time.perf_counter``) and by the process's CPU time (``time.process_time``,
less sensitive to other programs sharing the cores, but it counts every thread); TD
errors are drawn up front so that only the buffer is timed. The target is printed next
to the figures; nothing is asserted, since timings depend on the machine.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from bench import Record, best_of, header
from portdock.learn.prioritized import PrioritizedReplayBuffer
from portdock.learn.replay import ReplayBuffer

CAPACITY, BATCH, N_FEATURES, ALPHA, BETA, EPS = 10_000, 32, 52, 0.5, 0.5, 1e-3
TARGET = 20_000  # calls/s (sample + update) of ours, on 2 cores (not checked)


def transitions(rng, n):
    """``n`` random transitions: (obs, actions, rewards, next_obs, terminated)."""
    obs = rng.standard_normal((n, N_FEATURES), dtype=np.float32)
    return obs, rng.integers(0, 4, n), rng.standard_normal(n), obs[::-1].copy(), rng.random(n) < 0.05


class NaivePrioritizedReplay:
    """The ``O(N)`` baseline: ``P(i)`` of eq. (5) recomputed over all priorities per call."""

    def __init__(self, capacity, rng):
        self.rng, self.size = rng, 0
        self.priorities = np.zeros(capacity)
        self.obs = np.zeros((capacity, N_FEATURES), np.float32)
        self.next_obs, self.actions = np.zeros_like(self.obs), np.zeros(capacity, np.int64)
        self.rewards, self.terminated = np.zeros(capacity, np.float32), np.zeros(capacity, bool)

    def add(self, obs, actions, rewards, next_obs, terminated):
        n = len(actions)
        self.obs[:n], self.next_obs[:n], self.actions[:n] = obs, next_obs, actions
        self.rewards[:n], self.terminated[:n] = rewards, terminated
        self.priorities[:n], self.size = 1.0, n

    def sample(self, batch_size, beta):
        p_alpha = self.priorities[:self.size] ** ALPHA
        probs = p_alpha / p_alpha.sum()
        idx = self.rng.choice(self.size, batch_size, p=probs)
        weights = (self.size * probs[idx]) ** -beta
        return (self.obs[idx], self.actions[idx], self.rewards[idx], self.next_obs[idx],
                self.terminated[idx], idx, (weights / weights.max()).astype(np.float32))

    def update_priorities(self, idx, td_errors):
        self.priorities[idx] = np.abs(td_errors) + EPS


def rate(buffer, td_pool, n_calls, repeats, sample=None, update=None) -> tuple[float, float]:
    """Calls per wall and per CPU second of ``sample(32)`` then ``update_priorities(32)``."""
    sample = sample or (lambda: buffer.sample(BATCH, BETA))
    update = update or (lambda s, td: buffer.update_priorities(s[5], td))

    def run():
        for i in range(n_calls):
            update(sample(), td_pool[i % len(td_pool)])

    wall, cpu = best_of(run, repeats)
    return n_calls / wall, n_calls / cpu


def torchrl_rate(data, td_pool, n_calls, repeats):
    """torchrl's PrioritizedReplayBuffer on the same data, or a line saying why not."""
    try:
        import tensordict
        import torch
        import torchrl
        from torchrl.data import LazyTensorStorage, PrioritizedReplayBuffer as TorchRLPER
    except ImportError:
        return "torchrl: not installed"
    try:
        torch.set_num_threads(os.cpu_count() or 1)
        rb = TorchRLPER(alpha=ALPHA, beta=BETA, eps=EPS, storage=LazyTensorStorage(CAPACITY),
                        batch_size=BATCH)
        obs, actions, rewards, next_obs, terminated = (torch.as_tensor(x) for x in data)
        rb.extend(tensordict.TensorDict(
            {"obs": obs, "action": actions, "reward": rewards, "next_obs": next_obs,
             "terminated": terminated}, batch_size=[CAPACITY]))
        pool = [torch.as_tensor(td) for td in td_pool]
        figure = rate(rb, pool, n_calls, repeats, sample=lambda: rb.sample(return_info=True),
                      update=lambda s, td: rb.update_priority(s[1]["index"], td))
    except Exception as err:  # noqa: BLE001 (report any failure and go on)
        why = (str(err).strip().splitlines() or [type(err).__name__])[0]
        try:  # the usual cause: its C++ extension was built for another torch
            import torchrl._torchrl  # noqa: F401
        except ImportError as ext_err:
            detail = str(ext_err).rpartition(": ")[2][:48]  # e.g. the undefined symbol
            why = f"its C++ extension does not load: {detail}..."
        return (f"torchrl {torchrl.__version__}: installed but not usable next to torch "
                f"{torch.__version__} ({why})")
    return figure, f"torchrl {torchrl.__version__} PrioritizedReplayBuffer (torch {torch.__version__})"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a short run (fewer calls)")
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats (best is kept)")
    parser.add_argument("--out", help="results file (default benchmarks/results/replay[_quick].json)")
    args = parser.parse_args(argv)
    record = Record(__file__, argv, variant="quick" if args.quick else "", out=args.out)
    n_calls = 2_000 if args.quick else 20_000
    repeats = 3 if args.quick else args.repeats

    rng = np.random.default_rng(0)
    data = transitions(rng, CAPACITY)
    td_pool = [rng.standard_normal(BATCH) for _ in range(256)]
    ours = PrioritizedReplayBuffer(CAPACITY, obs_shape=(N_FEATURES,), obs_dtype=np.float32,
                                   alpha=ALPHA, eps=EPS, rng=np.random.default_rng(1))
    uniform = ReplayBuffer(CAPACITY, obs_shape=(N_FEATURES,), obs_dtype=np.float32,
                           rng=np.random.default_rng(1))
    naive = NaivePrioritizedReplay(CAPACITY, np.random.default_rng(1))
    for buffer in (ours, uniform, naive):
        buffer.add(*data)
    for buffer in (ours, naive):  # spread the priorities, as after some training
        buffer.update_priorities(np.arange(CAPACITY), rng.standard_normal(CAPACITY))

    print(header())
    print(record.setting("setting", f"capacity {CAPACITY:,} (full), batch {BATCH}, obs {N_FEATURES} float32, "
                                    f"alpha {ALPHA}, beta {BETA}"))
    print(record.setting("run", f"{'quick' if args.quick else 'full'}, {n_calls:,} calls, best of {repeats} "
                                f"after a warm-up"))
    print()

    rows = [("portdock PrioritizedReplayBuffer (sum tree)",
             rate(ours, td_pool, n_calls, repeats), f">= {TARGET:,}"),
            ("naive O(N): Generator.choice(p=...) each call",
             rate(naive, td_pool, n_calls, repeats), ""),
            ("portdock ReplayBuffer (uniform, for scale)",
             rate(uniform, td_pool, n_calls, repeats), "")]
    torchrl = torchrl_rate(data, td_pool, n_calls, repeats)
    if isinstance(torchrl, tuple):
        rows.insert(2, (torchrl[1], torchrl[0], ""))

    cells = [(what, calls, 1e6 / calls, f"{calls / rows[0][1][0]:.2f}x", per_cpu_s, target)
             for what, (calls, per_cpu_s), target in rows]
    notes = [] if isinstance(torchrl, tuple) else [torchrl]
    print(record.table(cells, ["sample(32) + update_priorities(32)", "calls/s", "us/call", "vs ours", "calls/CPU-s",
                               "target"], [None, ",.0f", ".1f", None, ",.0f", None], notes=notes))
    for note in notes:
        print(f"\n{note}")
    print(f"\nwritten to {record.save()}")


if __name__ == "__main__":
    main()
