"""portdock.threads: the thread counts numpy's BLAS and torch are set to."""

import glob
import os
import subprocess
import sys

import numpy as np

import pytest
import torch

from portdock import threads


#: numpy's wheels bundle OpenBLAS here; a numpy built against another BLAS has none
BUNDLED_OPENBLAS = bool(glob.glob(os.path.join(os.path.dirname(os.path.dirname(np.__file__)), "numpy.libs",
                                               "*openblas*")))


@pytest.fixture
def restore():
    saved = {name: os.environ.get(name) for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
    torch_before = torch.get_num_threads()
    yield
    for name, value in saved.items():
        if value is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = value
    threads.set_threads(1)
    torch.set_num_threads(torch_before)


def test_set_threads_reaches_torch_blas_and_the_environment(restore):
    for n in (2, 1):
        assert threads.set_threads(n) == n
        assert torch.get_num_threads() == n
        assert os.environ["OPENBLAS_NUM_THREADS"] == str(n)
        # numpy's bundled OpenBLAS is told directly, although numpy was imported long before
        assert threads.blas_threads() == n if BUNDLED_OPENBLAS else threads.blas_threads() in (n, None)
        assert threads.current()["blas"] == threads.blas_threads()


def test_choose_reads_portdock_threads_first(monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    monkeypatch.setenv("PORTDOCK_THREADS", "2")
    assert threads.choose() == 2
    monkeypatch.delenv("PORTDOCK_THREADS")
    assert threads.choose() == 3
    monkeypatch.setenv("PORTDOCK_THREADS", "two")
    with pytest.raises(ValueError, match="PORTDOCK_THREADS must be a positive whole number"):
        threads.choose()
    with pytest.raises(ValueError, match="positive whole number"):
        threads.set_threads(0)


def _threads_in_a_fresh_process(**env_vars):
    """``[torch's threads, OPENBLAS_NUM_THREADS, numpy's OpenBLAS threads]`` in a new interpreter
    that imports numpy before portdock (so only the direct call can reach its BLAS)."""
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "PORTDOCK_THREADS",
                                                               "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
    env.update(env_vars)
    code = ("import numpy, portdock, torch, os; from portdock.threads import blas_threads; "
            "print(torch.get_num_threads(), os.environ['OPENBLAS_NUM_THREADS'], blas_threads())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    return out.stdout.split()


def test_the_package_runs_on_one_thread_unless_told_otherwise():
    for env, n in (({}, "1"), ({"PORTDOCK_THREADS": "2"}, "2"), ({"OMP_NUM_THREADS": "2"}, "2")):
        torch_n, variable, blas = _threads_in_a_fresh_process(**env)
        assert (torch_n, variable) == (n, n)
        assert blas == n if BUNDLED_OPENBLAS else blas in (n, "None")
