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

__all__ = ["LEARNING_MODULES", "ProvenanceError", "source_hash", "hashed_paths", "dirty_paths", "git_commit",
           "check_clean", "machine", "provenance"]

#: The package modules whose code the :func:`source_hash` covers.
LEARNING_MODULES = ("learn/config", "learn/presets", "learn/shaping", "learn/starts", "learn/learner", "learn/targets",
                    "learn/qlearning", "learn/qlearner", "learn/runs",
                    "learn/dqn", "learn/loop",
                    "learn/state", "learn/pbt", "learn/improved", "learn/schedules", "learn/networks",
                    "learn/optimizer", "learn/regression", "learn/replay", "learn/prioritized", "learn/sumtree", "learn/tablestep", "world/model", "world/wind", "world/expansion", "world/vector",
                    "world/env", "exact/paths", "exact/values", "exact/cost", "exact/evaluation", "stats/runs",
                    "stats/arms", "stats/population", "results")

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


class ProvenanceError(ValueError):
    """A results file would not say truly which code made it (one line, for the command line)."""


def hashed_paths(modules=LEARNING_MODULES) -> list[str]:
    """The checkout-relative paths of the files :func:`source_hash` covers (``portdock/learn/dqn.py``, ...)."""
    return [f"portdock/{name}.py" for name in modules]


def _git(*args) -> str | None:
    try:
        done = subprocess.run(["git", *args], cwd=_PACKAGE.parent, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout if done.returncode == 0 else None


def dirty_paths() -> list[str] | None:
    """The tracked files of the checkout with uncommitted changes (sorted), or None outside git."""
    out = _git("status", "--porcelain", "--untracked-files=no")
    if out is None:
        return None
    return sorted({line[3:].split(" -> ")[-1].strip('"') for line in out.splitlines() if line.strip()})


def git_commit() -> str | None:
    """The checkout's commit (with ``+dirty`` if tracked files changed: :func:`dirty_paths` names them), or None outside git."""
    commit = (_git("rev-parse", "HEAD") or "").strip()
    if not commit:
        return None
    return commit + ("+dirty" if dirty_paths() else "")


def check_clean(out) -> None:
    """Refuse to write the results file ``out`` into the checkout while code it depends on is uncommitted.

    A results file records the commit it came from; with uncommitted changes to a module
    of :func:`hashed_paths` that record would not name the code that made it. Files written
    outside the checkout (a test's temporary folder, say) are not refused. Raises
    :class:`ProvenanceError` with one line saying which files to commit.
    """
    root = _PACKAGE.parent.resolve()
    try:
        Path(out).resolve().relative_to(root)
    except ValueError:
        return
    dirty = set(dirty_paths() or ()) & set(hashed_paths())
    if dirty:
        shown = ", ".join(sorted(dirty)[:3]) + (f" and {len(dirty) - 3} more" if len(dirty) > 3 else "")
        raise ProvenanceError(f"{shown} {'has' if len(dirty) == 1 else 'have'} uncommitted changes that "
                              f"{Path(out).name} would depend on; commit them first, so the file names the code "
                              "that made it (or write it outside the checkout)")


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _blas() -> str | None:
    """numpy's BLAS as ``name version`` (from numpy's build record), or None where numpy does not say."""
    import numpy

    try:
        blas = numpy.show_config(mode="dicts")["Build Dependencies"]["blas"]
    except (KeyError, TypeError, ValueError):
        return None
    return " ".join(str(blas.get(k, "")) for k in ("name", "version")).strip() or None


def machine() -> dict:
    """The machine and software a run used (no host names or paths): CPU model, cores, BLAS and threads."""
    import numpy
    import torch

    from .threads import blas_threads

    return {"cpu": _cpu_model(), "cores": os.cpu_count(), "arch": platform.machine(),
            "system": platform.system(), "python": platform.python_version(), "numpy": numpy.__version__,
            "blas": _blas(), "blas_threads": blas_threads(), "torch": torch.__version__,
            "torch_threads": torch.get_num_threads()}


def provenance(argv=None, out=None) -> dict:
    """Command, commit (and which tracked files were dirty), source hash and machine, to store beside a result.

    ``argv`` is the command's arguments (default ``sys.argv``); the program is written as
    ``python -m portdock`` or the script's name relative to the checkout, never a path.
    With ``out``, the results file about to be written, :func:`check_clean` first refuses
    a file in the checkout that uncommitted hashed code would make.
    """
    if out is not None:
        check_clean(out)
    argv = list(sys.argv if argv is None else argv)
    if argv and not argv[0].startswith("python "):  # a program path: as a command, never a path
        prog = Path(argv[0])
        try:
            prog = prog.resolve().relative_to(_PACKAGE.parent)
        except ValueError:
            prog = Path(prog.name)
        argv[0] = "python -m portdock" if prog.name in ("__main__.py", "portdock") else f"python {prog}"
    command = " ".join([argv[0], *map(shlex.quote, argv[1:])]) if argv else ""
    return {"command": command, "commit": git_commit(), "dirty": dirty_paths(), "source_hash": source_hash(),
            "machine": machine()}
