"""Fascicle evidence per pixel: oriented second-derivative (ridge) responses, and overlay segments.

The Hessian of the smoothed image gives the second derivative across a line of any angle in
closed form, so the ridge response at the fascicle angle and at its mirror image cost three
Sobel filters in all. Their difference is the sign-consistent oblique texture that tells the
muscle layer from subcutaneous fat (near-horizontal or random septa) and from a second muscle
below; laterally elongated speckle responds alike at both angles and cancels.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

__all__ = ["hessian", "oriented_ridge", "line_integral", "fascicle_segments"]


def hessian(work: np.ndarray, *, sigma_px: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Second derivatives ``(dxx, dyy, dxy)`` of the Gaussian-smoothed image (image axes, y down).

    Parameters
    ----------
    work : ndarray, shape (rows, cols), float32
        The image at working scale.
    sigma_px : float
        Smoothing, pixels.

    Returns
    -------
    dxx, dyy, dxy : ndarray, shape (rows, cols), float32
        Scaled by ``sigma_px**2`` (scale-normalised).
    """
    g = cv2.GaussianBlur(work, (0, 0), sigmaX=sigma_px, sigmaY=sigma_px)
    s2 = np.float32(sigma_px * sigma_px)
    dxx = cv2.Sobel(g, cv2.CV_32F, 2, 0, ksize=3) * s2
    dyy = cv2.Sobel(g, cv2.CV_32F, 0, 2, ksize=3) * s2
    dxy = cv2.Sobel(g, cv2.CV_32F, 1, 1, ksize=3) * s2
    return dxx, dyy, dxy


def oriented_ridge(dxx: np.ndarray, dyy: np.ndarray, dxy: np.ndarray, angle_rad: float) -> np.ndarray:
    """Bright-ridge response to lines at screen ``angle_rad`` (counter-clockwise positive).

    ``max(0, -d2/dn2 - |d2/dt2| / 2)`` with ``n`` across and ``t`` along the line.

    Parameters
    ----------
    dxx, dyy, dxy : ndarray, shape (rows, cols)
        From :func:`hessian`.
    angle_rad : float
        Line angle on screen against the horizontal, counter-clockwise positive.

    Returns
    -------
    ndarray, shape (rows, cols)
        Non-negative.

    Examples
    --------
    >>> img = np.zeros((61, 61), np.float32)
    >>> _ = cv2.line(img, (0, 60), (60, 0), 1.0, 2)       # rising right at 45 degrees
    >>> h = hessian(img, sigma_px=1.5)
    >>> bool(oriented_ridge(*h, math.radians(45))[30, 30] > 5 * oriented_ridge(*h, math.radians(-45))[30, 30])
    True
    """
    s, c = math.sin(angle_rad), math.cos(angle_rad)
    # line direction t = (c, -s), normal n = (s, c) in image axes (x right, y down)
    dnn = s * s * dxx + 2.0 * s * c * dxy + c * c * dyy
    dtt = c * c * dxx - 2.0 * s * c * dxy + s * s * dyy
    return np.maximum(-dnn - 0.5 * np.abs(dtt), 0.0)


def line_integral(values: np.ndarray, angle_rad: float, *, length_px: int) -> np.ndarray:
    """Mean of ``values`` along ``length_px``-long line pieces at screen ``angle_rad``.

    The image is sheared so that lines at the angle become rows, box-filtered along the rows and
    sheared back: a long straight structure adds up, short speckle averages away.

    Parameters
    ----------
    values : ndarray, shape (rows, cols)
    angle_rad : float
        Line angle on screen, counter-clockwise positive.
    length_px : int
        Length of the pieces, measured along x.

    Returns
    -------
    ndarray, shape (rows, cols), float32

    Examples
    --------
    >>> v = np.zeros((40, 80), np.float32); v[20, :] = 1
    >>> out = line_integral(v, 0.0, length_px=9)
    >>> float(out[20, 40]), float(out[10, 40])
    (1.0, 0.0)
    """
    rows, cols = values.shape
    t = math.tan(angle_rad)
    pad = int(math.ceil(abs(t) * cols / 2.0)) + 2
    xc = 0.5 * cols
    # (x, y) -> (x, y + t (x - xc) + pad): a line rising at the angle becomes a row
    fwd = np.float32([[1, 0, 0], [t, 1, pad - t * xc]])
    sheared = cv2.warpAffine(values.astype(np.float32, copy=False), fwd, (cols, rows + 2 * pad),
                             flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    sheared = cv2.blur(sheared, (max(1, int(length_px)), 1), borderType=cv2.BORDER_REFLECT)
    back = cv2.invertAffineTransform(fwd)
    return cv2.warpAffine(sheared, back, (cols, rows), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def fascicle_segments(
    response: np.ndarray,
    mask: np.ndarray,
    *,
    angle_rad: float,
    max_segments: int = 40,
) -> np.ndarray:
    """Line segments of the ridges along ``angle_rad`` (for overlays), working pixels.

    The strongest tenth of the response inside ``mask`` is traced by a probabilistic Hough
    transform; segments more than 6 degrees off ``angle_rad`` are dropped.

    Parameters
    ----------
    response : ndarray, shape (rows, cols)
        :func:`oriented_ridge` at ``angle_rad``.
    mask : ndarray of bool, shape (rows, cols)
        Where to look (the muscle between the aponeuroses).
    angle_rad : float
        The fascicle angle on screen; NaN gives no segments.
    max_segments : int

    Returns
    -------
    ndarray, shape (n, 4)
        ``x1, y1, x2, y2`` per segment, longest first; ``n`` may be 0.
    """
    sel = mask & (response > 0)
    if not math.isfinite(angle_rad) or sel.sum() < 10:
        return np.empty((0, 4))
    vals = response[sel]
    thr = float(np.partition(vals, int(0.9 * (vals.size - 1)))[int(0.9 * (vals.size - 1))])
    binary = ((response >= thr) & mask).astype(np.uint8) * 255
    lines = cv2.HoughLinesP(binary, 1, np.pi / 180, threshold=8,
                            minLineLength=max(8, mask.shape[1] // 12), maxLineGap=3)
    if lines is None:
        return np.empty((0, 4))
    segs = np.asarray(lines).reshape(-1, 4).astype(float)
    d = segs[:, 2:] - segs[:, :2]
    ang = np.arctan2(-d[:, 1], d[:, 0])
    ang = (ang + np.pi / 2) % np.pi - np.pi / 2
    segs = segs[np.abs(ang - angle_rad) <= math.radians(6.0)]
    length = np.hypot(*(segs[:, 2:] - segs[:, :2]).T)
    return segs[np.argsort(-length)][:max_segments]
