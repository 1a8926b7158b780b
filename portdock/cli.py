"""The command line: ``python -m portdock plan`` and ``python -m portdock train``.

``plan`` trains a Double DQN + PER learner on a port (the bundled marina, an image or an
ASCII file), follows its greedy policy from a start, smooths the grid path into a route
and writes a figure and a JSON summary. ``train`` trains with checkpoints and can resume.

Every flag, path and value is checked before anything expensive starts (:func:`validate`,
then :func:`prepare`): a bad one ends with one line saying what is wrong and how to fix
it, and exit status 2, before exact planning or training and before any file is written.
Ctrl-C (or SIGTERM) during training stops at the end of the iteration, saves a checkpoint
and a JSON record of what was done, prints how to resume and exits with status 130.

Introduced in chapter 10, *The final feasible route*.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import shlex
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

__all__ = ["main", "build_parser", "validate", "prepare", "CLIError", "EXIT_BAD_INPUT", "EXIT_INTERRUPTED"]


#: Ports with more water cells than this get :func:`portdock.dqn.large_port_config` by default.
LARGE_WATER = 1_000
#: Exit status of bad input (as argparse uses).
EXIT_BAD_INPUT = 2
#: Exit status after Ctrl-C (128 + SIGINT), once the run is saved.
EXIT_INTERRUPTED = 130
#: Image suffixes read as pictures; any other file is read as an ASCII map unless its
#: first bytes are a picture's signature.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".gif", ".webp")
_IMAGE_SIGNATURES = (b"\x89PNG", b"\xff\xd8\xff", b"GIF8", b"BM", b"II*\x00", b"MM\x00*")
#: Largest seed accepted (seeds are stored as 64-bit signed integers).
MAX_SEED = 2**63 - 1
#: Largest training budget accepted, in env steps.
MAX_STEPS = 10**12
#: The entries a DQN checkpoint holds (``DQN.save``); a test checks they match.
DQN_CHECKPOINT_KEYS = ("kind", "config", "seeds", "task", "counters", "seconds", "online", "target", "optimizer",
                       "replay", "rngs", "envs", "states", "loss", "loss_count", "histories")
#: Pillow warns above this many pixels (a possible decompression bomb); refused here.
MAX_IMAGE_PIXELS = 89_478_485

EPILOG = """\
threads: numpy's BLAS and torch run on ONE thread unless --threads N or the environment
(PORTDOCK_THREADS=N, else OMP_NUM_THREADS) asks for more: these learners' small matrix
products, split over threads, stall on a busy machine (12 to 15x slower with two threads
on a loaded 2-core machine).

Bad input ends with one line and exit status 2 before any training; Ctrl-C during
training saves a checkpoint and prints how to resume (exit status 130)."""


class CLIError(Exception):
    """A problem with the command line's input, reported in one line."""


class _Parser(argparse.ArgumentParser):
    """argparse with its errors on one line (no usage block), exit status 2."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"portdock: error: {message} (see `{self.prog} --help`)\n")


# -- flag types: each names what it expects ---------------------------------------------
def _cell(text: str) -> tuple[int, int]:
    try:
        r, c = (int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected ROW,COL (e.g. 46,3), got {text!r}") from None
    if r < 0 or c < 0:
        raise argparse.ArgumentTypeError(f"expected a cell ROW,COL of whole numbers >= 0, got {text!r}")
    return r, c


def _whole(least: int, most: int, what: str):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or not least <= value <= most:
            raise argparse.ArgumentTypeError(f"expected {what}, a whole number from {_n(least)} to {_n(most)}; "
                                             f"got {text!r}")
        return value
    return parse


_positive_int = _whole(1, MAX_STEPS, "a positive number of env steps")
def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"expected a seed, a whole number from 0 to 2^63 - 1; got {text!r}")
    return value


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
        if text.strip().lower() not in ("nan", "+nan", "-nan"):
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m portdock``."""
    from .planning import MAX_EXACT_CELLS
    from .wind import DIRECTIONS, LEVELS

    p = _Parser(prog="python -m portdock", description=__doc__.split("\n\n")[0], epilog=EPILOG,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def task_args(sp):
        sp.add_argument("--map", default="bundled",
                        help="'bundled', 'training' (the small harbour), an image file or an ASCII map file")
        sp.add_argument("--block", type=_whole(1, 10**6, "pixels per cell"), default=10,
                        help="pixels per cell for an image map (a larger block gives a smaller grid)")
        sp.add_argument("--land", choices=["bright", "dark"], default="bright", help="land colour in an image map")
        sp.add_argument("--start", type=_cell, action="append", help="start cell ROW,COL (repeatable)")
        sp.add_argument("--goal", type=_cell, help="berth cell ROW,COL")
        sp.add_argument("--wind", default="medium", choices=[*LEVELS, "mixed"], help="wind level (default medium)")
        sp.add_argument("--wind-direction", choices=list(DIRECTIONS), help="one direction for every zone")
        sp.add_argument("--wind-seed", type=_seed, default=0, help="seed of the wind zones")
        sp.add_argument("--expansion", type=_whole(0, 1000, "an expansion depth"), default=None,
                        help="expansion depth (default: chosen by the rule)")
        sp.add_argument("--collision", type=_finite, default=None,
                        help="reward on hitting land, negative (default -10); deep expansion needs a larger "
                             "penalty, e.g. -50")
        sp.add_argument("--max-episode-steps", type=_whole(1, 10**7, "an episode limit in steps"), default=None,
                        help="episode time limit under which policies are scored (default 400)")
        sp.add_argument("--seed", type=_seed, default=None, help="training seed (default 0)")
        sp.add_argument("--steps", type=_positive_int, default=None,
                        help="a fixed training budget in env steps (default: train until near-optimal on the exact "
                             "score, at most 60 000 + 100 per water cell)")
        sp.add_argument("--learner", choices=["improved", "dqn", "ddqn", "ddqn_per"], default=None,
                        help="the learner, with portdock.improved's settings: 'improved' (the paper's: Double DQN "
                             "+ PER + the dynamic epsilon of eq. 7 + PBT of 10 members), 'dqn', 'ddqn', 'ddqn_per'; "
                             "default: Double DQN + PER with --preset's settings")
        sp.add_argument("--preset", choices=["auto", "small", "large"], default=None,
                        help="learner settings: 'small' = book_config (the training harbour), 'large' = "
                             f"large_port_config (the marina); 'auto' (default) picks 'large' above {LARGE_WATER} "
                             "water cells")
        sp.add_argument("--max-cells", type=_whole(1, 10**9, "a number of grid cells"), default=MAX_EXACT_CELLS,
                        help=f"largest grid planned exactly (default {MAX_EXACT_CELLS}: a 400 x 400 grid, about a "
                             "minute per exact solve); larger grids are refused with the --block that fits")
        sp.add_argument("--threads", type=_whole(1, 1024, "a number of threads"), default=None,
                        help="threads for torch (default 1, or PORTDOCK_THREADS / OMP_NUM_THREADS)")
        sp.add_argument("--no-progress", action="store_true", help="hide the progress bars")

    plan = sub.add_parser("plan", help="train, then plan and smooth a route; write a figure and JSON",
                          epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    task_args(plan)
    plan.add_argument("--out", type=Path, help="figure file (PNG, SVG, PDF, ...)")
    plan.add_argument("--json", type=Path, help="summary file (JSON)")
    plan.add_argument("--min-clearance", type=_finite, default=0.5, help="route clearance from land, cells (>= 0)")
    plan.add_argument("--checkpoint-dir", type=Path, default=None,
                      help="folder for agent.pt and run.json (default: none; an interrupted run is saved to "
                           "a new folder beside --json, --out or here)")
    plan.add_argument("--resume", action="store_true", help="continue training from --checkpoint-dir's checkpoint")
    plan.add_argument("--checkpoint-every", type=_positive_int, default=10_000,
                      help="env steps between checkpoints (with --checkpoint-dir)")

    sub.add_parser("experiment", add_help=False,
                   help="run (or resume) the paper's convergence experiment and write results/paper_experiment.json "
                        "(python -m portdock experiment --help)")
    train = sub.add_parser("train", help="train with checkpoints; resume with --resume",
                           epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    task_args(train)
    train.add_argument("--config", type=Path, help="JSON file of DQNConfig fields")
    train.add_argument("--checkpoint-dir", type=Path, required=True, help="folder for agent.pt and run.json")
    train.add_argument("--resume", action="store_true", help="continue from the folder's checkpoint")
    train.add_argument("--checkpoint-every", type=_positive_int, default=10_000, help="env steps between checkpoints")
    train.add_argument("--json", type=Path, help="summary file (JSON) of the run")
    return p


# -- 1. flags and paths, before anything is read or computed -----------------------------
def _first_existing(path: Path) -> Path:
    """The nearest ancestor of ``path`` (or ``path`` itself) that exists."""
    path = Path(os.path.abspath(path))
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _probe_writable(folder: Path, flag: str, shown: Path) -> None:
    """Create and delete a file in ``folder``: the one test of writability that root and
    read-only file systems cannot fool."""
    try:
        fd, name = tempfile.mkstemp(prefix=".portdock-probe.", dir=folder)
        os.close(fd)
        os.unlink(name)
    except OSError as err:
        raise CLIError(f"{flag} {shown}: cannot write in {folder} ({err.strerror or err}); "
                       "choose a folder you can write to") from None


def _check_output_file(flag: str, path: Path | None) -> None:
    """An output file: not a folder, not under a file, in a folder that can be written."""
    if path is None:
        return
    if str(path) in ("", "."):
        raise CLIError(f"{flag}: give a file name")
    if path.is_dir():
        example = path / ("route.png" if flag == "--out" else "route.json")
        raise CLIError(f"{flag} {path} is a folder; give a file name inside it, such as {example}")
    if path.exists() and not path.is_file():
        raise CLIError(f"{flag} {path} exists and is not a regular file; give another file name")
    base = _first_existing(path.parent)
    if not base.is_dir():
        raise CLIError(f"{flag} {path}: {base} is a file, not a folder; choose a file name in a folder")
    _probe_writable(base, flag, path)


def _check_checkpoint_dir(path: Path | None) -> None:
    if path is None:
        return
    if path.exists() and not path.is_dir():
        raise CLIError(f"--checkpoint-dir {path} is a file; give a folder (it is created if missing)")
    base = _first_existing(path)
    if not base.is_dir():
        raise CLIError(f"--checkpoint-dir {path}: {base} is a file, not a folder; choose another folder")
    _probe_writable(base, "--checkpoint-dir", path)
    if (path / "agent.pt").is_dir():
        raise CLIError(f"--checkpoint-dir {path}: {path / 'agent.pt'} is a folder; remove it or choose another folder")


def _check_figure_suffix(path) -> None:
    """Refuse an ``--out`` file whose suffix matplotlib cannot write (before any training)."""
    if path is None:
        return
    from matplotlib.figure import Figure

    formats = Figure().canvas.get_supported_filetypes()
    if path.suffix[1:].lower() not in formats:
        raise CLIError(f"--out {path}: give a figure file ending in one of "
                       f"{', '.join('.' + f for f in sorted(formats))} (for example route.png)")


def _same(a: Path, b: Path) -> bool:
    return os.path.abspath(a) == os.path.abspath(b)


def validate(args) -> None:
    """Check every flag and path that can be checked without reading a file.

    Values (finite, of the right sign), output files (not folders, not under files,
    writable, distinct from each other and from the inputs) and the checkpoint folder.
    Raises :class:`CLIError` with a one-line message naming the flag.
    """
    if args.collision is not None and not args.collision < 0:
        raise CLIError(f"--collision must be negative (a penalty), got {args.collision:g}")
    if getattr(args, "min_clearance", 0.0) < 0:
        raise CLIError(f"--min-clearance must be >= 0 cells, got {args.min_clearance:g}")
    outputs = [(flag, getattr(args, name, None)) for flag, name in (("--out", "out"), ("--json", "json"))]
    for flag, path in outputs:
        _check_output_file(flag, path)
    _check_figure_suffix(getattr(args, "out", None))
    if args.resume and args.checkpoint_dir is None:
        raise CLIError("--resume needs --checkpoint-dir, the folder of the run to continue")
    if args.resume and getattr(args, "learner", None) == "improved":
        raise CLIError("--resume is not available for --learner improved (a PBT population); "
                       "use --learner ddqn_per to train a resumable single learner")
    _check_checkpoint_dir(args.checkpoint_dir)
    written = [(flag, p) for flag, p in outputs if p is not None]
    if args.checkpoint_dir is not None:
        written += [("--checkpoint-dir", args.checkpoint_dir / name) for name in ("agent.pt", "run.json")]
    inputs = [("--map", Path(args.map))] if args.map not in ("bundled", "training") else []
    if getattr(args, "config", None) is not None:
        inputs.append(("--config", args.config))
    for i, (flag, path) in enumerate(written):
        for other_flag, other in written[i + 1:] + inputs:
            if _same(path, other):
                raise CLIError(f"{flag} {path} is also {other_flag}'s file; give each its own file")
    if args.map not in ("bundled", "training"):
        path = Path(args.map)
        if path.is_dir():
            raise CLIError(f"--map {path} is a folder; give an image or ASCII map file")
        if not path.is_file():
            raise CLIError(f"--map: no map file at {path}; give 'bundled', 'training' or a file")
    if getattr(args, "config", None) is not None and not args.config.is_file():
        raise CLIError(f"--config: no config file at {args.config}")
    if args.checkpoint_dir is not None:
        ckpt = args.checkpoint_dir / "agent.pt"
        if args.resume and not ckpt.is_file():
            raise CLIError(f"--resume: no checkpoint at {ckpt}; drop --resume to start a new run there")
        if args.resume:
            from .checkpoint import check_file

            check_file(ckpt)  # an empty or cut-short file, before torch loads
        if not args.resume and ckpt.exists():
            raise CLIError(f"{ckpt} exists; pass --resume to continue it or choose another --checkpoint-dir")


# -- 2. inputs, sizes and costs, before the model is built --------------------------------
def _available_memory() -> int | None:
    """Bytes of memory available to a new allocation, or None where it cannot be told.

    Linux's MemAvailable, or less where a control group (a container) limits this process.
    """
    available = None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    available = int(line.split()[1]) * 1024
    except (OSError, ValueError):
        pass
    if available is None:
        try:
            available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            return None
    try:  # cgroup v2: the limit and what is used of it
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if limit.isdigit():
            used = int(Path("/sys/fs/cgroup/memory.current").read_text())
            available = min(available, int(limit) - used)
    except (OSError, ValueError):
        pass
    return max(available, 0)


def _n(value: int) -> str:
    """A whole number with thin groups of three digits: 160 000."""
    return f"{value:,}".replace(",", " ")


def _gb(n: float) -> str:
    if n >= 1e12:
        return f"{n / 1e12:,.0f} TB".replace(",", " ")
    return f"{n / 1e9:.1f} GB" if n >= 1e8 else f"{n / 1e6:.0f} MB"


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min"


def _is_image(path: Path) -> bool:
    if path.suffix.lower() in IMAGE_SUFFIXES:
        return True
    try:
        with open(path, "rb") as f:
            head = f.read(16)
    except OSError:
        return False
    return head.startswith(_IMAGE_SIGNATURES) or (head[:4] == b"RIFF" and head[8:12] == b"WEBP")


def _too_many_cells(args, rows: int, cols: int, what: str, fix: str) -> None:
    from .planning import exact_planning_cost

    cells = rows * cols
    if cells <= args.max_cells:
        return
    cost = exact_planning_cost((rows, cols))
    raise CLIError(f"{what} gives a grid of {rows} x {cols} = {_n(cells)} cells: exact planning would take about "
                   f"{_duration(cost.seconds)} and {_gb(cost.bytes)} per solve, over the limit of "
                   f"{_n(args.max_cells)} cells (--max-cells); {fix}")


def _block_that_fits(height: int, width: int, block: int, max_cells: int) -> int:
    b = max(block, int(math.sqrt(height * width / max_cells)))
    while (height // b) * (width // b) > max_cells:
        b += 1
    return b


def _load_map(args):
    """The port map of ``--map``, ``--start`` and ``--goal``, its size checked before it is decoded."""
    from . import imaging, maps
    from .maps import PortMap, PortMapError

    if args.map == "bundled":
        pm = maps.bundled()
    elif args.map == "training":
        pm = maps.training_harbour()
    else:
        path = Path(args.map)
        if _is_image(path):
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
            fits = _block_that_fits(height, width, args.block, args.max_cells)
            _too_many_cells(args, rows, cols, f"--map {path} at --block {args.block}",
                            f"use --block {fits} (a {height // fits} x {width // fits} grid) or raise --max-cells")
            if height * width > MAX_IMAGE_PIXELS:
                raise CLIError(f"--map {path} has {_n(height * width)} pixels, more than the "
                               f"{_n(MAX_IMAGE_PIXELS)} that are decoded safely; scale the image down (by "
                               f"{args.block}, with --block 1, for the same grid)")
            available = _available_memory()
            if available is not None and 40 * height * width > available:
                raise CLIError(f"--map {path}: decoding its {width} x {height} pixels needs about "
                               f"{_gb(40 * height * width)}, more than the {_gb(available)} available; "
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
            raise CLIError(f"--map {path} holds {_n(size)} bytes, more than a map of {_n(args.max_cells)} cells "
                           "(--max-cells) can; draw the map with fewer cells")
        try:
            pm = PortMap.from_ascii_file(path)
        except PortMapError as err:
            raise CLIError(f"--map {err}") from None
        _too_many_cells(args, *pm.shape, f"--map {path}", "draw the map with larger (fewer) cells, or raise "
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
    from .dqn import DQNConfig  # loads torch

    known = {f.name for f in dataclasses.fields(DQNConfig)}
    unknown = sorted(set(fields) - known)
    if unknown:
        import difflib

        hints = [f"{u!r} (did you mean {close[0]!r}?)" if (close := difflib.get_close_matches(u, known, 1)) else repr(u)
                 for u in unknown]
        raise CLIError(f"--config {args.config}: unknown config field{'s' if len(unknown) > 1 else ''} "
                       f"{', '.join(hints)}; the fields are those of portdock.dqn.DQNConfig: "
                       f"{', '.join(sorted(known))}")
    return fields


def _config(args, port_map, fields=None):
    """The learner's :class:`DQNConfig`: the preset, then ``--config``'s fields, then the flags."""
    fields = _config_fields(args) if fields is None else fields  # a file that is not JSON: before torch loads
    from .dqn import book_config, large_port_config

    preset = args.preset or "auto"
    large = preset == "large" or (preset == "auto" and port_map.water.sum() > LARGE_WATER)
    if getattr(args, "learner", None) is not None:
        from . import improved

        if args.preset is not None:
            raise CLIError("--preset applies to the default learner only; drop it or drop --learner")
        cfg = improved.learner_config(args.learner, port_map)
    else:
        cfg = large_port_config() if large else book_config()
    if fields:
        try:
            cfg = dataclasses.replace(cfg, **fields)  # DQNConfig checks every value
        except (ValueError, TypeError) as err:
            raise CLIError(f"--config {args.config}: {err}") from None
    changes = {}
    if args.max_episode_steps is not None:
        changes["max_episode_steps"] = args.max_episode_steps
    from .improved import default_budget

    steps = args.steps if args.steps is not None else default_budget(port_map)
    changes["total_steps"] = int(steps)
    try:
        return dataclasses.replace(cfg, **changes)
    except ValueError as err:
        raise CLIError(str(err)) from None


def learner_bytes(cfg, members: int, n_states: int) -> int:
    """Memory a :class:`portdock.dqn.DQN` of ``cfg`` needs for its replay memory and episodes.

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
    return 2 * members * per_member + 200 * members * cfg.n_envs + 16 * members * n_states


def _check_resources(args, port_map, cfg) -> None:
    """Refuse a learner or a grid that cannot fit in memory; say what exact planning costs."""
    from .planning import exact_planning_cost

    available = _available_memory()
    cost = exact_planning_cost(port_map)
    need = learner_bytes(cfg, 10 if getattr(args, "learner", None) == "improved" else 1, port_map.land.size)
    if available is not None:
        if cost.bytes > available:
            raise CLIError(f"exact planning on this {port_map.shape[0]} x {port_map.shape[1]} grid needs about "
                           f"{_gb(cost.bytes)}, more than the {_gb(available)} available; use a larger --block "
                           "(fewer cells)")
        if need + cost.bytes > available:
            source = f"--config {args.config}: " if getattr(args, "config", None) else ""
            raise CLIError(f"{source}a replay memory of buffer_size={_n(cfg.buffer_size)} transitions and "
                           f"n_envs={_n(cfg.n_envs)} episodes needs about {_gb(need)}, more than the "
                           f"{_gb(max(available - cost.bytes, 0))} available; lower buffer_size (the preset's is "
                           f"{_n(_preset_buffer(args, port_map))})")
    if cost.seconds > 5 and not args.no_progress:
        print(f"portdock: note: exact planning on this {port_map.shape[0]} x {port_map.shape[1]} grid takes about "
              f"{_duration(cost.seconds)} per solve (two or three before training; progress bars follow)",
              file=sys.stderr)


def _preset_buffer(args, port_map) -> int:
    from .dqn import book_config, large_port_config

    preset = args.preset or "auto"
    large = preset == "large" or (preset == "auto" and port_map.water.sum() > LARGE_WATER)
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
    from . import routes

    for what, cell in (("start", port_map.starts[0]), ("berth", port_map.goal)):
        room = routes.clearance([cell], port_map.land).cells
        if args.min_clearance > room + 1e-9:
            raise CLIError(f"--min-clearance {args.min_clearance:g}: the {what} {cell} is only {room:.2f} cells "
                           f"from land, so no route from it can keep {args.min_clearance:g}; give "
                           f"--min-clearance {math.floor(room * 100) / 100:g} or less")


class Task(NamedTuple):
    """What :func:`prepare` checked and built: everything a run needs but the learner."""

    port_map: object
    env: object
    config: object
    checkpoint: Path | None
    resume_state: dict | None


def _check_resume(args, env, cfg, path: Path) -> dict:
    """Read the checkpoint and refuse flags that contradict it."""
    from . import checkpoint as ckpt
    from .dqn import DQNConfig

    state = ckpt.load(path, kind="portdock.dqn", task=ckpt.task_fingerprint(env.model), keys=DQN_CHECKPOINT_KEYS)
    try:
        saved = DQNConfig.from_json(state["config"])
        seeds = [int(s) for s in state["seeds"].tolist()]
        step = int(state["counters"][0])
    except Exception as err:  # written by another version, or edited
        raise CLIError(f"--resume: {path} holds a config or counters this version cannot read "
                       f"({type(err).__name__}: {err}); train afresh in another --checkpoint-dir") from None
    fix = f"drop it to continue the run in {args.checkpoint_dir}, or start a new run in another --checkpoint-dir"
    if args.seed is not None and seeds != [args.seed]:
        raise CLIError(f"--resume: --seed {args.seed} contradicts the checkpoint, trained with seed "
                       f"{', '.join(map(str, seeds))}; {fix}")
    given = [f for f, v in (("--preset", args.preset), ("--config", getattr(args, "config", None)),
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
    from .env import PortDockingEnv
    from .model import Rewards

    pm = _load_map(args)
    if getattr(args, "min_clearance", None) is not None:
        _check_clearance(args, pm)
    if args.max_episode_steps is not None:  # the flag decides the limit: check it before torch loads
        _check_episode_limit(pm, args.max_episode_steps)
    cfg = _config(args, pm)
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
    return Task(pm, env, cfg, path, state)


# -- 3. the expensive part ---------------------------------------------------------------
def _warn_if_the_optimum_does_not_dock(env, scorer, horizon: int) -> float:
    """Warn on stderr when even the exact optimum may fail to dock; returns its worst success.

    If the same task docks clearly more often with a collision penalty of -50, or with a
    longer episode limit, that is named as the cause (with the flag that changes it);
    otherwise the wind itself makes docking uncertain.
    """
    from . import planning
    from .env import PortDockingEnv

    worst = float(planning.policy_statistics(env, scorer.optimal_policy, horizon=horizon).success.min())
    if worst >= 0.99:
        return worst
    rewards = env.model.rewards
    why = "the wind makes docking uncertain on this task even for the best policy"
    longer = planning.policy_statistics(env, scorer.optimal_policy, horizon=4 * horizon).success.min()
    if longer > worst + 0.05:
        why = (f"it needs more than the {horizon}-step episode limit; with --max-episode-steps {4 * horizon} "
               f"it docks with probability {longer:.2f}")
    elif rewards.collision > -50:
        harsher = PortDockingEnv(env.port_map, wind=env.wind, expansion_depth=env.expansion_depth,
                                 rewards=dataclasses.replace(rewards, collision=-50.0))
        policy = planning.value_iteration(harsher, 1.0)[1]
        alt = float(planning.policy_statistics(env, policy, horizon=horizon).success.min())
        if alt > worst + 0.05:
            why = (f"a collision ({rewards.collision:g}) costs less than the expansion penalties on the way in; "
                   f"with --collision -50 the optimum docks with probability {alt:.2f}")
    print(f"portdock: warning: even the optimal policy docks with probability only {worst:.2f} from its "
          f"worst start: {why}.", file=sys.stderr)
    return worst


class _StopOnSignal:
    """Ctrl-C / SIGTERM set a flag that the training loop reads once per iteration.

    The learner then stops at the end of an iteration, a consistent point to save. A
    second signal gives up waiting (``KeyboardInterrupt``); an atomic save it cuts short
    leaves the previous checkpoint in place.
    """

    def __init__(self):
        self.signal = None
        self._before = {}

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._before[sig] = signal.signal(sig, self._handle)
            except ValueError:  # not the main thread: leave signals alone
                pass
        return self

    def _handle(self, signum, frame):
        if self.signal is not None:
            raise KeyboardInterrupt
        self.signal = signum
        print("\nportdock: stopping at the end of this iteration to save the run (press Ctrl-C again to abandon "
              "the save)", file=sys.stderr, flush=True)

    def __call__(self, agent) -> bool:
        return self.signal is not None

    def __exit__(self, *exc):
        for sig, handler in self._before.items():
            signal.signal(sig, handler)
        return False


def _resume_command(argv, checkpoint_dir: Path) -> str:
    """The command that continues this run: the same flags, with the checkpoint and ``--resume``."""
    kept, skip = [], False
    for a in argv:
        if skip:
            skip = False
            continue
        if a in ("--checkpoint-dir", "--resume") or a.startswith("--checkpoint-dir="):
            skip = a == "--checkpoint-dir"
            continue
        kept.append(a)
    return "python -m portdock " + shlex.join([*kept, "--checkpoint-dir", str(checkpoint_dir), "--resume"])


def _run_record(agent, argv, status: str, checkpoint: Path | None, until: int) -> dict:
    from .evaluation import first_near_optimal

    h = agent.histories[0]
    last = {k: h[k][-1] for k in ("eval/step", "eval/score", "eval/success", "eval/near_optimal") if h[k]}
    near = first_near_optimal(h)
    record = {"command": "python -m portdock " + shlex.join(argv), "status": status,
              "env_steps": int(agent.step), "until": int(until), "total_steps": int(agent.config.total_steps),
              "seconds": round(float(agent.seconds), 2), "seeds": list(agent.seeds),
              "last_evaluation": {k.split("/")[1]: v for k, v in last.items()},
              "near_optimal_at": near["step"] if near else None,
              "checkpoint": str(checkpoint) if checkpoint is not None else None}
    if checkpoint is not None and status == "interrupted":
        record["resume"] = _resume_command(argv, checkpoint.parent)
    return record


def _free_folder(base: Path) -> Path:
    for i in range(1, 10_000):
        candidate = base if i == 1 else base.with_name(f"{base.name}-{i}")
        if not candidate.exists():
            return candidate
    raise CLIError(f"no free folder name beside {base}")  # pragma: no cover


def _train(args, task: Task, argv, until: int | None = None):
    """Build or load the learner and train it under the Ctrl-C guard.

    Returns ``(agent, interrupted, optimal_success, until)``.
    """
    from . import checkpoint as ckpt
    from .dqn import DQN
    from .evaluation import first_near_optimal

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
            from .improved import improved_pbt
            from .pbt import PBT

            population = PBT(env, cfg, improved_pbt(seed))
            agent = population.agent
        else:
            agent = DQN(env, cfg, seeds=[seed])
        until = cfg.total_steps
    optimal_success = _warn_if_the_optimum_does_not_dock(env, agent.scorer, agent.config.max_episode_steps)
    auto = args.steps is None and task.resume_state is None  # the port's budget: stop once near-optimal
    if auto:
        print(f"portdock: training until near-optimal on the exact score (3 evaluations in a row), at most "
              f"{until:,} env steps (60 000 + 100 per water cell); --steps sets a fixed budget", file=sys.stderr)
    guard = _StopOnSignal()

    def callback(a) -> bool:
        if population is not None:
            population._callback(a)  # PBT's exploit and explore steps
        return guard(a) or (auto and any(first_near_optimal(h) for h in a.histories))

    with guard:
        agent.run(until=until, progress=not args.no_progress, checkpoint_path=path,
                  checkpoint_every=args.checkpoint_every if path is not None else None, callback=callback,
                  saver=population.save if population is not None else None)
        interrupted = guard.signal is not None and agent.step < until
        if interrupted:
            if path is None:  # plan without a checkpoint folder: save the run beside its outputs
                near = next((p for p in (args.json, getattr(args, "out", None)) if p is not None), None)
                folder = _free_folder((near.parent if near is not None else Path(".")) / "portdock-run")
                path = folder / "agent.pt"
                (population or agent).save(path)
            record = _run_record(agent, argv, "interrupted", path, until)
            ckpt.atomic_write_text(path.parent / "run.json", json.dumps(record, indent=2))
            if args.command == "train" and args.json is not None:
                ckpt.atomic_write_text(args.json, json.dumps(record, indent=2))
            print(f"portdock: interrupted at {agent.step} of {until} env steps; saved {path} and "
                  f"{path.parent / 'run.json'}; resume with: {record['resume']}", file=sys.stderr)
        elif path is not None:
            ckpt.atomic_write_text(path.parent / "run.json",
                                   json.dumps(_run_record(agent, argv, "finished", path, until), indent=2))
    return agent, interrupted, optimal_success, until


def _plan(args, task: Task, argv) -> int:
    from . import planning, plotting, routes
    from .checkpoint import atomic_write, atomic_write_text

    t0 = time.perf_counter()
    agent, interrupted, optimal_success, _ = _train(args, task, argv)
    if interrupted:
        return EXIT_INTERRUPTED
    seconds = time.perf_counter() - t0
    env, horizon = task.env, agent.config.max_episode_steps
    from .evaluation import first_near_optimal

    hits = [first_near_optimal(h) for h in agent.histories]
    counted = [i for i, h in enumerate(hits) if h is not None]
    best = min(counted, key=lambda i: hits[i]["step"]) if counted else int(np.argmax(
        [min(h["eval/score"][-1]) if h["eval/score"] else -np.inf for h in agent.histories]))
    policy = agent.greedy_policies()[best]
    pm = env.port_map
    start = pm.starts[0]
    stats = planning.policy_statistics(env, policy, horizon=horizon)
    grid_path = planning.nominal_path(env, policy, start, max_steps=horizon)
    # a bump against the chart's edge repeats a cell; it is not a move of the path
    grid_path = [c for i, c in enumerate(grid_path) if i == 0 or c != grid_path[i - 1]]
    success = grid_path[-1] == pm.goal
    route = report = None
    if success:
        route, report = routes.plan_route(grid_path, pm, min_clearance=args.min_clearance)
    summary = {
        "map": pm.name, "start": list(start), "goal": list(pm.goal), "wind": args.wind,
        "expansion_depth": env.expansion_depth, "max_episode_steps": horizon,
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
        "learner": getattr(args, "learner", None) or "ddqn_per", "member": best, "members": agent.members,
        "near_optimal": bool(hits[best] is not None),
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


def _train_command(args, task: Task, argv) -> int:
    from .checkpoint import atomic_write_text

    agent, interrupted, _, until = _train(args, task, argv)
    if interrupted:
        return EXIT_INTERRUPTED
    if args.json is not None:
        atomic_write_text(args.json, json.dumps(_run_record(agent, argv, "finished", task.checkpoint, until),
                                                indent=2))
    h = agent.histories[0]
    score = h["eval/score"][-1] if h["eval/score"] else None
    print(f"trained to {agent.step} env steps; last exact score {score}; checkpoint {task.checkpoint}")
    return 0


def _one_line(err: BaseException) -> str:
    return " ".join(str(err).split()) or type(err).__name__


def main(argv=None) -> int:
    """Run the command line; returns the exit status (0 done, 1 did not dock, 2 bad input,
    130 interrupted)."""
    from . import threads
    from .checkpoint import CheckpointError
    from .planning import progress_bars

    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["experiment"]:  # its own options: portdock.experiment
        from . import experiment

        return experiment.main(argv[1:])
    args = build_parser().parse_args(argv)
    if args.threads is not None:
        threads.set_threads(args.threads)
    try:
        with progress_bars(not args.no_progress):
            validate(args)
            task = prepare(args)
            return _plan(args, task, argv) if args.command == "plan" else _train_command(args, task, argv)
    except (CLIError, CheckpointError, ValueError, FileNotFoundError) as err:
        print(f"portdock: error: {_one_line(err)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError as err:
        print(f"portdock: error: out of memory ({_one_line(err)}); use a smaller map (a larger --block) or a "
              "smaller buffer_size in --config", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("\nportdock: interrupted; files already written are complete (every write is atomic)",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as err:  # a disk that fills up, a folder removed while training, ...
        where = f" {err.filename}:" if getattr(err, "filename", None) else ""
        print(f"portdock: error:{where} {err.strerror or _one_line(err)}", file=sys.stderr)
        return 1
    except Exception as err:  # a bug: one line, and the traceback on request
        if os.environ.get("PORTDOCK_TRACEBACK"):
            raise
        print(f"portdock: internal error: {type(err).__name__}: {_one_line(err)} (set PORTDOCK_TRACEBACK=1 to "
              "see where)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
