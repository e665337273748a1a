"""The synthetic B-mode phantom: its truth is exact and self-consistent, its pixels B-mode-like."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pennaview.measurement.result import Rise
from pennaview.phantom import make_phantom, phantom_frames


def test_pixels_are_float32_in_unit_range():
    ph = make_phantom(seed=4)
    assert ph.pixels.shape == (480, 560)
    assert ph.pixels.dtype == np.float32
    assert float(ph.pixels.min()) >= 0.0 and float(ph.pixels.max()) <= 1.0
    # speckle: the muscle layer is textured, not flat
    band = ph.pixels[150:300, 100:460]
    assert float(band.std()) > 0.05


@pytest.mark.parametrize("fascicle, sup, deep", [(20.0, 0.0, 0.0), (35.0, 2.0, -4.0), (8.0, -1.0, 3.0)])
def test_truth_is_consistent(fascicle, sup, deep):
    ph = make_phantom(fascicle_angle_deg=fascicle, superficial_angle_deg=sup, deep_angle_deg=deep,
                      thickness_px=220.0, seed=1)
    t = ph.truth
    assert math.degrees(t.fascicle_angle_rad) == pytest.approx(fascicle)
    assert math.degrees(t.superficial_angle_rad) == pytest.approx(sup)
    assert math.degrees(t.deep_angle_rad) == pytest.approx(deep)
    assert math.degrees(t.pennation_angle_rad) == pytest.approx(fascicle - deep)
    assert t.thickness_px == pytest.approx(220.0)
    assert t.deep_y_px - t.superficial_y_px == pytest.approx(220.0)
    assert t.roi.as_list() == [0, 0, 560, 480]
    # fascicle length: the line through the midpoint at the centre, cut by both aponeuroses
    a, g, b = t.fascicle_angle_rad, t.deep_angle_rad, t.superficial_angle_rad
    # law of sines in the triangle formed with the vertical through the centre
    half = 110.0
    up = half * math.cos(b) / math.sin(a - b) if a != b else math.inf
    down = half * math.cos(g) / math.sin(a - g)
    assert t.fascicle_length_px == pytest.approx(up + down, rel=1e-9)


def test_left_rise_is_the_mirror_image():
    right = make_phantom(fascicle_angle_deg=25.0, rise=Rise.RIGHT, seed=9, deep_angle_deg=-2.0)
    left = make_phantom(fascicle_angle_deg=25.0, rise=Rise.LEFT, seed=9, deep_angle_deg=-2.0)
    np.testing.assert_array_equal(left.pixels, right.pixels[:, ::-1])
    assert left.truth.rise is Rise.LEFT and right.truth.rise is Rise.RIGHT
    assert left.truth.fascicle_angle_rad == right.truth.fascicle_angle_rad


def test_seed_reproducible_and_distinct():
    a = make_phantom(seed=3).pixels
    np.testing.assert_array_equal(a, make_phantom(seed=3).pixels)
    assert not np.array_equal(a, make_phantom(seed=4).pixels)


def test_aponeuroses_are_bright_bands_at_the_truth():
    ph = make_phantom(noise=0.1, seed=2, thickness_px=200.0)
    prof = ph.pixels[:, 200:360].mean(axis=1)
    ys, yd = int(round(ph.truth.superficial_y_px)), int(round(ph.truth.deep_y_px))
    muscle = prof[ys + 30 : yd - 30].mean()
    assert prof[ys] > 1.5 * muscle
    assert prof[yd] > 1.5 * muscle


def test_frames_follow_the_trajectory_with_decorrelated_speckle():
    angles = [18.0, 19.0, 21.0, 24.0]
    frames = list(phantom_frames(angles, thickness_px=[230.0, 228.0, 226.0, 224.0], seed=5))
    assert [round(math.degrees(f.truth.fascicle_angle_rad), 9) for f in frames] == angles
    assert [f.truth.thickness_px for f in frames] == pytest.approx([230.0, 228.0, 226.0, 224.0])
    # neighbouring frames are alike but not identical
    a, b = frames[0].pixels, frames[1].pixels
    r = np.corrcoef(a.ravel(), b.ravel())[0, 1]
    assert 0.5 < r < 0.999


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(fascicle_angle_deg=0.0), "fascicle_angle_deg"),
        (dict(thickness_px=1000.0), "thickness_px"),
        (dict(noise=1.5), "noise"),
        (dict(shape=(10, 10)), "shape"),
        (dict(psf_px=(3.0, 0.0)), "psf_px"),
        (dict(fascicle_length_px=(40.0, 20.0)), "fascicle_length_px"),
    ],
)
def test_bad_arguments_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_phantom(**kwargs)


def test_frames_reject_mismatched_thickness():
    with pytest.raises(ValueError, match="thickness_px"):
        list(phantom_frames([10.0, 11.0], thickness_px=[200.0]))
