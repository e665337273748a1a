"""``pennaview.Image`` and ``io.convert.grey_pixels``: a user's array is checked and converted once,
by the rule the readers and the cine path use, and then read-only."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import tifffile

from pennaview.errors import ArgumentError
from pennaview.io import array_frames, load_image
from pennaview.io.convert import grey_pixels, to_grey
from pennaview.measurement import measure
from pennaview.measurement.scale import file_scale_source, find_scale
from pennaview.types import Image


@pytest.mark.parametrize(
    "arr",
    [
        np.array([[0, 128, 255]], np.uint8),
        np.array([[0, 1000, 4000]], np.uint16),
        np.array([[0.0, 100.0, 255.0]]),
        np.array([[0.0, 0.5, 1.0]], np.float32),
        np.array([[False, True]]),
    ],
    ids=["uint8", "uint16", "float-0-255", "float-0-1", "bool"],
)
def test_image_converts_as_the_cine_path_does(arr):
    got = Image(arr).pixels
    assert got.dtype == np.float32 and float(got.max()) == 1.0
    np.testing.assert_array_equal(got, array_frames(arr[None])[0].image.pixels)
    np.testing.assert_array_equal(got, to_grey(arr))


def test_grey_float32_is_neither_copied_nor_changed():
    px = np.random.default_rng(0).random((20, 30)).astype(np.float32)
    assert grey_pixels(px) is px
    # a converted white can sit a few ulps above 1: it is left as it is, not divided again
    white = to_grey(np.full((2, 2, 3), 255, np.uint8))
    np.testing.assert_array_equal(to_grey(white), white)


def test_image_pixels_are_read_only_and_the_callers_array_is_not():
    px = np.zeros((8, 8), np.float32)
    img = Image(px)
    assert not img.pixels.flags.writeable and px.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        img.pixels[0, 0] = 1.0


@pytest.mark.parametrize(
    "pixels, match",
    [
        (np.zeros((3, 4, 4)), r"`pixels` must be a 2-D grey image, got an array of shape \(3, 4, 4\)"),
        (np.zeros((3, 4), complex), "complex numbers"),
        (None, "`pixels` must be a 2-D array of grey levels, got NoneType"),
        (np.full((4, 4), np.nan), "`pixels` holds 16 NaN or infinite values"),
    ],
)
def test_image_refuses_what_is_no_grey_image(pixels, match):
    with pytest.raises(ArgumentError, match=match):
        Image(pixels)


def test_image_from_a_list_is_an_array():
    assert Image([[0, 1], [1, 0]]).pixels.tolist() == [[0.0, 1.0], [1.0, 0.0]]


@pytest.mark.parametrize("value", [-1.0, 0.0, float("nan"), "0.1", True])
def test_image_refuses_a_pixel_size_that_is_not_positive(value):
    with pytest.raises(ArgumentError, match="`mm_per_px` must be a positive number"):
        Image(np.zeros((8, 8)), mm_per_px=value)
    with pytest.raises(ArgumentError, match="`mm_per_px` must be a positive number"):
        array_frames(np.zeros((2, 8, 8)), mm_per_px=value)


def test_image_pixel_sizes_are_plain_floats():
    img = Image(np.zeros((8, 8)), mm_per_px=np.float64(0.1), mm_per_px_xy=(np.float32(0.1), 0.1))
    assert type(img.mm_per_px) is float and all(type(v) is float for v in img.mm_per_px_xy)
    with pytest.raises(ArgumentError, match="`mm_per_px_xy` must be two pixel sizes"):
        Image(np.zeros((8, 8)), mm_per_px_xy=0.1)
    with pytest.raises(ArgumentError, match="`mm_per_px_xy` must be a positive number"):
        Image(np.zeros((8, 8)), mm_per_px_xy=(0.1, -0.1))


def test_a_hand_built_images_scale_is_given_a_files_is_the_files(tmp_path: Path):
    px = np.zeros((100, 100))
    assert measure(Image(px, mm_per_px=0.1)).to_dict()["scale_source"] == "given"
    assert find_scale(Image(px, mm_per_px=0.1)).source == "given"
    p = tmp_path / "scaled.tif"
    tifffile.imwrite(p, np.zeros((64, 64), np.uint8), imagej=True, resolution=(10.0, 10.0), metadata={"unit": "mm"})
    img = load_image(p)
    if img.mm_per_px is not None:  # an ImageJ TIFF's own scale
        assert file_scale_source(img) == "file"


def test_a_float_tiff_with_missing_samples_reads_them_as_black(tmp_path: Path):
    arr = np.linspace(0.0, 1.0, 64 * 64, dtype=np.float32).reshape(64, 64)
    arr[0, :5] = np.nan
    arr[1, 0] = np.inf
    p = tmp_path / "gaps.tif"
    tifffile.imwrite(p, arr)
    px = load_image(p).pixels
    assert np.isfinite(px).all() and px[0, 0] == 0.0 and px[1, 0] == 0.0
