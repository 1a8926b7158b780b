"""The checks the experiment command makes before it starts (its flags: :mod:`portdock.cli.args`).

``python -m portdock experiment paper`` (:func:`portdock.cli.commands.experiment_command`) keeps the
command line's contract: every flag, path and size is checked before a learner is built,
and a bad one ends with one line that names the flag, exit status 2, and nothing written.
:func:`check_experiment_args` makes every check without loading torch, so that a refusal takes
about as long as starting Python: the flags' ranges and combinations, the results file and
its checkpoints, and the memory the largest unit of work will need, estimated before
anything is allocated, as ``train`` does (:func:`portdock.cli.task.learner_bytes`).

Part of :mod:`portdock.cli`.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .args import (BASELINE_ARMS, DEFAULT_COUNTS, DEFAULT_RESULTS, EXPERIMENT_ARMS, MAX_LEARNERS, MAX_POPULATIONS,
                   MAX_STEPS, QUICK_COUNTS, QUICK_RESULTS, CLIError, build_parser, count_text)
from .checks import _check_output_file

#: The results files' format, as :data:`portdock.results.FORMAT` (a test checks they match).
RESULTS_FORMAT = 1
#: Each arm's replay memory as :func:`portdock.learn.improved.learner_config` sets it, the
#: only settings the memory depends on: transitions per learner, and whether it is
#: prioritized (a test checks the estimate against the arms' real configs).
ARM_REPLAY = {"dqn": (300_000, False), "ddqn": (300_000, False), "ddqn_per": (300_000, True),
              "improved": (300_000, True)}


def _shown(value: int) -> str:
    """A whole number as a message shows it (a very long one shortened)."""
    text = str(value)
    return text if len(text) <= 30 else f"{text[:12]}... ({len(text)} digits)"


def _check_range(flag: str, value: int, least: int, most: int, what: str) -> None:
    """Refuse ``value`` outside ``[least, most]`` in one line naming ``flag``."""
    if least <= value <= most:
        return
    if least == 1:
        raise CLIError(f"{flag} must be a positive whole number ({what}) of at most {count_text(most)}; "
                       f"got {_shown(value)}")
    raise CLIError(f"{flag} must be a whole number from {count_text(least)} to {count_text(most)} ({what}); "
                   f"got {_shown(value)}")


def _arms(text: str) -> tuple:
    """The arms ``--arms`` selects: known, each once, at least one."""
    arms = [a.strip() for a in text.split(",") if a.strip()]
    if not arms:
        raise CLIError(f"--arms {text!r} selects no arm; give one or more of {','.join(EXPERIMENT_ARMS)}")
    for arm in arms:
        if arm not in EXPERIMENT_ARMS:
            raise CLIError(f"--arms: unknown learner {arm!r}; choose one or more of {', '.join(EXPERIMENT_ARMS)}")
        if arms.count(arm) > 1:
            raise CLIError(f"--arms names {arm} {arms.count(arm)} times; give each arm once")
    return tuple(arms)


def _check_effect(explicit: list, arms: tuple) -> None:
    """Refuse a count flag that the selected arms would not use."""
    if "seeds" in explicit and not set(arms) & set(BASELINE_ARMS):
        raise CLIError(f"--seeds counts the learners of {', '.join(BASELINE_ARMS)}, and --arms {','.join(arms)} "
                       "selects none of them; drop --seeds or add a baseline arm to --arms")
    for name in ("populations", "members"):
        if name in explicit and "improved" not in arms:
            raise CLIError(f"--{name} applies to the improved learner's PBT populations, and --arms "
                           f"{','.join(arms)} does not select improved; drop --{name} or add improved to --arms")


def _check_results_file(out: Path, fresh: bool, args) -> None:
    """An existing ``--out`` must be a results file of this experiment (and, to resume, of this
    format and these flags)."""
    try:
        data = json.loads(out.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as err:
        reason = " ".join(str(getattr(err, "strerror", None) or err).split())
        raise CLIError(f"--out {out}: cannot read it as a results file ({type(err).__name__}: {reason}); it is left "
                       "as it is: move it away (or restore it) to start anew, or choose another --out") from None
    if not isinstance(data, dict) or data.get("experiment") != "paper":
        raise CLIError(f"--out {out} is not a results file of this experiment, so it is neither resumed nor "
                       "replaced; choose another --out")
    if fresh:
        return
    if data.get("format") != RESULTS_FORMAT:
        raise CLIError(f"--out {out} holds results in format {data.get('format')!r}, and this code writes format "
                       f"{RESULTS_FORMAT}; pass --fresh to start over, or choose another --out")
    _check_same_settings(out, data.get("spec"), args)


def _check_same_settings(out: Path, recorded, args) -> None:
    """A flag whose value differs from the one the results in ``--out`` were run with is refused.

    (The task, the learners' settings and the learning code are compared when the run
    starts, :func:`portdock.experiment.run_experiment`.)
    """
    if not isinstance(recorded, dict):
        return
    for name in ("seeds", "populations", "members", "budget", "arms", "potential", "epsilon", "ranking", "rates"):
        value = list(args.arms) if name == "arms" else getattr(args, name)
        if name in recorded and recorded[name] != value:
            given = f"leaving out --{name}" if value is None else _flag_text(name, value, args)
            was = f"without --{name}" if recorded[name] is None else f"with {_flag_text(name, recorded[name], None)}"
            raise CLIError(f"{given} contradicts the results in --out {out}, run {was}; "
                           f"{'drop --quick and ' if args.quick and name in DEFAULT_COUNTS else ''}"
                           f"{_resume_hint(name, recorded[name])}, pass "
                           "--fresh to start over, or choose another --out")


def _flag_text(name: str, value, args) -> str:
    """How a flag's value reads in a message: ``--seeds 10 (the default)``, ``--arms dqn,ddqn``."""
    text = f"--{name} {','.join(value) if isinstance(value, (list, tuple)) else value}"
    if args is not None and name in DEFAULT_COUNTS and name not in args.explicit:
        text += " (set by --quick)" if args.quick else " (the default)"
    return text


def _resume_hint(name: str, recorded) -> str:
    """What to give to resume results run with ``recorded``."""
    return f"drop --{name} to resume them" if recorded is None else f"give {_flag_text(name, recorded, None)} to resume them"


def _check_checkpoints(out: Path, fresh: bool) -> None:
    """The units' checkpoints beside ``--out`` (``<out>.ckpt/*.pt``) that a rerun resumes must be readable."""
    from ..learn.checkpoint import CheckpointError, check_file

    ckpt = out.with_name(out.name + ".ckpt")
    if ckpt.exists() and not ckpt.is_dir():
        raise CLIError(f"--out {out}: its checkpoint folder {ckpt} is a file; move it away or choose another --out")
    if fresh or not ckpt.is_dir():
        return  # --fresh removes them
    for path in sorted(ckpt.glob("*.pt")):
        try:
            check_file(path)
        except CheckpointError as err:
            raise CLIError(f"--out {out}: the checkpoint of a unit to resume: {err}; remove it to restart that "
                           "unit, or pass --fresh") from None


def _check_memory(args) -> None:
    """Refuse a unit too large for the memory available (each unit runs alone, so the largest counts)."""
    from ..exact.cost import exact_planning_cost
    from ..learn.presets import book_config
    from ..world.ports import bundled
    from .checks import available_memory, gigabytes
    from .task import learner_bytes

    available = available_memory()
    if available is None:
        return
    port_map = bundled()  # the command's task: the marina
    room = max(available - exact_planning_cost(port_map).bytes, 0)
    for arm in args.arms:
        name, count = ("members", args.members) if arm == "improved" else ("seeds", args.seeds)
        buffer_size, prioritized = ARM_REPLAY[arm]
        each = learner_bytes(book_config(buffer_size=buffer_size, prioritized=prioritized, network="table", hidden=()),
                             1, port_map.land.size)
        if count * each > room:
            fit = room // each
            raise CLIError(f"{_flag_text(name, count, args)}: {count_text(count)} "
                           f"{'members' if arm == 'improved' else 'stacked learners'} of {arm} need about "
                           f"{gigabytes(count * each)} (a replay memory of {count_text(buffer_size)} transitions "
                           f"each), more than the {gigabytes(room)} available; "
                           + (f"at most {count_text(fit)} fit, so lower --{name}" if fit else
                              "not even one fits: free some memory"))


def experiment_args(argv: list) -> argparse.Namespace:
    """``python -m portdock experiment ARGV``'s flags, parsed (:func:`portdock.cli.args.build_parser`) and checked.

    argparse exits with status 2 on a value that is not of the flag's type; the rest is
    :func:`check_experiment_args`.
    """
    return check_experiment_args(build_parser().parse_args(["experiment", *argv]))


def check_experiment_args(args: argparse.Namespace) -> argparse.Namespace:
    """Check the experiment command's parsed flags, paths and memory, without loading torch.

    Returns ``args`` with the counts filled in (``--quick``'s or the defaults), ``arms``
    as a tuple, ``out`` the results file and ``explicit`` the count flags given. Raises
    :class:`CLIError` (one line naming the flag) on bad input.
    """
    explicit = [name for name in DEFAULT_COUNTS if getattr(args, name) is not None]
    if args.quick and explicit:
        given = ", ".join(f"--{name}" for name in explicit)
        preset = ", ".join(f"--{name} {value}" for name, value in QUICK_COUNTS.items())
        raise CLIError(f"--quick sets {preset}, so it is not combined with {given}: drop --quick to choose them "
                       f"yourself, or drop {given}")
    for name, value in (QUICK_COUNTS if args.quick else DEFAULT_COUNTS).items():
        if getattr(args, name) is None:
            setattr(args, name, value)
    _check_range("--seeds", args.seeds, 1, MAX_LEARNERS, "learners per baseline arm")
    _check_range("--populations", args.populations, 1, MAX_POPULATIONS, "PBT populations")
    _check_range("--members", args.members, 2, MAX_LEARNERS, "members per population: PBT needs at least 2")
    if args.budget is not None:
        _check_range("--budget", args.budget, 1, MAX_STEPS, "env steps per learner")
    _check_range("--checkpoint-every", args.checkpoint_every, 1, MAX_STEPS, "env steps between checkpoints")
    args.arms = _arms(args.arms)
    _check_effect(explicit, args.arms)
    args.explicit = explicit
    args.out = args.out if args.out is not None else (QUICK_RESULTS if args.quick else DEFAULT_RESULTS)
    _check_output_file("--out", args.out, example=DEFAULT_RESULTS.name)
    if args.out.is_file():
        _check_results_file(args.out, args.fresh, args)
    _check_checkpoints(args.out, args.fresh)
    _check_memory(args)
    return args
