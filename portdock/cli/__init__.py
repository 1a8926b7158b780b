"""The command line: ``python -m portdock plan`` and ``python -m portdock train``.

``plan`` trains a Double DQN + PER learner on a port (the bundled marina, an image or an
ASCII file), follows its greedy policy from a start, smooths the grid path into a route
and writes a figure and a JSON summary. ``train`` trains with checkpoints and can resume.
``experiment`` runs the paper's convergence experiment (:func:`portdock.experiment.run_experiment`),
a subcommand like the others, its flags checked under the same contract by
:mod:`portdock.cli.experiment_args`. All three train through one entry point,
:func:`portdock.learn.improved.train`.

Every flag, path and value is checked before anything expensive starts (:func:`validate`,
then :func:`prepare`): a bad one ends with one line saying what is wrong and how to fix
it, and exit status 2, before exact planning or training and before any file is written.
Ctrl-C (or SIGTERM) during training stops at the end of the iteration, saves a checkpoint
and a JSON record of what was done, prints how to resume and exits with status 130.

Introduced in chapter 10, *The final feasible route*.
"""

from __future__ import annotations

import os
import sys

from .args import (DQN_CHECKPOINT_KEYS, EXIT_BAD_INPUT, EXIT_INTERRUPTED, LARGE_WATER, CLIError,  # noqa: F401
                   build_parser)
from .checks import validate  # noqa: F401
from .commands import experiment_command, one_line, plan, train_command, warn_if_the_optimum_does_not_dock  # noqa: F401
from .task import Task, config_from_args, learner_bytes, load_map, prepare  # noqa: F401

__all__ = ["main", "build_parser", "validate", "prepare", "CLIError", "EXIT_BAD_INPUT", "EXIT_INTERRUPTED"]


def main(argv=None) -> int:
    """Run the command line; returns the exit status (0 done, 1 did not dock, 2 bad input,
    130 interrupted)."""
    from .. import threads
    from ..learn.checkpoint import CheckpointError
    from ..exact.cost import progress_bars

    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    if args.command == "experiment":
        return _experiment(args, argv)
    if args.threads is not None:
        threads.set_threads(args.threads)
    try:
        with progress_bars(not args.no_progress):
            validate(args)
            task = prepare(args)
            return plan(args, task, argv) if args.command == "plan" else train_command(args, task, argv)
    except (CLIError, CheckpointError, ValueError, FileNotFoundError) as err:
        print(f"portdock: error: {one_line(err)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError as err:
        print(f"portdock: error: out of memory ({one_line(err)}); use a smaller map (a larger --block) or a "
              "smaller buffer_size in --config", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("\nportdock: interrupted; files already written are complete (every write is atomic)",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as err:  # a disk that fills up, a folder removed while training, ...
        where = f" {err.filename}:" if getattr(err, "filename", None) else ""
        print(f"portdock: error:{where} {err.strerror or one_line(err)}", file=sys.stderr)
        return 1
    except Exception as err:  # a bug: one line, and the traceback on request
        if os.environ.get("PORTDOCK_TRACEBACK"):
            raise
        print(f"portdock: internal error: {type(err).__name__}: {one_line(err)} (set PORTDOCK_TRACEBACK=1 to "
              "see where)", file=sys.stderr)
        return 1


def _experiment(args, argv) -> int:
    """The ``experiment`` subcommand: its torch-free checks first, then the run under the signal guard."""
    from ..learn.runs import signal_guard
    from .experiment_args import check_experiment_args

    try:  # before torch loads, so that a bad flag is refused at once
        check_experiment_args(args)
    except CLIError as err:
        print(f"portdock: error: {one_line(err)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    with signal_guard(claim=True):
        return experiment_command(args, ["python -m portdock experiment", *argv[argv.index("experiment") + 1:]])


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
