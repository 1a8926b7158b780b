"""The command line: ``python -m portdock plan`` and ``python -m portdock train``.

``plan`` trains a Double DQN + PER learner on a port (the bundled marina, an image or an
ASCII file), follows its greedy policy from a start, smooths the grid path into a route
and writes a figure and a JSON summary. ``train`` trains with checkpoints and can resume.
Bad flags or files end with a one-line reason and exit status 2.

Introduced in chapter 9, *The final feasible route*.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["main", "build_parser"]


#: Ports with more water cells than this get :func:`portdock.dqn.large_port_config` by default.
LARGE_WATER = 1_000


class CLIError(Exception):
    """A problem with the command line's input, reported in one line."""


def _cell(text: str) -> tuple[int, int]:
    try:
        r, c = (int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected ROW,COL (e.g. 46,3), got {text!r}") from None
    return r, c


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive whole number of env steps, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m portdock``."""
    p = argparse.ArgumentParser(prog="python -m portdock", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)

    def task_args(sp):
        sp.add_argument("--map", default="bundled",
                        help="'bundled', 'training' (the small harbour), an image file or an ASCII map file")
        sp.add_argument("--block", type=int, default=10, help="pixels per cell for an image map")
        sp.add_argument("--land", choices=["bright", "dark"], default="bright", help="land colour in an image map")
        sp.add_argument("--start", type=_cell, action="append", help="start cell ROW,COL (repeatable)")
        sp.add_argument("--goal", type=_cell, help="berth cell ROW,COL")
        sp.add_argument("--wind", default="medium", help="none, low, medium, high or mixed")
        sp.add_argument("--wind-direction", choices=["E", "S", "W", "N"], help="one direction for every zone")
        sp.add_argument("--wind-seed", type=int, default=0, help="seed of the wind zones")
        sp.add_argument("--expansion", type=int, default=None, help="expansion depth (default: chosen by the rule)")
        sp.add_argument("--collision", type=float, default=None,
                        help="reward on hitting land (default -10); deep expansion needs a larger penalty, e.g. -50")
        sp.add_argument("--seed", type=int, default=0, help="training seed")
        sp.add_argument("--steps", type=_positive_int, default=None, help="training budget in env steps")
        sp.add_argument("--preset", choices=["auto", "small", "large"], default="auto",
                        help="learner settings: 'small' = book_config (the training harbour), 'large' = "
                             f"large_port_config (the marina); 'auto' picks 'large' above {LARGE_WATER} water cells")
        sp.add_argument("--no-progress", action="store_true", help="hide the progress bar")

    plan = sub.add_parser("plan", help="train, then plan and smooth a route; write a figure and JSON")
    task_args(plan)
    plan.add_argument("--out", type=Path, help="figure file (PNG)")
    plan.add_argument("--json", type=Path, help="summary file (JSON)")
    plan.add_argument("--min-clearance", type=float, default=0.5, help="route clearance from land, cells")

    train = sub.add_parser("train", help="train with checkpoints; resume with --resume")
    task_args(train)
    train.add_argument("--config", type=Path, help="JSON file of DQNConfig fields")
    train.add_argument("--checkpoint-dir", type=Path, required=True, help="folder for agent.pt")
    train.add_argument("--resume", action="store_true", help="continue from the folder's checkpoint")
    train.add_argument("--checkpoint-every", type=_positive_int, default=10_000, help="env steps between checkpoints")
    return p


def _load_map(args):
    from . import maps
    from .maps import PortMap

    if args.map == "bundled":
        pm = maps.bundled()
    elif args.map == "training":
        pm = maps.training_harbour()
    else:
        path = Path(args.map)
        if not path.is_file():
            raise CLIError(f"no map file at {path}")
        if path.suffix.lower() in (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"):
            if not (args.start and args.goal):
                raise CLIError("an image map needs --start ROW,COL and --goal ROW,COL")
            return PortMap.from_image(path, args.start, args.goal, block=args.block, land=args.land)
        pm = PortMap.from_ascii(path.read_text(), name=path.stem)
    if args.start or args.goal:
        pm = pm.replace(starts=args.start or pm.starts, goal=args.goal or pm.goal)
    return pm


def _task(args):
    from .env import PortDockingEnv
    from .model import Rewards

    pm = _load_map(args)
    rewards = Rewards() if args.collision is None else Rewards(collision=args.collision)
    if rewards.collision >= 0:
        raise CLIError(f"--collision must be negative (a penalty), got {args.collision:g}")
    return PortDockingEnv(pm, wind=args.wind, wind_direction=args.wind_direction,
                          wind_seed=args.wind_seed, expansion_depth=args.expansion, rewards=rewards)


def _warn_if_the_optimum_does_not_dock(env, scorer) -> float:
    """Warn on stderr when even the exact optimum may fail to dock; returns its worst success.

    If the same task with a collision penalty of -50 docks clearly more often, the
    penalty is the cause and the warning says so; otherwise the wind itself makes
    docking uncertain.
    """
    from . import planning
    from .env import PortDockingEnv

    worst = float(planning.policy_statistics(env, scorer.optimal_policy).success.min())
    if worst >= 0.99:
        return worst
    rewards = env.model.rewards
    why = "the wind makes docking uncertain on this task even for the best policy"
    if rewards.collision > -50:
        harsher = PortDockingEnv(env.port_map, wind=env.wind, expansion_depth=env.expansion_depth,
                                 rewards=dataclasses.replace(rewards, collision=-50.0))
        policy = planning.value_iteration(harsher, 1.0)[1]
        alt = float(planning.policy_statistics(env, policy).success.min())
        if alt > worst + 0.05:
            why = (f"a collision ({rewards.collision:g}) costs less than the expansion penalties on the way in; "
                   f"with --collision -50 the optimum docks with probability {alt:.2f}")
    print(f"portdock: warning: even the optimal policy docks with probability only {worst:.2f} from its "
          f"worst start: {why}.", file=sys.stderr)
    return worst


def _config(args, env):
    from .dqn import DQNConfig, book_config, large_port_config

    large = args.preset == "large" or (args.preset == "auto" and env.port_map.water.sum() > LARGE_WATER)
    cfg = large_port_config() if large else book_config()
    if getattr(args, "config", None):
        try:
            fields = json.loads(Path(args.config).read_text())
        except (OSError, json.JSONDecodeError) as err:
            raise CLIError(f"cannot read config {args.config}: {err}") from None
        if not isinstance(fields, dict):
            raise CLIError(f"config {args.config} must hold one JSON object of DQNConfig fields, "
                           f"got a {type(fields).__name__}")
        known = {f.name for f in dataclasses.fields(DQNConfig)}
        unknown = sorted(set(fields) - known)
        if unknown:
            raise CLIError(f"unknown config fields {unknown}; known: {sorted(known)}")
        cfg = dataclasses.replace(cfg, **fields)  # DQNConfig checks every value (ValueError)
    steps = args.steps if args.steps is not None else max(cfg.total_steps, 40 * env.model.port_map.water.sum())
    return dataclasses.replace(cfg, total_steps=int(steps))


def _check_figure_suffix(path) -> None:
    """Refuse an ``--out`` file whose suffix matplotlib cannot write (before any training)."""
    if path is None:
        return
    from matplotlib.figure import Figure

    formats = Figure().canvas.get_supported_filetypes()
    if path.suffix[1:].lower() not in formats:
        raise CLIError(f"--out {path}: give a figure file ending in one of "
                       f"{', '.join('.' + f for f in sorted(formats))} (for example route.png)")


def _plan(args) -> int:
    from . import planning, plotting, routes
    from .checkpoint import atomic_write, atomic_write_text
    from .dqn import DQN

    _check_figure_suffix(args.out)  # before training, not after
    env = _task(args)
    cfg = _config(args, env)
    t0 = time.perf_counter()
    agent = DQN(env, cfg, seeds=[args.seed])
    optimal_success = _warn_if_the_optimum_does_not_dock(env, agent.scorer)  # before training, not after
    agent.run(progress=not args.no_progress)
    seconds = time.perf_counter() - t0
    policy = agent.greedy_policies()[0]
    pm = env.port_map
    start = pm.starts[0]
    stats = planning.policy_statistics(env, policy)
    grid_path = planning.nominal_path(env, policy, start)
    # a bump against the chart's edge repeats a cell; it is not a move of the path
    grid_path = [c for i, c in enumerate(grid_path) if i == 0 or c != grid_path[i - 1]]
    success = grid_path[-1] == pm.goal
    route = report = None
    if success:
        route, report = routes.plan_route(grid_path, pm, min_clearance=args.min_clearance)
    summary = {
        "map": pm.name, "start": list(start), "goal": list(pm.goal), "wind": args.wind,
        "expansion_depth": env.expansion_depth,
        "grid_path": [list(map(int, c)) for c in grid_path],
        "turning_points": [list(map(int, c)) for c in routes.turning_points(grid_path)] if success else [],
        "route": np.round(route.points, 4).tolist() if route is not None else [],
        "success": bool(success),
        "collision_free": bool(route is not None and not routes.collides(route.points, pm.land)),
        "min_clearance": float(report.clearance) if report is not None else None,
        "min_clearance_m": report.clearance_m if report is not None else None,
        "policy_return": float(stats.returns[0]),
        "optimal_return": float(agent.scorer.g_star[0]),
        "success_probability": float(stats.success[0]),
        "optimal_success_probability": optimal_success,
        "env_steps": int(agent.step), "seconds": round(seconds, 2),
    }
    if args.json:
        atomic_write_text(args.json, json.dumps(summary, indent=2))
    if args.out:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(8, 6))
        plotting.plot_map(pm, env.model.layers, ax=ax, title=f"{pm.name}: {args.wind} wind")
        lines, labels = [grid_path], ["grid path"]
        if route is not None:
            lines.append(route.points)
            labels.append("smoothed route")
        plotting.plot_paths(lines, labels, ax=ax)
        atomic_write(args.out, lambda f: fig.savefig(f, format=args.out.suffix[1:].lower(), dpi=110,
                                                     bbox_inches="tight"))
        plt.close(fig)
    print(f"{'docked' if success else 'did not dock'}: policy return {summary['policy_return']:.2f} "
          f"(optimum {summary['optimal_return']:.2f}), {summary['env_steps']} env steps, {seconds:.1f} s")
    return 0 if success else 1


def _train(args) -> int:
    from .dqn import DQN

    env = _task(args)
    path = args.checkpoint_dir / "agent.pt"
    if args.resume:
        agent = DQN.load(path, env)
        until = args.steps if args.steps is not None else agent.config.total_steps
    else:
        if path.exists():
            raise CLIError(f"{path} exists; pass --resume to continue it or choose another --checkpoint-dir")
        agent = DQN(env, _config(args, env), seeds=[args.seed])
        until = agent.config.total_steps
    histories = agent.run(until=until, progress=not args.no_progress, checkpoint_path=path,
                          checkpoint_every=args.checkpoint_every)
    score = histories[0]["eval/score"][-1] if histories[0]["eval/score"] else None
    print(f"trained to {agent.step} env steps; last exact score {score}; checkpoint {path}")
    return 0


def main(argv=None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return _plan(args) if args.command == "plan" else _train(args)
    except (CLIError, ValueError, FileNotFoundError) as err:
        print(f"portdock: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
