"""Short training histories of every learner, and the fingerprint of the machine that ran them.

``python tests/histories.py`` writes :data:`FIXTURE` (``tests/data/histories.json``): the
histories of a few seconds of tabular Q-learning, DQN, Double DQN (with a tabulated and
an untabulated target network, and without one), Double DQN + PER with the ε of eq. (7),
a small Population Based Training population of the improved learner (in process, no
Ray) and the same through :func:`portdock.learn.improved.train`, all on the training harbour,
together with :func:`fingerprint` of the machine and the numpy/torch builds. The test
``tests/test_same_history.py`` runs the same cases with the package as it is and compares.

Only the old public import paths are used, so the same script runs against the package
before and after its modules move. Wall-clock entries (``charts/SPS``, ``eval/seconds``)
are left out: they are measurements, not results.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

#: Where the stored histories live.
FIXTURE = Path(__file__).resolve().parent / "data" / "histories.json"

#: History entries that measure time, not learning (never compared).
WALL_CLOCK = ("charts/SPS", "eval/seconds")


#: The improved learner's shared settings when the fixture was written (``improved.BASE`` then).
MLP_WITH_CHART_Q = {"hidden": (128, 128), "batch_size": 64, "buffer_size": 300_000, "updates_per_iteration": 2,
                    "target_update_period": 250, "epsilon_fraction": 0.05, "potential": "chart_q", "shaping": 1.0,
                    "start_share": 0.5, "eval_every": 5_000}

def fingerprint() -> dict:
    """The machine and builds whose arithmetic the histories depend on (no host names or paths)."""
    import torch

    from portdock.threads import blas_threads

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        capability = torch.backends.cpu.get_cpu_capability()
    except AttributeError:  # older torch
        capability = None
    return {"cpu": cpu, "arch": platform.machine(), "python": platform.python_version(),
            "numpy": np.__version__, "torch": torch.__version__, "torch_cpu_capability": capability,
            "torch_config": hashlib.sha256(torch.__config__.show().encode()).hexdigest()[:16],
            "torch_threads": torch.get_num_threads(), "blas_threads": blas_threads()}


def _plain(history: dict) -> dict:
    """A history as JSON-ready lists, without its wall-clock entries."""
    return {k: np.asarray(v).tolist() if isinstance(v, np.ndarray) else v
            for k, v in history.items() if k not in WALL_CLOCK}


def _weights_digest(agent) -> str:
    """SHA-256 (16 hex digits) of the online and target weights of a DQN, to the bit."""
    h = hashlib.sha256()
    for net in (agent.online, agent.target):
        for p in net.parameters():
            h.update(p.detach().numpy().tobytes())
    return h.hexdigest()[:16]


def _dqn_case(agent) -> dict:
    agent.run(progress=False)
    return {"histories": [_plain(h) for h in agent.histories], "weights": _weights_digest(agent),
            "policies": agent.greedy_policies().tolist(),
            "initial_q": None}


def cases() -> dict:
    """Run every case and return ``{name: result}`` (a few seconds on one core)."""
    import dataclasses

    import torch

    from portdock import PortDockingEnv, world
    from portdock.learn.dqn import DQN
    from portdock.learn.presets import book_config
    from portdock.learn.improved import ARM_CHANGES, improved_pbt, train
    from portdock.learn.pbt import PBT
    from portdock.learn.qlearner import train_q_learning
    from portdock.learn.qlearning import QLearningConfig

    torch.set_num_threads(1)
    env = PortDockingEnv(world.training_harbour(), wind="medium", wind_seed=1)
    out = {}

    q, hist = train_q_learning(env, QLearningConfig(n_envs=8, total_steps=24_000, eval_every=4_000), seed=3,
                               progress=False)
    out["q_learning"] = {"histories": [_plain(hist)], "table": q.tolist()}
    q, hist = train_q_learning(env, QLearningConfig(n_envs=4, total_steps=8_000, eval_every=2_000, q_init=10.0,
                                                    exploring_starts=True), seed=5, progress=False)
    out["q_learning_exploring"] = {"histories": [_plain(hist)], "table": q.tolist()}

    small = book_config(total_steps=1_600, learning_starts=200, eval_every=400, n_envs=4, hidden=(32, 32))
    arms = {
        "dqn": dict(target="dqn", prioritized=False),
        "ddqn": dict(target="double", prioritized=False),
        "ddqn_untabulated": dict(target="double", prioritized=False, target_update_period=2, batch_size=32),
        "dqn_untabulated": dict(target="dqn", prioritized=True, target_update_period=3, batch_size=32),
        "no_target_network": dict(target="none", prioritized=False),
        "ddqn_per_eq7": dict(target="double", prioritized=True, epsilon="paper", beta_end=1.0),
        "distance_shaping_exponential": dict(potential="distance", epsilon="exponential", features="local"),
        "chart_q_start_share": dict(potential="chart_q", start_share=0.5, features="coords"),
    }
    for name, changes in arms.items():
        agent = DQN(env, dataclasses.replace(small, **changes), seeds=(0, 1))
        initial = agent.action_values()
        result = _dqn_case(agent)
        result["initial_q"] = initial.tolist()
        out[name] = result

    # the improved learner as it was when the fixture was written: the MLP with the chart's
    # action values (the default is now the table from the reward alone), Adam, PBT over [1e-4, 1e-3]
    members = book_config(**{**MLP_WITH_CHART_Q, **ARM_CHANGES["improved"], "total_steps": 1_600,
                             "learning_starts": 200, "eval_every": 400, "n_envs": 4, "hidden": (32, 32),
                             "buffer_size": 4_000})
    for ranking in ("returns", "exact"):
        pop = PBT(env, members, improved_pbt(seed=2, members=4, interval=60, ranking=ranking, lr_range=(1e-4, 1e-3)))
        pop.run(progress=False)
        out[f"pbt_{ranking}"] = {"histories": [_plain(h) for h in pop.histories],
                                 "weights": _weights_digest(pop.agent), "lineage": pop.lineage,
                                 "lr_history": pop.lr_history, "eval_history": pop.eval_history,
                                 "schedule": pop.schedule_of(pop.best_member())}
    trained = train(env, "improved", seeds=4, config=members,
                    pbt=improved_pbt(seed=4, members=3, interval=60, lr_range=(1e-4, 1e-3)),
                    stop="best", progress=False)
    out["improved_train"] = {"histories": [_plain(h) for h in trained.histories], "best": trained.best,
                             "policies": np.asarray(trained.policies).tolist(),
                             "lineage": trained.extra["lineage"], "schedule": trained.extra["schedule"]}
    return out


def main() -> int:
    """Write :data:`FIXTURE` (the cases and the fingerprint)."""
    data = {"fingerprint": fingerprint(), "cases": cases()}
    FIXTURE.parent.mkdir(parents=True, exist_ok=True)
    tmp = FIXTURE.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, sort_keys=True) + "\n", encoding="utf-8")
    os.replace(tmp, FIXTURE)
    print(f"wrote {FIXTURE.relative_to(Path(__file__).resolve().parent.parent)} "
          f"({FIXTURE.stat().st_size / 1e6:.1f} MB, {len(data['cases'])} cases)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
