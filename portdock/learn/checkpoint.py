"""Safe checkpoints: atomic writes, ``weights_only`` loads, and clear errors.

A checkpoint is a dict of tensors, numbers and strings (anything else is stored as JSON
text), written with ``torch.save`` to a temporary file beside the target, flushed to disk
and moved over the target in one ``os.replace``: a crash or a full disk mid-write leaves
the previous checkpoint intact. A temporary file that a killed process left behind (its
name carries the writer's process id) is removed by the next write of the same file, or
by :func:`remove_stale_temporaries`. Loading uses ``torch.load(..., weights_only=True)``, so
a checkpoint cannot run code, and checks that it was written for the same task and holds
every entry it needs.

Introduced in chapter 3, *DQN*.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from ..world.model import PortModel

# torch is imported where a checkpoint is read or written, so that the command line can
# check its flags (and import CheckpointError) without the second it takes to load

__all__ = ["CheckpointError", "save", "load", "check_file", "task_fingerprint", "atomic_write", "atomic_write_text",
           "remove_stale_temporaries"]


class CheckpointError(ValueError):
    """A checkpoint that cannot be used: unreadable, of another kind, or for another task."""


def task_fingerprint(model: PortModel) -> str:
    """A hash of everything that defines the task: map, wind zones, expansion and rewards."""
    h = hashlib.sha256(model.port_map.fingerprint().encode())
    h.update(np.ascontiguousarray(model.wind.zones).tobytes())
    h.update(repr((model.wind.levels, model.wind.directions, model.depth, model.rewards)).encode())
    return h.hexdigest()[:16]


def _read_umask() -> int:
    mask = os.umask(0)  # the only way to read it is to set it, so do it once, at import
    os.umask(mask)
    return mask


_UMASK = _read_umask()


def _temporary_prefix(path: Path) -> str:
    """``.NAME.PID.``: the start of the temporary files this process writes for ``path``."""
    return f".{path.name}.{os.getpid()}."


def _writer_alive(pid: int) -> bool:
    """Whether process ``pid`` exists (so its temporary file may still be being written)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # it exists but belongs to someone else
        return True
    return True


def remove_stale_temporaries(path) -> list[Path]:
    """Delete the temporary files an interrupted write of ``path`` left beside it.

    :func:`save` and the atomic writers name their temporary file ``.NAME.PID.XXXX.tmp``;
    one whose writer ``PID`` no longer runs (killed mid-save: SIGKILL, a power cut) can
    never be completed, and is removed, as is one of the form ``.NAME.XXXX.tmp`` that
    earlier versions wrote. Files of a writer still running, and any other file, are left
    alone. Returns the removed paths.
    """
    path = Path(path)
    folder = path.parent
    if not folder.is_dir():
        return []
    pattern = re.compile(rf"^\.{re.escape(path.name)}\.(?:(\d+)\.)?[A-Za-z0-9_]+\.tmp$")
    removed = []
    for entry in folder.iterdir():
        match = pattern.match(entry.name)
        if match is None or not entry.is_file():
            continue
        # no process id: written by an older version of this module, whose writer is gone
        if match.group(1) is not None and _writer_alive(int(match.group(1))):
            continue
        try:
            entry.unlink()
            removed.append(entry)
        except FileNotFoundError:
            pass
    return removed


def _atomic(path: Path, write, check=None) -> Path:
    """Write ``path`` through a temporary file in its folder, then rename it into place.

    ``check(tmp)``, if given, runs on the complete temporary file before the rename (and
    may raise); on any failure the temporary file is removed and ``path`` is untouched.
    Temporary files of ``path`` left by writers that were killed are removed first.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(path)
    fd, tmp = tempfile.mkstemp(prefix=_temporary_prefix(path), suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes it private; give it a normal file's mode
        if check is not None:
            check(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write(path, write) -> Path:
    """Write a file atomically: ``write(f)`` fills a binary file object (a figure, say).

    The bytes go to a temporary file next to ``path``, which is renamed into place only
    once complete; if ``write`` raises, ``path`` keeps its old content (or stays absent).
    """
    return _atomic(Path(path), write)


def atomic_write_text(path, text: str) -> Path:
    """Write a text file atomically (results, JSON summaries)."""
    return _atomic(Path(path), lambda f: f.write(text.encode()))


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

    return _atomic(Path(path), lambda f: torch.save(state, f), check)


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


def load(path, kind: str, task: str | None = None, keys=()) -> dict:
    """Load a checkpoint safely and check that it is a ``kind`` checkpoint for ``task``.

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
    if not isinstance(state, dict) or state.get("kind") != kind:
        found = state.get("kind") if isinstance(state, dict) else type(state).__name__
        raise CheckpointError(f"{path} holds a {found!r} checkpoint, not {kind!r}")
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
