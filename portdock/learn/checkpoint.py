"""Safe checkpoints: atomic saves, ``weights_only`` loads, and clear errors.

A checkpoint is a dict of tensors, numbers and strings (anything else is stored as JSON
text), written with ``torch.save`` through :func:`portdock.files.atomic_write`: a crash or
a full disk mid-write leaves the previous checkpoint intact, and a temporary file that a
killed writer left behind is removed by the next save (or by
:func:`portdock.files.remove_stale_temporaries`). It records the task it was trained on
(:func:`portdock.files.task_fingerprint`). Loading uses ``torch.load(..., weights_only=True)``, so
a checkpoint cannot run code, and checks that it was written for the same task and holds
every entry it needs.

Introduced in chapter 3, *DQN*.
"""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

from ..files import atomic_write

# torch is imported where a checkpoint is read or written, so that the command line can
# check its flags (and import CheckpointError) without the second it takes to load

__all__ = ["CheckpointError", "save", "load", "check_file"]


class CheckpointError(ValueError):
    """A checkpoint that cannot be used: unreadable, of another kind, or for another task."""


def save(state: dict, path) -> Path:
    """Write ``state`` to ``path`` atomically with ``torch.save``.

    The written file is read back with ``weights_only=True`` before it replaces ``path``,
    so a state that :func:`load` would refuse (a numpy array, an arbitrary object) raises
    a :class:`CheckpointError` here and the last good checkpoint stays in place.
    """
    import torch

    def check(tmp):
        try:
            torch.load(tmp, map_location="cpu", weights_only=True)
        except Exception as err:
            raise CheckpointError(
                f"cannot save this state to {path}: it would not load back safely ({_reason(err)}); "
                "store tensors, numbers, strings, lists and dicts only") from None

    return atomic_write(path, lambda f: torch.save(state, f), check)


def _first_line(err: BaseException) -> str:
    """``TypeName: first line of the message`` (at most 200 characters of it)."""
    lines = str(err).strip().splitlines()
    if not lines:
        return type(err).__name__
    first = re.split(r"(?<=[.!?])\s", lines[0])[0]  # its first sentence
    return f"{type(err).__name__}: {first[:200]}"


def _reason(err: BaseException) -> str:
    """Why ``torch.load(weights_only=True)`` refused a file, without torch's advice.

    torch's message for a file holding objects other than tensors suggests loading it with
    ``weights_only=False``, which would run whatever code the file holds; only the reason
    itself (the line after "WeightsUnpickler error:") is kept.
    """
    text = str(err)
    found = re.search(r"WeightsUnpickler error:\s*(.+)", text)
    if found:
        reason = found.group(1).strip().splitlines()[0]
        reason = re.split(r"\.\s+(?:Please|Check|To|We|You)", reason)[0]
        return f"it holds objects a safe load refuses: {reason[:200]}"
    line = _first_line(err)
    if "weights_only" in line or "Weights only" in line:
        return f"{type(err).__name__}: it holds objects a safe load refuses"
    return line


#: What every error about a checkpoint that cannot be used advises (never an unsafe load).
_ADVICE = "use an earlier checkpoint or train afresh"


def check_file(path) -> Path:
    """Refuse, without loading torch, a path that cannot be a checkpoint: missing, a folder,
    or not the zip archive ``torch.save`` writes (empty, cut short, another kind of file)."""
    path = Path(path)
    if path.is_dir():
        raise CheckpointError(f"{path} is a folder, not a checkpoint file")
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at {path}")
    if not zipfile.is_zipfile(path):
        raise CheckpointError(f"{path} is not a readable checkpoint (not the zip archive torch.save writes); "
                              f"it may be truncated, corrupt or not written by portdock — {_ADVICE}")
    return path


def load(path, kind, task: str | None = None, keys=()) -> dict:
    """Load a checkpoint safely and check that it is a ``kind`` checkpoint for ``task``.

    ``kind`` is one kind (``"portdock.learn.dqn"``) or a tuple of the kinds accepted.

    ``keys`` are entries the checkpoint must hold (a file written by another version of
    the code, or edited, may lack some): a missing one is a :class:`CheckpointError`
    naming it, not a ``KeyError`` later.
    """
    path = check_file(path)
    import torch

    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # a truncated, corrupt or foreign file
        raise CheckpointError(
            f"{path} is not a readable checkpoint ({_reason(err)}); "
            f"it may be truncated, corrupt or not written by portdock — {_ADVICE}"
        ) from None
    kinds = (kind,) if isinstance(kind, str) else tuple(kind)
    if not isinstance(state, dict) or state.get("kind") not in kinds:
        found = state.get("kind") if isinstance(state, dict) else type(state).__name__
        wanted = " or ".join(repr(k) for k in kinds)
        raise CheckpointError(f"{path} holds a {found!r} checkpoint, not {wanted}")
    if task is not None and state.get("task") != task:
        raise CheckpointError(
            f"{path} was trained on another task (map, wind, expansion or rewards: fingerprint "
            f"{state.get('task')}, this env {task}); load it with the env it was trained on"
        )
    missing = [k for k in keys if k not in state]
    if missing:
        raise CheckpointError(f"{path} lacks the entries {missing} (written by another version, or damaged); "
                              f"{_ADVICE}")
    return state
