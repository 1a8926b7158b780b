"""From flags to a task: the map, the learner's config, the resources it needs, a resume.

Part of :mod:`portdock.cli`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import NamedTuple

from .args import DQN_CHECKPOINT_KEYS, LARGE_WATER, MAX_IMAGE_PIXELS, CLIError, count_text
from .checks import available_memory, block_that_fits, duration_text, gigabytes, is_image, too_many_cells


def load_map(args):
    """The port map of ``--map``, ``--start`` and ``--goal``, its size checked before it is decoded."""
    from ..world import imaging
    from ..world.ports import bundled, dalian, training_harbour
    from ..world.portmap import PortMap, PortMapError

    if args.map == "bundled":
        pm = bundled()
    elif args.map == "training":
        pm = training_harbour()
    elif args.map == "dalian":
        pm = dalian()
    else:
        path = Path(args.map)
        if is_image(path):
            if not (args.start and args.goal):
                raise CLIError(f"--map {path}: an image map needs --start ROW,COL and --goal ROW,COL")
            try:
                height, width = imaging.image_size(path)
            except ValueError as err:
                raise CLIError(f"--map {err}") from None
            rows, cols = height // args.block, width // args.block
            if rows == 0 or cols == 0:
                raise CLIError(f"--map {path}: the {width} x {height}-pixel image is smaller than one cell of "
                               f"--block {args.block} pixels; give a smaller --block")
            fits = block_that_fits(height, width, args.block, args.max_cells)
            too_many_cells(args, rows, cols, f"--map {path} at --block {args.block}",
                            f"use --block {fits} (a {height // fits} x {width // fits} grid) or raise --max-cells")
            if height * width > MAX_IMAGE_PIXELS:
                raise CLIError(f"--map {path} has {count_text(height * width)} pixels, more than the "
                               f"{count_text(MAX_IMAGE_PIXELS)} that are decoded safely; scale the image down (by "
                               f"{args.block}, with --block 1, for the same grid)")
            available = available_memory()
            if available is not None and 40 * height * width > available:
                raise CLIError(f"--map {path}: decoding its {width} x {height} pixels needs about "
                               f"{gigabytes(40 * height * width)}, more than the {gigabytes(available)} available; "
                               "scale the image down")
            try:
                return PortMap.from_image(path, args.start, args.goal, block=args.block, land=args.land)
            except PortMapError as err:
                if str(path) in str(err):  # about the image itself (all land, all water)
                    raise CLIError(f"--map {err}") from None
                raise CLIError(f"--map {path}, --start/--goal: {err}") from None
            except ValueError as err:
                raise CLIError(f"--map {err}" if str(path) in str(err) else f"--map {path}: {err}") from None
        size = path.stat().st_size
        if size > 4 * args.max_cells + 65_536:  # more bytes than any map within the limit has
            raise CLIError(f"--map {path} holds {count_text(size)} bytes, more than a map of {count_text(args.max_cells)} cells "
                           "(--max-cells) can; draw the map with fewer cells")
        try:
            pm = PortMap.from_ascii_file(path)
        except PortMapError as err:
            raise CLIError(f"--map {err}") from None
        too_many_cells(args, *pm.shape, f"--map {path}", "draw the map with larger (fewer) cells, or raise "
                                                          "--max-cells")
    if args.start or args.goal:
        try:
            pm = pm.replace(starts=args.start or pm.starts, goal=args.goal or pm.goal)
        except PortMapError as err:
            flags = "/".join(f for f, v in (("--start", args.start), ("--goal", args.goal)) if v)
            raise CLIError(f"{flags}: {err}") from None
    return pm


def _config_fields(args) -> dict:
    """The fields of ``--config`` (a JSON object), checked against DQNConfig's names."""
    if getattr(args, "config", None) is None:
        return {}
    try:
        fields = json.loads(Path(args.config).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise CLIError(f"--config: cannot read {args.config}: {err}") from None
    if not isinstance(fields, dict):
        raise CLIError(f"--config {args.config} must hold one JSON object of DQNConfig fields, "
                       f"got a {type(fields).__name__}")
    from ..learn.config import DQNConfig  # no torch: a bad file fails fast

    known = {f.name for f in dataclasses.fields(DQNConfig)}
    unknown = sorted(set(fields) - known)
    if unknown:
        import difflib

        hints = [f"{u!r} (did you mean {close[0]!r}?)" if (close := difflib.get_close_matches(u, known, 1)) else repr(u)
                 for u in unknown]
        raise CLIError(f"--config {args.config}: unknown config field{'s' if len(unknown) > 1 else ''} "
                       f"{', '.join(hints)}; the fields are those of portdock.learn.config.DQNConfig: "
                       f"{', '.join(sorted(known))}")
    return fields


def config_from_args(args, port_map, fields=None):
    """The learner's :class:`DQNConfig`: the preset, then ``--config``'s fields, then the flags."""
    fields = _config_fields(args) if fields is None else fields  # a file that is not JSON: before torch loads
    from ..learn.presets import book_config, large_port_config

    if getattr(args, "learner", None) is not None and args.preset is not None:
        raise CLIError("--preset applies to the default learner only; drop it or drop --learner")
    if args.preset is not None:  # the chapters' settings, shaped by the chart (help from a solved model)
        large = args.preset == "large" or (args.preset == "auto" and port_map.water.sum() > LARGE_WATER)
        cfg = large_port_config() if large else book_config()
    else:  # the reward alone, unless --potential names a help
        from ..learn import improved

        cfg = improved.learner_config(getattr(args, "learner", None) or DEFAULT_LEARNER, port_map)
    if getattr(args, "potential", None) is not None:
        from ..learn.config import HELP

        cfg = dataclasses.replace(cfg, **HELP[args.potential])
    if fields:
        try:
            cfg = dataclasses.replace(cfg, **fields)  # DQNConfig checks every value
        except (ValueError, TypeError) as err:
            raise CLIError(f"--config {args.config}: {err}") from None
    changes = {}
    if args.max_episode_steps is not None:
        changes["max_episode_steps"] = args.max_episode_steps
    from ..learn.improved import default_budget

    steps = args.steps if args.steps is not None else default_budget(port_map)
    changes["total_steps"] = int(steps)
    try:
        return dataclasses.replace(cfg, **changes)
    except ValueError as err:
        raise CLIError(str(err)) from None


def learner_bytes(cfg, members: int, n_states: int) -> int:
    """Memory a :class:`portdock.learn.dqn.DQN` of ``cfg`` needs for its replay memory and episodes.

    Per member and stored transition: state, next state and action (8 bytes each), reward
    (4) and termination (1); prioritized replay adds a sum tree of ``2 * 2^ceil(log2 N)``
    float64 nodes. A checkpoint copies it once more while it is written. Plus the batched
    episodes (about 200 bytes each) and the target network's table of Q-values (``S x 4``
    float32 per member).
    """
    n = cfg.buffer_size
    per_member = 29 * n
    if cfg.prioritized:
        per_member += 16 * (1 << max(n - 1, 0).bit_length())
    table = 48 * members * n_states if getattr(cfg, "network", "mlp") == "table" else 0  # values, target, gradient
    return 2 * members * per_member + 200 * members * cfg.n_envs + 16 * members * n_states + table


def _check_resources(args, port_map, cfg) -> None:
    """Refuse a learner or a grid that cannot fit in memory; say what exact planning costs."""
    from ..exact.cost import exact_planning_cost

    available = available_memory()
    cost = exact_planning_cost(port_map)
    need = learner_bytes(cfg, 10 if getattr(args, "learner", None) == "improved" else 1, port_map.land.size)
    if available is not None:
        if cost.bytes > available:
            raise CLIError(f"exact planning on this {port_map.shape[0]} x {port_map.shape[1]} grid needs about "
                           f"{gigabytes(cost.bytes)}, more than the {gigabytes(available)} available; use a larger --block "
                           "(fewer cells)")
        if need + cost.bytes > available:
            source = f"--config {args.config}: " if getattr(args, "config", None) else ""
            raise CLIError(f"{source}a replay memory of buffer_size={count_text(cfg.buffer_size)} transitions and "
                           f"n_envs={count_text(cfg.n_envs)} episodes needs about {gigabytes(need)}, more than the "
                           f"{gigabytes(max(available - cost.bytes, 0))} available; lower buffer_size (the preset's is "
                           f"{count_text(_preset_buffer(args, port_map))})")
    if cost.seconds > 5 and not args.no_progress:
        print(f"portdock: note: exact planning on this {port_map.shape[0]} x {port_map.shape[1]} grid takes about "
              f"{duration_text(cost.seconds)} per solve (two or three before training; progress bars follow)",
              file=sys.stderr)


def _preset_buffer(args, port_map) -> int:
    from ..learn.presets import book_config, large_port_config

    if args.preset is None:
        from ..learn import improved

        return improved.learner_config(getattr(args, "learner", None) or DEFAULT_LEARNER, port_map).buffer_size
    large = args.preset == "large" or (args.preset == "auto" and port_map.water.sum() > LARGE_WATER)
    return (large_port_config() if large else book_config()).buffer_size


def _check_episode_limit(port_map, horizon: int) -> None:
    """Refuse a task where the berth is beyond the episode limit from a start."""
    dist = port_map.water_distance()
    for start in port_map.starts:
        d = dist[start]
        if d > horizon:
            suggested = int(2 ** math.ceil(math.log2(max(2 * d, 1))))
            raise CLIError(f"the berth {port_map.goal} is {int(d)} steps from the start {start} along the shortest "
                           f"water route, more than the {horizon}-step episode limit, so no policy can dock in "
                           f"time; raise it with --max-episode-steps {suggested}")


def _check_clearance(args, port_map) -> None:
    """Refuse a ``--min-clearance`` that the start or the berth cannot have."""
    from ..route.clearance import clearance
    for what, cell in (("start", port_map.starts[0]), ("berth", port_map.goal)):
        room = clearance([cell], port_map.land).cells
        if args.min_clearance > room + 1e-9:
            raise CLIError(f"--min-clearance {args.min_clearance:g}: the {what} {cell} is only {room:.2f} cells "
                           f"from land, so no route from it can keep {args.min_clearance:g}; give "
                           f"--min-clearance {math.floor(room * 100) / 100:g} or less")


#: The learner the command line trains without ``--learner``: Double DQN + PER (the reward alone; or ``--preset``'s settings).
DEFAULT_LEARNER = "ddqn_per"
#: The kind of checkpoint each learner writes (:meth:`DQN.save`, :meth:`PBT.save`).
KINDS = {"portdock.learn.dqn": "a single learner", "portdock.learn.pbt": "a PBT population (--learner improved)"}


class Task(NamedTuple):
    """What :func:`prepare` checked and built: everything a run needs but the learner."""

    port_map: object
    env: object
    config: object
    checkpoint: Path | None
    resume_state: dict | None
    learner: str = DEFAULT_LEARNER
    """the arm of :func:`portdock.learn.improved.train`: ``--learner``, or the checkpoint's kind on ``--resume``"""


def _resumed_learner(args, state: dict, path: Path) -> str:
    """The learner a checkpoint continues (a population is ``improved``), refused if ``--learner`` contradicts it."""
    population = state["kind"] == "portdock.learn.pbt"
    given = getattr(args, "learner", None)
    if given is not None and (given == "improved") != population:
        raise CLIError(f"--resume: --learner {given} contradicts the checkpoint {path}, {KINDS[state['kind']]}; "
                       f"drop --learner to continue it, or start a new run in another --checkpoint-dir")
    return "improved" if population else (given or DEFAULT_LEARNER)


def _check_resume(args, env, cfg, path: Path) -> dict:
    """Read the checkpoint (a single learner's or a population's) and refuse flags that contradict it."""
    from ..files import task_fingerprint
    from ..learn import checkpoint as ckpt
    from ..learn.config import DQNConfig

    state = ckpt.load(path, kind=tuple(KINDS), task=task_fingerprint(env.model), keys=DQN_CHECKPOINT_KEYS)
    try:
        saved = DQNConfig.from_json(state["config"])
        seeds = [int(s) for s in state["seeds"].tolist()]
        if state["kind"] == "portdock.learn.pbt":  # the members' seeds derive from the population's
            seeds = [int(json.loads(state["pbt"])["seed"])]
        step = int(state["counters"][0])
    except Exception as err:  # written by another version, or edited
        raise CLIError(f"--resume: {path} holds a config or counters this version cannot read "
                       f"({type(err).__name__}: {err}); train afresh in another --checkpoint-dir") from None
    _resumed_learner(args, state, path)
    fix = f"drop it to continue the run in {args.checkpoint_dir}, or start a new run in another --checkpoint-dir"
    if args.seed is not None and seeds != [args.seed]:
        raise CLIError(f"--resume: --seed {args.seed} contradicts the checkpoint, trained with seed "
                       f"{', '.join(map(str, seeds))}; {fix}")
    given = [f for f, v in (("--preset", args.preset), ("--config", getattr(args, "config", None)),
                            ("--learner", getattr(args, "learner", None)),
                            ("--max-episode-steps", args.max_episode_steps)) if v is not None]
    if given:
        # the settings these flags give a new run (a preset or a config file sets them all)
        names = [f.name for f in dataclasses.fields(DQNConfig) if f.name != "total_steps"] \
            if given != ["--max-episode-steps"] else ["max_episode_steps"]
        differ = [k for k in names if getattr(cfg, k) != getattr(saved, k)]
        if differ:
            shown = ", ".join(f"{k}={getattr(cfg, k)!r} (checkpoint: {getattr(saved, k)!r})" for k in differ[:3])
            raise CLIError(f"--resume: {' and '.join(given)} set{'s' if len(given) == 1 else ''} {shown}"
                           f"{' and more' if len(differ) > 3 else ''}, which contradicts the checkpoint; {fix}")
    _check_episode_limit(env.port_map, saved.max_episode_steps)
    until = args.steps if args.steps is not None else saved.total_steps
    if until <= step:
        raise CLIError(f"--resume: the checkpoint in {args.checkpoint_dir} is already trained to {step} env steps; "
                       f"give --steps above {step} to continue it")
    return state


def prepare(args) -> Task:
    """Read the inputs and check every cost and consistency before anything expensive.

    Loads the map (an image's size is checked from its header before its pixels are
    decoded), the config, checks the grid against ``--max-cells``, memory against what
    is available, the episode limit against the berth's distance, ``--min-clearance``
    against the start and berth, and a checkpoint to resume against the flags. Builds the
    environment (the exact model's tables, cheap within the limits); no value iteration or
    training has run yet.
    """
    from ..world.env import PortDockingEnv
    from ..world.model import Rewards

    pm = load_map(args)
    if getattr(args, "min_clearance", None) is not None:
        _check_clearance(args, pm)
    if args.max_episode_steps is not None:  # the flag decides the limit: check it before torch loads
        _check_episode_limit(pm, args.max_episode_steps)
    cfg = config_from_args(args, pm)
    if not args.resume:  # a resumed run keeps its checkpoint's limit (checked in _check_resume)
        _check_episode_limit(pm, cfg.max_episode_steps)
    _check_resources(args, pm, cfg)
    rewards = Rewards() if args.collision is None else Rewards(collision=args.collision)
    try:
        env = PortDockingEnv(pm, wind=args.wind, wind_direction=args.wind_direction, wind_seed=args.wind_seed,
                             expansion_depth=args.expansion, rewards=rewards)
    except ValueError as err:
        raise CLIError(f"--wind/--expansion: {err}") from None
    path = args.checkpoint_dir / "agent.pt" if args.checkpoint_dir is not None else None
    state = _check_resume(args, env, cfg, path) if args.resume else None
    learner = _resumed_learner(args, state, path) if state is not None else \
        (getattr(args, "learner", None) or DEFAULT_LEARNER)
    return Task(pm, env, cfg, path, state, learner)


# -- 3. the expensive part ---------------------------------------------------------------
