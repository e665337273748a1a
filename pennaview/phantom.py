"""Synthetic B-mode images of a pennate muscle with exactly known architecture.

A phantom is drawn in the analysis frame (fascicles rising to the right) and mirrored when the
fascicles should rise to the left. It holds what makes real images hard: laterally elongated
multiplicative (Rayleigh) speckle, a skin line and subcutaneous layers above, two thick bright
aponeurosis bands, many thin bright fascicle streaks of finite length between them, a second
muscle with other fascicles below the deep aponeurosis, blur and depth attenuation. With
``psf_px`` the tissue and its speckle are imaged alike through one anisotropic point-spread
function instead, as a scanner does (slower; short fascicle fragments then look flatter).

Examples
--------
>>> ph = make_phantom(fascicle_angle_deg=25.0, seed=2)
>>> ph.pixels.shape, ph.pixels.dtype.name
((480, 560), 'float32')
>>> round(math.degrees(ph.truth.pennation_angle_rad), 6)
25.0
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace

import cv2
import numpy as np
from scipy.special import erf

from pennaview.measurement.geometry import line_fit, representative_fascicle
from pennaview.measurement.result import Rise
from pennaview.types import Roi

__all__ = ["Phantom", "PhantomTruth", "make_phantom", "phantom_frames", "sweep_angles", "stretched_loop", "lag_frames"]

_SUPERSAMPLE = 4


def _band_px(rows: int) -> float:
    """Width of an aponeurosis band for an image of ``rows`` rows, pixels."""
    return max(6.0, 0.035 * rows)


@dataclass(frozen=True)
class PhantomTruth:
    """The phantom's architecture, with the quantities of a :class:`Measurement`.

    Angles in radians in the analysis frame; lengths in pixels; thickness is vertical at the
    region's horizontal centre; the aponeurosis lines are the bright bands' muscle-side (inner)
    edges, where a careful observer draws them.

    Attributes
    ----------
    fascicle_angle_rad : float
        Fascicle angle against the horizontal (positive).
    superficial_angle_rad, deep_angle_rad : float
        Aponeurosis angles, counter-clockwise positive.
    pennation_angle_rad : float
        ``fascicle_angle_rad - deep_angle_rad``.
    thickness_px : float
        Vertical distance between the aponeurosis lines at the horizontal centre.
    fascicle_length_px : float
        The representative fascicle's length between the aponeurosis lines (NaN when it
        does not meet both).
    rise : Rise
        Direction of the fascicles on screen.
    roi : Roi
        The whole image.
    superficial_y_px, deep_y_px : float
        The aponeurosis lines' ``y`` at the horizontal centre.
    """

    fascicle_angle_rad: float
    superficial_angle_rad: float
    deep_angle_rad: float
    pennation_angle_rad: float
    thickness_px: float
    fascicle_length_px: float
    rise: Rise
    roi: Roi
    superficial_y_px: float
    deep_y_px: float


@dataclass(frozen=True)
class Phantom:
    """A synthetic image and its known architecture.

    Attributes
    ----------
    pixels : ndarray, shape (rows, cols), float32
        The B-mode image, 0..1.
    truth : PhantomTruth
    """

    pixels: np.ndarray
    truth: PhantomTruth


@dataclass(frozen=True)
class _Layout:
    rows: int
    cols: int
    xc: float
    ys: float
    yd: float
    tan_s: float  # screen slope dy/dx in the analysis-frame drawing (y down)
    tan_d: float
    streaks: np.ndarray  # (n, 5): centre x, centre y, length, width, brightness
    deep_streaks: np.ndarray
    sub_lines: np.ndarray  # (k, 3): y, width, brightness
    band_px: float


def _layout(rng: np.random.Generator, shape, thickness_px, sup_angle, deep_angle, superficial_y_px, density,
            length_px=None) -> _Layout:
    rows, cols = int(shape[0]), int(shape[1])
    xc = 0.5 * (cols - 1)
    ys = float(superficial_y_px) if superficial_y_px is not None else 0.2 * rows
    yd = ys + float(thickness_px)
    # fascicle streak centres: uniform over the band (drawn wide so they fill it when rotated)
    area = cols * thickness_px
    n = max(20, int(density * area / 400.0))
    cx = rng.uniform(-0.3 * cols, 1.3 * cols, n)
    cy = rng.uniform(ys - 0.2 * thickness_px, yd + 0.2 * thickness_px, n)
    length = (rng.uniform(0.25, 0.9, n) * max(thickness_px, 60.0) if length_px is None
              else rng.uniform(length_px[0], length_px[1], n))
    width = rng.uniform(1.2, 2.6, n)
    bright = rng.uniform(0.35, 1.0, n)
    streaks = np.column_stack([cx, cy, length, width, bright])
    m = max(10, n // 3)
    below = max(rows - yd, 1.0)
    deep_streaks = np.column_stack([
        rng.uniform(-0.2 * cols, 1.2 * cols, m),
        rng.uniform(yd, yd + below + 20, m),
        rng.uniform(30, 120, m),
        rng.uniform(1.2, 2.4, m),
        rng.uniform(0.2, 0.6, m),
    ])
    k = 4
    sub_lines = np.column_stack([
        np.sort(rng.uniform(0.1 * ys, 0.65 * ys, k)),
        rng.uniform(1.0, 2.5, k),
        rng.uniform(0.15, 0.4, k),
    ])
    return _Layout(rows, cols, xc, ys, yd, -math.tan(sup_angle), -math.tan(deep_angle),
                   streaks, deep_streaks, sub_lines, band_px=_band_px(rows))


def _speckle(rng: np.random.Generator, shape) -> tuple[np.ndarray, np.ndarray]:
    """Two correlated Gaussian fields (real, imaginary) whose magnitude is Rayleigh speckle."""
    re = rng.standard_normal(shape).astype(np.float32)
    im = rng.standard_normal(shape).astype(np.float32)
    return re, im


def _speckle_magnitude(re: np.ndarray, im: np.ndarray) -> np.ndarray:
    # laterally elongated speckle, as the beam is wider than the pulse is long
    f_re = cv2.GaussianBlur(re, (0, 0), sigmaX=2.2, sigmaY=0.9)
    f_im = cv2.GaussianBlur(im, (0, 0), sigmaX=2.2, sigmaY=0.9)
    mag = np.sqrt(f_re * f_re + f_im * f_im)
    return mag / max(float(mag.mean()), 1e-9)


def _render(lay: _Layout, fascicle_angle: float, speckle: np.ndarray | tuple[np.ndarray, np.ndarray], noise: float,
            blur_px: float, psf_px: tuple[float, float] | None = None) -> np.ndarray:
    rows, cols, s = lay.rows, lay.cols, _SUPERSAMPLE
    canvas = np.zeros((rows * s, cols * s), np.uint8)
    # fascicles rise to the right: screen direction (cos a, -sin a)
    dx, dy = math.cos(fascicle_angle), -math.sin(fascicle_angle)
    lines = [canvas.copy() for _ in range(4)]  # four brightness levels, then weighted sum
    levels = np.array([0.4, 0.6, 0.8, 1.0])
    for cx, cy, length, width, bright in lay.streaks:
        h = 0.5 * length
        p1 = (int(round((cx - h * dx) * s)), int(round((cy - h * dy) * s)))
        p2 = (int(round((cx + h * dx) * s)), int(round((cy + h * dy) * s)))
        li = int(np.argmin(np.abs(levels - bright)))
        cv2.line(lines[li], p1, p2, 255, max(1, int(round(width * s))), lineType=cv2.LINE_8)
    # the second muscle: shallower fascicles rising the other way
    da = math.radians(8.0)
    ddx, ddy = -math.cos(da), -math.sin(da)
    deep_canvas = canvas.copy()
    for cx, cy, length, width, bright in lay.deep_streaks:
        h = 0.5 * length
        p1 = (int(round((cx - h * ddx) * s)), int(round((cy - h * ddy) * s)))
        p2 = (int(round((cx + h * ddx) * s)), int(round((cy + h * ddy) * s)))
        cv2.line(deep_canvas, p1, p2, int(255 * bright), max(1, int(round(width * s))), lineType=cv2.LINE_8)

    def down(a: np.ndarray) -> np.ndarray:
        return cv2.resize(a, (cols, rows), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0

    fas = sum(lv * down(c) for lv, c in zip(levels, lines))
    deep_tex = down(deep_canvas)
    y = np.arange(rows, dtype=np.float32)[:, None]
    x = np.arange(cols, dtype=np.float32)[None, :]
    y_s = lay.ys + lay.tan_s * (x - lay.xc)
    y_d = lay.yd + lay.tan_d * (x - lay.xc)
    w = lay.band_px
    # the aponeurosis lines are the bands' muscle-side (inner) edges: the superficial band lies
    # above its line, the deep band below its line; fascicles fill the space between the lines
    inside = np.clip((y - y_s) / 2.0 + 0.5, 0, 1) * np.clip((y_d - y) / 2.0 + 0.5, 0, 1)
    below = np.clip((y - y_d - w) / 2.0 + 0.5, 0, 1)
    img = 0.2 + 0.55 * np.minimum(fas, 1.0) * inside + 0.35 * deep_tex * below
    # aponeuroses: thick bright bands, a box of width w smoothed by a Gaussian of w/6, whose
    # half-level crossings are exactly the box's edges
    img += 0.9 * (_box(y, y_s - w, y_s, w / 6.0) + _box(y, y_d, y_d + w, w / 6.0))
    # skin and subcutaneous layers: near-horizontal bright lines above the superficial band
    img += 0.6 * np.exp(-0.5 * ((y - 0.03 * rows) / 2.0) ** 2)
    for yl, wl, bl in lay.sub_lines:
        img += bl * np.exp(-0.5 * ((y - yl) / wl) ** 2) * np.ones_like(x)
    img = img.astype(np.float32)
    if psf_px is None:
        img = cv2.GaussianBlur(img, (0, 0), sigmaX=blur_px, sigmaY=blur_px)
        # multiplicative speckle of strength `noise`
        img = img * ((1.0 - noise) + noise * speckle)
    else:
        # the scanner's physics: the tissue's echoes from random scatterers, tissue and speckle
        # imaged alike through one point-spread function (lateral, axial widths)
        sx, sy = psf_px
        re, im = speckle
        f_re = cv2.GaussianBlur(img * re, (0, 0), sigmaX=sx, sigmaY=sy)
        f_im = cv2.GaussianBlur(img * im, (0, 0), sigmaX=sx, sigmaY=sy)
        echo = np.sqrt(f_re * f_re + f_im * f_im)
        tissue = cv2.GaussianBlur(img, (0, 0), sigmaX=sx, sigmaY=sy)
        img = (1.0 - noise) * tissue + noise * echo * (float(tissue.mean()) / max(float(echo.mean()), 1e-9))
    # depth attenuation
    img *= np.exp(-0.9 * y / rows)
    img = img / max(float(np.quantile(img, 0.999)), 1e-6)
    return np.clip(img, 0.0, 1.0).astype(np.float32)


def _box(y: np.ndarray, lo: np.ndarray, hi: np.ndarray, sigma: float) -> np.ndarray:
    """A unit box on ``[lo, hi]`` smoothed by a Gaussian of ``sigma`` (closed form)."""
    k = 1.0 / (math.sqrt(2.0) * sigma)
    return (0.5 * (erf((y - lo) * k) - erf((y - hi) * k))).astype(np.float32)


def _truth(lay: _Layout, fascicle_angle: float, sup_angle: float, deep_angle: float, rise: Rise) -> PhantomTruth:
    roi = Roi(0, 0, lay.cols, lay.rows)
    # geometry in the analysis frame equals the screen frame of the unmirrored drawing
    s = line_fit(x_centre_px=lay.xc, y_centre_px=lay.ys, slope=lay.tan_s, rise=Rise.RIGHT)
    d = line_fit(x_centre_px=lay.xc, y_centre_px=lay.yd, slope=lay.tan_d, rise=Rise.RIGHT)
    rep = representative_fascicle(s, d, fascicle_angle_rad=fascicle_angle, rise=Rise.RIGHT, x_px=lay.xc)
    length = rep[0] if rep is not None else float("nan")
    return PhantomTruth(
        fascicle_angle_rad=fascicle_angle,
        superficial_angle_rad=sup_angle,
        deep_angle_rad=deep_angle,
        pennation_angle_rad=fascicle_angle - deep_angle,
        thickness_px=lay.yd - lay.ys,
        fascicle_length_px=length,
        rise=rise,
        roi=roi,
        superficial_y_px=lay.ys,
        deep_y_px=lay.yd,
    )


def _check(shape, fascicle_angle_deg, thickness_px, noise, superficial_y_px) -> None:
    if len(shape) != 2 or min(shape) < 64:
        raise ValueError(f"`shape` must be (rows, cols) of at least 64x64, got {shape!r}")
    if not 0.5 <= fascicle_angle_deg <= 85.0:
        raise ValueError(f"`fascicle_angle_deg` must lie in 0.5..85, got {fascicle_angle_deg!r}")
    ys = 0.2 * shape[0] if superficial_y_px is None else superficial_y_px
    limit = shape[0] - ys - _band_px(shape[0]) - 10
    if not 10 <= thickness_px <= limit:
        raise ValueError(
            f"`thickness_px` must leave the deep aponeurosis inside the image (10..{limit:.0f}), "
            f"got {thickness_px!r}"
        )
    if not 0.0 <= noise <= 1.0:
        raise ValueError(f"`noise` must lie in 0..1, got {noise!r}")


def make_phantom(
    *,
    shape: tuple[int, int] = (480, 560),
    fascicle_angle_deg: float = 20.0,
    superficial_angle_deg: float = 0.0,
    deep_angle_deg: float = 0.0,
    thickness_px: float = 250.0,
    rise: Rise = Rise.RIGHT,
    noise: float = 0.3,
    seed: int = 0,
    superficial_y_px: float | None = None,
    blur_px: float = 1.0,
    fascicle_density: float = 1.0,
    fascicle_length_px: tuple[float, float] | None = None,
    psf_px: tuple[float, float] | None = None,
) -> Phantom:
    """A synthetic B-mode image of a pennate muscle with known architecture.

    Parameters
    ----------
    shape : (rows, cols)
    fascicle_angle_deg : float
        Fascicle angle against the horizontal, analysis frame (always positive).
    superficial_angle_deg, deep_angle_deg : float
        Aponeurosis angles, analysis frame, counter-clockwise positive.
    thickness_px : float
        Vertical distance between the aponeurosis lines (the bands' inner edges) at the
        horizontal centre.
    rise : Rise
        Direction of the fascicles on screen.
    noise : float
        Speckle strength, 0 (none) .. 1 (fully developed).
    seed : int
        Random seed of the layout and the speckle.
    superficial_y_px : float, optional
        Superficial aponeurosis line's ``y`` at the centre; default 20 % of the height.
    blur_px : float
        Gaussian blur (the system's point spread), pixels.
    fascicle_density : float
        Relative number of fascicle streaks.
    fascicle_length_px : (shortest, longest), optional
        Range of the streaks' lengths; default 25-90 % of the thickness (at least 60 px).
    psf_px : (lateral, axial), optional
        Image tissue and speckle alike through a Gaussian point-spread function of these
        widths (standard deviations, pixels), as a scanner does: echoes of random scatterers
        weighted by the tissue's reflectivity, whose magnitude is the speckle. Default: the
        cheaper model, a blur of ``blur_px`` and multiplicative laterally elongated speckle.

    Returns
    -------
    Phantom

    Raises
    ------
    ValueError
        ``shape`` smaller than 64x64, ``fascicle_angle_deg`` outside 0.5..85, a deep
        aponeurosis outside the image, ``noise`` outside 0..1, or a malformed ``psf_px`` or
        ``fascicle_length_px``.

    Examples
    --------
    >>> ph = make_phantom(fascicle_angle_deg=30.0, rise=Rise.LEFT, deep_angle_deg=-3.0)
    >>> ph.truth.rise.value, round(math.degrees(ph.truth.pennation_angle_rad), 6)
    ('left', 33.0)
    """
    _check(shape, fascicle_angle_deg, thickness_px, noise, superficial_y_px)
    if psf_px is not None and not (len(psf_px) == 2 and min(psf_px) > 0):
        raise ValueError(f"`psf_px` must be two positive widths (lateral, axial), got {psf_px!r}")
    if fascicle_length_px is not None and not (len(fascicle_length_px) == 2
                                               and 0 < fascicle_length_px[0] <= fascicle_length_px[1]):
        raise ValueError(f"`fascicle_length_px` must be (shortest, longest) with 0 < shortest <= longest, "
                         f"got {fascicle_length_px!r}")
    rng = np.random.default_rng(seed)
    a, b, g = (math.radians(v) for v in (fascicle_angle_deg, superficial_angle_deg, deep_angle_deg))
    lay = _layout(rng, shape, thickness_px, b, g, superficial_y_px, fascicle_density, fascicle_length_px)
    re, im = _speckle(rng, (lay.rows, lay.cols))
    img = _render(lay, a, _speckle_magnitude(re, im) if psf_px is None else (re, im), noise, blur_px, psf_px)
    if rise is Rise.LEFT:
        img = np.ascontiguousarray(img[:, ::-1])
    return Phantom(pixels=img, truth=_truth(lay, a, b, g, Rise(rise)))


def phantom_frames(
    fascicle_angles_deg: Sequence[float],
    *,
    thickness_px: float | Sequence[float] = 250.0,
    shape: tuple[int, int] = (480, 560),
    superficial_angle_deg: float = 0.0,
    deep_angle_deg: float = 0.0,
    rise: Rise = Rise.RIGHT,
    noise: float = 0.3,
    seed: int = 0,
    decorrelation: float = 0.2,
    blur_px: float = 1.0,
) -> Iterator[Phantom]:
    """A cine loop with a known fascicle-angle trajectory (one :class:`Phantom` per frame).

    The layout (fascicle positions, layers) stays; the fascicles turn about their centres; each
    frame's speckle is the previous one's partly renewed (``decorrelation`` 0 = frozen,
    1 = independent).

    Parameters
    ----------
    fascicle_angles_deg : sequence of float
        Fascicle angle of every frame.
    thickness_px : float or sequence of float
        Thickness, fixed or per frame (same length as the angles).
    shape, superficial_angle_deg, deep_angle_deg, rise, noise, seed, blur_px
        As in :func:`make_phantom`.
    decorrelation : float
        Share of each frame's speckle renewed from the previous frame's, 0..1.

    Yields
    ------
    Phantom
        One per angle, in order.

    Raises
    ------
    ValueError
        ``thickness_px`` of another length than the angles, ``decorrelation`` outside 0..1, or
        a frame :func:`make_phantom` would refuse; raised when the first frame is asked for.

    Examples
    --------
    >>> frames = list(phantom_frames([20.0, 21.0, 22.0], seed=1))
    >>> [round(math.degrees(f.truth.fascicle_angle_rad), 6) for f in frames]
    [20.0, 21.0, 22.0]
    """
    angles = [float(v) for v in fascicle_angles_deg]
    if np.ndim(thickness_px) == 0:
        thick = [float(thickness_px)] * len(angles)  # type: ignore[arg-type]
    else:
        thick = [float(v) for v in thickness_px]  # type: ignore[union-attr]
        if len(thick) != len(angles):
            raise ValueError(
                f"`thickness_px` has {len(thick)} values but `fascicle_angles_deg` has {len(angles)}"
            )
    if not 0.0 <= decorrelation <= 1.0:
        raise ValueError(f"`decorrelation` must lie in 0..1, got {decorrelation!r}")
    for a_deg, t in zip(angles, thick):
        _check(shape, a_deg, t, noise, None)
    rng = np.random.default_rng(seed)
    b, g = math.radians(superficial_angle_deg), math.radians(deep_angle_deg)
    base = _layout(rng, shape, max(thick), b, g, None, 1.0)
    re, im = _speckle(rng, (base.rows, base.cols))
    keep = math.sqrt(1.0 - decorrelation**2)
    for i, (a_deg, t) in enumerate(zip(angles, thick)):
        if i:
            nre, nim = _speckle(rng, (base.rows, base.cols))
            re = keep * re + decorrelation * nre
            im = keep * im + decorrelation * nim
        # the deep aponeurosis moves with the thickness; the streaks stay (clipped to the band)
        lay = replace(base, yd=base.ys + t)
        a = math.radians(a_deg)
        img = _render(lay, a, _speckle_magnitude(re, im), noise, blur_px)
        if rise is Rise.LEFT:
            img = np.ascontiguousarray(img[:, ::-1])
        yield Phantom(pixels=img, truth=_truth(lay, a, b, g, Rise(rise)))


def sweep_angles(frame_rate_hz: float, sweep_s: float, *, low_deg: float = 12.0, high_deg: float = 50.0,
                 hold_s: float = 0.3) -> np.ndarray:
    """A contraction's fascicle-angle trajectory: hold, one raised-cosine cycle, hold.

    The cycle goes ``low -> high -> low`` in ``sweep_s``.

    Parameters
    ----------
    frame_rate_hz : float
        Frames per second.
    sweep_s : float
        Duration of the whole rise and fall, seconds. The rise then takes ``sweep_s / 2`` and is
        fastest at its middle, ``pi / 2`` times its mean rate.
    low_deg, high_deg : float
        The resting and the peak angle.
    hold_s : float
        Rest before and after, seconds.

    Returns
    -------
    ndarray, shape (n,)
        Degrees, one per frame; the peak is at frame ``round(hold_s * fps) + n_sweep // 2``.

    Raises
    ------
    ValueError
        ``frame_rate_hz`` or ``sweep_s`` not positive, or ``hold_s`` negative.

    Examples
    --------
    >>> a = sweep_angles(30.0, 1.14)  # 12 -> 50 deg in 0.57 s: 20 deg in 0.3 s on average
    >>> len(a), float(a.min()), round(float(a.max()), 1)
    (52, 12.0, 50.0)
    """
    if not (frame_rate_hz > 0 and sweep_s > 0 and hold_s >= 0):
        raise ValueError("`frame_rate_hz` and `sweep_s` must be positive and `hold_s` not negative")
    n_hold, n_sweep = int(round(hold_s * frame_rate_hz)), int(round(sweep_s * frame_rate_hz))
    t = np.arange(n_sweep) / frame_rate_hz
    sweep = low_deg + (high_deg - low_deg) * (1.0 - np.cos(2.0 * np.pi * t / sweep_s)) / 2.0
    return np.concatenate([np.full(n_hold, low_deg), sweep, np.full(n_hold, low_deg)])


def stretched_loop(pixels: np.ndarray, roi: Roi, n_frames: int, *, stretch_max: float = 2.2,
                   ) -> tuple[list[np.ndarray], Roi, np.ndarray]:
    """A cine loop made from one real image whose fascicles steepen frame by frame.

    As in a contraction: frame ``k`` is the image with its aspect ratio changed by ``s_k`` (from
    1 to ``stretch_max``), so that a line at ``alpha`` turns to ``atan(s_k tan alpha)``.

    The aspect is changed by compressing the image horizontally by ``1 / s_k`` about the region's
    centre (the same as stretching it vertically by ``s_k`` and rescaling by ``1 / s_k``), so every
    frame keeps the image's size and depth. The region analysed in every frame is the region's
    middle ``1 / stretch_max`` of its width, full height: it holds the same tissue throughout.

    Parameters
    ----------
    pixels : ndarray, shape (rows, cols)
    roi : Roi
        The muscle's region in ``pixels``.
    n_frames : int
        Frames of the loop (at least 2).
    stretch_max : float
        The last frame's ``s`` (greater than 1).

    Returns
    -------
    frames : list of ndarray, each shaped like ``pixels``
    region : Roi
        The region to analyse in every frame.
    stretch : ndarray, shape (n_frames,)
        ``s_k`` of every frame.

    Raises
    ------
    ValueError
        ``n_frames`` below 2 or ``stretch_max`` not above 1.

    Examples
    --------
    >>> img = np.random.default_rng(0).random((100, 120)).astype(np.float32)
    >>> frames, region, s = stretched_loop(img, Roi(10, 10, 100, 80), 5, stretch_max=2.0)
    >>> len(frames), region.as_text(), s.tolist()
    (5, '35,10,50,80', [1.0, 1.25, 1.5, 1.75, 2.0])
    """
    if n_frames < 2 or not stretch_max > 1:
        raise ValueError("`n_frames` must be at least 2 and `stretch_max` greater than 1")
    xc = roi.x + roi.w / 2.0
    stretch = 1.0 + (stretch_max - 1.0) * np.arange(n_frames) / (n_frames - 1)
    rows, cols = pixels.shape
    src = np.asarray(pixels, np.float32)
    frames = []
    for s in stretch:
        # resized by area (no aliasing of the speckle), placed so that x = xc stays put
        narrow = cv2.resize(src, (max(1, int(round(cols / s))), rows), interpolation=cv2.INTER_AREA)
        frame = np.zeros_like(src)
        x0 = int(round(xc - xc / s))
        frame[:, x0:x0 + narrow.shape[1]] = narrow[:, : cols - x0]
        frames.append(frame)
    w = max(8, int(roi.w / stretch_max))
    return frames, Roi(int(round(xc - w / 2.0)), roi.y, w, roi.h), stretch


def lag_frames(values: np.ndarray, truth: np.ndarray, *, reach: int = 4) -> float:
    """How many frames a tracked series runs behind its known truth (negative: ahead).

    The shift that lays ``values`` best over ``truth`` (least mean squared difference over
    integer shifts up to ``reach`` frames, refined by a parabola through the best three).

    Parameters
    ----------
    values, truth : ndarray, shape (n,)
        The tracked series and the truth, one value per frame (NaN in ``values`` is skipped).
    reach : int
        Largest shift tried, frames.

    Returns
    -------
    float
        The lag, frames (positive: ``values`` late).

    Examples
    --------
    >>> truth = sweep_angles(30.0, 1.14)
    >>> round(lag_frames(np.roll(truth, 2), truth), 1)
    2.0
    """
    v, z = np.asarray(values, dtype=float), np.asarray(truth, dtype=float)
    n = len(z)
    cost = [float(np.nanmean((v[max(d, 0): n + min(d, 0)] - z[max(-d, 0): n - max(d, 0)]) ** 2))
            for d in range(-reach, reach + 1)]
    i = int(np.argmin(cost))
    if 0 < i < len(cost) - 1:
        c0, c1, c2 = cost[i - 1], cost[i], cost[i + 1]
        den = c0 - 2.0 * c1 + c2
        return float(i - reach + (0.5 * (c0 - c2) / den if den > 0 else 0.0))
    return float(i - reach)
