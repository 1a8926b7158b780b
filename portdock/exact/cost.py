"""What exact planning costs on a grid (time and memory), known before the model is built, and
the progress bar of a long solve.

Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

import contextlib
import math
import time
from typing import NamedTuple

import numpy as np

from ..world.portmap import PortMap

__all__ = ["BYTES_PER_STATE", "MAX_EXACT_CELLS", "PROGRESS_DELAY", "PlanningCost", "SWEEP_SECONDS_PER_STATE",
           "SweepProgress", "exact_planning_cost", "progress_bars"]


# -- what exact planning costs ---------------------------------------------------------
#: Grid cells (states) up to which the command line plans exactly without ``--max-cells``:
#: a 400 x 400 grid, about a minute of value iteration per solve on a 2-core x86_64 machine
#: (:func:`exact_planning_cost`); the bundled marina has 3 500 cells.
MAX_EXACT_CELLS = 160_000
#: Seconds of one value-iteration sweep per state (its 12 outcomes per action): 0.20 to
#: 0.29 microseconds measured on a 2-core x86_64 machine, numpy on one thread.
SWEEP_SECONDS_PER_STATE = 3.0e-7
#: Peak bytes per state of building the exact model's tables and one value iteration
#: (measured: about 1.5 kB; the tables themselves keep 0.4 kB).
BYTES_PER_STATE = 2_000


class PlanningCost(NamedTuple):
    """What one exact solve (the model's tables and a value iteration) is expected to cost."""

    cells: int
    """states of the grid, land included (value iteration sweeps them all)"""
    sweeps: int
    """sweeps of value iteration: about one per step of the longest water route (or of the
    grid's height plus width, where the routes are not known yet), plus 100"""
    seconds: float
    """expected seconds of one value iteration (machines differ 2x)"""
    bytes: int
    """expected peak memory in bytes"""


def exact_planning_cost(port_map_or_shape) -> PlanningCost:
    """Estimate the time and memory of exact planning on a map, or on a grid shape.

    A sweep of value iteration backs up every state once (``S`` states, 12 outcomes per
    action); the values travel about one cell per sweep, so it converges in about as many
    sweeps as the longest water route to the berth has steps, plus some for the wind's
    drift (measured: 240 to 340 sweeps where that route has 233 steps, 310 to 450 where it
    has 467). Given only a ``(rows, cols)`` shape, as before an image is decoded, the route
    length is taken as ``rows + cols``. No model is built, so this is cheap for any size.
    """
    if isinstance(port_map_or_shape, PortMap):
        rows, cols = port_map_or_shape.shape
        dist = port_map_or_shape.water_distance()
        longest = float(dist[np.isfinite(dist)].max())
    else:
        rows, cols = (int(v) for v in port_map_or_shape)
        longest = float(rows + cols)
    cells = rows * cols
    sweeps = int(longest) + 100
    return PlanningCost(cells, sweeps, SWEEP_SECONDS_PER_STATE * cells * sweeps, BYTES_PER_STATE * cells)


# -- progress --------------------------------------------------------------------------
#: Seconds a value iteration runs before it shows a progress bar.
PROGRESS_DELAY = 2.0
#: Whether long solves show a bar: True, False, or None (the default: only where the
#: progress goes to a terminal, so notebooks and logs stay clean).
_progress = {"enabled": None}


@contextlib.contextmanager
def progress_bars(enabled: bool = True):
    """Within this block, long value iterations show a progress bar (``enabled``) or not.

    A bar appears only once a solve has run for :data:`PROGRESS_DELAY` seconds, so short
    solves print nothing; outside this block bars show only where the error stream is a
    terminal (never in a notebook); the command line's ``--no-progress`` turns them off.
    """
    before = _progress["enabled"]
    _progress["enabled"] = bool(enabled)
    try:
        yield
    finally:
        _progress["enabled"] = before


def _stderr_is_a_terminal() -> bool:
    import sys

    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


class SweepProgress:
    """A progress bar for value iteration, on the log scale of its largest change.

    The largest change falls roughly geometrically from its first value to ``tol``, so
    ``log(first / change) / log(first / tol)`` is the fraction done.
    """

    def __init__(self, tol: float, desc: str):
        self.tol, self.desc = tol, desc
        self.t0 = time.perf_counter()
        self.first = None
        self.bar = None
        enabled = _progress["enabled"]
        self.enabled = _stderr_is_a_terminal() if enabled is None else enabled

    def update(self, sweep: int, change: float) -> None:
        if not self.enabled:
            return
        if self.first is None and change > 0 and math.isfinite(change):
            self.first = max(change, self.tol * 10)
        if self.bar is None:
            if time.perf_counter() - self.t0 < PROGRESS_DELAY:
                return
            from tqdm.auto import tqdm

            self.bar = tqdm(total=100, desc=self.desc, unit="%", leave=False,
                            bar_format="{desc}: {percentage:3.0f}%|{bar}| [{elapsed}<{remaining}{postfix}]")
        if self.first is not None and change > 0 and math.isfinite(change):
            done = math.log(self.first / max(change, self.tol)) / math.log(self.first / self.tol)
            target = int(100 * min(max(done, 0.0), 1.0))
            if target > self.bar.n:
                self.bar.update(target - self.bar.n)
        self.bar.set_postfix_str(f"sweep {sweep}", refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
