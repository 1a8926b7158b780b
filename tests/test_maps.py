"""PortMap: parsing, validation with clear errors, the image pipeline, bundled and generated ports."""

from pathlib import Path

import numpy as np
import pytest

from conftest import bfs_distances
from portdock import NoWaterRouteError, PortMap, PortMapError, world
from conftest import CORRIDOR_MAP as CORRIDOR

ASCII = """
S..#....
.#.#.##.
.#...#G.
.###....
.......S
"""


# -- ASCII ---------------------------------------------------------------------------
def test_from_ascii_round_trips_through_to_ascii():
    pm = PortMap.from_ascii(ASCII)
    assert pm.to_ascii() == ASCII.strip("\n")
    assert PortMap.from_ascii(pm.to_ascii()).fingerprint() == pm.fingerprint()


def test_from_ascii_parses_cells_starts_and_goal():
    pm = PortMap.from_ascii(ASCII, cell_size=5.0, name="demo")
    assert pm.shape == (5, 8)
    assert pm.starts == [(0, 0), (4, 7)]  # row-major order
    assert pm.goal == (2, 6)
    assert pm.cell_size == 5.0 and pm.name == "demo"
    expected_land = [(0, 3), (1, 1), (1, 3), (1, 5), (1, 6), (2, 1), (2, 5), (3, 1), (3, 2), (3, 3)]
    assert sorted(map(tuple, np.argwhere(pm.land).tolist())) == expected_land
    np.testing.assert_array_equal(pm.water, ~pm.land)


def test_from_ascii_ignores_indentation_and_blank_lines():
    pm = PortMap.from_ascii("\n\n    S.#\n    ..G\n\n")
    assert pm.to_ascii() == "S.#\n..G"


def test_land_grid_is_read_only():
    pm = PortMap.from_ascii(ASCII)
    with pytest.raises(ValueError):
        pm.land[0, 0] = True


@pytest.mark.parametrize(
    "text, message",
    [
        ("S..\n...\n...", r"exactly one 'G', found 0"),
        ("S.G\n...\n..G", r"exactly one 'G', found 2"),
        ("S..\n....\n..G", r"rows differ in length: \[3, 4\]"),
        ("\n\n", "the ASCII map is empty"),
        ("...\n...\n..G", "at least one start"),
    ],
)
def test_from_ascii_errors_name_the_problem(text, message):
    with pytest.raises(PortMapError, match=message):
        PortMap.from_ascii(text)


def test_unknown_character_raises_and_names_it():
    with pytest.raises(PortMapError, match=r"unknown characters .*'x'.*use '#' land, '\.' water"):
        PortMap.from_ascii("S.x\n...\n..G")


def test_unknown_character_message_lists_plain_characters():
    with pytest.raises(PortMapError, match=r"unknown characters \['x', '~'\];"):
        PortMap.from_ascii("S.x\n..~\n..G")


def test_no_water_route_names_the_cut_off_starts():
    text = """
    S.#..
    ###.S
    .G...
    S....
    """
    with pytest.raises(NoWaterRouteError, match=r"start\(s\) \[\(0, 0\)\] to the berth \(2, 1\)"):
        PortMap.from_ascii(text)
    assert issubclass(NoWaterRouteError, PortMapError) and issubclass(PortMapError, ValueError)


# -- arrays --------------------------------------------------------------------------
LAND = np.array(
    [
        [0, 0, 1, 0],
        [0, 1, 1, 0],
        [0, 0, 0, 1],
    ],
    dtype=bool,
)


@pytest.mark.parametrize(
    "starts, goal, message",
    [
        ([(0, 2)], (2, 2), r"start \(0, 2\) is on land"),
        ([(0, 0)], (1, 1), r"goal \(1, 1\) is on land"),
        ([(3, 0)], (2, 2), r"start \(3, 0\) is off the grid, which has rows 0\.\.2 and cols 0\.\.3"),
        ([(0, -1)], (2, 2), r"start \(0, -1\) is off the grid"),
        ([(0, 0)], (2, 9), r"goal \(2, 9\) is off the grid"),
        ([(2, 2)], (2, 2), r"start \(2, 2\) is the berth itself"),
        ([(0, 0)], "xy", r"goal must be a \(row, col\) pair"),
        ([], (2, 2), "at least one start"),
    ],
)
def test_from_array_errors_name_the_problem(starts, goal, message):
    with pytest.raises(PortMapError, match=message):
        PortMap.from_array(LAND, starts, goal)


def test_from_array_rejects_bad_land_and_scale():
    with pytest.raises(PortMapError, match="non-empty 2-D array"):
        PortMap.from_array(np.zeros(5), [(0,)], (0,))
    with pytest.raises(PortMapError, match="cell_size must be positive"):
        PortMap.from_array(LAND, [(0, 0)], (2, 2), cell_size=0.0)


def test_pocket_start_raises_no_water_route():
    # (0, 3) and (1, 3) are water walled off from the berth at (2, 2)
    with pytest.raises(NoWaterRouteError, match=r"\[\(0, 3\)\]"):
        PortMap.from_array(LAND, [(0, 0), (0, 3)], (2, 2))


def test_reachable_and_replace():
    pm = PortMap.from_array(LAND, [(0, 0)], (2, 2))
    expected = np.array([[1, 1, 0, 0], [1, 0, 0, 0], [1, 1, 1, 0]], dtype=bool)
    np.testing.assert_array_equal(pm.reachable(), expected)
    moved = pm.replace(goal=(2, 0), starts=[(0, 1)])
    assert moved.goal == (2, 0) and moved.starts == [(0, 1)] and pm.goal == (2, 2)
    with pytest.raises(NoWaterRouteError):
        pm.replace(starts=[(0, 3)])


# -- water distance and fingerprint --------------------------------------------------
def test_water_distance_on_a_hand_drawn_map():
    pm = PortMap.from_array(LAND, [(0, 0)], (2, 2))
    inf = np.inf
    expected = np.array(
        [
            [4, 5, inf, inf],
            [3, inf, inf, inf],
            [2, 1, 0, inf],
        ]
    )
    np.testing.assert_array_equal(pm.water_distance(), expected)
    np.testing.assert_array_equal(pm.water_distance((0, 1)), bfs_distances(LAND, (0, 1)))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_water_distance_matches_an_independent_bfs(seed):
    pm = world.generate(seed, 20, 28)
    np.testing.assert_array_equal(pm.water_distance(), bfs_distances(pm.land, pm.goal))
    s = pm.starts[0]
    np.testing.assert_array_equal(pm.water_distance(s), bfs_distances(pm.land, s))


def test_fingerprint_changes_with_one_land_cell_and_the_starts():
    pm = PortMap.from_ascii(ASCII)
    same = PortMap.from_ascii(ASCII)
    assert pm.fingerprint() == same.fingerprint()
    land = pm.land.copy()
    land[4, 3] = True  # one more land cell
    other = PortMap.from_array(land, pm.starts, pm.goal)
    assert other.fingerprint() != pm.fingerprint()
    assert pm.replace(starts=[(0, 0)]).fingerprint() != pm.fingerprint()
    assert pm.replace(goal=(2, 7)).fingerprint() != pm.fingerprint()


# -- images --------------------------------------------------------------------------
#: The 4 x 6 grid drawn in the test image (10 px per cell).
DRAWN = np.array(
    [
        [1, 1, 1, 1, 1, 1],
        [0, 0, 1, 0, 0, 0],
        [0, 0, 1, 0, 0, 0],
        [0, 0, 0, 0, 0, 0],
    ],
    dtype=bool,
)


def _draw_port(path, land_colour, water_colour):
    from PIL import Image, ImageDraw

    img = Image.new("RGB", (60, 40), water_colour)
    draw = ImageDraw.Draw(img)
    draw.rectangle([0, 0, 59, 9], fill=land_colour)  # the quay along the top row of cells
    draw.rectangle([20, 10, 29, 29], fill=land_colour)  # a pier, cell column 2, rows 1-2
    draw.rectangle([41, 21, 43, 23], fill=land_colour)  # a buoy: 9 of 100 px, stays water
    img.save(path)
    return path


def test_from_image_gives_the_drawn_grid(tmp_path):
    path = _draw_port(tmp_path / "harbour.png", (220, 215, 200), (20, 60, 120))
    pm = PortMap.from_image(path, [(3, 0)], (1, 3), block=10)
    np.testing.assert_array_equal(pm.land, DRAWN)
    assert pm.name == "harbour"


def test_from_image_with_dark_land(tmp_path):
    path = _draw_port(tmp_path / "night.png", (15, 15, 15), (200, 220, 240))
    pm = PortMap.from_image(path, [(3, 0)], (1, 3), block=10, land="dark")
    np.testing.assert_array_equal(pm.land, DRAWN)
    # read the wrong way round, the quay is water and the sea is land
    with pytest.raises(PortMapError, match=r"start \(3, 0\) is on land"):
        PortMap.from_image(path, [(3, 0)], (1, 3), block=10)


def test_from_image_of_constant_images_raises(tmp_path):
    from PIL import Image

    white, black = tmp_path / "white.png", tmp_path / "black.png"
    Image.new("RGB", (40, 40), (255, 255, 255)).save(white)
    Image.new("RGB", (40, 40), (0, 0, 0)).save(black)
    for path in (white, black):
        with pytest.raises(ValueError, match="single gray level"):
            PortMap.from_image(path, [(0, 0)], (3, 3))
    with pytest.raises(PortMapError, match="binarizes to all land"):
        PortMap.from_image(white, [(0, 0)], (3, 3), threshold=128)
    with pytest.raises(PortMapError, match="binarizes to all water"):
        PortMap.from_image(black, [(0, 0)], (3, 3), threshold=128)


# -- the bundled marina --------------------------------------------------------------
def test_bundled_png_ships_inside_the_package():
    import portdock

    path = world.bundled_image_path()
    assert path.is_file() and path.suffix == ".png"
    assert path.parent == Path(portdock.__file__).parent / "data"


def test_bundled_marina():
    pm = world.bundled()
    assert pm.shape == (50, 70)
    assert pm.starts == [(46, 3), (28, 68)]
    assert pm.goal == (21, 29)
    assert pm.cell_size == 5.0
    assert not pm.land[pm.goal] and not any(pm.land[s] for s in pm.starts)
    dist = bfs_distances(pm.land, pm.goal)
    assert all(np.isfinite(dist[s]) for s in pm.starts)
    assert 0.1 < pm.land.mean() < 0.6  # a port, neither open sea nor solid land


# -- the generator -------------------------------------------------------------------
def test_generate_300_seeds_all_valid():
    fingerprints = set()
    for seed in range(300):
        pm = world.generate(seed)
        assert pm.shape == (40, 56)
        assert len(pm.starts) >= 2
        assert not pm.land[pm.goal]
        dist = bfs_distances(pm.land, pm.goal)
        for s in pm.starts:
            assert not pm.land[s]
            assert np.isfinite(dist[s]), f"seed {seed}: start {s} cannot reach the berth"
        fingerprints.add(pm.fingerprint())
    assert len(fingerprints) == 300  # different seeds, different ports


def test_generate_same_seed_same_map():
    a, b = world.generate(17), world.generate(17)
    np.testing.assert_array_equal(a.land, b.land)
    assert a.starts == b.starts and a.goal == b.goal
    c = world.generate(18)
    assert not (np.array_equal(a.land, c.land) and a.starts == c.starts and a.goal == c.goal)


def test_generate_other_sizes_and_too_small():
    pm = world.generate(3, 20, 28)
    assert pm.shape == (20, 28)
    assert np.isfinite(bfs_distances(pm.land, pm.goal)[pm.starts[1]])
    with pytest.raises(ValueError, match="at least 20 x 28"):
        world.generate(0, 19, 40)


# -- bad input (cases found in review) --------------------------------------------------
def test_from_array_accepts_a_single_start():
    pm = PortMap.from_array(CORRIDOR.land, (0, 0), CORRIDOR.goal)
    assert pm.starts == [(0, 0)]


def test_cells_must_be_whole_and_a_single_start_is_accepted_everywhere():
    with pytest.raises(ValueError, match="whole cell indices"):
        PortMap.from_array(CORRIDOR.land, [(0.9, 1.6)], CORRIDOR.goal)
    assert CORRIDOR.replace(starts=(0, 1)).starts == [(0, 1)]
