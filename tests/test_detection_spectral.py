"""The point-spread function's lateral excess blur, measured from speckle (``lateral_blur_slope``)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from pennaview.detection.spectral import _PSF_RINGS, lateral_blur_slope


def _spectrum_samples(img: np.ndarray, r_lo: float = 0.04, r_hi: float = 0.35):
    """Power, angle (deg), fx**2 and radial shell of the frequency samples in the annulus (the
    image apodised, as ``spectral_orientation`` does, so that its borders leave no cross)."""
    n = img.shape[0]
    hann = np.hanning(n)
    spec = np.fft.rfft2((img - img.mean()) * np.outer(hann, hann))
    fy, fx = np.fft.fftfreq(n)[:, None], np.fft.rfftfreq(n)[None, :]
    r = np.hypot(fx, fy) * np.ones(spec.shape)
    angle = (np.degrees(np.arctan2(fx, fy) * np.ones(spec.shape)) + 90.0) % 180.0 - 90.0
    sel = (r >= r_lo) & (r <= r_hi)
    shell = np.minimum(((r[sel] - r_lo) / (r_hi - r_lo) * _PSF_RINGS).astype(np.intp), _PSF_RINGS - 1)
    return np.abs(spec[sel]) ** 2, angle[sel], (fx * fx * np.ones(spec.shape))[sel], shell


@pytest.mark.parametrize("sigma_x, sigma_y", [(1.0, 1.0), (1.5, 0.5), (0.5, 1.5)])
def test_slope_of_blurred_noise_is_4pi2_times_the_variance_excess(sigma_x, sigma_y):
    """White noise through a Gaussian PSF has power exp(-4 pi^2 (sx^2 fx^2 + sy^2 fy^2))."""
    noise = np.random.default_rng(0).standard_normal((256, 256)).astype(np.float32)
    img = cv2.GaussianBlur(noise, (0, 0), sigmaX=sigma_x, sigmaY=sigma_y)
    slope = lateral_blur_slope(*_spectrum_samples(img), exclude_deg=20.0)
    expected = 4 * math.pi**2 * (sigma_x**2 - sigma_y**2)
    assert slope == pytest.approx(expected, abs=0.1 * abs(expected) + 3.0)


def test_bright_oblique_lines_do_not_pass_for_lateral_blur():
    """Fascicle-like lines over isotropic speckle: a slope near 0, not the ~80 of a 1.5 x 0.5 px
    blur (the fascicles' own spoke and its mirror are left out of the fit)."""
    rng = np.random.default_rng(1)
    img = cv2.GaussianBlur(rng.standard_normal((256, 256)).astype(np.float32), (0, 0), sigmaX=1.0)
    for c in range(-300, 300, 12):
        cv2.line(img, (0, 128 + c), (255, 128 + c - 93), 4.0, 1, lineType=cv2.LINE_AA)  # about 20 deg
    slope = lateral_blur_slope(*_spectrum_samples(img), exclude_deg=20.0)
    assert abs(slope) < 15.0  # reached 10.6; the blur gives ~80


def test_a_tie_goes_to_the_lobe_with_more_power_not_the_taller_peak():
    """Two peaks of nearly the same contrast: a narrow spike and a lobe five bins wide whose peak
    is lower but whose total one-sided power is four times the spike's. The lobe's total is what
    its fibres hold (its width changes with the view, its total does not), so the wide lobe wins;
    without a tie (ratio 1) the best contrast does."""
    from pennaview.detection.spectral import _tie_winner

    centres = np.arange(-20.0, 21.0, 1.0)
    power = np.zeros_like(centres)
    contrast = np.zeros_like(centres)
    spike, wide = int(np.flatnonzero(centres == 8.0)[0]), int(np.flatnonzero(centres == 15.0)[0])
    power[spike], contrast[spike] = 5.0, 0.36
    power[wide - 2:wide + 3], contrast[wide] = [3.5, 3.8, 4.0, 3.8, 3.5], 0.33
    side = contrast > 0
    in_range = np.abs(centres) >= 3.0
    assert _tie_winner(spike, contrast, power, centres, side, 0.85, in_range, 0.6) == wide
    assert _tie_winner(spike, contrast, power, centres, side, 1.0, in_range, 0.6) == spike
    # the peak bin's power alone (no lobe) keeps the taller spike
    assert _tie_winner(spike, contrast, power, centres, side, 0.85, in_range, 0.0) == spike
