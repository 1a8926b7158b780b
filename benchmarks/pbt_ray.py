"""Population Based Training on Ray Tune against the in-process engine; writes a results file.

Two runs, each a command whose results file chapter 7 reads (with its provenance):

1. **Same population, two engines** (``--task harbour``, the default): ``--seeds``
   populations of ``--members`` on chapter 7's task (training harbour, medium wind,
   :func:`book_config`, ``--steps`` env steps per member, ranked by the exact score),
   each trained by :class:`portdock.learn.pbt.PBT` (all members in one process) and by
   :func:`portdock.pbt_ray.run` (one Ray trial per member on a local instance with
   ``--num-cpus`` CPUs), the same seeds and initial rates. Printed side by side: the wall
   clock of each and their ratio, and the best and worst member's late score (the median
   of its exact scores at the last four rounds, before copies, and the end; chapter 7).
2. **A paper-scale population** (``--task marina``): ``--members`` (default 40) members of
   :func:`large_port_config` on the bundled marina, through Ray only. The budget per member
   is cut to ``--steps`` so that the run fits about 10 minutes on 2 cores; the replay
   memory is sized to hold every transition of that budget (the same learner, smaller
   checkpoints).

::

    python benchmarks/pbt_ray.py                                  # about 5 minutes on 2 cores
    python benchmarks/pbt_ray.py --task marina --members 40 --steps 8000 --interval 500   # about 10 minutes

Needs Ray (``requirements-ray.txt``). Nothing is asserted: timings depend on the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
from portdock import PortDockingEnv, world, pbt_ray
from portdock.files import atomic_write_text
from portdock.learn.presets import book_config, large_port_config
from portdock.learn.pbt import PBT, PBTConfig, late_moments
from portdock.provenance import ProvenanceError, check_clean
from portdock.provenance import provenance as portdock_provenance

ROUNDS = 4  # late rounds looked at, besides the end of training (as chapter 7)
DROP = ("charts/episodic_return", "charts/episode_step")  # not stored: the file stays small


def late_scores(learners) -> list[float]:
    """Each member's median exact score over the last ``ROUNDS`` rounds (before copies) and the end."""
    scores, _ = late_moments(learners, learners.eval_history["updates"][-ROUNDS:])
    return np.median(scores, axis=1).tolist()


def provenance(seconds: float) -> dict:
    """Command, commit, source hash (learning code and the Ray backend), machine and seconds."""
    import ray

    record = portdock_provenance(sys.argv)
    record["machine"] = {**record["machine"], "ray": ray.__version__}
    record.update(source_hash=pbt_ray.source_hash(), seconds=round(seconds, 1),
                  date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))
    return record


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", choices=("harbour", "marina"), default="harbour")
    parser.add_argument("--members", type=int, default=None, help="members per population (10; marina 40)")
    parser.add_argument("--seeds", type=int, default=3, help="populations per engine (harbour)")
    parser.add_argument("--steps", type=int, default=None, help="env steps per member (16 000; marina 8 000)")
    parser.add_argument("--interval", type=int, default=None, help="gradient updates between rounds (250; marina 500)")
    parser.add_argument("--num-cpus", type=int, default=2, help="CPUs of the local Ray instance")
    parser.add_argument("--address", default=None, help="a running Ray cluster (host:port) instead of a local one")
    parser.add_argument("--storage", default=None,
                        help="folder for Ray's trials and checkpoints, to resume an interrupted run (default: temporary)")
    parser.add_argument("--out", default=None, help="results file (default results/pbt_ray.json, or _marina)")
    args = parser.parse_args(argv)
    marina = args.task == "marina"
    members = args.members or (40 if marina else 10)
    steps = args.steps or (8_000 if marina else 16_000)
    interval = args.interval or (500 if marina else 250)
    out = Path(args.out or ROOT / "results" / f"pbt_ray{'_marina' if marina else ''}.json")
    if steps < 1 or args.seeds < 1 or args.num_cpus < 1:
        parser.error("--steps, --seeds and --num-cpus must be positive")
    try:  # a results file in the checkout must name committed code
        check_clean(out)
    except ProvenanceError as err:
        parser.error(str(err))
    pbts = [PBTConfig(members=members, interval=interval, seed=s, ranking="exact")
            for s in range(1 if marina else args.seeds)]
    try:  # every setting refused before anything runs: population, address, Ray itself
        for p in pbts:
            pbt_ray.check_settings(p, args.address)
    except (ValueError, ImportError, ConnectionError) as err:
        parser.exit(2, f"{parser.prog}: error: {err}\n")
    torch.set_num_threads(1)
    if marina:
        env = PortDockingEnv(world.bundled(), wind="medium")
        config = large_port_config(total_steps=steps, buffer_size=min(steps, 100_000))
    else:
        env = PortDockingEnv(world.training_harbour(), wind="medium")
        config = book_config(total_steps=steps)
    if not args.address:
        pbt_ray.use_loopback()
    import ray

    t0 = time.perf_counter()
    ray.init(address=args.address, num_cpus=None if args.address else args.num_cpus, include_dashboard=False,
             logging_level="warning", log_to_driver=False, runtime_env={"env_vars": {"OMP_NUM_THREADS": "1"}},
             **({} if args.address else pbt_ray.LOOPBACK))
    init_s = time.perf_counter() - t0
    cpus = int(ray.cluster_resources().get("CPU", 0))
    print(f"portdock PBT on Ray: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, torch "
          f"{torch.__version__} on 1 thread, ray {ray.__version__} with {cpus} CPUs (started in {init_s:.1f} s); "
          f"{'marina' if marina else 'training harbour'}, medium wind, {members} members, {steps:,} env steps each, "
          f"interval {interval} updates, ranked by the exact score\n")
    storage = Path(args.storage) if args.storage else Path(tempfile.mkdtemp(prefix="portdock-ray-"))  # removed at the end
    rows = []
    for p in pbts:
        row = {"seed": p.seed}
        if not marina:
            w = time.perf_counter()
            local = PBT(env, config, p)
            local.run(progress=False)
            row["in_process"] = {"seconds": time.perf_counter() - w, "late": late_scores(local),
                                 "copies": len(local.lineage), "updates": local.agent.updates}
        w = time.perf_counter()
        rec = pbt_ray.run(env, config, p, storage=storage, name=f"{args.task}_{p.seed}", progress=False)
        row["ray"] = {"seconds": time.perf_counter() - w, "late": late_scores(rec), "copies": len(rec.lineage),
                      "updates": rec.agent.updates, "record": json.loads(rec.to_json(drop=DROP))}
        rows.append(row)
        for engine in ("in_process", "ray"):
            if engine in row:
                r = row[engine]
                print(f"population {p.seed} {engine:10s} {r['seconds']:7.1f} s wall, {r['copies']:3d} copies, late "
                      f"score best {max(r['late']):6.3f} worst {min(r['late']):6.3f}")
        if not marina:
            print(f"population {p.seed} Ray / in-process wall clock: {row['ray']['seconds'] / row['in_process']['seconds']:.1f}x\n")
    if not marina:
        ratio = np.median([r["ray"]["seconds"] / r["in_process"]["seconds"] for r in rows])
        print(f"median wall-clock ratio, Ray / in-process, over {len(rows)} populations: {ratio:.1f}x "
              f"(Ray's start, {init_s:.1f} s, not included)")
    ray.shutdown()
    if not args.storage:
        shutil.rmtree(storage, ignore_errors=True)
    results = {"provenance": provenance(time.perf_counter() - t0), "task": args.task, "members": members,
               "steps": steps, "interval": interval, "ray_cpus": cpus, "ray_init_seconds": init_s,
               "config": config.to_json(), "populations": rows}
    atomic_write_text(out, json.dumps(results))
    print(f"\nwrote {out.relative_to(ROOT) if out.is_relative_to(ROOT) else out}")


if __name__ == "__main__":
    main()
