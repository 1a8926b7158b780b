"""A seeded port generator that always returns a solvable port (it retries until it is).

Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

import numpy as np

from .portmap import PortMap, PortMapError

__all__ = ["generate"]


# -- the seeded generator ------------------------------------------------------------
def generate(seed: int, height: int = 40, width: int = 56, *, max_tries: int = 200) -> PortMap:
    """A random port: coast, breakwater with an entrance, piers with moored vessels, a berth.

    The coast runs along the top, the basin is closed by a breakwater with one entrance
    gap, piers reach south from the coast, vessels are moored alongside them, the berth
    is a water cell beside a pier and two starts lie in the open sea outside the
    breakwater, one to the south-west and one to the east. Like Gymnasium's
    ``generate_random_map`` it retries until the map is valid (every start reaches the
    berth by water), so the result is always solvable; the same seed gives the same map.
    """
    if height < 20 or width < 28:
        raise ValueError(f"generate needs at least 20 x 28 cells, got {height} x {width}")
    rng = np.random.default_rng(seed)
    for _ in range(max_tries):
        land, starts, goal = _draw_port(rng, height, width)
        try:
            return PortMap(land, starts, goal, name=f"generated-{seed}")
        except PortMapError:
            continue
    raise RuntimeError(f"no valid port after {max_tries} tries for seed {seed}")  # pragma: no cover


def _draw_port(rng: np.random.Generator, h: int, w: int):
    """One random port layout (may be invalid; :func:`generate` checks and retries)."""
    land = np.zeros((h, w), dtype=bool)
    # Coast along the top: a ragged shore 3..6 cells deep.
    depth = np.clip(4 + np.cumsum(rng.integers(-1, 2, size=w)) // 3, 3, 6)
    for c in range(w):
        land[: depth[c], c] = True
    # Basin walls: west wall at x0, east wall at x1, south wall at y1.
    x0 = int(rng.integers(w // 6, w // 4))
    x1 = int(rng.integers(int(w * 0.65), int(w * 0.8)))
    y1 = int(rng.integers(int(h * 0.55), int(h * 0.7)))
    land[:y1, x0] = True
    land[:y1 + 1, x1] = True
    land[y1, x0:x1 + 1] = True
    # One entrance gap, 3 or 4 cells wide: in the south wall near its east end, or in the
    # east wall near its south end.
    gap = int(rng.integers(3, 5))
    if rng.random() < 0.5:
        g0 = int(rng.integers(x1 - gap - 8, x1 - gap))
        land[y1, g0:g0 + gap] = False
    else:
        g0 = int(rng.integers(y1 - gap - 6, y1 - gap))
        land[g0:g0 + gap, x1] = False
    # Piers from the coast southward, with vessels moored alongside.
    n_piers = int(rng.integers(2, 5))
    pier_cols = np.linspace(x0 + 4, x1 - 4, n_piers).round().astype(int)
    piers = []
    for pc in pier_cols:
        length = int(rng.integers(max(9, y1 // 2), max(10, y1 - 4)))
        land[:length, pc] = True
        piers.append((pc, length))
        for _ in range(int(rng.integers(0, 3))):
            side = -1 if rng.random() < 0.5 else 1
            r0 = int(rng.integers(7, max(8, length - 2)))
            land[r0:r0 + int(rng.integers(2, 4)), pc + side] = True
    # The berth: a water cell alongside a pier, below the coast.
    pc, length = piers[int(rng.integers(len(piers)))]
    side = -1 if rng.random() < 0.5 else 1
    goal = (int(rng.integers(7, length)), int(pc + side))
    # Starts in the open sea: south-west, and east (or south-east when the east is narrow).
    starts = [(int(rng.integers(y1 + 2, h)), int(rng.integers(0, x0 + 1)))]
    if x1 + 2 < w - 1:
        starts.append((int(rng.integers(h // 3, h)), int(rng.integers(x1 + 2, w))))
    else:  # pragma: no cover - x1 <= 0.8 w leaves room in the east
        starts.append((h - 1, w - 1))
    return land, starts, goal
