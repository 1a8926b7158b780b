"""A local cache of trained agents, so a book build trains each agent once.

Chapters that need the same trained learner (the improved Double DQN on the marina, say,
for the convergence figures, Fig. 5 and the final routes) call
:func:`portdock.learn.improved.train_cached`, which looks here first. An entry is keyed by
everything that decides the result:

- the task (:func:`portdock.files.task_fingerprint`: map, wind zones, expansion,
  rewards),
- the learner and its settings (:class:`portdock.learn.config.DQNConfig`, and for a population its
  :class:`portdock.learn.pbt.PBTConfig`),
- the seeds and the budget,
- the learning code (:func:`portdock.provenance.source_hash`),

so a change to any of them is a different entry, never a stale one. An entry holds the
learners' greedy policies, their histories and their exact scores; it is written
atomically (:func:`portdock.learn.checkpoint.save`) and loaded with ``weights_only=True``. A
loaded entry is scored again exactly before use: an unreadable entry, one whose key does
not match, or one whose policies no longer score what they scored when stored, is
retrained with a warning, never used silently.

The cache lives in ``$PORTDOCK_CACHE`` if set, else in ``.cache/portdock`` of the
checkout when run from one (``make clean`` removes it), else in
``~/.cache/portdock``.

Introduced in chapter 8, *The improved learner on the marina*.
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings
from pathlib import Path

import numpy as np
import torch

from . import checkpoint as ckpt

__all__ = ["ENV_VAR", "cache_dir", "AgentCache", "CacheError", "entry_key"]

#: The environment variable that sets the cache's folder.
ENV_VAR = "PORTDOCK_CACHE"

_CHECKOUT = Path(__file__).resolve().parents[2]


class CacheError(OSError):
    """The cache folder cannot be used (not a folder, or not writable)."""


def cache_dir() -> Path:
    """The cache's folder: ``$PORTDOCK_CACHE``, the checkout's ``.cache/portdock``, or ``~/.cache/portdock``."""
    if os.environ.get(ENV_VAR):
        return Path(os.environ[ENV_VAR]).expanduser()
    if (_CHECKOUT / "pyproject.toml").is_file() and (_CHECKOUT / "portdock").is_dir():
        return _CHECKOUT / ".cache" / "portdock"
    return Path.home() / ".cache" / "portdock"


def entry_key(**parts) -> str:
    """A 24-hex-digit SHA-256 of ``parts`` (JSON with sorted keys): the entry's name."""
    text = json.dumps(parts, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


class AgentCache:
    """Trained agents on disk, one file per :func:`entry_key`.

    Args:
        root: the folder (default :func:`cache_dir`); checked to be a writable folder
            when the first entry is stored, with a :class:`CacheError` that says what to do.
    """

    KIND = "portdock.cached_agent"

    def __init__(self, root=None):
        self.root = Path(root) if root is not None else cache_dir()

    def path(self, key: str) -> Path:
        """The file of entry ``key``."""
        return self.root / f"{key}.pt"

    def check_writable(self) -> None:
        """Raise :class:`CacheError` unless the folder exists (or can be made) and takes files."""
        if self.root.exists() and not self.root.is_dir():
            raise CacheError(f"the agent cache {self.root} is not a folder; remove it or set {ENV_VAR} "
                             "to a writable folder")
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            probe = self.root / f".probe-{os.getpid()}"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as err:
            raise CacheError(f"the agent cache {self.root} is not writable ({err.strerror or err}); set "
                             f"{ENV_VAR} to a writable folder") from None

    def load(self, key: str, rescore=None) -> dict | None:
        """The entry ``key``, or None (absent, unreadable, mismatched: the last two with a warning).

        ``rescore(policies)``, if given, returns the exact worst-start scores of the stored
        policies now; an entry whose stored scores differ from them by more than 1e-6 is
        not used.
        """
        path = self.path(key)
        if not path.is_file():
            return None
        try:
            state = ckpt.load(path, kind=self.KIND)
        except ckpt.CheckpointError as err:
            warnings.warn(f"ignoring the cached agent {path.name}: {err}; training again", stacklevel=2)
            return None
        if state.get("key") != key:
            warnings.warn(f"ignoring the cached agent {path.name}: it was stored under another key; training again",
                          stacklevel=2)
            return None
        entry = {"policies": state["policies"].numpy(), "scores": np.array(json.loads(state["scores"])),
                 "histories": json.loads(state["histories"]), "extra": json.loads(state["extra"]),
                 "seconds": float(state["seconds"])}
        if rescore is not None:
            now = np.asarray(rescore(entry["policies"]), dtype=float)
            if now.shape != entry["scores"].shape or not np.allclose(now, entry["scores"], rtol=0, atol=1e-6):
                warnings.warn(f"ignoring the cached agent {path.name}: its policies now score {np.round(now, 4)} "
                              f"where {np.round(entry['scores'], 4)} was stored; training again", stacklevel=2)
                return None
        return entry

    def store(self, key: str, policies, scores, histories, extra=None, seconds: float = 0.0) -> Path:
        """Write entry ``key`` atomically; raises :class:`CacheError` if the folder cannot take it."""
        self.check_writable()
        state = {"kind": self.KIND, "key": key,
                 "policies": torch.as_tensor(np.asarray(policies, dtype=np.int64)),
                 "scores": json.dumps(np.asarray(scores, dtype=float).tolist()),
                 "histories": json.dumps(histories), "extra": json.dumps(extra or {}),
                 "seconds": float(seconds)}
        return ckpt.save(state, self.path(key))

    def clear(self) -> int:
        """Remove every entry; returns how many."""
        n = 0
        if self.root.is_dir():
            for p in self.root.glob("*.pt"):
                p.unlink()
                n += 1
        return n
