"""Safe checkpoints: atomic writes, ``weights_only`` loads, and clear errors.

A checkpoint is a dict of tensors, numbers and strings (anything else is stored as JSON
text), written with ``torch.save`` to a temporary file beside the target, flushed to disk
and moved over the target in one ``os.replace``: a crash or a full disk mid-write leaves
the previous checkpoint intact. Loading uses ``torch.load(..., weights_only=True)``, so a
checkpoint cannot run code, and checks that it was written for the same task.

Introduced in chapter 3, *DQN*.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np
import torch

from .model import PortModel

__all__ = ["CheckpointError", "save", "load", "task_fingerprint", "atomic_write", "atomic_write_text"]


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


def _atomic(path: Path, write, check=None) -> Path:
    """Write ``path`` through a temporary file in its folder, then rename it into place.

    ``check(tmp)``, if given, runs on the complete temporary file before the rename (and
    may raise); on any failure the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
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
    def check(tmp):
        try:
            torch.load(tmp, map_location="cpu", weights_only=True)
        except Exception as err:
            raise CheckpointError(
                f"cannot save this state to {path}: it would not load back safely ({_first_line(err)}); "
                "store tensors, numbers, strings, lists and dicts only") from None

    return _atomic(Path(path), lambda f: torch.save(state, f), check)


def _first_line(err: BaseException) -> str:
    """``TypeName: first line of the message`` (at most 200 characters of it)."""
    lines = str(err).strip().splitlines()
    return f"{type(err).__name__}: {lines[0][:200]}" if lines else type(err).__name__


def load(path, kind: str, task: str | None = None) -> dict:
    """Load a checkpoint safely and check that it is a ``kind`` checkpoint for ``task``."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at {path}")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # a truncated, corrupt or foreign file
        raise CheckpointError(
            f"{path} is not a readable checkpoint ({_first_line(err)}); "
            "it may be truncated or corrupt — use an earlier checkpoint or train afresh"
        ) from None
    if not isinstance(state, dict) or state.get("kind") != kind:
        found = state.get("kind") if isinstance(state, dict) else type(state).__name__
        raise CheckpointError(f"{path} holds a {found!r} checkpoint, not {kind!r}")
    if task is not None and state.get("task") != task:
        raise CheckpointError(
            f"{path} was trained on another task (map, wind, expansion or rewards: fingerprint "
            f"{state.get('task')}, this env {task}); load it with the env it was trained on"
        )
    return state
