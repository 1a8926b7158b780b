"""The command line's flags: the parser, its value types and its constants.

Part of :mod:`portdock.cli`.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path


#: Ports with more water cells than this get :func:`portdock.learn.presets.large_port_config` by default.
LARGE_WATER = 1_000
#: Exit status of bad input (as argparse uses).
EXIT_BAD_INPUT = 2
#: Exit status after Ctrl-C (128 + SIGINT), once the run is saved.
EXIT_INTERRUPTED = 130
#: Image suffixes read as pictures; any other file is read as an ASCII map unless its
#: first bytes are a picture's signature.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".gif", ".webp")
IMAGE_SIGNATURES = (b"\x89PNG", b"\xff\xd8\xff", b"GIF8", b"BM", b"II*\x00", b"MM\x00*")
#: The ports ``--map`` knows by name (any other value is a file): the marina, the small
#: training harbour and Dalian's Xinghai Bay (real outline, invented harbour works).
NAMED_MAPS = ("bundled", "training", "dalian")
#: Largest seed accepted (seeds are stored as 64-bit signed integers).
MAX_SEED = 2**63 - 1
#: Largest training budget accepted, in env steps.
MAX_STEPS = 10**12
#: The entries a DQN checkpoint holds (``DQN.save``); a test checks they match.
DQN_CHECKPOINT_KEYS = ("kind", "config", "seeds", "task", "counters", "seconds", "online", "target", "optimizer",
                       "replay", "rngs", "envs", "states", "loss", "loss_count", "histories")
#: Pillow warns above this many pixels (a possible decompression bomb); refused here.
MAX_IMAGE_PIXELS = 89_478_485

# -- the experiment command's constants: copies of the package's own (a test checks they
# match), kept here so that its flags are checked without loading torch
#: The arms, as :data:`portdock.learn.improved.LEARNERS` names them.
EXPERIMENT_ARMS = ("dqn", "ddqn", "ddqn_per", "improved")
#: The arms whose learners ``--seeds`` counts (one stacked DQN each).
BASELINE_ARMS = ("dqn", "ddqn", "ddqn_per")
#: The default results file, as :data:`portdock.results.DEFAULT_OUT` (a test checks they match).
DEFAULT_RESULTS = Path("results") / "paper_experiment.json"
#: The results file of ``--quick`` unless ``--out`` is given.
QUICK_RESULTS = DEFAULT_RESULTS.with_name("paper_experiment_quick.json")
#: ``--seeds``, ``--populations`` and ``--members`` without ``--quick`` and with it.
DEFAULT_COUNTS = {"seeds": 10, "populations": 2, "members": 10}
QUICK_COUNTS = {"seeds": 3, "populations": 1, "members": 4}
#: Largest ``--seeds`` and ``--members`` accepted (the memory estimate refuses far fewer on most machines).
MAX_LEARNERS = 10**6
#: Largest ``--populations`` accepted (the populations train one after another).
MAX_POPULATIONS = 1_000

EXPERIMENT_EPILOG = f"""\
--quick is a preset: {QUICK_COUNTS['seeds']} seeds per baseline arm and {QUICK_COUNTS['populations']} \
population of {QUICK_COUNTS['members']} members, written to
{QUICK_RESULTS} unless --out is given. It sets --seeds, --populations and
--members, so giving any of them together with --quick is refused (drop one or the other).

A flag that would have no effect is refused too: --seeds without a baseline arm
({', '.join(BASELINE_ARMS)}) in --arms, --populations or --members without improved.

Every flag, the results file and the memory the largest unit needs are checked before
any training; bad input ends with one line naming the flag and exit status 2, and
nothing is written. An interrupted run continues when the same command is run again."""

#: The experiment command's description in ``--help``.
EXPERIMENT_DESCRIPTION = "Run (or resume) the paper's convergence experiment and write one results file."

#: The first line of ``--help``.
DESCRIPTION = ("The command line: ``python -m portdock plan``, ``python -m portdock train`` and "
               "``python -m portdock experiment``.")

EPILOG = """\
threads: numpy's BLAS and torch run on ONE thread unless --threads N or the environment
(PORTDOCK_THREADS=N, else OMP_NUM_THREADS) asks for more: these learners' small matrix
products, split over threads, stall on a busy machine (12 to 15x slower with two threads
on a loaded 2-core machine).

Bad input ends with one line and exit status 2 before any training; Ctrl-C during
training saves a checkpoint and prints how to resume (exit status 130)."""

def count_text(value: int) -> str:
    """A whole number with thin groups of three digits: 160 000."""
    return f"{value:,}".replace(",", " ")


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
            raise argparse.ArgumentTypeError(f"expected {what}, a whole number from {count_text(least)} to {count_text(most)}; "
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
    p = _Parser(prog="python -m portdock", description=DESCRIPTION, epilog=EPILOG,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    plan = sub.add_parser("plan", help="train, then plan and smooth a route; write a figure and JSON",
                          epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_task_args(plan)
    _add_plan_args(plan)

    experiment = sub.add_parser("experiment", description=EXPERIMENT_DESCRIPTION, epilog=EXPERIMENT_EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                help="run (or resume) the paper's convergence experiment and write "
                                     "results/paper_experiment.json")
    _add_experiment_args(experiment)
    train = sub.add_parser("train", help="train with checkpoints; resume with --resume",
                           epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_task_args(train)
    _add_train_args(train)
    return p


def _add_task_args(sp) -> None:
    """The options of ``plan`` and ``train``: the map, its wind and rewards, then the learner."""
    from ..world.wind import DIRECTIONS, LEVELS

    sp.add_argument("--map", default="bundled",
                    help="'bundled' (the marina), 'training' (the small harbour), 'dalian' (Xinghai Bay's real "
                         "outline with invented piers and breakwaters), an image file or an ASCII map file")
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
    _add_learner_args(sp)


def _add_learner_args(sp) -> None:
    """The learner's options shared by ``plan`` and ``train``: seed, budget, settings, limits."""
    from ..exact.cost import MAX_EXACT_CELLS

    sp.add_argument("--seed", type=_seed, default=None, help="training seed (default 0)")
    sp.add_argument("--steps", type=_positive_int, default=None,
                    help="a fixed training budget in env steps (default: train until near-optimal on the exact "
                         "score, at most 200 per water cell and at least 300 000)")
    sp.add_argument("--learner", choices=["improved", "dqn", "ddqn", "ddqn_per"], default=None,
                    help="the learner, with portdock.learn.improved's settings (the table network, the reward "
                         "alone): 'improved' (the paper's: Double DQN + PER + the dynamic epsilon of eq. (7) + PBT "
                         "of 10 members), 'dqn', 'ddqn', 'ddqn_per' (default)")
    sp.add_argument("--potential", choices=["none", "distance", "chart", "chart_q"], default=None,
                    help="help for the learner (default none: the environment's reward alone): 'distance' shapes "
                         "by the water distance to the berth (the map's geometry); 'chart' shapes by, and "
                         "'chart_q' adds, the windless chart's optimal values (help from a solved model)")
    sp.add_argument("--preset", choices=["auto", "small", "large"], default=None,
                    help="the chapters' settings instead: 'small' = book_config (the training harbour), 'large' = "
                         f"large_port_config (the marina), 'auto' picks 'large' above {LARGE_WATER} water cells; "
                         "they shape by the chart (help from a solved model) and start episodes anywhere")
    sp.add_argument("--max-cells", type=_whole(1, 10**9, "a number of grid cells"), default=MAX_EXACT_CELLS,
                    help=f"largest grid planned exactly (default {MAX_EXACT_CELLS}: a 400 x 400 grid, about a "
                         "minute per exact solve); larger grids are refused with the --block that fits")
    sp.add_argument("--threads", type=_whole(1, 1024, "a number of threads"), default=None,
                    help="threads for torch (default 1, or PORTDOCK_THREADS / OMP_NUM_THREADS)")
    sp.add_argument("--no-progress", action="store_true", help="hide the progress bars")


def _add_plan_args(sp) -> None:
    """The options of ``plan`` only: its outputs, clearance and checkpoints."""
    sp.add_argument("--out", type=Path, help="figure file (PNG, SVG, PDF, ...)")
    sp.add_argument("--json", type=Path, help="summary file (JSON)")
    sp.add_argument("--min-clearance", type=_finite, default=0.5, help="route clearance from land, cells (>= 0)")
    sp.add_argument("--checkpoint-dir", type=Path, default=None,
                    help="folder for agent.pt and run.json (default: none; an interrupted run is saved to "
                         "a new folder beside --json, --out or here)")
    sp.add_argument("--resume", action="store_true", help="continue training from --checkpoint-dir's checkpoint")
    sp.add_argument("--checkpoint-every", type=_positive_int, default=10_000,
                    help="env steps between checkpoints (with --checkpoint-dir)")


def _add_train_args(sp) -> None:
    """The options of ``train`` only: its config, checkpoints and summary."""
    sp.add_argument("--config", type=Path, help="JSON file of DQNConfig fields")
    sp.add_argument("--checkpoint-dir", type=Path, required=True, help="folder for agent.pt and run.json")
    sp.add_argument("--resume", action="store_true", help="continue from the folder's checkpoint")
    sp.add_argument("--checkpoint-every", type=_positive_int, default=10_000, help="env steps between checkpoints")
    sp.add_argument("--json", type=Path, help="summary file (JSON) of the run")


# -- the experiment command's flags ------------------------------------------------------
def _whole_number(text: str) -> int:
    """Any whole number (its range is checked with the flag's name, after parsing)."""
    try:
        return int(text)
    except ValueError:
        shown = text if len(text) <= 40 else text[:20] + "..."
        raise argparse.ArgumentTypeError(f"expected a whole number, got {shown!r}") from None


def _add_experiment_args(p) -> None:
    """The experiment command's flags (their ranges and combinations: :mod:`portdock.cli.experiment_args`)."""
    p.add_argument("name", nargs="?", default="paper", choices=["paper"], help="the experiment (only 'paper')")
    p.add_argument("--seeds", type=_whole_number, default=None,
                   help=f"learners per baseline arm, 1 to {count_text(MAX_LEARNERS)} (default "
                        f"{DEFAULT_COUNTS['seeds']})")
    p.add_argument("--populations", type=_whole_number, default=None,
                   help=f"PBT populations of the improved learner, 1 to {count_text(MAX_POPULATIONS)} (default "
                        f"{DEFAULT_COUNTS['populations']})")
    p.add_argument("--members", type=_whole_number, default=None,
                   help=f"members per population, 2 to {count_text(MAX_LEARNERS)} (default "
                        f"{DEFAULT_COUNTS['members']})")
    p.add_argument("--budget", type=_whole_number, default=None,
                   help="env steps per learner (default: the port's budget)")
    p.add_argument("--arms", default=",".join(EXPERIMENT_ARMS),
                   help=f"comma-separated arms, each at most once (default all: {','.join(EXPERIMENT_ARMS)})")
    p.add_argument("--potential", choices=["chart_q", "chart", "distance", "none"], default=None,
                   help="help for the learners (default none: the environment's reward alone; chart_q: the labelled condition of residual learning on the windless plan)")
    p.add_argument("--ranking", choices=["returns", "exact"], default="returns",
                   help="what PBT ranks members by: 'returns' (default; the paper's Eval, episodes from the map's "
                        "own starts) or 'exact' (the oracle's exact score: what PBT could do at best)")
    p.add_argument("--rates", choices=["tuned", "default"], default="tuned",
                   help="the baselines' step sizes: 'tuned' (default; each at the best α of its sweep in "
                        "benchmarks/reward_alone.py: DQN and Double DQN 0.25, Double DQN + PER 0.5) or "
                        "'default' (all at the package's α = 0.5)")
    p.add_argument("--epsilon", choices=["linear", "exponential", "paper"], default=None,
                   help="the ε schedule of every arm (default each arm's own: eq. (7) for the improved learner)")
    p.add_argument("--quick", action="store_true",
                   help=f"{QUICK_COUNTS['seeds']} seeds per arm and one population of {QUICK_COUNTS['members']} "
                        "members; refused together with --seeds, --populations or --members")
    p.add_argument("--out", type=Path, default=None,
                   help=f"results file (default {DEFAULT_RESULTS}; {QUICK_RESULTS} with --quick)")
    p.add_argument("--checkpoint-every", type=_whole_number, default=25_000,
                   help="env steps between checkpoints of a unit (default 25000)")
    p.add_argument("--fresh", action="store_true", help="start over instead of resuming --out")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bars")
