"""Files that outlive a run: written atomically, and stamped with the task they belong to.

Every file the package writes (checkpoints, results, run records, figures, JSON
summaries) goes through :func:`atomic_write`: the bytes go to a temporary file beside the
target, are flushed to disk and moved over the target in one ``os.replace``, so a crash
or a full disk mid-write leaves the previous file intact. A temporary file that a killed
process left behind (its name carries the writer's process id) is removed by the next
write of the same file, or by :func:`remove_stale_temporaries`. :func:`task_fingerprint`
names the task a file was computed for (map, wind zones, expansion, rewards), so that a
checkpoint, a cached agent or a results file is never read for another task.

This module imports nothing from the package: every layer may use it.

Introduced in chapter 3, *DQN*.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["task_fingerprint", "atomic_write", "atomic_write_text", "remove_stale_temporaries"]


def task_fingerprint(model) -> str:
    """A hash of everything that defines the task: map, wind zones, expansion and rewards.

    ``model`` is a :class:`portdock.world.model.PortModel`; checkpoints, cached agents and
    results files record it, and refuse to be read for another task.
    """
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


def atomic_write(path, write, check=None) -> Path:
    """Write a file atomically: ``write(f)`` fills a binary file object (a figure, a checkpoint).

    The bytes go to a temporary file next to ``path``, which is renamed into place only
    once complete; if ``write`` raises, ``path`` keeps its old content (or stays absent).
    ``check(tmp)``, if given, runs on the complete temporary file before the rename and
    may refuse it by raising (:func:`portdock.learn.checkpoint.save` reads it back).
    """
    return _atomic(Path(path), write, check)


def atomic_write_text(path, text: str) -> Path:
    """Write a text file atomically (results, JSON summaries)."""
    return _atomic(Path(path), lambda f: f.write(text.encode()))
