"""Draw the synthetic satellite-style marina image used by portdock.

Writes ``portdock/data/marina.png``: a 700 x 500 px top-down view of a small
yacht port. Land lies along the top, a breakwater encloses a harbour basin
with four piers and moored boats, and one entrance gap on the south-east
corner leads to the open sea. The image is deterministic (fixed seed) and
uses only numpy and Pillow.

The picture is built on a 10 px grid (50 rows x 70 cols) so that it
binarizes cleanly: obstacles are bright (luma > ~150) and water is dark
(luma < ~100). Run the script directly to redraw the image and check that
the grid derived from it (luma, Otsu threshold, majority per 10 x 10 block)
matches the intended layout and that both STARTS reach GOAL only through
the ENTRANCE.
"""
from collections import deque
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFilter

SEED = 2024
CELL, ROWS, COLS = 10, 50, 70            # grid cells; image is 700 x 500 px
STARTS = [(46, 3), (28, 68)]             # (row, col): south-west sea, east sea
GOAL = (21, 29)                          # free berth on the east side of pier 2
ENTRANCE = [(r, c) for r in (39, 40) for c in range(58, 62)]
QUAY = [(6, 14, 29), (5, 30, 45), (6, 46, 61)]    # (row, col0, col1) quay edge

# Obstacle rectangles in cells, inclusive: (row0, row1, col0, col1).
BREAKWATER = [(4, 40, 6, 7), (39, 40, 6, 57), (4, 40, 62, 63)]
WALKWAYS = [(4, 38, 7, 7), (39, 39, 7, 57), (4, 38, 62, 62)]  # inner concrete
PIERS = [(5, 30, 16, 16), (5, 32, 27, 28), (5, 30, 40, 40),
         (5, 28, 51, 52), (28, 28, 49, 54)]                   # last: T-head
BOATS = [  # 1-cell-wide hulls alongside the piers (some with a 1-cell gap)
    (11, 13, 17, 17), (15, 16, 17, 17), (19, 21, 17, 17),
    (12, 14, 14, 14), (17, 19, 14, 14), (23, 25, 14, 14),
    (11, 13, 26, 26), (15, 17, 26, 26), (20, 21, 26, 26), (25, 27, 26, 26),
    (11, 12, 29, 29), (15, 17, 29, 29), (26, 28, 29, 29),
    (11, 13, 38, 38), (16, 18, 38, 38), (22, 24, 38, 38),
    (12, 14, 41, 41), (18, 19, 41, 41), (24, 26, 41, 41),
    (11, 13, 50, 50), (17, 19, 50, 50),
    (11, 12, 53, 53), (14, 16, 53, 53), (20, 22, 53, 53),
    (14, 16, 60, 60), (20, 21, 60, 60),
    (38, 38, 14, 16), (38, 38, 22, 24), (38, 38, 34, 35),     # along the mole
]


def shore_rows(rng):
    """Last land row of every column: ragged beach outside, quay inside."""
    rows, r = np.empty(COLS, int), 7
    for c in range(COLS):
        r = int(np.clip(r + rng.integers(-1, 2), 5, 9))
        rows[c] = r + max(0, c - 63) // 2          # headland in the east
    for r, c0, c1 in QUAY:                         # stepped quay in the basin
        rows[c0:c1 + 1] = r
    return rows


def layout(rng):
    """Boolean (ROWS, COLS) obstacle grid and the land-only part of it."""
    land = np.arange(ROWS)[:, None] <= shore_rows(rng)[None, :]
    grid = land.copy()
    for r0, r1, c0, c1 in BREAKWATER + PIERS + BOATS:
        grid[r0:r1 + 1, c0:c1 + 1] = True
    return grid, land


def smooth_noise(rng, shape, coarse):
    """Low-frequency noise in [-1, 1] made by upsampling a coarse random field."""
    small = Image.fromarray(rng.uniform(0, 255, coarse).astype(np.uint8))
    big = small.resize(shape[::-1], Image.BICUBIC)
    return np.asarray(big, float) / 127.5 - 1.0


def px(r0, r1, c0, c1, inset=0):
    """Pixel box (x0, y0, x1, y1) of an inclusive cell rectangle."""
    return (c0 * CELL + inset, r0 * CELL + inset,
            (c1 + 1) * CELL - 1 - inset, (r1 + 1) * CELL - 1 - inset)


def boat_polygon(r0, r1, c0, c1, dx=0, dy=0):
    """Hull outline: 1 px inset box with a short bow pointing south or east."""
    x0, y0, x1, y1 = px(r0, r1, c0, c1)
    x0, y0, x1, y1 = x0 + dx, y0 + dy, x1 + dx, y1 + dy
    if r1 - r0 >= c1 - c0:                         # vertical, bow down
        return [(x0 + 1, y0 + 2), (x0 + 3, y0), (x1 - 3, y0), (x1 - 1, y0 + 2),
                (x1 - 1, y1), ((x0 + x1) / 2, y1 + 5), (x0 + 1, y1)]
    return [(x0 + 2, y0 + 1), (x1, y0 + 1), (x1 + 5, (y0 + y1) / 2),
            (x1, y1 - 1), (x0 + 2, y1 - 1), (x0, y1 - 3), (x0, y0 + 3)]


def draw(seed=SEED):
    """Render the marina; returns the PIL image and the intended obstacle grid."""
    rng = np.random.default_rng(seed)
    grid, land = layout(rng)
    big = lambda m: np.kron(m, np.ones((CELL, CELL))).astype(bool)
    h, w = ROWS * CELL, COLS * CELL
    # Water: deep blue offshore, turquoise near land, calmer teal in the basin.
    shallow = Image.fromarray((big(grid) * 255).astype(np.uint8))
    shallow = np.asarray(shallow.filter(ImageFilter.GaussianBlur(18)), float)[..., None] / 255
    deep, shoal, basin = np.array([14, 52, 92.]), np.array([34, 100, 116.]), np.array([28, 82, 88.])
    inside = np.zeros((h, w, 1))
    inside[8 * CELL:39 * CELL, 8 * CELL:62 * CELL] = 1
    water = deep + (shoal - deep) * np.clip(1.6 * shallow, 0, 1)
    water = water * (1 - inside * 0.6) + basin * inside * 0.6
    yy, xx = np.mgrid[0:h, 0:w]
    waves = np.sin(0.21 * xx + 0.34 * yy + 5 * smooth_noise(rng, (h, w), (6, 8)))
    img = water + (3 * waves * (1 - inside[..., 0]))[..., None]
    img += 6 * smooth_noise(rng, (h, w), (10, 14))[..., None]
    # Land: mottled sand and scrub, sandy beach along the outer shore.
    scrub, sand = np.array([158, 184, 118.]), np.array([224, 208, 168.])
    mix = np.clip(0.5 + 0.8 * smooth_noise(rng, (h, w), (8, 12)), 0, 1)[..., None]
    terrain = scrub * (1 - mix) + sand * mix
    beach = big(land & ~np.roll(land, -2, axis=0))[..., None]
    terrain = np.where(beach, sand + 8, terrain)
    img = np.where(big(land)[..., None], terrain, img)
    im = Image.fromarray(np.clip(img, 0, 255).astype(np.uint8))
    d = ImageDraw.Draw(im)
    for r, c0, c1 in QUAY:                                          # quay edge
        d.rectangle(px(r, r, c0, c1), fill=(196, 194, 188))
    d.rectangle((0, 40, w - 1, 47), fill=(176, 176, 172))           # coast road
    d.rectangle(px(0, 3, 30, 39, 2), fill=(186, 186, 182))          # car park
    for x in range(306, 396, 8):
        d.line((x, 4, x, 14), fill=(236, 236, 232))
        d.line((x, 24, x, 34), fill=(236, 236, 232))
    for _ in range(60):                                             # trees
        cx, cy, rad = rng.integers(0, w), rng.integers(2, 38), rng.integers(3, 6)
        d.ellipse((cx - rad, cy - rad, cx + rad, cy + rad), fill=(138, 172, 100))
    x = 2
    while x < w - 20:                                               # buildings
        bw, bh = int(rng.integers(18, 46)), int(rng.integers(14, 30))
        if not (x + bw > 290 and x < 400):   # keep the car park clear
            tone = rng.choice([(236, 232, 224), (214, 210, 204), (228, 214, 190)])
            d.rectangle((x, 3, x + bw, 3 + bh), fill=tuple(int(t) for t in tone))
            d.line((x, 3 + bh // 2, x + bw, 3 + bh // 2), fill=(190, 186, 180))
        x += bw + int(rng.integers(6, 16))
    # Shadows (south-east) on the water only, then the structures on top.
    shadow = Image.new("L", (w, h), 0)
    sd = ImageDraw.Draw(shadow)
    for r0, r1, c0, c1 in BREAKWATER + PIERS:
        x0, y0, x1, y1 = px(r0, r1, c0, c1)
        sd.rectangle((x0 + 3, y0 + 3, x1 + 3, y1 + 3), fill=255)
    for b in BOATS:
        sd.polygon(boat_polygon(*b, dx=3, dy=2), fill=255)
    arr = np.asarray(im, float)
    dark = (np.asarray(shadow) > 0) & ~big(grid)
    arr[dark] *= 0.62
    im = Image.fromarray(arr.astype(np.uint8))
    d = ImageDraw.Draw(im)
    for rect in BREAKWATER:                                         # rip-rap
        x0, y0, x1, y1 = px(*rect)
        d.rectangle((x0, y0, x1, y1), fill=(178, 174, 166))
        for _ in range((x1 - x0 + 1) * (y1 - y0 + 1) // 12):
            rad = int(rng.integers(2, 4))                           # stay inside
            cx, cy = rng.integers(x0 + rad, x1 - rad + 1), rng.integers(y0 + rad, y1 - rad + 1)
            g = int(rng.integers(160, 222))
            d.ellipse((cx - rad, cy - rad, cx + rad, cy + rad), fill=(g, g - 3, g - 8))
    for rect in WALKWAYS:
        d.rectangle(px(*rect, 1), fill=(206, 204, 198))
    d.ellipse((572, 397, 578, 403), fill=(220, 60, 50))             # port light
    d.ellipse((622, 397, 628, 403), fill=(90, 200, 110))            # starboard
    for r0, r1, c0, c1 in PIERS:
        x0, y0, x1, y1 = px(r0, r1, c0, c1)
        d.rectangle((x0, y0, x1, y1), fill=(208, 192, 160))
        for y in range(y0 + 2, y1, 4):
            d.line((x0, y, x1, y), fill=(190, 174, 142))
    for b in BOATS:
        d.polygon(boat_polygon(*b), fill=(244, 244, 240), outline=(214, 214, 210))
        x0, y0, x1, y1 = px(*b, 3)
        if rng.random() < 0.5:                                      # motor yacht
            vert = b[1] - b[0] >= b[3] - b[2]
            cabin = ((x0, y0 + 2, x1, (y0 + y1) // 2) if vert
                     else (x0 + 2, y0, (x0 + x1) // 2, y1))
            d.rectangle(cabin, fill=(214, 216, 220))
        else:                                                       # sailboat
            d.rectangle((x0, y0, x1, y1), fill=(206, 184, 140))
            d.ellipse(((x0 + x1) // 2 - 1, (y0 + y1) // 2 - 1,
                       (x0 + x1) // 2 + 1, (y0 + y1) // 2 + 1), fill=(90, 90, 90))
    arr = np.asarray(im, float) + rng.normal(0, 3, (h, w, 1)) + rng.normal(0, 2, (h, w, 3))
    return Image.fromarray(np.clip(arr, 0, 255).astype(np.uint8)), grid


def image_grid(im):
    """Grid from an image: luma, Otsu threshold, majority per 10 x 10 block."""
    a = np.asarray(im.convert("RGB"), float)
    gray = np.round(a @ [0.299, 0.587, 0.114]).astype(int)
    hist = np.bincount(gray.ravel(), minlength=256).astype(float)
    w0, m0 = np.cumsum(hist), np.cumsum(hist * np.arange(256))
    w1, total = w0[-1] - w0, m0[-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        between = (m0 / w0 - (total - m0) / w1) ** 2 * w0 * w1
    t = int(np.nanargmax(between))
    bright = (gray > t).reshape(ROWS, CELL, COLS, CELL).mean(axis=(1, 3))
    return bright >= 0.5, t


def reachable(grid, start):
    """Cells reachable from start through 4-connected water."""
    seen, todo = {start}, deque([start])
    while todo:
        r, c = todo.popleft()
        for nr, nc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            if 0 <= nr < ROWS and 0 <= nc < COLS and not grid[nr, nc] and (nr, nc) not in seen:
                seen.add((nr, nc))
                todo.append((nr, nc))
    return seen


if __name__ == "__main__":
    out = Path(__file__).resolve().parents[1] / "portdock" / "data" / "marina.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    im, intended = draw()
    im.save(out)
    grid, t = image_grid(Image.open(out))
    chars = np.where(grid, "#", ".")
    for r, c in STARTS:
        chars[r, c] = "S"
    chars[GOAL] = "G"
    print("\n".join("".join(row) for row in chars))
    print(f"wrote {out} {im.size}, Otsu threshold {t}")
    assert (grid == intended).all(), np.argwhere(grid != intended)
    assert not any(grid[p] for p in STARTS + [GOAL] + ENTRANCE)
    assert all(GOAL in reachable(grid, s) for s in STARTS), "goal unreachable"
    closed = grid.copy()
    for p in ENTRANCE:
        closed[p] = True
    assert not any(GOAL in reachable(closed, s) for s in STARTS), "second way in"
    print("checks passed: starts and goal are water, both starts reach the goal "
          "only through the entrance")
