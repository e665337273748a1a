"""The image motion between consecutive frames, as a deformation of the muscle band.

UltraTimTrack (Van der Zee et al.) follows fascicles by combining a per-frame Hough estimate with
the optical flow between frames: the flow knows how the tissue moved from one frame to the next
(precise, but it drifts and fails on decorrelated speckle), the per-frame estimate where the
fascicles are (noisy, but it never drifts). This module gives the first half; the smoother
(:func:`pennaview.cine.tracking.smooth_series`, ``increments``) combines the two.

How the motion of a frame pair is measured (:func:`frame_motion`):

1. Both frames' regions at the measurement's working resolution (the same ``to_working`` the
   measurement uses), as 8-bit images.
2. Dense optical flow from the earlier to the later frame, OpenCV's DIS (Kroeger et al. 2016) at
   its ``ULTRAFAST`` preset, refined down to half the working resolution
   (``FlowParams.finest_scale``), its 8 px patches 6 px apart. Measured on real labelled images steepened frame by frame (the
   benchmark's loops, 23 frame pairs each, 11 images): the fitted horizontal strain was off by
   0.0015 (of 0.05 per frame) with ``ULTRAFAST`` in 0.47 ms a pair, by 0.0002 with ``MEDIUM`` in
   4-8 ms, Farneback 0.0009 in 20 ms. ``ULTRAFAST`` stops at a quarter of the working
   resolution, where the fine speckle of a high-frequency probe is no longer resolved: on the
   gm-philips images it saw 25 % less strain than there was (other sets 4-6 %); refined to half
   the resolution 4 % (other sets under 1 %), for about 0.6 ms more a pair; to full resolution
   2 % for 2.5 ms more.
3. A robust affine fit ``u(x) = c + G x`` of the flow over the muscle band (between the two
   aponeurosis lines, their own bright bands and the region's border left out), reweighted once
   so that flow vectors far off the fit (a vessel, a shadow, a patch that lost its match) do not
   pull it. ``F = I + G`` is the deformation gradient: a material line along ``d`` turns to
   ``F d``.
4. How far the fit explains the change: the correlation, over the band, of the later frame
   with the earlier one warped by the fitted map. Speckle that decorrelated (probe lifted,
   out-of-plane motion, a frame of noise) gives a low correlation, and its motion is not used.

:func:`line_angle_change`, :func:`thickness_ratio` and :func:`length_ratio` turn ``F`` into the
predicted change of each tracked quantity between the two frames.

Examples
--------
A texture compressed horizontally by 5 % between two frames (a contraction steepens the
fascicles):

>>> import cv2
>>> rng = np.random.default_rng(0)
>>> tex = cv2.GaussianBlur(rng.random((240, 280)).astype(np.float32), (0, 0), 1.5)
>>> warp = np.array([[0.95, 0.0, 0.05 * 140], [0.0, 1.0, 0.0]])
>>> later = cv2.warpAffine(tex, warp, (280, 240), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
>>> mo = frame_motion(working_image(tex, Roi(0, 0, 280, 240)), working_image(later, Roi(0, 0, 280, 240)),
...                   Roi(0, 0, 280, 240))
>>> round(float(mo.gradient[0][0]), 2), round(float(mo.gradient[1][1]), 2), bool(mo.correlation > 0.9)
(0.95, 1.0, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pennaview.types import Roi

__all__ = ["FlowParams", "FrameMotion", "WorkingImage", "working_image", "frame_motion",
           "analysis_gradient", "line_angle_change", "thickness_ratio", "length_ratio"]


@dataclass(frozen=True)
class FlowParams:
    """Options of :func:`frame_motion`; every constant with its reason.

    Attributes
    ----------
    work_size_px : int
        Longer side of the working image the flow is computed on: the measurement's own
        (``MeasureParams.work_size_px``), so the flow sees the texture the Hough estimate sees
        and costs no more than a fraction of it (DIS at 256 px: about 0.5 ms a pair).
    border_work_px : float
        Flow within this distance of the region's border is not fitted: tissue entering the
        region has no match in the earlier frame, and DIS patches (8 px at ``ULTRAFAST``) that
        reach over the border see only part of their content. Two patches. Measured on the
        steepened real loops: the fitted strain's bias fell from 7 % to 3 % of the change by
        leaving out 16 px.
    band_margin : float
        Share of the muscle's thickness left out next to each aponeurosis line: the fit is of the
        muscle (the fascicles' deformation), and the aponeuroses' own bright bands slide against
        it. A tenth of the thickness is about the width of an aponeurosis band.
    min_pixels : int
        Fewest band pixels (working resolution) to fit six affine parameters robustly: a
        10 x 20 px patch, several speckle cells each way.
    huber_k : float
        Flow residuals beyond this many robust standard deviations are downweighted in the
        second pass of the fit (Huber; the usual 95 %-efficiency constant is 1.345, 2 keeps
        more of a good field).
    finest_scale : int
        The finest pyramid level DIS refines to (0 = the working image, 1 = half of it): half,
        where speckle cells of a few working pixels are still resolved (``ULTRAFAST``'s own 2,
        a quarter, loses them; measured above).
    min_correlation : float
        A pair whose warped-earlier-to-later correlation is below this is not used: fully
        developed speckle of the same tissue stays correlated well above 0.5 between frames
        tens of milliseconds apart, and once half of its variance is new the pattern the flow
        followed is no longer the tissue's.

    Examples
    --------
    >>> FlowParams().work_size_px, FlowParams().min_correlation
    (256, 0.5)
    >>> FlowParams(min_correlation=1.5)
    Traceback (most recent call last):
    ...
    ValueError: `min_correlation` must lie in 0..1, got 1.5
    """

    work_size_px: int = 256
    border_work_px: float = 16.0
    band_margin: float = 0.1
    min_pixels: int = 200
    huber_k: float = 2.0
    finest_scale: int = 1
    min_correlation: float = 0.5

    def __post_init__(self) -> None:
        if not (isinstance(self.work_size_px, int) and self.work_size_px >= 16):
            raise ValueError(f"`work_size_px` must be an integer of at least 16, got {self.work_size_px!r}")
        for name in ("border_work_px", "band_margin", "huber_k"):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ValueError(f"`{name}` must be a non-negative number, got {v!r}")
        if not 0.0 <= self.min_correlation <= 1.0:
            raise ValueError(f"`min_correlation` must lie in 0..1, got {self.min_correlation!r}")
        if not (isinstance(self.finest_scale, int) and 0 <= self.finest_scale <= 4):
            raise ValueError(f"`finest_scale` must be an integer 0..4, got {self.finest_scale!r}")
        if self.min_pixels < 6:
            raise ValueError(f"`min_pixels` must be at least 6, got {self.min_pixels!r}")


@dataclass(frozen=True)
class WorkingImage:
    """One frame's region at working resolution, 8-bit, with its scale (what a pair needs).

    Attributes
    ----------
    pixels : ndarray, shape (rows', cols'), uint8
    scale_x, scale_y : float
        Working pixels per image pixel.
    index : int
        The frame's number (a pair is used only for consecutive frames).
    """

    pixels: np.ndarray
    scale_x: float
    scale_y: float
    index: int = -1


@dataclass(frozen=True)
class FrameMotion:
    """The fitted deformation of the muscle band from the previous frame to this one.

    Attributes
    ----------
    gradient : tuple of tuple of float, shape (2, 2)
        ``F = I + grad u`` in screen coordinates (x right, y down, image pixels): a material
        line along ``d`` in the previous frame lies along ``F d`` in this one.
    shift_px : tuple of float
        The fitted displacement (x, y) of the band's centre, image pixels.
    correlation : float
        Correlation over the band of this frame with the previous one warped by the fitted
        map, -1..1: how far the map explains the change (low: decorrelated speckle).
    gradient_sd : float
        Standard error of the entries of ``F`` from the flow's scatter about the fit, with
        one independent flow vector per DIS patch (8 x 8 working pixels): how precisely the
        band's deformation is known (dimensionless, like ``F``).
    pixels : int
        Band pixels (working resolution) the fit used.
    usable : bool
        ``correlation`` reaches ``FlowParams.min_correlation`` (the motion may be used).

    Examples
    --------
    >>> mo = FrameMotion(((1.0, 0.0), (0.0, 1.0)), (0.0, 0.0), 0.97, 5000, True, 0.002)
    >>> np.asarray(mo.gradient).shape, mo.usable
    ((2, 2), True)
    """

    gradient: tuple[tuple[float, float], tuple[float, float]]
    shift_px: tuple[float, float]
    correlation: float
    pixels: int
    usable: bool
    gradient_sd: float = math.nan


def working_image(pixels: np.ndarray, roi: Roi, *, index: int = -1,
                  params: FlowParams = FlowParams()) -> WorkingImage:
    """A frame's region at working resolution, as the 8-bit image the flow needs.

    Parameters
    ----------
    pixels : ndarray, shape (rows, cols)
        The whole frame, grey values 0..1 (only ``roi`` is read).
    roi : Roi
    index : int
        The frame's number.
    params : FlowParams

    Returns
    -------
    WorkingImage

    Examples
    --------
    >>> w = working_image(np.full((300, 400), 0.5, np.float32), Roi(0, 0, 400, 300))
    >>> w.pixels.shape, w.pixels.dtype.name, int(w.pixels[0, 0]), round(w.scale_x, 2)
    ((192, 256), 'uint8', 128, 0.64)
    """
    import cv2

    from pennaview.detection.ridge import to_working

    work, sx, sy = to_working(np.asarray(pixels, dtype=np.float32)[roi.slices], size_px=params.work_size_px)
    # the speckle's own contrast, not the display's: stretch the region's mean +- 3 sd to 8 bits
    # (a dim region would otherwise lose most of its grey levels to the quantisation)
    mean, sd = cv2.meanStdDev(work)
    lo, hi = float(mean[0, 0]) - 3.0 * float(sd[0, 0]), float(mean[0, 0]) + 3.0 * float(sd[0, 0])
    if not hi - lo > 1e-6:  # a flat region: no texture to stretch
        lo, hi = 0.0, 1.0
    span = float(hi - lo)
    u8 = cv2.convertScaleAbs(work, alpha=255.0 / span, beta=-255.0 * float(lo) / span)
    return WorkingImage(u8, float(sx), float(sy), int(index))


def frame_motion(prev: WorkingImage, cur: WorkingImage, roi: Roi, *, superficial=None, deep=None,
                 params: FlowParams = FlowParams()) -> FrameMotion | None:
    """The affine deformation of the muscle band from ``prev`` to ``cur`` (see the module docstring).

    Parameters
    ----------
    prev, cur : WorkingImage
        The two frames' regions (:func:`working_image`), same shape.
    roi : Roi
        The region both were taken from (image pixels).
    superficial, deep : LineFit, optional
        The aponeurosis lines (screen coordinates, image pixels) bounding the band: this
        frame's own, or the loop's reference. Without them the whole region is fitted.
    params : FlowParams

    Returns
    -------
    FrameMotion or None
        ``None`` when the two images differ in shape or the band is too small to fit.

    Examples
    --------
    Two identical frames: no motion.

    >>> rng = np.random.default_rng(1)
    >>> img = rng.random((200, 200)).astype(np.float32)
    >>> w = working_image(img, Roi(0, 0, 200, 200))
    >>> mo = frame_motion(w, w, Roi(0, 0, 200, 200))
    >>> np.allclose(mo.gradient, np.eye(2), atol=1e-3), mo.usable
    (True, True)
    """
    import cv2

    a, b = prev.pixels, cur.pixels
    if a.shape != b.shape:
        return None
    flow = _dis(params.finest_scale).calc(a, b, None)  # (rows', cols', 2): where each earlier pixel went
    rows, cols = a.shape
    mask = _band(rows, cols, cur, roi, superficial, deep, params)
    # every second pixel each way: DIS averages 8 px patches, so neighbouring vectors carry
    # nearly the same information, and a quarter of them fits as well at a quarter of the cost
    mask[1::2, :] = False
    mask[:, 1::2] = False
    ys, xs = np.nonzero(mask)
    if ys.size < params.min_pixels:
        return None
    # centred coordinates: the fit's constant is then the band centre's displacement
    xm, ym = float(xs.mean()), float(ys.mean())
    x, y = xs - xm, ys - ym
    uv = flow[ys, xs].astype(np.float64)
    u, v = uv[:, 0], uv[:, 1]
    w = np.ones(xs.size)
    for _ in range(2):
        cu, cv_ = _affine_fit(x, y, u, v, w)
        ru = u - (cu[0] + cu[1] * x + cu[2] * y)
        rv = v - (cv_[0] + cv_[1] * x + cv_[2] * y)
        r = np.hypot(ru, rv)
        # the median length of a 2-D Gaussian residual is sqrt(2 ln 2) = 1.1774 sd of each part
        sd = float(np.median(r)) / 1.1774
        if not sd > 0 or params.huber_k == 0:
            break
        w = np.minimum(1.0, params.huber_k * sd / np.maximum(r, 1e-12))

    # the earlier frame warped onto the later one by the fitted map, compared over the band
    to_later = np.array([[1 + cu[1], cu[2], cu[0] - cu[1] * xm - cu[2] * ym],
                         [cv_[1], 1 + cv_[2], cv_[0] - cv_[1] * xm - cv_[2] * ym]])
    warped = cv2.warpAffine(a, to_later, (cols, rows), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    corr = _correlation(warped[ys, xs], b[ys, xs])

    # standard errors of the gradient: one independent vector per DIS patch (8 x 8 working px;
    # each vector fitted stands for 2 x 2 of them)
    n_eff = max(1.0, ys.size * 4.0 / 64.0)
    vx, vy = max(float((x * x).mean()), 1e-12), max(float((y * y).mean()), 1e-12)
    grad_sd = sd * math.sqrt(0.5 * (1.0 / vx + 1.0 / vy) / n_eff)

    # back to image pixels: u_img = u_work / sx, x_img = x_work / sx (and y with sy)
    sx, sy = cur.scale_x, cur.scale_y
    g = ((1.0 + cu[1], cu[2] * sy / sx), (cv_[1] * sx / sy, 1.0 + cv_[2]))
    shift = (float(cu[0] / sx), float(cv_[0] / sy))
    grad = tuple(tuple(float(e) for e in row) for row in g)
    return FrameMotion(grad, shift, corr, int(ys.size), bool(corr >= params.min_correlation), grad_sd)


def _dis(finest_scale: int):
    """A new DIS instance for each pair: an instance kept from pair to pair gave results that
    depended on what it had computed before (a loop measured in the view's thread and by the
    command line differed in the test suite), and a new one costs about 0.1 ms."""
    import cv2

    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_ULTRAFAST)
    dis.setFinestScale(finest_scale)
    # patches 6 px apart instead of 4: as accurate on the steepened real loops (strain bias
    # 2.4 % against 3.7 % on gm-philips, under 1 % elsewhere) at two thirds of the time
    dis.setPatchStride(6)
    return dis


def _band(rows: int, cols: int, cur: WorkingImage, roi: Roi, superficial, deep, params: FlowParams) -> np.ndarray:
    """The working pixels of the muscle band, away from the region's border."""
    m = int(math.ceil(params.border_work_px))
    mask = np.zeros((rows, cols), dtype=bool)
    if rows <= 2 * m or cols <= 2 * m:
        return mask
    mask[m:rows - m, m:cols - m] = True
    if superficial is None or deep is None:
        return mask
    xw = np.arange(cols, dtype=float)
    x_img = roi.x + (xw + 0.5) / cur.scale_x - 0.5
    top = (np.asarray(superficial.y_at(x_img)) - roi.y + 0.5) * cur.scale_y - 0.5
    bottom = (np.asarray(deep.y_at(x_img)) - roi.y + 0.5) * cur.scale_y - 0.5
    gap = bottom - top
    top, bottom = top + params.band_margin * gap, bottom - params.band_margin * gap
    yw = np.arange(rows, dtype=float)[:, None]
    return mask & (yw >= top[None, :]) & (yw <= bottom[None, :])


def _affine_fit(x, y, u, v, w):
    """Weighted least squares of ``u`` and ``v`` on ``(1, x, y)``: two 3-vectors.

    The normal equations from plain sums: a matrix product here would go to the BLAS, whose
    threads spin for a long time on a busy machine (measured: 30 ms instead of 0.1 ms).
    """
    wx, wy = w * x, w * y
    m = np.array([[w.sum(), wx.sum(), wy.sum()],
                  [wx.sum(), (wx * x).sum(), (wx * y).sum()],
                  [wy.sum(), (wy * x).sum(), (wy * y).sum()]])
    try:
        return (np.linalg.solve(m, [(w * u).sum(), (wx * u).sum(), (wy * u).sum()]),
                np.linalg.solve(m, [(w * v).sum(), (wx * v).sum(), (wy * v).sum()]))
    except np.linalg.LinAlgError:
        z = np.zeros(3)
        return z, z.copy()


def _correlation(p: np.ndarray, q: np.ndarray) -> float:
    # plain sums, not a dot product (see _affine_fit)
    p = p.astype(np.float64) - p.mean()
    q = q.astype(np.float64) - q.mean()
    den = math.sqrt(float((p * p).sum()) * float((q * q).sum()))
    return float((p * q).sum() / den) if den > 0 else 0.0


# --------------------------------------------------------------------------------------------
# the deformation turned into each tracked quantity's change (analysis frame, radians)


def analysis_gradient(gradient, rise) -> np.ndarray:
    """``F`` in the analysis frame: mirrored left-right when the fascicles rise to the left.

    Parameters
    ----------
    gradient : array_like, shape (2, 2) or (n, 2, 2)
        Screen ``F`` (:attr:`FrameMotion.gradient`), or one per frame.
    rise : {'right', 'left'}, or array_like of them, shape (n,)
        The direction, or each frame's.

    Returns
    -------
    ndarray, shape of ``gradient``

    Examples
    --------
    >>> analysis_gradient([[1.0, 0.1], [0.2, 1.0]], "left").tolist()
    [[1.0, -0.1], [-0.2, 1.0]]
    >>> analysis_gradient([[[1.0, 0.1], [0.2, 1.0]]] * 2, ["right", "left"])[:, 0, 1].tolist()
    [0.1, -0.1]
    """
    f = np.array(gradient, dtype=float)
    left = np.asarray(rise) == "left"
    # M F M with M = diag(-1, 1)
    f[..., 0, 1] = np.where(left, -f[..., 0, 1], f[..., 0, 1])
    f[..., 1, 0] = np.where(left, -f[..., 1, 0], f[..., 1, 0])
    return f


def _direction(angle_rad: float) -> np.ndarray:
    # counter-clockwise positive on a screen whose y points down
    return np.array([math.cos(angle_rad), -math.sin(angle_rad)])


def _angle(d: np.ndarray) -> float:
    return math.atan2(-float(d[1]), float(d[0]))


def line_angle_change(f: np.ndarray, angle_rad: float) -> float:
    """How much a line at ``angle_rad`` turns under ``F`` (analysis frame), radians.

    Parameters
    ----------
    f : ndarray, shape (2, 2)
        Deformation gradient in the analysis frame (:func:`analysis_gradient`), image axes
        (x right, y down).
    angle_rad : float
        The line's angle, counter-clockwise positive.

    Returns
    -------
    float
        The turn, counter-clockwise positive, within +-pi/2 (a line, not a vector).

    Examples
    --------
    A horizontal compression of 1 / 1.1 steepens a 20-degree line to atan(1.1 tan 20 deg):

    >>> f = np.array([[1 / 1.1, 0.0], [0.0, 1.0]])
    >>> round(math.degrees(line_angle_change(f, math.radians(20.0))), 3)
    1.82
    """
    d = f @ _direction(angle_rad)
    turn = _angle(d) - angle_rad
    return (turn + math.pi / 2) % math.pi - math.pi / 2  # a line, not a vector: within +-90 deg


def length_ratio(f: np.ndarray, angle_rad: float) -> float:
    """How a material line at ``angle_rad`` stretches under ``F`` (the fascicle length's ratio).

    Parameters
    ----------
    f : ndarray, shape (2, 2)
        Deformation gradient in the analysis frame, image axes.
    angle_rad : float
        The line's angle, counter-clockwise positive.

    Returns
    -------
    float
        New length over old, ``|F t|``.

    Examples
    --------
    >>> round(length_ratio(np.array([[0.9, 0.0], [0.0, 1.0]]), 0.0), 3)
    0.9
    """
    return float(np.linalg.norm(f @ _direction(angle_rad)))


def thickness_ratio(f: np.ndarray, superficial_rad: float, deep_rad: float) -> float:
    """How the vertical distance between the two aponeurosis lines changes under ``F``.

    Two near-parallel lines along ``t`` a perpendicular distance ``h`` apart are ``h det F / |F t|``
    apart afterwards (area is scaled by ``det F``, length along the lines by ``|F t|``); the
    vertical thickness is the perpendicular distance over the cosine of the lines' angle.

    Parameters
    ----------
    f : ndarray, shape (2, 2)
        Deformation gradient in the analysis frame, image axes.
    superficial_rad, deep_rad : float
        The aponeurosis angles; the lines are taken along their mean.

    Returns
    -------
    float
        New vertical thickness over old; NaN when the lines turn vertical.

    Examples
    --------
    A vertical stretch of 1.2 thickens a muscle with horizontal aponeuroses by 1.2:

    >>> round(thickness_ratio(np.array([[1.0, 0.0], [0.0, 1.2]]), 0.0, 0.0), 3)
    1.2
    """
    theta = 0.5 * (superficial_rad + deep_rad)
    t = _direction(theta)
    ft = f @ t
    theta2 = _angle(ft)
    den = float(np.linalg.norm(ft)) * math.cos(theta2)
    if not den > 0:
        return math.nan
    return float(np.linalg.det(f)) * math.cos(theta) / den
