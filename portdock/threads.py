"""How many threads numpy and torch use: one unless told otherwise.

The learners' arithmetic is many small matrix products (minibatches of 64 to 256 through
layers of 64 to 128 units) and sparse backups; split over threads, each call waits for
the slowest thread, and on a machine whose cores are busy with something else a thread
that is not scheduled stalls the whole call. On a 2-core x86_64 machine whose load
average other jobs kept at 7 to 9, ``python -m portdock plan --map training --steps
20000`` took 10.1 and 10.4 s on one thread and 128 and 153 s with ``OMP_NUM_THREADS=2``
(numpy's and torch's two threads). So the package runs numpy's BLAS and torch on one
thread unless the environment says otherwise:

- ``PORTDOCK_THREADS=N`` sets the number for portdock (the command line's ``--threads``);
- otherwise an ``OMP_NUM_THREADS`` already set is respected.

:func:`configure` runs when :mod:`portdock` is imported. Libraries read their thread
variables when they load, so where numpy was imported first its OpenBLAS (the one numpy's
wheels bundle) is told directly as well, as torch is. The count also fixes the rounding:
OpenBLAS splits a large matrix product differently on two threads than on one, so the
learners' results are the same to the bit only for the same thread count.
"""

from __future__ import annotations

import ctypes
import glob
import os
import sys

__all__ = ["choose", "configure", "set_threads", "current", "blas_threads"]

#: The variables thread pools read when their library loads.
_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _parse(name: str, text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise ValueError(f"{name} must be a positive whole number of threads, got {text!r}")
    return n


def choose() -> int:
    """The thread count to use: ``PORTDOCK_THREADS``, else ``OMP_NUM_THREADS``, else 1."""
    for name in ("PORTDOCK_THREADS", "OMP_NUM_THREADS"):
        text = os.environ.get(name, "").strip()
        if text:
            return _parse(name, text)
    return 1


def set_threads(n: int) -> int:
    """Use ``n`` threads in numpy's BLAS (where it has not loaded yet) and in torch.

    The thread variables are set for libraries that load later (and for child
    processes); torch, if loaded, is told directly. Returns ``n``.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"the number of threads must be a positive whole number, got {n!r}")
    for name in _VARIABLES:
        os.environ[name] = str(n)
    _set_torch(n)
    _set_blas(n)
    return n


def _openblas():
    """numpy's bundled OpenBLAS as ``(library, set_name, get_name)``, or None (numpy not loaded, or another BLAS)."""
    np = sys.modules.get("numpy")
    if np is None or not getattr(np, "__file__", None):
        return None
    libs = glob.glob(os.path.join(os.path.dirname(os.path.dirname(np.__file__)), "numpy.libs", "*openblas*.so*"))
    for path in libs:
        try:
            lib = ctypes.CDLL(path)  # already loaded by numpy: the same library, not a second copy
        except OSError:
            continue
        for prefix in ("scipy_openblas", "openblas"):
            for suffix in ("64_", "_64_", ""):
                setter, getter = f"{prefix}_set_num_threads{suffix}", f"{prefix}_get_num_threads{suffix}"
                if hasattr(lib, setter) and hasattr(lib, getter):
                    return lib, setter, getter
    return None


def blas_threads() -> int | None:
    """The thread count of numpy's bundled OpenBLAS, or None where it cannot be read."""
    found = _openblas()
    if found is None:
        return None
    lib, _, getter = found
    return int(getattr(lib, getter)())


def _set_blas(n: int) -> None:
    """Set numpy's bundled OpenBLAS to ``n`` threads if numpy is already imported (never import it here)."""
    found = _openblas()
    if found is not None:
        lib, setter, _ = found
        getattr(lib, setter)(ctypes.c_int(n))


def _set_torch(n: int) -> None:
    """Set torch's thread count to ``n`` if torch is already imported (never import it here)."""
    torch = sys.modules.get("torch")
    if torch is not None and hasattr(torch, "set_num_threads"):
        torch.set_num_threads(n)


def configure() -> int:
    """Apply :func:`choose` without overriding a thread variable the user set.

    Unset variables get the chosen count (for libraries that load later); torch, if
    already imported, is set to it. A ``PORTDOCK_THREADS`` that is not a positive whole
    number is reported with a warning and one thread is used. Returns the chosen count.
    """
    try:
        n = choose()
    except ValueError as err:
        import warnings

        warnings.warn(f"{err}; using 1 thread", stacklevel=2)
        n = 1
    for name in _VARIABLES:
        os.environ.setdefault(name, str(n))
    _set_torch(n)
    _set_blas(n)
    return n


def current() -> dict:
    """The thread counts in force: torch's (if loaded) and the environment's variables."""
    torch = sys.modules.get("torch")
    info = {name: os.environ.get(name) for name in ("PORTDOCK_THREADS", *_VARIABLES)}
    info["torch"] = torch.get_num_threads() if torch is not None and hasattr(torch, "get_num_threads") else None
    info["blas"] = blas_threads()
    return info
