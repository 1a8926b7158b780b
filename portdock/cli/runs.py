"""A command-line run's lifetime: stopping on a signal, its ``run.json`` record, saving an interrupted run.

Part of :mod:`portdock.cli`: Ctrl-C or SIGTERM never loses a run; it is saved at the end
of the iteration under way, with the command that resumes it.
"""

from __future__ import annotations

import json
import shlex
import signal
import sys
from pathlib import Path

from .args import CLIError

__all__ = ["StopOnSignal", "resume_command", "run_record", "free_folder", "save_interrupted"]


class StopOnSignal:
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


def resume_command(argv, checkpoint_dir: Path) -> str:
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


def run_record(agent, argv, status: str, checkpoint: Path | None, until: int) -> dict:
    """The ``run.json`` of a run: its command, status, steps, last evaluation and how to resume it."""
    from ..exact.evaluation import first_near_optimal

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
        record["resume"] = resume_command(argv, checkpoint.parent)
    return record


def free_folder(base: Path) -> Path:
    """``base``, or ``base-2``, ``base-3``, ...: the first of them that does not exist yet."""
    for i in range(1, 10_000):
        candidate = base if i == 1 else base.with_name(f"{base.name}-{i}")
        if not candidate.exists():
            return candidate
    raise CLIError(f"no free folder name beside {base}")  # pragma: no cover


def save_interrupted(args, agent, population, argv, path, until: int) -> None:
    """Save an interrupted run (beside ``plan``'s outputs when it has no checkpoint folder) and say how to resume."""
    from ..learn import checkpoint as ckpt

    if path is None:  # plan without a checkpoint folder: save the run beside its outputs
        near = next((p for p in (args.json, getattr(args, "out", None)) if p is not None), None)
        folder = free_folder((near.parent if near is not None else Path(".")) / "portdock-run")
        path = folder / "agent.pt"
        (population or agent).save(path)
    record = run_record(agent, argv, "interrupted", path, until)
    ckpt.atomic_write_text(path.parent / "run.json", json.dumps(record, indent=2))
    if args.command == "train" and args.json is not None:
        ckpt.atomic_write_text(args.json, json.dumps(record, indent=2))
    print(f"portdock: interrupted at {agent.step} of {until} env steps; saved {path} and "
          f"{path.parent / 'run.json'}; resume with: {record['resume']}", file=sys.stderr)
