"""Where a result came from: the learning code's hash, the commit, the machine, the command.

Results that take too long to compute inside a book build are written by commands
(:mod:`portdock.experiment`, the benchmarks) into files that the book reads. Each such
file records :func:`provenance`; a test compares the recorded :func:`source_hash` with the
package's current one, so a result computed by older learning code cannot stay in the
book unnoticed.

:data:`LEARNING_MODULES` are the modules that decide what a result says about a task: the
learner (its algorithm, networks, replay, schedules), the dynamics, wind and expansion it
learns in, the exact planner and scorer that give the optimum, and the analysis that turns
histories into verdicts (``stats``, ``results``); their
code is hashed without its documentation (docstrings, comments, Table II's notes), so that
rewording a docstring does not make a result stale. The
task itself (map, wind zones, expansion, rewards) is pinned separately by
:func:`portdock.files.task_fingerprint`, which results files also record.

Introduced in chapter 8, *The improved learner on the marina*.
"""

from __future__ import annotations

import ast
import hashlib
import os
import platform
import shlex
import subprocess
import sys
from pathlib import Path

__all__ = ["LEARNING_MODULES", "source_hash", "git_commit", "machine", "provenance", "restamp"]

#: The package modules whose code the :func:`source_hash` covers.
LEARNING_MODULES = ("learn/config", "learn/presets", "learn/shaping", "learn/starts", "learn/learner", "learn/targets",
                    "learn/dqn", "learn/loop",
                    "learn/state", "learn/pbt", "learn/improved", "learn/schedules", "learn/networks",
                    "learn/optimizer", "learn/replay", "learn/prioritized", "learn/sumtree", "world/model", "world/wind", "world/expansion", "world/vector",
                    "world/env", "exact/paths", "exact/values", "exact/cost", "exact/evaluation", "stats/runs",
                    "stats/arms", "results")

_PACKAGE = Path(__file__).resolve().parent


#: Module-level names whose values are documentation, not learning code (not hashed).
DOCUMENTATION = ("TABLE_II",)


def _code_only(source: str) -> str:
    """The module's syntax tree without its documentation, as text.

    Dropped: comments and layout (not in the tree), docstrings and every other bare string
    statement (the attribute docs of dataclass fields), and the assignments to
    :data:`DOCUMENTATION`. A change to any of these leaves the hash as it was; a change to
    anything that runs changes it.
    """
    tree = ast.parse(source)
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list):
            node.body = [n for n in body if not (isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant)
                                                 and isinstance(n.value.value, str))] or [ast.Pass()]
    tree.body = [n for n in tree.body if not (
        isinstance(n, (ast.Assign, ast.AnnAssign)) and any(
            isinstance(t, ast.Name) and t.id in DOCUMENTATION for t in (n.targets if isinstance(n, ast.Assign)
                                                                          else [n.target])))]
    return ast.dump(tree)


def source_hash(modules=LEARNING_MODULES) -> str:
    """A 16-hex-digit SHA-256 of the code of ``modules`` (names and :func:`_code_only` trees, in order)."""
    h = hashlib.sha256()
    for name in modules:
        path = _PACKAGE / f"{name}.py"
        h.update(name.encode() + b"\0")
        h.update(_code_only(path.read_text(encoding="utf-8")).encode())
        h.update(b"\0")
    return h.hexdigest()[:16]


def git_commit() -> str | None:
    """The checkout's commit (with ``+dirty`` if tracked files changed), or None outside git."""
    root = _PACKAGE.parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True,
                                timeout=10).stdout.strip()
        if not commit:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return commit + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict:
    """The machine and software a run used (no host names or paths)."""
    import numpy
    import torch

    return {"cpu": _cpu_model(), "cores": os.cpu_count(), "arch": platform.machine(),
            "system": platform.system(), "python": platform.python_version(), "numpy": numpy.__version__,
            "torch": torch.__version__, "torch_threads": torch.get_num_threads()}


def provenance(argv=None) -> dict:
    """Command, commit, learning-code hash and machine, to store beside a result.

    ``argv`` is the command's arguments (default ``sys.argv``); the program is written as
    ``python -m portdock`` or the script's name relative to the checkout, never a path.
    """
    argv = list(sys.argv if argv is None else argv)
    if argv and argv[0].startswith("python "):  # already written as a command
        return {"command": " ".join([argv[0], *map(shlex.quote, argv[1:])]), "commit": git_commit(),
                "source_hash": source_hash(), "machine": machine()}
    if argv:
        prog = Path(argv[0])
        try:
            prog = prog.resolve().relative_to(_PACKAGE.parent)
        except ValueError:
            prog = Path(prog.name)
        argv[0] = "python -m portdock" if prog.name in ("__main__.py", "portdock") else f"python {prog}"
    command = " ".join([argv[0], *map(shlex.quote, argv[1:])]) if argv else ""
    return {"command": command, "commit": git_commit(), "source_hash": source_hash(), "machine": machine()}


def restamp(path, old: str, new: str, note: str) -> None:
    """Record in the results file ``path`` that its learning code is now hashed as ``new``.

    For code that was moved or re-hashed but not changed (a test must show that it gives
    the same results): ``provenance.source_hash`` goes from ``old`` to ``new`` and
    ``provenance.source_hash_note`` says why (an earlier note is kept after it). Only
    those two entries change; the rest of the file, its layout included, stays as it was.
    The file is replaced atomically. A file whose hash is not ``old`` raises ValueError.
    """
    import json
    import re

    from .files import atomic_write_text

    path = Path(path)
    text = path.read_text(encoding="utf-8")
    data = json.loads(text)
    prov = data["provenance"]
    if prov.get("source_hash") != old:
        raise ValueError(f"{path.name} records source hash {prov.get('source_hash')}, not {old}")
    if "source_hash_note" in prov:
        note = f"{note}; before that: {prov['source_hash_note']}"
        # the old note's text as json.dumps wrote it, in either layout
        text, n = re.subn(r'("source_hash_note":\s*)' + re.escape(json.dumps(prov["source_hash_note"])),
                          lambda m: m.group(1) + json.dumps(note), text, count=1)
        if n != 1:
            raise ValueError(f"{path.name}: cannot find its source_hash_note to rewrite")
        text, n = re.subn(r'("source_hash":\s*)"' + old + '"', lambda m: f'{m.group(1)}"{new}"', text, count=1)
    else:
        text, n = re.subn(r'("source_hash":\s*)"' + old + '"',
                          lambda m: f'{m.group(1)}"{new}", "source_hash_note": {json.dumps(note)}', text, count=1)
    if n != 1:
        raise ValueError(f"{path.name}: cannot find its source hash to rewrite")
    check = json.loads(text)["provenance"]
    if check["source_hash"] != new or check["source_hash_note"] != note:
        raise ValueError(f"{path.name}: the rewritten provenance does not read back")
    atomic_write_text(path, text)
