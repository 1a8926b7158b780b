"""An interrupted command-line run: saved (beside ``plan``'s outputs without a checkpoint folder), and how to resume it.

Part of :mod:`portdock.cli`. The signal guard, the interruption and the run record are
the training entry point's (:mod:`portdock.learn.runs`); this module adds what only the
command line does once a run stops on Ctrl-C or SIGTERM.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from .args import CLIError

__all__ = ["free_folder", "save_interrupted"]


def free_folder(base: Path) -> Path:
    """``base``, or ``base-2``, ``base-3``, ...: the first of them that does not exist yet."""
    for i in range(1, 10_000):
        candidate = base if i == 1 else base.with_name(f"{base.name}-{i}")
        if not candidate.exists():
            return candidate
    raise CLIError(f"no free folder name beside {base}")  # pragma: no cover


def save_interrupted(args, agent, argv, path, until: int) -> None:
    """Save an interrupted run where it has no checkpoint yet, write its record and say how to resume.

    ``path`` is the checkpoint the training entry point saved (its ``run.json`` beside it is
    written already); None for ``plan`` without ``--checkpoint-dir``: the run is saved to a
    new folder ``portdock-run`` beside ``--json`` or ``--out`` (or here). ``train``'s
    ``--json`` gets the same record.
    """
    from ..files import atomic_write_text
    from ..learn.runs import run_record, write_record

    if path is None:
        near = next((p for p in (args.json, getattr(args, "out", None)) if p is not None), None)
        folder = free_folder((near.parent if near is not None else Path(".")) / "portdock-run")
        path = folder / "agent.pt"
        agent.save(path)
        record = write_record(path.parent / "run.json", agent, "interrupted", path, until, argv)
    else:
        record = run_record(agent, argv, "interrupted", path, until)
    if args.command == "train" and args.json is not None:
        atomic_write_text(args.json, json.dumps(record, indent=2))
    print(f"portdock: interrupted at {agent.step} of {until} env steps; saved {path} and "
          f"{path.parent / 'run.json'}; resume with: {record['resume']}", file=sys.stderr)
