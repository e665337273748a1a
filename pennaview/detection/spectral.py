"""Fascicle orientation from the angular distribution of the region's antisymmetric power spectrum.

By the projection-slice theorem, the power spectrum along a direction is the spectrum of the
Radon (Hough) projection of the image at the perpendicular angle: long parallel bright lines
(fascicles) put their energy on a narrow spoke through the origin, normal to the lines, so the
angular profile of the spectral power is a Hough accumulator over orientation in which every
pixel votes with its contrast, summed along entire lines. Averaging (not summing) the power of
the frequency samples in each angle bin removes the Cartesian grid's density pattern, the source
of the quantisation bias of discrete Hough transforms near 45 degrees.

The beam runs vertically, so what the scanner adds is mirror-symmetric about the vertical axis
in expectation: speckle smeared laterally by the point-spread function (a broad, strong lobe
near the horizontal), reverberation, horizontal bands. Fascicles all lean one way. The
antisymmetric spectrum ``P(fx, fy) - P(fx, -fy)`` keeps their spoke and cancels that floor,
whatever its anisotropy: the peak is placed on the one-sided contrast
``(P(a) - P(-a)) / (P(a) + P(-a))`` of the angular profiles and refined as the mean angle of the
positive antisymmetric power about it, or over its whole lobe (``lobe_frac``: fascicles a few
degrees apart, as across a curved muscle, make one broad or double lobe whose humps a peak alone
would jump between) (no floor to subtract).

The point-spread function also weighs the finite-width spoke of short fascicle fragments towards
the horizontal (it damps the components of larger ``|fx|`` more). With ``compensate_psf`` the
lateral excess blur is measured from the region's own speckle floor (the slope of log power
against ``fx**2`` at fixed radius, away from the fascicles' spoke) and divided out before the
peak is refined. The compensated peak stays within ``refine_half_deg`` of the contrast peak: the
blur shifts a spoke by a degree or so (a 4 px lateral blur flattens short fragments by about
0.8 deg), while the gain grows with ``|fx|``, i.e. with the angle, and would otherwise lift a
steeper neighbouring lobe over the one the contrast chose (seen on real images stretched
vertically: 28 deg measured as 39).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np
import scipy.fft

from pennaview.detection.ridge import box_gaussian

__all__ = ["SpectralOrientation", "spectral_orientation", "apodised_window", "lateral_blur_slope"]


@dataclass(frozen=True)
class SpectralOrientation:
    """A line orientation estimate (:func:`spectral_orientation`), in the pixels of its image.

    Angles are in the screen frame (x right, y down on screen; counter-clockwise positive)
    against the image horizontal, radians.

    Attributes
    ----------
    angle_rad : float
        The lines' signed angle: positive when they rise to the right, within the searched
        range of ``|angle|``; NaN when no one-sided peak was found (nor one of a given sign).
    sharpness : float
        The peak's one-sided (antisymmetric) power over the median of the angular profile in
        the searched range, relative to that median; 0 without a peak.
    direction_margin : float
        The one-sided contrast ``(P(a) - P(-a)) / (P(a) + P(-a))`` at the winning sign's best
        peak (the chosen one unless a tie went to another), 0..1: 0 when the angle and its
        mirror carry the same power, 1 when all of it is on the winning side.
    angles_rad : ndarray, shape (n_bins,)
        Centres of the angle bins, ``-pi/2 .. pi/2``; empty when the window is all zero.
    profile : ndarray, shape (n_bins,)
        The smoothed per-bin mean power (frequency-weighted, both sides alike) on
        ``angles_rad``, for diagnostics.
    runner_up_contrast : float
        Contrast of the best other peak of either sign more than ``2 * refine_half_deg``
        away (how close a second orientation came); 0 when there is none.
    opposite_contrast : float
        Contrast of the best peak of the other sign (how close the other direction came); 0
        when there is none.

    Examples
    --------
    >>> est = SpectralOrientation(0.3, 2.0, 0.6, np.zeros(0), np.zeros(0))
    >>> est.angle_rad > 0, est.opposite_contrast  # rising to the right; no rival direction
    (True, 0.0)
    """

    angle_rad: float
    sharpness: float
    direction_margin: float
    angles_rad: np.ndarray
    profile: np.ndarray
    runner_up_contrast: float = 0.0
    opposite_contrast: float = 0.0


_SIZES = (32, 48, 64, 96, 128, 160, 192, 256, 320, 384, 512)
# the speckle-floor fit: radial rings, angle bins (degrees), and the fit's cap on the slope
# (a lateral excess blur of about 2.5 working pixels; beyond it the region is not speckle)
_PSF_RINGS, _PSF_BIN_DEG, _PSF_MAX_SLOPE = 6, 6.0, 250.0


@functools.lru_cache(maxsize=16)
def _grid(n_rows: int, n_cols: int, r_lo: float, r_hi: float, bin_deg: float):
    fy = np.fft.fftfreq(n_rows)[:, None]
    fx = np.fft.rfftfreq(n_cols)[None, :]
    r = np.hypot(fx, fy)
    # a line at screen angle a has its spectrum along the normal (sin a, cos a) in (fx, fy)
    ang = np.degrees(np.arctan2(fx, fy) * np.ones_like(r))
    ang = (ang + 90.0) % 180.0 - 90.0
    sel = (r >= r_lo) & (r <= r_hi)
    idx = np.flatnonzero(sel)
    # sorted by angle, so that a window of angles is a contiguous slice
    idx = idx[np.argsort(ang.ravel()[idx], kind="stable")]
    a = ang.ravel()[idx]
    nb = int(round(180.0 / bin_deg))
    b = np.clip(((a + 90.0) / bin_deg).astype(np.intp), 0, nb - 1)
    counts = np.bincount(b, minlength=nb).astype(np.float64)
    centres = -90.0 + (np.arange(nb) + 0.5) * bin_deg
    weight = r.ravel()[idx]  # whitening: speckle power falls with frequency, line power less so
    fx2 = (fx * fx * np.ones_like(r)).ravel()[idx]
    shell = np.minimum(((r.ravel()[idx] - r_lo) / max(r_hi - r_lo, 1e-12) * _PSF_RINGS).astype(np.intp),
                       _PSF_RINGS - 1)
    # each sample's mirror image about the beam axis, (fx, -fy): row -k of the half-plane transform
    n_half = fx.shape[1]
    mirror = ((-(idx // n_half)) % n_rows) * n_half + idx % n_half
    return idx, mirror, a, b, counts, centres, weight, fx2, shell


def lateral_blur_slope(power: np.ndarray, angle_deg: np.ndarray, fx2: np.ndarray, shell: np.ndarray, *,
                       exclude_deg: float, exclude_half_deg: float = 8.0) -> float:
    """How much faster the power falls with ``fx**2`` than with radius: ``4 pi**2 (sx**2 - sy**2)``.

    For a Gaussian point-spread function of widths ``sx`` (lateral) and ``sy`` (axial), the log
    power at fixed radius falls linearly in ``fx**2`` with this slope. Per radial ring, the
    mean log power of each 6-degree angle bin is fitted against the bin's mean ``fx**2`` with a
    Theil-Sen slope (robust to structure in a few bins); bins within ``exclude_half_deg`` of
    the lines at ``+-exclude_deg`` (their spoke and its mirror) are left out.

    Parameters
    ----------
    power : ndarray, shape (n,)
        Power of each frequency sample (non-positive values count as ``1e-300``).
    angle_deg : ndarray, shape (n,)
        Each sample's angle, degrees, ``-90 .. 90``: the screen angle of the lines whose
        spectrum passes through it (``atan2(fx, fy)``).
    fx2 : ndarray, shape (n,)
        Each sample's squared horizontal frequency, (cycles per pixel) squared.
    shell : ndarray of int, shape (n,)
        Each sample's radial ring, ``0 .. 5``.
    exclude_deg : float
        Angle of the lines to leave out, degrees (either sign: both are left out).
    exclude_half_deg : float
        Half-width of the angles left out about ``+-exclude_deg``, degrees.

    Returns
    -------
    float
        The median slope over the rings, in log power per (cycles per pixel) squared (``sx``,
        ``sy`` in pixels); 0 when no ring has at least 8 bins of 3 samples or more to fit.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> ang = rng.uniform(-90, 90, 20000); r = rng.uniform(0.04, 0.35, ang.size)
    >>> fx2 = (r * np.sin(np.radians(ang))) ** 2
    >>> shell = np.minimum(((r - 0.04) / 0.31 * 6).astype(int), 5)
    >>> round(lateral_blur_slope(np.exp(-100.0 * fx2), ang, fx2, shell, exclude_deg=20.0), 6)
    100.0
    """
    nb = int(round(180.0 / _PSF_BIN_DEG))
    keep = (np.abs(angle_deg - exclude_deg) > exclude_half_deg) & (np.abs(angle_deg + exclude_deg) > exclude_half_deg)
    ab = np.clip(((angle_deg[keep] + 90.0) / _PSF_BIN_DEG).astype(np.intp), 0, nb - 1)
    key = shell[keep] * nb + ab
    lp = np.log(np.maximum(power[keep], 1e-300))
    n_groups = _PSF_RINGS * nb
    counts = np.bincount(key, minlength=n_groups)
    x = np.bincount(key, weights=fx2[keep], minlength=n_groups) / np.maximum(counts, 1)
    # the mean log power: a speckle sample's power is exponentially distributed, so its log
    # mean is the log of the mean power less a constant (Euler's), and the slope is unaffected
    mlp = np.bincount(key, weights=lp, minlength=n_groups) / np.maximum(counts, 1)
    slopes = []
    for q in range(_PSF_RINGS):
        g = slice(q * nb, (q + 1) * nb)
        ok = counts[g] >= 3
        xs, ys = x[g][ok], mlp[g][ok]
        if xs.size < 8:
            continue
        i, j = np.triu_indices(xs.size, 1)
        dx = xs[j] - xs[i]
        good = np.abs(dx) > 1e-12
        if good.any():
            slopes.append(-float(np.median((ys[j] - ys[i])[good] / dx[good])))
    return float(np.median(slopes)) if slopes else 0.0


def apodised_window(mask: np.ndarray, *, sigma_px: float) -> np.ndarray:
    """A smooth window from a boolean mask: the mask blurred, zeros taken beyond the image.

    Parameters
    ----------
    mask : ndarray of bool, shape (rows, cols)
    sigma_px : float
        Width of the blur (:func:`pennaview.detection.ridge.box_gaussian`), pixels.

    Returns
    -------
    ndarray, shape (rows, cols), float32
        0..1: 1 well inside the mask, falling off across its edges and the image border.

    Examples
    --------
    >>> win = apodised_window(np.ones((32, 32), bool), sigma_px=4)
    >>> float(win[16, 16]), bool(win[0, 0] < 0.5)
    (1.0, True)
    """
    # zeros beyond the image: the window fades out at the border as at the mask's own edges
    return box_gaussian(mask.astype(np.float32), sigma_px=sigma_px, border=cv2.BORDER_CONSTANT)


def _smooth_circular(v: np.ndarray, sigma_bins: float) -> np.ndarray:
    k = max(1, int(math.ceil(3 * sigma_bins)))
    t = np.arange(-k, k + 1, dtype=np.float64)
    ker = np.exp(-0.5 * (t / max(sigma_bins, 1e-6)) ** 2)
    ker /= ker.sum()
    ext = np.concatenate([v[-k:], v, v[:k]])
    return np.convolve(ext, ker, mode="valid")


def _profile(values: np.ndarray, b: np.ndarray, counts: np.ndarray, sigma_bins: float) -> np.ndarray:
    """Smoothed per-bin mean of ``values`` (one per frequency sample) over the angle bins."""
    return _smooth_circular(np.bincount(b, weights=values, minlength=counts.size) / np.maximum(counts, 1.0),
                            sigma_bins)


def _lobe(values: np.ndarray, centres: np.ndarray, in_range: np.ndarray, j: int, frac: float) -> tuple[int, int]:
    """First and last bin of the lobe about bin ``j``: the contiguous bins of its sign, in range,
    whose ``values`` stay at or above ``frac`` of ``values[j]``."""
    sgn, thr = np.sign(centres[j]), frac * values[j]

    def inside(k: int) -> bool:
        return 0 <= k < centres.size and in_range[k] and np.sign(centres[k]) == sgn and values[k] >= thr

    a0 = a1 = j
    while inside(a0 - 1):
        a0 -= 1
    while inside(a1 + 1):
        a1 += 1
    return a0, a1


def _tie_winner(best: int, contrast: np.ndarray, power: np.ndarray, centres: np.ndarray, side: np.ndarray,
                tie_ratio: float, in_range: np.ndarray, lobe_frac: float) -> int:
    """The chosen peak's bin: ``best`` (the best ``contrast`` among ``side``), unless a peak of
    its sign within ``tie_ratio`` of that contrast has clearly more one-sided power (its
    power times ``tie_ratio`` is still the larger): then the most powerful of those.

    Contrasts that close are not ordered by the image: the same peak's contrast moves by a few
    per cent when the region moves by a few pixels, while a lobe that a whole fascicle
    population fills can carry several times the power of a sparse texture that happens to be
    as lopsided. A peak's power is its lobe's (:func:`_lobe`, the angles whose power stays above
    ``lobe_frac`` of the peak's, as for the angle; the peak bin's alone when ``lobe_frac`` is 0),
    so a shoulder joined to a higher peak counts with it: the power per degree of a lobe changes
    with its width, which a vertical stretch of the image (a steeper view of the same fibres)
    changes differently at every angle, while the lobe's total, the power of its fibres, does not.

    Examples
    --------
    >>> c = np.array([0.0, 0.36, 0.0, 0.33, 0.0]); pw = np.array([0.0, 1.0, 0.0, 5.0, 0.0])
    >>> a = np.array([-20.0, 31.0, 0.0, 11.0, 20.0]); side = c > 0; rng = np.ones(5, bool)
    >>> _tie_winner(1, c, pw, a, side, 1.0, rng, 0.6), _tie_winner(1, c, pw, a, side, 0.9, rng, 0.6)
    (1, 3)
    """
    if tie_ratio >= 1.0:
        return best
    tied = np.flatnonzero(side & (np.sign(centres) == np.sign(centres[best]))
                          & (contrast >= tie_ratio * contrast[best]))

    def lobe_power(k: int) -> float:
        if lobe_frac <= 0:
            return float(power[k])
        a0, a1 = _lobe(power, centres, in_range, k, lobe_frac)
        return float(power[a0:a1 + 1].sum())

    powers = {int(k): lobe_power(int(k)) for k in tied}
    j = max(powers, key=powers.get)
    return j if powers[j] * tie_ratio > powers[best] else best  # `best` is among the tied


def spectral_orientation(
    image: np.ndarray,
    window: np.ndarray,
    *,
    min_angle_rad: float,
    max_angle_rad: float,
    sign: int | None = None,
    r_lo: float = 0.04,
    r_hi: float = 0.35,
    bin_deg: float = 0.25,
    smooth_deg: float = 1.0,
    refine_half_deg: float = 2.0,
    lobe_frac: float = 0.0,
    square: bool = True,
    compensate_psf: bool = False,
    tie_ratio: float = 1.0,
    along_slopes: tuple[float, ...] = (),
    along_frac: float = 0.0,
) -> SpectralOrientation:
    """Dominant one-sided line orientation inside ``window`` from the antisymmetric power spectrum.

    The beam runs vertically, so everything the scanner adds (speckle, the point-spread
    function's lateral smear, reverberation, horizontal bands) is mirror-symmetric about the
    vertical axis in expectation: its power at ``(fx, fy)`` equals its power at ``(fx, -fy)``.
    Fascicles are not: they all lean one way. The difference ``P(fx, fy) - P(fx, -fy)`` keeps
    the fascicles' spoke and cancels the symmetric floor, however anisotropic it is, so a
    broad near-horizontal lobe of speckle can neither win the peak search nor drag the estimate
    towards the horizontal. The peak is placed on the contrast
    ``(P(a) - P(-a)) / (P(a) + P(-a))`` of the angular profiles (relative noise is the same at
    every angle, so a weak spoke on a quiet floor counts as much as a strong one on a loud
    floor; peaks of nearly equal contrast are a tie, won by a clearly larger one-sided power:
    ``tie_ratio``), then refined as the mean angle of the positive antisymmetric power about it.

    Parameters
    ----------
    image : ndarray, shape (rows, cols), float
        Angles are measured in its pixels, screen frame (y down, counter-clockwise positive).
    window : ndarray, shape (rows, cols)
        Non-negative weights (an apodised mask of the muscle band); the image's weighted mean
        is taken out before the transform.
    min_angle_rad, max_angle_rad : float
        Range of ``|angle|`` searched (the fascicles' plausible range), radians; the result is
        clipped to it.
    sign : {+1, -1} or None
        Fix the direction (+1 rising right); None decides from the spectrum.
    r_lo, r_hi : float
        Radial band of spatial frequencies used, cycles per pixel.
    bin_deg : float
        Width of the angle bins, degrees.
    smooth_deg : float
        Gaussian smoothing of the angular profiles, degrees.
    refine_half_deg : float
        Half-width about the peak over which the angle is refined, degrees.
    square : bool
        Pad to a square transform (isotropic angular resolution); False pads each axis on its
        own, cheaper for thin layers.
    compensate_psf : bool
        Divide the lateral excess blur of the point-spread function, measured from the region's
        speckle, out of the spectrum before the angle is placed, within ``refine_half_deg`` of the
        plain peak (see the module notes); the
        direction, ``sharpness`` and ``direction_margin`` stay those of the plain spectrum.
    lobe_frac : float
        0..1: the angle is the mean of the one-sided power over the peak's whole lobe, the
        contiguous same-signed angles whose contrast stays above ``lobe_frac`` of the peak's
        (widened by ``refine_half_deg``); 0: over ``refine_half_deg`` about the peak only.
    tie_ratio : float
        0..1: peaks of the winning sign whose contrast is at least this share of the best are
        a tie, which one with clearly more one-sided power wins (by more than the same
        ratio); 1: the best contrast alone.
    along_slopes, along_frac : tuple of float, float
        Angles whose tangent differs from one of ``along_slopes`` (tangents of screen angles) by
        less than ``along_frac`` of their own are left out of the search: lines running along
        those (an aponeurosis's own lamination).

    Returns
    -------
    SpectralOrientation
        ``direction_margin`` is the best contrast of the winning sign (0..1: 0 when the two
        mirror angles carry the same power, 1 when all of it is on the winning side);
        ``runner_up_contrast`` the contrast of the best other peak more than ``2 * refine_half_deg`` away, of either
        sign (how close a second orientation came), ``opposite_contrast`` that of the best peak
        of the other sign (how close the other direction came); ``sharpness`` the peak's one-sided excess
        over the profile's median, relative to that median; ``profile`` the symmetric angular
        power profile on ``angles_rad``. ``angle_rad`` is NaN (and the scores 0) when the
        window sums to zero or no one-sided peak (of the given ``sign``) lies in the range;
        ``opposite_contrast`` then tells how strong the other sign's peak was.

    Raises
    ------
    ValueError
        ``image`` is not 2-D, or ``window`` does not broadcast to its shape.

    Examples
    --------
    >>> img = np.zeros((128, 128), np.float32)
    >>> for c in range(-200, 200, 9):
    ...     _ = cv2.line(img, (0, 127 - c), (127, 127 - c - 53), 1.0, 1)
    >>> est = spectral_orientation(img, np.ones_like(img), min_angle_rad=0.05, max_angle_rad=1.3)
    >>> abs(math.degrees(est.angle_rad) - math.degrees(math.atan(53 / 127))) < 0.5
    True
    >>> mirrored = spectral_orientation(img[:, ::-1].copy(), np.ones_like(img), min_angle_rad=0.05,
    ...                                 max_angle_rad=1.3)
    >>> bool(abs(mirrored.angle_rad + est.angle_rad) < 1e-6)
    True
    """
    rows, cols = image.shape
    wsum = float(window.sum())
    if wsum <= 0:
        return SpectralOrientation(float("nan"), 0.0, 0.0, np.empty(0), np.empty(0))
    mean = float((image * window).sum()) / wsum
    v = ((image - mean) * window).astype(np.float32)

    # square sampling keeps the angular resolution isotropic; a few fixed sizes keep the
    # frequency-grid cache small
    def size(k: int) -> int:
        return next((v for v in _SIZES if v >= k), cv2.getOptimalDFTSize(k))

    n_r, n_c = (size(max(rows, cols)),) * 2 if square else (size(rows), size(cols))
    # scipy's FFT: numpy's takes 8x longer on the square power-of-two sizes (256: 1.4 ms
    # against 0.16 ms), the same transform to float32 rounding
    spec = scipy.fft.rfft2(v, s=(n_r, n_c))
    idx, mirror, a_deg, b, counts, centres, rw, fx2, shell = _grid(n_r, n_c, r_lo, r_hi, bin_deg)
    flat = spec.ravel()
    z, zm = flat[idx], flat[mirror]
    p_sym = (z.real * z.real + z.imag * z.imag) * rw
    p_anti = p_sym - (zm.real * zm.real + zm.imag * zm.imag) * rw
    sigma_bins = smooth_deg / bin_deg
    prof = _profile(p_sym, b, counts, sigma_bins)
    prof_anti = _profile(p_anti, b, counts, sigma_bins)
    # the angle bins are symmetric about 0: reversing a profile mirrors it
    contrast = prof_anti / np.maximum(prof + prof[::-1], 1e-30)
    lo, hi = math.degrees(min_angle_rad), math.degrees(max_angle_rad)
    in_range = (np.abs(centres) >= lo) & (np.abs(centres) <= hi)
    if along_slopes:
        t = np.tan(np.radians(centres))
        for slope in along_slopes:
            in_range &= ~(np.abs(t - slope) < along_frac * np.abs(t))
    # interior local maxima only: a profile rising to the range's edge holds no peak there
    peak = np.zeros(centres.size, bool)
    peak[1:-1] = (contrast[1:-1] >= contrast[:-2]) & (contrast[1:-1] > contrast[2:])
    peaks = in_range & peak & (contrast > 0)
    side = peaks if sign is None else peaks & (np.sign(centres) == sign)
    if not side.any():
        # nothing leans this way (a given sign the image contradicts): say how strong the other was
        other = peaks & (np.sign(centres) == -sign) if sign is not None else peaks
        opp = float(contrast[other].max()) if other.any() else 0.0
        return SpectralOrientation(float("nan"), 0.0, 0.0, np.radians(centres), prof, opposite_contrast=opp)
    best = int(np.flatnonzero(side)[np.argmax(contrast[side])])
    i = _tie_winner(best, contrast, prof_anti, centres, side, tie_ratio, in_range, lobe_frac)
    theta = float(centres[i])
    sgn = 1 if theta > 0 else -1
    others = peaks & (np.abs(centres - theta) > 2 * refine_half_deg)
    runner = float(contrast[others].max()) if others.any() else 0.0
    opposite = peaks & (np.sign(centres) != sgn)
    opp = float(contrast[opposite].max()) if opposite.any() else 0.0
    floor = float(np.median(prof[in_range]))
    sharp = max(float(prof_anti[i]), 0.0) / max(floor, 1e-30)
    if compensate_psf:
        slope = float(np.clip(lateral_blur_slope(p_sym, a_deg, fx2, shell, exclude_deg=theta), 0.0, _PSF_MAX_SLOPE))
        p_anti = p_anti * np.exp(slope * fx2)
        near = in_range & (np.sign(centres) == sgn) & (np.abs(centres - theta) <= refine_half_deg)
        comp = _profile(p_anti, b, counts, sigma_bins)
        theta = float(centres[int(np.flatnonzero(near)[np.argmax(comp[near])])])
    # the peak's lobe: the contiguous same-signed angles whose contrast stays above lobe_frac of
    # the peak's (two fascicle populations a few degrees apart merge into one mean)
    span_lo, span_hi = theta, theta
    if lobe_frac > 0:
        a0, a1 = _lobe(prof_anti if not compensate_psf else comp, centres, in_range,
                       int(np.argmin(np.abs(centres - theta))), lobe_frac)
        span_lo, span_hi = float(centres[a0]), float(centres[a1])
    # sub-bin refinement: the mean angle of the one-sided power about the peak (no floor to
    # subtract: the antisymmetric spectrum has none)
    for _ in range(3):
        i0, i1 = np.searchsorted(a_deg, (min(theta, span_lo) - refine_half_deg, max(theta, span_hi) + refine_half_deg))
        ww = np.maximum(p_anti[i0:i1], 0.0)
        tot = float(ww.sum())
        if tot <= 0:
            break
        theta = float((a_deg[i0:i1] * ww).sum() / tot)
    theta = float(np.clip(abs(theta), lo, hi)) * sgn
    return SpectralOrientation(
        angle_rad=math.radians(theta),
        sharpness=sharp,
        direction_margin=float(np.clip(contrast[best], 0.0, 1.0)),
        angles_rad=np.radians(centres),
        profile=prof,
        runner_up_contrast=runner,
        opposite_contrast=opp,
    )
