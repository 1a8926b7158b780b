"""A training run's lifetime: the one signal guard, the interruption it raises, the run's record.

:func:`signal_guard` is the package's only handler of Ctrl-C (SIGINT) and SIGTERM. Within
it a first signal only sets ``guard.signal``; :func:`portdock.learn.loop.run` reads it after
every iteration, saves the checkpoint and raises :class:`Interrupted`, so a run is never
cut halfway through a step of the learners and never lost. A second signal gives up
waiting (a plain ``KeyboardInterrupt``; an atomic save it cuts short leaves the previous
checkpoint in place). Guards nest: an inner one (the loop's, inside the command line's or
:func:`portdock.learn.improved.train`'s) shares the outer one's state.

:func:`run_record` is what ``run.json`` beside a checkpoint says about the run: the command
that started it, how far it got, its last evaluation and, once interrupted, the command
that resumes it (:func:`resume_command`).

Introduced in chapter 3, *DQN*.
"""

from __future__ import annotations

import contextlib
import json
import shlex
import signal
import sys
import threading
from pathlib import Path

from ..files import atomic_write_text

__all__ = ["SignalGuard", "signal_guard", "Interrupted", "resume_command", "run_record", "write_record"]

#: The signals a run stops on.
SIGNALS = (signal.SIGINT, signal.SIGTERM)

#: What each signal's handler is when nobody has chosen one (only these are replaced).
_DEFAULTS = {signal.SIGINT: (signal.default_int_handler,), signal.SIGTERM: (signal.SIG_DFL,)}


class Interrupted(KeyboardInterrupt):
    """Training stopped on a signal at the end of an iteration (its checkpoint, if any, saved).

    ``agent`` is the learner, consistent and ready to save or resume; ``checkpoint`` the
    path it was saved to (None: not saved).
    """

    def __init__(self, agent, checkpoint=None):
        self.agent, self.checkpoint = agent, checkpoint
        where = f"; checkpoint saved to {checkpoint}" if checkpoint is not None else ""
        super().__init__(f"training interrupted at {agent.step} env steps per learner{where}")


class SignalGuard:
    """Which signal arrived (``signal``: None until one does), and the handler that records it."""

    def __init__(self, message: bool = True):
        self.signal = None
        self.message = message

    def handle(self, signum, frame) -> None:
        """The handler: note the first signal (and say so on stderr); a second raises ``KeyboardInterrupt``."""
        if self.signal is not None:
            raise KeyboardInterrupt
        self.signal = signum
        if self.message:
            print("\nportdock: stopping at the end of this iteration to save the run (press Ctrl-C again to "
                  "abandon the save)", file=sys.stderr, flush=True)


_active: list[SignalGuard] = []


@contextlib.contextmanager
def signal_guard(message: bool = True, claim: bool = False):
    """Within the block, SIGINT and SIGTERM set the yielded :class:`SignalGuard`'s ``signal``.

    Inside another guard, yields that one (its handlers stay). Outside the main thread
    nothing is changed (``signal`` stays None), and neither is a signal whose handler is
    not the default (ignored, as in a job started in the background with ``cmd &``, or
    handled by the program around us), unless ``claim``: a program's own entry point (the
    command line) takes both signals whatever it inherited. ``message``: say on stderr
    that the run will stop and save. The previous handlers come back on exit.
    """
    if _active:
        yield _active[-1]
        return
    guard = SignalGuard(message)
    before = {}
    if threading.current_thread() is threading.main_thread():
        for sig in SIGNALS:
            if claim or signal.getsignal(sig) in _DEFAULTS[sig]:
                before[sig] = signal.signal(sig, guard.handle)
    _active.append(guard)
    try:
        yield guard
    finally:
        _active.pop()
        for sig, handler in before.items():
            signal.signal(sig, handler)


def resume_command(argv, checkpoint_dir: Path) -> str:
    """The command that continues a run: the same flags, with the checkpoint folder and ``--resume``."""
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


def run_record(agent, command, status: str, checkpoint: Path | None, until: int) -> dict:
    """The ``run.json`` of a run: its command, status, steps, last evaluation and how to resume it.

    ``command`` is the argument list after ``python -m portdock`` (None: not started from
    the command line; then the record has no commands).
    """
    from ..exact.evaluation import first_near_optimal
    from .config import HELP_LABELS, help_of

    h = agent.histories[0]
    last = {k: h[k][-1] for k in ("eval/step", "eval/score", "eval/success", "eval/near_optimal") if h[k]}
    near = first_near_optimal(h)
    record = {"command": "python -m portdock " + shlex.join(command) if command is not None else None,
              "status": status, "env_steps": int(agent.step), "until": int(until),
              "total_steps": int(agent.config.total_steps), "seconds": round(float(agent.seconds), 2),
              "seeds": list(agent.seeds), "help": help_of(agent.config), "help_label": HELP_LABELS[help_of(agent.config)],
              "gamma": float(agent.config.gamma), "last_evaluation": {k.split("/")[1]: v for k, v in last.items()},
              "near_optimal_at": near["step"] if near else None,
              "checkpoint": str(checkpoint) if checkpoint is not None else None}
    if checkpoint is not None and status == "interrupted" and command is not None:
        record["resume"] = resume_command(command, Path(checkpoint).parent)
    return record


def write_record(path, agent, status: str, checkpoint, until: int, command=None) -> dict:
    """Write :func:`run_record` to ``path`` atomically (as indented JSON); returns the record."""
    record = run_record(agent, command, status, checkpoint, until)
    atomic_write_text(path, json.dumps(record, indent=2))
    return record
