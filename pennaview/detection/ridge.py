"""Ridge filters at the working resolution: OpenCV primitives only, so a frame costs milliseconds.

Bright line-like structures (fascicles, aponeuroses) are ridges of the grey level: across the
line the intensity has a strong negative second derivative, along it almost none.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["to_working", "hessian_ridges", "horizontal_ridges", "local_contrast"]


def to_working(pixels: np.ndarray, *, size_px: int) -> tuple[np.ndarray, float, float]:
    """Resize a region so its longer side is about ``size_px`` (area averaging, never enlarging).

    Parameters
    ----------
    pixels : ndarray, shape (rows, cols), float32
    size_px : int
        Target length of the longer side.

    Returns
    -------
    work : ndarray, shape (rows', cols'), float32
    scale_x, scale_y : float
        ``cols' / cols`` and ``rows' / rows`` (working pixels per input pixel).

    Examples
    --------
    >>> w, sx, sy = to_working(np.zeros((100, 200), np.float32), size_px=100)
    >>> w.shape, sx, sy
    ((50, 100), 0.5, 0.5)
    """
    rows, cols = pixels.shape
    s = min(1.0, size_px / max(rows, cols))
    img = np.ascontiguousarray(pixels, dtype=np.float32)
    if s >= 1.0:
        return img, 1.0, 1.0
    w_cols = max(8, int(round(cols * s)))
    w_rows = max(8, int(round(rows * s)))
    work = cv2.resize(img, (w_cols, w_rows), interpolation=cv2.INTER_AREA)
    return work, w_cols / cols, w_rows / rows


def hessian_ridges(work: np.ndarray, *, sigma_px: float) -> tuple[np.ndarray, np.ndarray]:
    """Bright-ridge strength and ridge direction from the Hessian at one scale.

    Parameters
    ----------
    work : ndarray, shape (rows, cols), float32
    sigma_px : float
        Gaussian scale, about half the width of the lines sought.

    Returns
    -------
    strength : ndarray, shape (rows, cols), float32
        ``max(0, -l1 - |l2|/2) * sigma**2``: large across bright thin lines, zero on blobs
        (both curvatures strong) and on dark lines.
    angle_rad : ndarray, shape (rows, cols), float32
        Direction of the ridge on screen (counter-clockwise positive, y down in the array),
        in ``[-pi/2, pi/2)``.

    Examples
    --------
    >>> img = np.zeros((41, 41), np.float32); img[20, :] = 1
    >>> s, a = hessian_ridges(img, sigma_px=1.5)
    >>> bool(s[20, 20] > 0), round(float(np.degrees(a[20, 20])), 3)
    (True, 0.0)
    """
    g = cv2.GaussianBlur(work, (0, 0), sigmaX=sigma_px, sigmaY=sigma_px)
    dxx = cv2.Sobel(g, cv2.CV_32F, 2, 0, ksize=3)
    dyy = cv2.Sobel(g, cv2.CV_32F, 0, 2, ksize=3)
    dxy = cv2.Sobel(g, cv2.CV_32F, 1, 1, ksize=3)
    half_diff = 0.5 * (dxx - dyy)
    root = np.sqrt(half_diff * half_diff + dxy * dxy)
    mean = 0.5 * (dxx + dyy)
    l1 = mean - root  # most negative curvature: across the ridge
    l2 = mean + root
    strength = np.maximum(-l1 - 0.5 * np.abs(l2), 0.0) * np.float32(sigma_px * sigma_px)
    # Along a bright ridge the curvature is the larger eigenvalue l2 (about 0); its eigenvector
    # lies at phi = atan2(2 dxy, dxx - dyy) / 2 in image axes (x right, y down).
    phi = 0.5 * np.arctan2(2.0 * dxy, dxx - dyy)
    # screen angles are counter-clockwise positive: flip y
    angle = -phi
    angle = (angle + np.pi / 2) % np.pi - np.pi / 2
    return strength.astype(np.float32), angle.astype(np.float32)


def horizontal_ridges(
    work: np.ndarray, *, sigma_x_px: float, sigma_y_px: float, return_smoothed: bool = False
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Strength of near-horizontal bright bands: ``max(0, -d2/dy2)`` of an anisotropic blur.

    Parameters
    ----------
    work : ndarray, shape (rows, cols), float32
    sigma_x_px, sigma_y_px : float
        Blur along and across the band; a long ``sigma_x_px`` averages speckle away.

    Returns
    -------
    ndarray, shape (rows, cols), float32
        The ridge strength; with ``return_smoothed`` also the blurred image.

    Examples
    --------
    >>> img = np.zeros((40, 60), np.float32); img[18:22, :] = 1
    >>> int(np.argmax(horizontal_ridges(img, sigma_x_px=4, sigma_y_px=2)[:, 30]))
    19
    """
    g = cv2.GaussianBlur(work, (0, 0), sigmaX=sigma_x_px, sigmaY=sigma_y_px)
    d2 = cv2.Sobel(g, cv2.CV_32F, 0, 2, ksize=3)
    ridge = np.maximum(-d2, 0.0) * np.float32(sigma_y_px * sigma_y_px)
    return (ridge, g) if return_smoothed else ridge


def local_contrast(work: np.ndarray, *, sigma_px: float) -> np.ndarray:
    """Zero-mean, unit-local-contrast image: ``(I - mean) / std`` over a Gaussian neighbourhood.

    Equalises contrast across layers, so that a few very bright structures (fat septa, the
    aponeuroses) cannot outweigh the fascicle texture of a whole muscle in a spectrum.

    Examples
    --------
    >>> img = np.random.default_rng(0).random((64, 64)).astype(np.float32)
    >>> img[:32] *= 10
    >>> out = local_contrast(img, sigma_px=6)
    >>> bool(abs(out[:12].std() / out[52:].std() - 1) < 0.2)
    True
    """
    mean = cv2.GaussianBlur(work, (0, 0), sigmaX=sigma_px, sigmaY=sigma_px)
    d = work - mean
    var = cv2.GaussianBlur(d * d, (0, 0), sigmaX=sigma_px, sigmaY=sigma_px)
    floor = np.float32(1e-4 + 1e-3 * float(var.mean()))
    return (d / np.sqrt(var + floor)).astype(np.float32)
