"""The port as a grid: :class:`PortMap`, a land grid with starts and a berth, validated when made.

A port map is a boolean land grid (``True`` = land or any other obstacle), one or more
start cells and a goal cell, the berth. Cells are ``(row, col)`` tuples with row 0 at the
top. Every constructor validates the map: starts and goal on the grid and in water, and a
4-connected water route from every start to the berth.

Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

import hashlib
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import ndimage

from . import imaging

__all__ = ["Cell", "NEIGHBOURS", "NoWaterRouteError", "PortMap", "PortMapError"]


#: a grid cell, ``(row, col)``; row 0 is the top of the chart
Cell = tuple[int, int]

#: 4-connected moves (up, down, left, right) as (d_row, d_col).
NEIGHBOURS = ((-1, 0), (1, 0), (0, -1), (0, 1))


class PortMapError(ValueError):
    """A port map that cannot be used: bad shape, a start or goal off the grid or on land."""


class NoWaterRouteError(PortMapError):
    """No 4-connected water route joins a start to the berth."""


@dataclass(frozen=True, eq=False)
class PortMap:
    """A port as a grid of land and water, with start cells and a berth.

    Attributes:
        land: boolean array ``(H, W)``, ``True`` where the cell is land or an obstacle.
        starts: list of ``(row, col)`` start cells, all in water.
        goal: the ``(row, col)`` berth cell, in water.
        cell_size: metres per cell, or ``None`` when the map has no scale.
        name: a label for plots and checkpoints.
    """

    land: np.ndarray
    starts: list[Cell]
    goal: Cell
    cell_size: float | None = None
    name: str = "port"
    _labels: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        land = np.array(self.land, dtype=bool, copy=True)
        if land.ndim != 2 or land.size == 0:
            raise PortMapError(f"land must be a non-empty 2-D array, got shape {land.shape}")
        land.setflags(write=False)
        object.__setattr__(self, "land", land)
        starts = self.starts
        if len(starts) == 2 and all(np.isscalar(v) for v in starts):
            starts = [starts]  # a single (row, col) given as the list of starts
        starts = [self.as_cell(s, "start") for s in starts]
        if not starts:
            raise PortMapError("a port map needs at least one start cell")
        object.__setattr__(self, "starts", starts)
        object.__setattr__(self, "goal", self.as_cell(self.goal, "goal"))
        if self.cell_size is not None and not self.cell_size > 0:
            raise PortMapError(f"cell_size must be positive metres per cell, got {self.cell_size}")
        labels, _ = ndimage.label(~land)  # 4-connected water components
        object.__setattr__(self, "_labels", labels)
        self._validate()

    # -- validation -----------------------------------------------------------------
    def as_cell(self, cell, what: str) -> Cell:
        """``cell`` as a ``(row, col)`` water cell of this map, else a PortMapError naming ``what``."""
        try:
            r, c = (int(v) for v in cell)
            whole = all(float(v) == int(v) for v in cell)
        except (TypeError, ValueError):
            raise PortMapError(f"{what} must be a (row, col) pair, got {cell!r}") from None
        if not whole:
            raise PortMapError(f"{what} must be a (row, col) pair of whole cell indices, got {tuple(cell)!r}")
        h, w = self.land.shape
        if not (0 <= r < h and 0 <= c < w):
            raise PortMapError(
                f"{what} {(r, c)} is off the grid, which has rows 0..{h - 1} and cols 0..{w - 1}"
            )
        if self.land[r, c]:
            raise PortMapError(f"{what} {(r, c)} is on land; choose a water cell")
        return (r, c)

    def _validate(self) -> None:
        goal_label = self._labels[self.goal]
        for s in self.starts:
            if s == self.goal:
                raise PortMapError(f"start {s} is the berth itself; choose a start elsewhere")
        cut_off = [s for s in self.starts if self._labels[s] != goal_label]
        if cut_off:
            raise NoWaterRouteError(
                f"no 4-connected water route from start(s) {cut_off} to the berth {self.goal}; "
                "open a channel in the land grid or move the start or berth"
            )

    # -- constructors ---------------------------------------------------------------
    @classmethod
    def from_array(cls, land, starts, goal, *, cell_size=None, name="port") -> "PortMap":
        """A port map from a boolean array (``True`` = land), start cells and a goal."""
        return cls(np.asarray(land, dtype=bool), list(starts), tuple(goal), cell_size, name)

    @classmethod
    def from_ascii(cls, text: str, *, cell_size=None, name="port") -> "PortMap":
        """Parse a map drawn in text: ``#`` land, ``.`` water, ``S`` a start, ``G`` the goal.

        Leading and trailing blank lines are ignored; all rows must have the same length.
        A leading byte-order mark (as some editors write) is ignored.
        """
        rows = [line.strip() for line in text.lstrip("\ufeff").strip("\n").splitlines()]
        rows = [r for r in rows if r]
        if not rows:
            raise PortMapError("the ASCII map is empty")
        widths = {len(r) for r in rows}
        if len(widths) != 1:
            bad = next(i for i, r in enumerate(rows) if len(r) != len(rows[0]))
            raise PortMapError(f"ASCII map rows differ in length: {sorted(widths)} characters (row {bad} has "
                               f"{len(rows[bad])}, row 0 has {len(rows[0])}); every row must be as wide as the map")
        grid = np.array([list(r) for r in rows])
        unknown = sorted(str(ch) for ch in set(grid.ravel().tolist()) - set("#.SG"))
        if unknown:
            raise PortMapError(
                f"ASCII map has unknown characters {unknown}; use '#' land, '.' water, "
                "'S' start, 'G' goal"
            )
        goals = list(zip(*np.nonzero(grid == "G")))
        if len(goals) != 1:
            raise PortMapError(f"the ASCII map needs exactly one 'G', found {len(goals)}")
        starts = [(int(r), int(c)) for r, c in zip(*np.nonzero(grid == "S"))]
        return cls(grid == "#", starts, tuple(int(v) for v in goals[0]), cell_size, name)

    @classmethod
    def from_ascii_file(cls, path, *, cell_size=None, name=None) -> "PortMap":
        """Read a map file in the text format of :meth:`from_ascii` (UTF-8, a BOM allowed).

        Every error names the file: one that cannot be read, is not UTF-8 text, or does
        not hold a valid map.
        """
        path = Path(path)
        try:
            data = path.read_bytes()
        except OSError as err:
            raise PortMapError(f"cannot read the map file {path}: {err.strerror or err}") from None
        if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
            raise PortMapError(f"{path} is UTF-16 text; save the map as UTF-8 text")
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError as err:
            raise PortMapError(
                f"{path} is not UTF-8 text (byte 0x{data[err.start]:02x} at offset {err.start}); an ASCII map "
                "holds only '#', '.', 'S' and 'G' — save it as UTF-8 text, or give an image file a "
                "picture's suffix (.png, .jpg, ...)") from None
        try:
            return cls.from_ascii(text, cell_size=cell_size, name=path.stem if name is None else name)
        except NoWaterRouteError as err:
            raise NoWaterRouteError(f"{path}: {err}") from None
        except PortMapError as err:
            raise PortMapError(f"{path}: {err}") from None

    @classmethod
    def from_image(
        cls,
        path,
        starts,
        goal,
        *,
        block: int = 10,
        threshold: float | None = None,
        land: str = "bright",
        land_fraction: float = 0.5,
        cell_size=None,
        name=None,
    ) -> "PortMap":
        """The paper's pipeline: read -> grayscale -> binarize -> grid of cells.

        Args:
            path: an image file Pillow can read.
            starts, goal: cells on the resulting grid (``(row, col)``).
            block: pixels per cell side; the grid is ``(H // block, W // block)``.
            threshold: gray level splitting land from water; ``None`` uses Otsu's method.
            land: ``"bright"`` if land is lighter than water in the image, else ``"dark"``.
            land_fraction: the mixed-cell rule, see :func:`portdock.world.imaging.block_grid`.
            cell_size: metres per cell, if the image has a known scale.
        """
        gray = imaging.read_grayscale(path)
        mask = imaging.binarize(gray, threshold, land)
        grid = imaging.block_grid(mask, block, land_fraction)
        if grid.all():
            raise PortMapError(f"{path} binarizes to all land; try another threshold or land=")
        if not grid.any():
            raise PortMapError(f"{path} binarizes to all water; try another threshold or land=")
        return cls(grid, list(starts), tuple(goal), cell_size, name or Path(path).stem)

    # -- views ----------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of the grid."""
        return self.land.shape

    @property
    def water(self) -> np.ndarray:
        """Boolean array, ``True`` on navigable water."""
        return ~self.land

    def replace(self, *, starts=None, goal=None, name=None) -> "PortMap":
        """A copy with other starts and/or goal, validated like a new map."""
        return PortMap(
            self.land,
            list(self.starts if starts is None else starts),
            tuple(self.goal if goal is None else goal),
            self.cell_size,
            self.name if name is None else name,
        )

    def reachable(self) -> np.ndarray:
        """Boolean array of the water cells connected to the berth."""
        return self._labels == self._labels[self.goal]

    def water_distance(self, target: Cell | None = None) -> np.ndarray:
        """Steps of the shortest 4-connected water path to ``target`` (default: the berth).

        Land and water cut off from the target get ``inf``.
        """
        target = self.goal if target is None else self.as_cell(target, "target")
        h, w = self.shape
        dist = np.full((h, w), np.inf)
        dist[target] = 0
        queue = deque([target])
        while queue:
            r, c = queue.popleft()
            for dr, dc in NEIGHBOURS:
                nr, nc = r + dr, c + dc
                if 0 <= nr < h and 0 <= nc < w and not self.land[nr, nc] and dist[nr, nc] == np.inf:
                    dist[nr, nc] = dist[r, c] + 1
                    queue.append((nr, nc))
        return dist

    def to_ascii(self) -> str:
        """The map in the text format read by :meth:`from_ascii`."""
        grid = np.where(self.land, "#", ".")
        for s in self.starts:
            grid[s] = "S"
        grid[self.goal] = "G"
        return "\n".join("".join(row) for row in grid)

    def fingerprint(self) -> str:
        """A short hash of the land grid, starts and goal (checkpoints record it)."""
        h = hashlib.sha256()
        h.update(np.asarray(self.shape, dtype=np.int64).tobytes())
        h.update(np.packbits(self.land).tobytes())
        h.update(np.asarray(self.starts + [self.goal], dtype=np.int64).tobytes())
        return h.hexdigest()[:16]

    def __repr__(self) -> str:
        h, w = self.shape
        return (
            f"PortMap(name={self.name!r}, shape=({h}, {w}), land={self.land.mean():.0%}, "
            f"starts={self.starts}, goal={self.goal})"
        )
