"""Wind over the port (the paper's Section IV): levels, directions and zones.

The paper spreads wind of three levels (low, medium, high) and four directions (E, S, W,
N) randomly over the port. Here the port is split into zones (a Voronoi partition around
seeded centres); each zone has one level and one direction. After every move the vessel
drifts downwind by a random number of cells whose distribution depends on the level:

=========  =================================  ==========
level      P(drift 0 / 1 / 2 cells)           mean drift
=========  =================================  ==========
none       1.0 / 0   / 0                      0.0
low        0.9 / 0.1 / 0                      0.1
medium     0.8 / 0.2 / 0                      0.2
high       0.6 / 0.3 / 0.1                    0.5
=========  =================================  ==========

A two-cell drift moves one cell at a time; meeting land on the way is a collision.

Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LEVELS", "DIRECTIONS", "DRIFT", "WindField", "check_level", "check_direction"]

#: Wind levels, weakest first.
LEVELS = ("none", "low", "medium", "high")
#: Directions the wind blows *towards*, as (d_row, d_col) with row 0 at the top (north).
DIRECTIONS = {"E": (0, 1), "S": (1, 0), "W": (0, -1), "N": (-1, 0)}
#: Probability of drifting 0, 1 or 2 cells after a move, per level.
DRIFT = {
    "none": (1.0, 0.0, 0.0),
    "low": (0.9, 0.1, 0.0),
    "medium": (0.8, 0.2, 0.0),
    "high": (0.6, 0.3, 0.1),
}
#: The longest drift of any level (cells).
MAX_DRIFT = 2


def check_level(level: str, allow_mixed: bool = False) -> str:
    """Return ``level`` if it is a known wind level, else raise a ``ValueError`` naming them."""
    valid = LEVELS + (("mixed",) if allow_mixed else ())
    if level not in valid:
        raise ValueError(f"unknown wind level {level!r}; choose one of {', '.join(valid)}")
    return level


def check_direction(direction: str) -> str:
    """Return ``direction`` if it is one of E, S, W, N, else raise a ``ValueError``."""
    if direction not in DIRECTIONS:
        raise ValueError(
            f"unknown wind direction {direction!r}; choose one of {', '.join(DIRECTIONS)}"
        )
    return direction


@dataclass(frozen=True, eq=False)
class WindField:
    """Wind zones over a grid: ``zones[r, c]`` indexes ``levels`` and ``directions``.

    Build one with :meth:`uniform` (one zone) or :meth:`random` (seeded zones).
    """

    zones: np.ndarray
    levels: tuple[str, ...]
    directions: tuple[str, ...]

    def __post_init__(self):
        raw = np.asarray(self.zones)
        if not (np.issubdtype(raw.dtype, np.integer) or (np.issubdtype(raw.dtype, np.floating)
                                                         and np.all(raw == np.round(raw)))):
            raise ValueError(f"zones must hold whole zone indices, got dtype {raw.dtype}"
                             + (" with fractional values" if np.issubdtype(raw.dtype, np.floating) else ""))
        zones = raw.astype(np.int64)
        if zones.ndim != 2:
            raise ValueError(f"zones must be a 2-D array of zone indices, got shape {zones.shape}")
        n = len(self.levels)
        if len(self.directions) != n:
            raise ValueError(f"{n} levels but {len(self.directions)} directions; give one per zone")
        if zones.min() < 0 or zones.max() >= n:
            raise ValueError(f"zone indices must lie in 0..{n - 1}")
        for lv in self.levels:
            check_level(lv)
        for d in self.directions:
            check_direction(d)
        zones.setflags(write=False)
        object.__setattr__(self, "zones", zones)
        object.__setattr__(self, "levels", tuple(self.levels))
        object.__setattr__(self, "directions", tuple(self.directions))

    @classmethod
    def uniform(cls, shape, level: str, direction: str = "E") -> "WindField":
        """The same level and direction everywhere."""
        return cls(np.zeros(shape, dtype=np.int64), (check_level(level),), (check_direction(direction),))

    @classmethod
    def random(
        cls,
        shape,
        level: str,
        seed: int = 0,
        n_zones: int = 4,
        direction: str | None = None,
    ) -> "WindField":
        """Seeded Voronoi zones around ``n_zones`` random centres.

        Every zone gets ``level``, or with ``level="mixed"`` its own level drawn from low,
        medium and high. Every zone gets ``direction``, or with ``None`` its own direction
        drawn from E, S, W, N.
        """
        check_level(level, allow_mixed=True)
        if direction is not None:
            check_direction(direction)
        if n_zones < 1:
            raise ValueError(f"n_zones must be at least 1, got {n_zones}")
        rng = np.random.default_rng(seed)
        h, w = shape
        centres = rng.uniform((0, 0), (h, w), size=(n_zones, 2))
        rr, cc = np.mgrid[0:h, 0:w]
        d2 = (rr[..., None] - centres[:, 0]) ** 2 + (cc[..., None] - centres[:, 1]) ** 2
        zones = d2.argmin(axis=-1)
        names = list(DIRECTIONS)
        dirs = [direction or names[i] for i in rng.integers(0, 4, size=n_zones)]
        if level == "mixed":
            levels = [LEVELS[i] for i in rng.integers(1, 4, size=n_zones)]
        else:
            levels = [level] * n_zones
        return cls(zones, tuple(levels), tuple(dirs))

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape the field covers."""
        return self.zones.shape

    def drift_probabilities(self) -> np.ndarray:
        """``(H, W, 3)`` array: probability of drifting 0, 1, 2 cells from each cell."""
        table = np.array([DRIFT[lv] for lv in self.levels])
        return table[self.zones]

    def drift_vectors(self) -> np.ndarray:
        """``(H, W, 2)`` array: the (d_row, d_col) unit drift of each cell's zone."""
        table = np.array([DIRECTIONS[d] for d in self.directions])
        return table[self.zones]

    def level_grid(self) -> np.ndarray:
        """``(H, W)`` array of level indices into :data:`LEVELS` (0 = none)."""
        idx = np.array([LEVELS.index(lv) for lv in self.levels])
        return idx[self.zones]

    def strongest(self) -> str:
        """The strongest level of any zone."""
        return max(self.levels, key=LEVELS.index)

    def __repr__(self) -> str:
        parts = ", ".join(f"{lv}->{d}" for lv, d in zip(self.levels, self.directions))
        return f"WindField(shape={self.shape}, zones=[{parts}])"
