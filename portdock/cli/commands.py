"""The commands: ``plan`` and ``train`` train through :func:`portdock.learn.improved.train`, then report;
``experiment`` runs :func:`portdock.experiment.run_experiment`.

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
from .runs import save_interrupted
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


def _train(args, task: Task, argv):
    """Train (or continue) the task's learner through :func:`portdock.learn.improved.train`.

    The one training entry point does the checkpoints, the resume, the stop rule, the
    signals and the run record; here go the command line's messages: temporaries of an
    interrupted save removed, the warning when even the optimum may not dock, the budget,
    and on Ctrl-C or SIGTERM the saved run and how to resume it. Returns ``(trained,
    optimal_success, until)``, with ``trained`` None when the run was interrupted.
    """
    from ..files import remove_stale_temporaries
    from ..learn import improved
    from ..learn.config import HELP_LABELS, help_of
    from ..learn.runs import Interrupted, signal_guard

    env, path = task.env, task.checkpoint
    if path is not None:
        for stale in remove_stale_temporaries(path):
            print(f"portdock: removed {stale.name}, left in {stale.parent} by a save that was interrupted",
                  file=sys.stderr)
    resume = task.resume_state is not None
    auto = args.steps is None and not resume  # the port's budget: stop once near-optimal
    seed = args.seed if args.seed is not None else 0
    found = {}
    config = task.config
    if not resume:
        config = _with_port_gamma(args, env, config)
        print(f"portdock: help: {HELP_LABELS[help_of(config)]} (--potential sets it)",
              file=sys.stderr)

    def on_start(runner) -> None:
        found["until"] = args.steps if args.steps is not None else runner.config.total_steps
        found["optimal_success"] = warn_if_the_optimum_does_not_dock(env, runner.scorer,
                                                                     runner.config.max_episode_steps)
        if auto:
            print(f"portdock: training until near-optimal on the exact score (3 evaluations in a row), at most "
                  f"{found['until']:,} env steps (200 per water cell, at least 300 000); --steps sets a fixed budget",
                  file=sys.stderr)

    with signal_guard(claim=True):  # the command line owns its signals, even where it inherited them ignored
        try:
            trained = improved.train(
                env, task.learner, None if resume else [seed], config=None if resume else config,
                until=args.steps if resume else None, stop="best" if auto else "none",
                progress=not args.no_progress, checkpoint_path=path,
                checkpoint_every=args.checkpoint_every if path is not None else None, resume=resume,
                record=path.parent / "run.json" if path is not None else None, command=argv, on_start=on_start)
        except Interrupted as stop:
            save_interrupted(args, stop.agent, argv, stop.checkpoint, found["until"])
            return None, found["optimal_success"], found["until"]
        except (KeyError, RuntimeError, TypeError, ValueError) as err:
            if not resume or found:
                raise
            raise CLIError(f"--resume: cannot continue from {path} ({type(err).__name__}: {err}); "
                           "train afresh in another --checkpoint-dir") from None
    return trained, found["optimal_success"], found["until"]


def _with_port_gamma(args, env, config):
    """``config`` with the discount :func:`portdock.learn.improved.choose_gamma` picks for the port.

    Only where nothing set γ: a ``--config`` file or ``--preset`` keeps its own. Says so on
    stderr when it is not the default 0.99.
    """
    from ..learn import improved
    from .task import _config_fields

    if args.preset is not None or "gamma" in _config_fields(args):
        return config
    gamma = improved.choose_gamma(env, horizon=config.max_episode_steps)
    if gamma != config.gamma:
        print(f"portdock: discount gamma = {gamma}: with {config.gamma} the optimum of the discounted objective "
              "is not near-optimal on this port's undiscounted score", file=sys.stderr)
    return dataclasses.replace(config, gamma=gamma)


def plan(args, task: Task, argv) -> int:
    """The ``plan`` command: train, follow the greedy policy, smooth its path; write JSON and a figure."""
    from ..exact.values import policy_statistics
    from ..route.clearance import collides
    from ..route.repair import plan_route
    from ..route.turns import turning_points
    from ..route.grid import grid_path as route_grid_path
    from ..files import atomic_write_text

    t0 = time.perf_counter()
    trained, optimal_success, _ = _train(args, task, argv)
    if trained is None:
        return EXIT_INTERRUPTED
    seconds = time.perf_counter() - t0
    agent = trained.agent
    env, horizon = task.env, agent.config.max_episode_steps
    from ..exact.evaluation import first_near_optimal
    from ..learn.config import HELP_LABELS, help_of

    best = trained.best  # the member near-optimal first, else the best final score
    policy = trained.policies[best]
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
        "learner": task.learner, "member": best, "members": agent.members,
        "help": help_of(agent.config), "help_label": HELP_LABELS[help_of(agent.config)],
        "gamma": agent.config.gamma,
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
    from ..files import atomic_write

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
    """The ``train`` command: train (or continue) with checkpoints; write ``--json``'s record of the run."""
    from ..files import atomic_write_text
    from ..learn.runs import run_record

    trained, _, until = _train(args, task, argv)
    if trained is None:
        return EXIT_INTERRUPTED
    agent = trained.agent
    if args.json is not None:
        atomic_write_text(args.json, json.dumps(run_record(agent, argv, "finished", task.checkpoint, until),
                                                indent=2))
    h = agent.histories[0]
    score = h["eval/score"][-1] if h["eval/score"] else None
    print(f"trained to {agent.step} env steps; last exact score {score}; checkpoint {task.checkpoint}")
    return 0


def experiment_command(args, command_line) -> int:
    """The ``experiment`` command, its flags checked (:func:`portdock.cli.experiment_args.check_experiment_args`).

    Runs :func:`portdock.experiment.run_experiment` (every unit through
    :func:`portdock.learn.improved.train`) and prints the summary; ``command_line`` is the
    command as the results' provenance records it. Returns the exit status: 0 done, 130
    interrupted (run the same command again to resume), 2 a results file or checkpoint
    that cannot be resumed (one line), 1 a full disk or a bug (one line).
    """
    import os

    from ..experiment import ExperimentSpec, run_experiment
    from ..results import format_summary, summarize
    from .args import EXIT_BAD_INPUT

    try:
        import torch

        torch.set_num_threads(1)
        spec = ExperimentSpec(seeds=args.seeds, populations=args.populations, members=args.members,
                              budget=args.budget, arms=args.arms, potential=args.potential, epsilon=args.epsilon,
                              ranking=args.ranking, rates=args.rates)
        t0 = time.perf_counter()
        results = run_experiment(spec, args.out, args.checkpoint_every, progress=not args.no_progress,
                                 argv=command_line, fresh=args.fresh)
    except KeyboardInterrupt as err:
        print(f"portdock: interrupted ({err or 'Ctrl-C'}); run the same command again to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (CLIError, ValueError) as err:  # ValueError: ResultsError, CheckpointError, the spec's own checks
        print(f"portdock: error: {one_line(err)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError as err:  # the estimate let it through; still one line
        print(f"portdock: error: out of memory ({one_line(err)}); lower --seeds or --members", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as err:  # a disk that fills up, a folder removed during the run, ...
        where = f" {err.filename}:" if getattr(err, "filename", None) else ""
        print(f"portdock: error:{where} {err.strerror or one_line(err)}; the units already finished are kept in "
              "--out", file=sys.stderr)
        return 1
    except Exception as err:  # a bug: one line, and the traceback on request
        if os.environ.get("PORTDOCK_TRACEBACK"):
            raise
        print(f"portdock: internal error: {type(err).__name__}: {one_line(err)} (set PORTDOCK_TRACEBACK=1 to "
              "see where)", file=sys.stderr)
        return 1
    print(f"wrote {args.out} in {time.perf_counter() - t0:.0f} s")
    summary = summarize(results)
    baselines = {arm: s for arm, s in summary.items() if arm != "improved"}
    if baselines:
        print(format_summary(baselines))
    if "improved" in summary:
        print(population_table(results))
    return 0


def population_table(results: dict) -> str:
    """The improved learner's populations of a results file, one line each (a population is one sample).

    Per population: its first member to count (the population's env steps to near-optimal),
    its median member's, how many members count and the spread of the members' late scores;
    then the medians over populations. Members are never pooled as independent runs.
    """
    import numpy as np

    from .. import stats

    pops = [u["histories"] for u in results["units"].values() if u["arm"] == "improved"]
    last = min([8] + [len(h["eval/score"]) for pop in pops for h in pop])
    rows = [stats.population_summary(pop, last=last) for pop in pops]
    steps = lambda v: f"{v / 1e3:.0f} k" if np.isfinite(v) else "n.r."  # noqa: E731
    lines = [f"{'improved, population':22s} {'first member':>13s} {'median member':>14s} {'members':>8s} "
             f"{'spread':>7s}"]
    for i, r in enumerate(rows):
        lines.append(f"{f'pop{i}':22s} {steps(r.first_steps):>13s} {steps(r.median_steps):>14s} "
                     f"{int(np.isfinite(r.steps).sum()):>3d}/{r.members:<4d} {r.spread:7.3f}")
    first = np.array([r.first_steps for r in rows])
    lines.append(f"{f'{int(np.isfinite(first).sum())} of {len(rows)} populations':22s} "
                 f"{steps(stats.censored_median(first)):>13s} "
                 f"{steps(stats.censored_median(np.array([r.median_steps for r in rows]))):>14s} "
                 f"{'':>8s} {float(np.median([r.spread for r in rows])):7.3f}  (medians over populations)")
    return "\n".join(lines)


def one_line(err: BaseException) -> str:
    """``err``'s message on one line (its type's name if it has none)."""
    return " ".join(str(err).split()) or type(err).__name__
