"""From a port image to a boolean grid: read, grayscale, binarize, aggregate into cells.

This is the pre-processing of the paper's Section IV (Fig. 4 a-c): a satellite picture of
the port is binarized into land and water and then divided into grid cells. Each step is a
small function so a chapter can show its intermediate result.

Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["read_grayscale", "image_size", "to_grayscale", "otsu_threshold", "binarize", "block_grid"]


def to_grayscale(image: np.ndarray) -> np.ndarray:
    """Convert an image array to float grayscale in [0, 255].

    ``image`` may be ``(H, W)`` (already gray), ``(H, W, 3)`` RGB or ``(H, W, 4)`` RGBA
    (alpha ignored), integers in [0, 255] or floats in [0, 1] (as ``matplotlib.pyplot.imread``
    returns for PNG files). Colour is mixed with the
    ITU-R 601 luma weights ``0.299 R + 0.587 G + 0.114 B``.
    """
    arr = np.asarray(image)
    if arr.ndim not in (2, 3) or (arr.ndim == 3 and arr.shape[2] not in (3, 4)):
        raise ValueError(
            f"expected an image of shape (H, W), (H, W, 3) or (H, W, 4), got {arr.shape}"
        )
    if not (np.issubdtype(arr.dtype, np.number) and np.isfinite(arr).all()):
        raise ValueError(f"an image must hold finite numbers, got dtype {arr.dtype}"
                         + ("" if not np.issubdtype(arr.dtype, np.number) else " with NaN or infinite values"))
    is_float = np.issubdtype(arr.dtype, np.floating)
    arr = arr.astype(np.float64)
    if is_float:  # floats are on matplotlib's [0, 1] scale
        if arr.min(initial=0) < 0 or arr.max(initial=0) > 1.0:
            raise ValueError("a float image must hold values in [0, 1]; pass integers for 0..255")
        arr = arr * 255.0
    if arr.ndim == 3:
        arr = arr[..., :3] @ np.array([0.299, 0.587, 0.114])
    return arr


def read_grayscale(path: str | Path) -> np.ndarray:
    """Read an image file (PNG, JPEG, ... anything Pillow opens) as float grayscale in [0, 255].

    16-bit gray images are put on the same scale (``v * 255 / 65535``), so that a given
    threshold means the same for every file; 32-bit and float gray images are stretched
    from their own minimum and maximum.
    """
    from PIL import Image, UnidentifiedImageError

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no image file at {path}")
    try:
        with _open(path) as img:
            if img.mode.startswith("I;16"):  # 16-bit gray: RGB conversion would clip it at 255
                return np.asarray(img, dtype=np.float64) * (255.0 / 65535.0)
            if img.mode in ("I", "F"):  # 32-bit integer or float gray: its own range to [0, 255]
                gray = np.asarray(img, dtype=np.float64)
                if not np.isfinite(gray).all():
                    raise ValueError(f"{path} holds NaN or infinite gray levels")
                span = gray.max() - gray.min()
                return (gray - gray.min()) * (255.0 / span if span > 0 else 0.0)
            rgb = np.asarray(img.convert("RGB"))
    except (OSError, SyntaxError, Image.DecompressionBombError) as err:
        # Pillow decodes lazily: a truncated or damaged file fails here, not in open()
        raise ValueError(f"{path} is a damaged or truncated image ({_message(err)}); export it again") from None
    return to_grayscale(rgb)


def _message(err: BaseException) -> str:
    lines = str(err).strip().splitlines()
    return lines[0][:200] if lines else type(err).__name__


def _open(path: Path):
    """``PIL.Image.open`` with errors that name the file and say what is wrong."""
    from PIL import Image, UnidentifiedImageError

    try:
        return Image.open(path)
    except UnidentifiedImageError:
        raise ValueError(f"{path} is not an image Pillow can read (PNG, JPEG, BMP, TIFF, ...)") from None
    except Image.DecompressionBombError as err:
        raise ValueError(f"{path} is too large to decode safely ({_message(err)}); shrink the image") from None
    except (OSError, SyntaxError) as err:
        raise ValueError(f"{path} cannot be read as an image ({_message(err)})") from None


def image_size(path: str | Path) -> tuple[int, int]:
    """``(height, width)`` in pixels of an image file, read from its header alone.

    Cheap for any size of image (no pixel is decoded), so a caller can check what a grid
    of the image would cost before reading it.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no image file at {path}")
    with _open(path) as img:
        width, height = img.size
    return int(height), int(width)


def otsu_threshold(gray: np.ndarray, bins: int = 256) -> float:
    """Otsu's threshold: the gray level that maximises the between-class variance.

    Returns a threshold ``t`` such that ``gray > t`` is one class and ``gray <= t`` the
    other. Raises ``ValueError`` on a constant image, which has no two classes to split.
    """
    values = np.asarray(gray, dtype=np.float64).ravel()
    lo, hi = values.min(), values.max()
    if hi - lo < 1e-9:
        raise ValueError(
            f"the image is a single gray level ({lo:.1f}); it cannot be split into land and water"
        )
    hist, edges = np.histogram(values, bins=bins, range=(lo, hi))
    centers = (edges[:-1] + edges[1:]) / 2
    w0 = np.cumsum(hist)  # pixels at or below each bin
    w1 = w0[-1] - w0
    m0 = np.cumsum(hist * centers)
    mu0 = m0 / np.maximum(w0, 1)
    mu1 = (m0[-1] - m0) / np.maximum(w1, 1)
    between = w0 * w1 * (mu0 - mu1) ** 2
    k = int(np.argmax(between[:-1]))  # the last split leaves class 1 empty
    return float(edges[k + 1])


def binarize(gray: np.ndarray, threshold: float | None = None, land: str = "bright") -> np.ndarray:
    """Split a grayscale image into land (``True``) and water (``False``) pixels.

    ``threshold=None`` uses :func:`otsu_threshold`. ``land="bright"`` (the default: quays,
    piers and hulls are lighter than water in most satellite pictures) marks pixels above
    the threshold as land; ``land="dark"`` marks those at or below it.
    """
    if land not in ("bright", "dark"):
        raise ValueError(f"land must be 'bright' or 'dark', got {land!r}")
    gray = np.asarray(gray, dtype=np.float64)
    t = otsu_threshold(gray) if threshold is None else float(threshold)
    bright = gray > t
    return bright if land == "bright" else ~bright


def block_grid(mask: np.ndarray, block: int, land_fraction: float = 0.5) -> np.ndarray:
    """Aggregate a pixel mask into grid cells of ``block x block`` pixels.

    **Mixed-cell rule**: a cell is land when at least ``land_fraction`` of its pixels are
    land. The default 0.5 is a majority vote; a lower value is more cautious (a cell with a
    sliver of quay becomes land), a higher one more permissive. Pixels beyond the last
    whole block on the right or bottom edge are dropped.
    """
    if block < 1:
        raise ValueError(f"block must be a positive number of pixels, got {block}")
    if not 0.0 < land_fraction <= 1.0:
        raise ValueError(f"land_fraction must be in (0, 1], got {land_fraction}")
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 2:
        raise ValueError(f"block_grid needs a 2-D pixel mask, got shape {mask.shape}")
    rows, cols = mask.shape[0] // block, mask.shape[1] // block
    if rows == 0 or cols == 0:
        raise ValueError(
            f"an image of {mask.shape[1]}x{mask.shape[0]} pixels is smaller than one "
            f"{block}x{block} block; use a smaller block"
        )
    cells = mask[: rows * block, : cols * block].reshape(rows, block, cols, block)
    return cells.mean(axis=(1, 3)) >= land_fraction
