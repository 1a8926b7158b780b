"""Checks of the command line's paths and sizes, made before anything expensive starts.

Part of :mod:`portdock.cli`.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

from .args import CLIError, IMAGE_SIGNATURES, IMAGE_SUFFIXES, NAMED_MAPS, count_text


def _first_existing(path: Path) -> Path:
    """The nearest ancestor of ``path`` (or ``path`` itself) that exists."""
    path = Path(os.path.abspath(path))
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _probe_writable(folder: Path, flag: str, shown: Path) -> None:
    """Create and delete a file in ``folder``: the one test of writability that root and
    read-only file systems cannot fool."""
    try:
        fd, name = tempfile.mkstemp(prefix=".portdock-probe.", dir=folder)
        os.close(fd)
        os.unlink(name)
    except OSError as err:
        raise CLIError(f"{flag} {shown}: cannot write in {folder} ({err.strerror or err}); "
                       "choose a folder you can write to") from None


def _check_output_file(flag: str, path: Path | None, example: str | None = None) -> None:
    """An output file: not a folder, not under a file, in a folder that can be written.

    ``example`` is the file name suggested inside a folder given instead of a file.
    """
    if path is None:
        return
    if str(path) in ("", "."):
        raise CLIError(f"{flag}: give a file name")
    if path.is_dir():
        example = path / (example or ("route.png" if flag == "--out" else "route.json"))
        raise CLIError(f"{flag} {path} is a folder; give a file name inside it, such as {example}")
    if path.exists() and not path.is_file():
        raise CLIError(f"{flag} {path} exists and is not a regular file; give another file name")
    base = _first_existing(path.parent)
    if not base.is_dir():
        raise CLIError(f"{flag} {path}: {base} is a file, not a folder; choose a file name in a folder")
    _probe_writable(base, flag, path)


def _check_checkpoint_dir(path: Path | None) -> None:
    if path is None:
        return
    if path.exists() and not path.is_dir():
        raise CLIError(f"--checkpoint-dir {path} is a file; give a folder (it is created if missing)")
    base = _first_existing(path)
    if not base.is_dir():
        raise CLIError(f"--checkpoint-dir {path}: {base} is a file, not a folder; choose another folder")
    _probe_writable(base, "--checkpoint-dir", path)
    if (path / "agent.pt").is_dir():
        raise CLIError(f"--checkpoint-dir {path}: {path / 'agent.pt'} is a folder; remove it or choose another folder")


def _check_figure_suffix(path) -> None:
    """Refuse an ``--out`` file whose suffix matplotlib cannot write (before any training)."""
    if path is None:
        return
    from matplotlib.figure import Figure

    formats = Figure().canvas.get_supported_filetypes()
    if path.suffix[1:].lower() not in formats:
        raise CLIError(f"--out {path}: give a figure file ending in one of "
                       f"{', '.join('.' + f for f in sorted(formats))} (for example route.png)")


def _same(a: Path, b: Path) -> bool:
    return os.path.abspath(a) == os.path.abspath(b)


def validate(args) -> None:
    """Check every flag and path that can be checked without reading a file.

    Values (finite, of the right sign), output files (not folders, not under files,
    writable, distinct from each other and from the inputs) and the checkpoint folder.
    Raises :class:`CLIError` with a one-line message naming the flag.
    """
    if args.collision is not None and not args.collision < 0:
        raise CLIError(f"--collision must be negative (a penalty), got {args.collision:g}")
    if getattr(args, "min_clearance", 0.0) < 0:
        raise CLIError(f"--min-clearance must be >= 0 cells, got {args.min_clearance:g}")
    outputs = [(flag, getattr(args, name, None)) for flag, name in (("--out", "out"), ("--json", "json"))]
    for flag, path in outputs:
        _check_output_file(flag, path)
    _check_figure_suffix(getattr(args, "out", None))
    if args.resume and args.checkpoint_dir is None:
        raise CLIError("--resume needs --checkpoint-dir, the folder of the run to continue")
    _check_checkpoint_dir(args.checkpoint_dir)
    written = [(flag, p) for flag, p in outputs if p is not None]
    if args.checkpoint_dir is not None:
        written += [("--checkpoint-dir", args.checkpoint_dir / name) for name in ("agent.pt", "run.json")]
    inputs = [("--map", Path(args.map))] if args.map not in NAMED_MAPS else []
    if getattr(args, "config", None) is not None:
        inputs.append(("--config", args.config))
    for i, (flag, path) in enumerate(written):
        for other_flag, other in written[i + 1:] + inputs:
            if _same(path, other):
                raise CLIError(f"{flag} {path} is also {other_flag}'s file; give each its own file")
    if args.map not in NAMED_MAPS:
        path = Path(args.map)
        if path.is_dir():
            raise CLIError(f"--map {path} is a folder; give an image or ASCII map file")
        if not path.is_file():
            raise CLIError(f"--map: no map file at {path}; give {', '.join(repr(m) for m in NAMED_MAPS)} or a file")
    if getattr(args, "config", None) is not None and not args.config.is_file():
        raise CLIError(f"--config: no config file at {args.config}")
    if args.checkpoint_dir is not None:
        ckpt = args.checkpoint_dir / "agent.pt"
        if args.resume and not ckpt.is_file():
            raise CLIError(f"--resume: no checkpoint at {ckpt}; drop --resume to start a new run there")
        if args.resume:
            from ..learn.checkpoint import check_file

            check_file(ckpt)  # an empty or cut-short file, before torch loads
        if not args.resume and ckpt.exists():
            raise CLIError(f"{ckpt} exists; pass --resume to continue it or choose another --checkpoint-dir")


# -- 2. inputs, sizes and costs, before the model is built --------------------------------
def available_memory() -> int | None:
    """Bytes of memory available to a new allocation, or None where it cannot be told.

    Linux's MemAvailable, or less where a control group (a container) limits this process.
    """
    available = None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    available = int(line.split()[1]) * 1024
    except (OSError, ValueError):
        pass
    if available is None:
        try:
            available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            return None
    try:  # cgroup v2: the limit and what is used of it
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if limit.isdigit():
            used = int(Path("/sys/fs/cgroup/memory.current").read_text())
            available = min(available, int(limit) - used)
    except (OSError, ValueError):
        pass
    return max(available, 0)



def gigabytes(n: float) -> str:
    if n >= 1e12:
        return f"{n / 1e12:,.0f} TB".replace(",", " ")
    return f"{n / 1e9:.1f} GB" if n >= 1e8 else f"{n / 1e6:.0f} MB"


def duration_text(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min"


def is_image(path: Path) -> bool:
    if path.suffix.lower() in IMAGE_SUFFIXES:
        return True
    try:
        with open(path, "rb") as f:
            head = f.read(16)
    except OSError:
        return False
    return head.startswith(IMAGE_SIGNATURES) or (head[:4] == b"RIFF" and head[8:12] == b"WEBP")


def too_many_cells(args, rows: int, cols: int, what: str, fix: str) -> None:
    from ..exact.cost import exact_planning_cost

    cells = rows * cols
    if cells <= args.max_cells:
        return
    cost = exact_planning_cost((rows, cols))
    raise CLIError(f"{what} gives a grid of {rows} x {cols} = {count_text(cells)} cells: exact planning would take about "
                   f"{duration_text(cost.seconds)} and {gigabytes(cost.bytes)} per solve, over the limit of "
                   f"{count_text(args.max_cells)} cells (--max-cells); {fix}")


def block_that_fits(height: int, width: int, block: int, max_cells: int) -> int:
    b = max(block, int(math.sqrt(height * width / max_cells)))
    while (height // b) * (width // b) > max_cells:
        b += 1
    return b
