"""The two commands, ``plan`` and ``train``: train (with checkpoints and Ctrl-C), then report.

Part of :mod:`portdock.cli`.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from .args import CLIError, EXIT_INTERRUPTED
from .runs import StopOnSignal, run_record, save_interrupted
from .task import Task


def warn_if_the_optimum_does_not_dock(env, scorer, horizon: int) -> float:
    """Warn on stderr when even the exact optimum may fail to dock; returns its worst success.

    If the same task docks clearly more often with a collision penalty of -50, or with a
    longer episode limit, that is named as the cause (with the flag that changes it);
    otherwise the wind itself makes docking uncertain.
    """
    from ..exact.values import policy_statistics, value_iteration
    from ..world.env import PortDockingEnv

    worst = float(policy_statistics(env, scorer.optimal_policy, horizon=horizon).success.min())
    if worst >= 0.99:
        return worst
    rewards = env.model.rewards
    why = "the wind makes docking uncertain on this task even for the best policy"
    longer = policy_statistics(env, scorer.optimal_policy, horizon=4 * horizon).success.min()
    if longer > worst + 0.05:
        why = (f"it needs more than the {horizon}-step episode limit; with --max-episode-steps {4 * horizon} "
               f"it docks with probability {longer:.2f}")
    elif rewards.collision > -50:
        harsher = PortDockingEnv(env.port_map, wind=env.wind, expansion_depth=env.expansion_depth,
                                 rewards=dataclasses.replace(rewards, collision=-50.0))
        policy = value_iteration(harsher, 1.0)[1]
        alt = float(policy_statistics(env, policy, horizon=horizon).success.min())
        if alt > worst + 0.05:
            why = (f"a collision ({rewards.collision:g}) costs less than the expansion penalties on the way in; "
                   f"with --collision -50 the optimum docks with probability {alt:.2f}")
    print(f"portdock: warning: even the optimal policy docks with probability only {worst:.2f} from its "
          f"worst start: {why}.", file=sys.stderr)
    return worst


def _train(args, task: Task, argv, until: int | None = None):
    """Build or load the learner and train it under the Ctrl-C guard.

    Returns ``(agent, interrupted, optimal_success, until)``.
    """
    from ..learn import checkpoint as ckpt
    from ..exact.evaluation import first_near_optimal

    env, path = task.env, task.checkpoint
    agent, population, until = _learner(args, task, until)
    optimal_success = warn_if_the_optimum_does_not_dock(env, agent.scorer, agent.config.max_episode_steps)
    auto = args.steps is None and task.resume_state is None  # the port's budget: stop once near-optimal
    if auto:
        print(f"portdock: training until near-optimal on the exact score (3 evaluations in a row), at most "
              f"{until:,} env steps (60 000 + 100 per water cell); --steps sets a fixed budget", file=sys.stderr)
    guard = StopOnSignal()

    def callback(a) -> bool:
        if population is not None:
            population.after_iteration(a)  # PBT's exploit and explore steps
        return guard(a)

    def near_optimal(a) -> bool:  # asked right after each evaluation: the policy that counted is kept
        return auto and any(first_near_optimal(h) for h in a.histories)

    with guard:
        agent.run(until=until, progress=not args.no_progress, checkpoint_path=path,
                  checkpoint_every=args.checkpoint_every if path is not None else None, callback=callback,
                  saver=population.save if population is not None else None, stop=near_optimal)
        interrupted = guard.signal is not None and agent.step < until
        if interrupted:
            save_interrupted(args, agent, population, argv, path, until)
        elif path is not None:
            ckpt.atomic_write_text(path.parent / "run.json",
                                   json.dumps(run_record(agent, argv, "finished", path, until), indent=2))
    return agent, interrupted, optimal_success, until


def _learner(args, task: Task, until: int | None):
    """The DQN (or PBT population) to train: loaded from ``--resume``'s checkpoint, or new.

    Removes temporaries left by an interrupted save first. Returns ``(agent, population,
    until)``: ``population`` is None unless the improved learner trains a new population.
    """
    from ..learn import checkpoint as ckpt
    from ..learn.dqn import DQN

    env, cfg, path = task.env, task.config, task.checkpoint
    if path is not None:
        for stale in ckpt.remove_stale_temporaries(path):
            print(f"portdock: removed {stale.name}, left in {stale.parent} by a save that was interrupted",
                  file=sys.stderr)
    if task.resume_state is not None:
        try:
            agent = DQN.load(path, env)
        except (KeyError, RuntimeError, TypeError, ValueError) as err:
            raise CLIError(f"--resume: cannot continue from {path} ({type(err).__name__}: {err}); "
                           "train afresh in another --checkpoint-dir") from None
        until = args.steps if args.steps is not None else agent.config.total_steps
    population = None
    if task.resume_state is None:
        seed = args.seed if args.seed is not None else 0
        if getattr(args, "learner", None) == "improved":
            from ..learn.improved import improved_pbt
            from ..learn.pbt import PBT

            population = PBT(env, cfg, improved_pbt(seed))
            agent = population.agent
        else:
            agent = DQN(env, cfg, seeds=[seed])
        until = cfg.total_steps
    return agent, population, until


def plan(args, task: Task, argv) -> int:
    """The ``plan`` command: train, follow the greedy policy, smooth its path; write JSON and a figure."""
    from ..exact.values import policy_statistics
    from ..route.clearance import collides
    from ..route.repair import plan_route
    from ..route.turns import turning_points
    from ..route.grid import grid_path as route_grid_path
    from ..learn.checkpoint import atomic_write_text

    t0 = time.perf_counter()
    agent, interrupted, optimal_success, _ = _train(args, task, argv)
    if interrupted:
        return EXIT_INTERRUPTED
    seconds = time.perf_counter() - t0
    env, horizon = task.env, agent.config.max_episode_steps
    from ..exact.evaluation import first_near_optimal
    from ..learn.improved import best_learner

    best = best_learner(agent.histories)  # the member near-optimal first, else the best final score
    policy = agent.greedy_policies()[best]
    pm = env.port_map
    start = pm.starts[0]
    stats = policy_statistics(env, policy, horizon=horizon)
    grid_path = route_grid_path(env, policy, start, max_steps=horizon)  # a bump against the edge is no move
    success = grid_path[-1] == pm.goal
    route = report = None
    if success:
        route, report = plan_route(grid_path, pm, min_clearance=args.min_clearance)
    summary = {
        "map": pm.name, "start": list(start), "goal": list(pm.goal), "wind": args.wind,
        "expansion_depth": env.expansion_depth, "max_episode_steps": horizon,
        "grid_path": [list(map(int, c)) for c in grid_path],
        "turning_points": [list(map(int, c)) for c in turning_points(grid_path)] if success else [],
        "route": np.round(route.points, 4).tolist() if route is not None else [],
        "success": bool(success),
        "collision_free": bool(route is not None and not collides(route.points, pm.land)),
        "min_clearance": float(report.clearance) if report is not None else None,
        "min_clearance_m": report.clearance_m if report is not None else None,
        "policy_return": float(stats.returns[0]),
        "optimal_return": float(agent.scorer.g_star[0]),
        "success_probability": float(stats.success[0]),
        "optimal_success_probability": optimal_success,
        "env_steps": int(agent.step), "seconds": round(seconds, 2),
        "learner": getattr(args, "learner", None) or "ddqn_per", "member": best, "members": agent.members,
        "near_optimal": first_near_optimal(agent.histories[best]) is not None,
    }
    if args.json:
        atomic_write_text(args.json, json.dumps(summary, indent=2))
    if args.out:
        _write_route_figure(args.out, env, args.wind, grid_path, route)
    print(f"{'docked' if success else 'did not dock'}: policy return {summary['policy_return']:.2f} "
          f"(optimum {summary['optimal_return']:.2f}), {summary['env_steps']} env steps, {seconds:.1f} s")
    return 0 if success else 1


def _write_route_figure(out: Path, env, wind: str, grid_path, route) -> None:
    """The map with its expansion layers, the grid path and the smoothed route, written atomically to ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .. import plotting
    from ..learn.checkpoint import atomic_write

    pm = env.port_map
    fig, ax = plt.subplots(figsize=(8, 6))
    plotting.plot_map(pm, env.model.layers, ax=ax, title=f"{pm.name}: {wind} wind")
    lines, labels = [grid_path], ["grid path"]
    if route is not None:
        lines.append(route.points)
        labels.append("smoothed route")
    plotting.plot_paths(lines, labels, ax=ax)
    atomic_write(out, lambda f: fig.savefig(f, format=out.suffix[1:].lower(), dpi=110, bbox_inches="tight"))
    plt.close(fig)


def train_command(args, task: Task, argv) -> int:
    from ..learn.checkpoint import atomic_write_text

    agent, interrupted, _, until = _train(args, task, argv)
    if interrupted:
        return EXIT_INTERRUPTED
    if args.json is not None:
        atomic_write_text(args.json, json.dumps(run_record(agent, argv, "finished", task.checkpoint, until),
                                                indent=2))
    h = agent.histories[0]
    score = h["eval/score"][-1] if h["eval/score"] else None
    print(f"trained to {agent.step} env steps; last exact score {score}; checkpoint {task.checkpoint}")
    return 0


def one_line(err: BaseException) -> str:
    return " ".join(str(err).split()) or type(err).__name__
