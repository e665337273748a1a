"""``pennaview.io.convert``: grey conversion and the short error reasons every reader uses."""

from __future__ import annotations

import numpy as np
import pytest

from pennaview.io.convert import short_reason, to_grey


@pytest.mark.parametrize("dtype", [np.int8, np.int16, np.int32])
def test_signed_pixels_are_shifted_to_start_at_black(dtype):
    arr = np.array([[-100, -20, 0], [20, 60, 100]], dtype=dtype)
    got = to_grey(arr)
    assert got.dtype == np.float32
    span = float(arr.max()) - float(arr.min())
    np.testing.assert_allclose(got, (arr.astype(np.float64) - float(arr.min())) / span, atol=1e-6)


def test_signed_colour_is_shifted_over_all_channels():
    rgb = np.zeros((2, 2, 3), np.int16)
    rgb[0, 0] = -50  # the darkest sample, in every channel
    rgb[1, 1] = 150
    got = to_grey(rgb)
    np.testing.assert_allclose(got, [[0.0, 0.25], [0.25, 1.0]], atol=1e-6)


def test_signed_without_negatives_keeps_the_type_range():
    arr = np.array([[0, 16383]], dtype=np.int16)
    np.testing.assert_allclose(to_grey(arr), [[0.0, 16383 / 32767]], atol=1e-6)


def test_short_reason_is_the_first_line_or_the_type():
    assert short_reason(OSError("  first line\nsecond line  ")) == "first line"
    assert short_reason(ValueError("x" * 500)) == "x" * 200
    assert short_reason(KeyError()) == "KeyError"


@pytest.mark.parametrize("dtype", [np.int32, np.int64, np.uint32])
def test_wide_integers_are_scaled_by_their_maximum(dtype):
    # an array of Python ints (int64) holding 0..255 is an image, not 1e-17 of one
    np.testing.assert_allclose(to_grey(np.array([[0, 51, 255]], dtype=dtype)), [[0.0, 0.2, 1.0]], atol=1e-7)
