"""Image -> grid: grayscale, Otsu's threshold, binarization and the mixed-cell rule."""

import numpy as np
import pytest

from portdock.world import imaging
from portdock import PortMap


# -- grayscale -----------------------------------------------------------------------
def test_to_grayscale_of_known_rgb_is_the_601_luma():
    rgb = np.array(
        [[[255, 0, 0], [0, 255, 0], [0, 0, 255]], [[10, 20, 30], [255, 255, 255], [0, 0, 0]]],
        dtype=np.uint8,
    )
    expected = np.array([[76.245, 149.685, 29.07], [18.15, 255.0, 0.0]])
    np.testing.assert_allclose(imaging.to_grayscale(rgb), expected, rtol=0, atol=1e-9)


def test_to_grayscale_ignores_alpha_and_scales_unit_floats():
    rgba = np.array([[[10, 20, 30, 0], [10, 20, 30, 255]]], dtype=np.uint8)
    np.testing.assert_allclose(imaging.to_grayscale(rgba), [[18.15, 18.15]], atol=1e-9)
    unit = np.array([[[1.0, 0.0, 0.0], [0.5, 0.5, 0.5]]])
    np.testing.assert_allclose(imaging.to_grayscale(unit), [[76.245, 127.5]], atol=1e-9)


def test_to_grayscale_passes_gray_through_and_rejects_bad_shapes():
    gray = np.array([[0, 17], [128, 255]], dtype=np.uint8)
    np.testing.assert_array_equal(imaging.to_grayscale(gray), gray.astype(float))
    with pytest.raises(ValueError, match=r"\(H, W\), \(H, W, 3\) or \(H, W, 4\)"):
        imaging.to_grayscale(np.zeros((4, 4, 2)))
    with pytest.raises(ValueError, match="got \\(4,\\)"):
        imaging.to_grayscale(np.zeros(4))


# -- Otsu ----------------------------------------------------------------------------
def test_otsu_threshold_separates_two_levels():
    gray = np.full((20, 30), 40.0)
    gray[:, 12:] = 210.0
    t = imaging.otsu_threshold(gray)
    assert 40.0 < t < 210.0
    np.testing.assert_array_equal(imaging.binarize(gray), gray == 210.0)


def test_otsu_threshold_separates_two_noisy_levels():
    rng = np.random.default_rng(7)
    gray = np.where(rng.random((60, 60)) < 0.3, 190.0, 60.0) + rng.normal(0, 6, (60, 60))
    t = imaging.otsu_threshold(gray)
    assert 60 + 4 * 6 < t < 190 - 4 * 6


def test_otsu_threshold_picks_the_split_with_the_largest_between_class_variance():
    # 50 px at 0, 30 at 100, 20 at 255. Between-class variance w0 w1 (mu0 - mu1)^2:
    #   {0} | {100, 255}:  0.5 * 0.5 * (0 - 162)^2     = 6561
    #   {0, 100} | {255}:  0.8 * 0.2 * (37.5 - 255)^2 = 7569   <- Otsu's choice
    gray = np.array([0.0] * 50 + [100.0] * 30 + [255.0] * 20).reshape(10, 10)
    t = imaging.otsu_threshold(gray)
    assert 100.0 < t < 255.0
    assert imaging.binarize(gray).sum() == 20


def test_otsu_threshold_of_a_constant_image_raises():
    with pytest.raises(ValueError, match="single gray level"):
        imaging.otsu_threshold(np.full((8, 8), 128.0))


# -- binarize ------------------------------------------------------------------------
def test_binarize_dark_land_is_the_inverse_of_bright_land():
    gray = np.array([[0.0, 99.0, 100.0, 101.0, 255.0]])
    bright = imaging.binarize(gray, threshold=100.0)
    dark = imaging.binarize(gray, threshold=100.0, land="dark")
    np.testing.assert_array_equal(bright, [[False, False, False, True, True]])
    np.testing.assert_array_equal(dark, ~bright)  # the threshold itself is dark
    rng = np.random.default_rng(0)
    noisy = rng.uniform(0, 255, (16, 16))
    np.testing.assert_array_equal(imaging.binarize(noisy, land="dark"), ~imaging.binarize(noisy))


def test_binarize_rejects_an_unknown_land_side():
    with pytest.raises(ValueError, match="'bright' or 'dark'"):
        imaging.binarize(np.array([[0.0, 255.0]]), land="grey")


# -- block_grid (the mixed-cell rule) ------------------------------------------------
#: 4 x 4 pixels, 2 x 2 blocks holding 0, 1, 2 and 3 land pixels (fractions 0, .25, .5, .75).
MASK = np.array(
    [
        [0, 0, 1, 0],
        [0, 0, 0, 0],
        [1, 0, 1, 1],
        [1, 0, 1, 0],
    ],
    dtype=bool,
)


@pytest.mark.parametrize(
    "land_fraction, expected",
    [
        (0.5, [[False, False], [True, True]]),  # exactly one half counts as land
        (0.25, [[False, True], [True, True]]),  # exactly one quarter counts as land
        (0.26, [[False, False], [True, True]]),
        (0.75, [[False, False], [False, True]]),
        (1.0, [[False, False], [False, False]]),
    ],
)
def test_block_grid_majority_rule(land_fraction, expected):
    np.testing.assert_array_equal(imaging.block_grid(MASK, 2, land_fraction), expected)


def test_block_grid_drops_partial_blocks_on_the_right_and_bottom():
    mask = np.zeros((5, 7), dtype=bool)
    mask[4, :] = True
    mask[:, 6] = True
    np.testing.assert_array_equal(imaging.block_grid(mask, 2), np.zeros((2, 3), dtype=bool))


def test_block_grid_rejects_bad_arguments():
    with pytest.raises(ValueError, match="positive number of pixels"):
        imaging.block_grid(MASK, 0)
    with pytest.raises(ValueError, match=r"land_fraction must be in \(0, 1\]"):
        imaging.block_grid(MASK, 2, land_fraction=0.0)
    with pytest.raises(ValueError, match="smaller than one 5x5 block"):
        imaging.block_grid(MASK, 5)


# -- reading files -------------------------------------------------------------------
def test_read_grayscale_of_a_png(tmp_path):
    from PIL import Image

    rgb = np.zeros((2, 3, 3), dtype=np.uint8)
    rgb[0, 0] = (255, 0, 0)
    rgb[1, 2] = (10, 20, 30)
    Image.fromarray(rgb).save(tmp_path / "tiny.png")
    gray = imaging.read_grayscale(tmp_path / "tiny.png")
    np.testing.assert_allclose(gray, [[76.245, 0, 0], [0, 0, 18.15]], atol=1e-9)


def test_read_grayscale_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no image file"):
        imaging.read_grayscale(tmp_path / "missing.png")
    (tmp_path / "notes.png").write_text("not an image")
    with pytest.raises(ValueError, match="not an image Pillow can read"):
        imaging.read_grayscale(tmp_path / "notes.png")


# -- bad input (cases found in review) --------------------------------------------------
def test_float_image_outside_unit_range_is_rejected():
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        imaging.to_grayscale(np.full((4, 4), 40.0))


def test_sixteen_bit_images_keep_their_contrast(tmp_path):
    from PIL import Image

    pixels = np.full((20, 40), 20_000, np.uint16)
    pixels[:, 20:] = 60_000  # the right half is bright: land
    Image.fromarray(pixels).save(tmp_path / "port.png")
    np.testing.assert_allclose(np.unique(imaging.read_grayscale(tmp_path / "port.png")),
                               [20_000 * 255 / 65_535, 60_000 * 255 / 65_535])
    pm = PortMap.from_image(tmp_path / "port.png", starts=[(0, 0)], goal=(3, 1), block=5)
    assert pm.land[:, :4].sum() == 0 and pm.land[:, 4:].all()


def test_bad_images_and_masks_are_refused():
    with pytest.raises(ValueError, match="finite numbers"):
        imaging.to_grayscale(np.array([[0.5, np.nan]]))
    with pytest.raises(ValueError, match="2-D pixel mask"):
        imaging.block_grid(np.zeros(10, bool), 2)
