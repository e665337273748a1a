"""Ridge filters at the working resolution: OpenCV primitives only, so a frame costs milliseconds.

Bright line-like structures (fascicles, aponeuroses) are ridges of the grey level: across the
line the intensity has a strong negative second derivative, along it almost none.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["to_working", "horizontal_ridges", "local_contrast", "box_gaussian"]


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
    # cv2.resize reads a strided view (a crop of the full image) as it is: copying the
    # full-resolution crop first would cost more than the resize; only a region kept at full
    # resolution becomes a contiguous array of its own
    img = np.asarray(pixels, dtype=np.float32)
    if s >= 1.0:
        return np.ascontiguousarray(img), 1.0, 1.0
    w_cols = max(8, int(round(cols * s)))
    w_rows = max(8, int(round(rows * s)))
    work = cv2.resize(img, (w_cols, w_rows), interpolation=cv2.INTER_AREA)
    return work, w_cols / cols, w_rows / rows


def horizontal_ridges(
    work: np.ndarray,
    *,
    sigma_x_px: float,
    sigma_y_px: float,
    return_smoothed: bool = False,
    scale_sigma_y_px: float | None = None,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Strength of near-horizontal bright bands: ``max(0, -d2/dy2)`` of an anisotropic blur.

    Parameters
    ----------
    work : ndarray, shape (rows, cols), float32
    sigma_x_px, sigma_y_px : float
        Blur along and across the band; a long ``sigma_x_px`` averages speckle away
        (0: no blur along, the input is already smoothed).
    return_smoothed : bool
        Also return the blurred image.
    scale_sigma_y_px : float, optional
        The total across-band scale (for scale normalisation) when the input was pre-blurred.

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
    if sigma_x_px > 0:
        g = cv2.GaussianBlur(work, (0, 0), sigmaX=sigma_x_px, sigmaY=sigma_y_px)
    else:
        g = cv2.GaussianBlur(work, (1, 0), sigmaX=1e-3, sigmaY=sigma_y_px)
    d2 = cv2.Sobel(g, cv2.CV_32F, 0, 2, ksize=3)
    s = sigma_y_px if scale_sigma_y_px is None else scale_sigma_y_px
    ridge = np.maximum(-d2, 0.0) * np.float32(s * s)
    return (ridge, g) if return_smoothed else ridge


def local_contrast(work: np.ndarray, *, sigma_px: float) -> np.ndarray:
    """Zero-mean, unit-local-contrast image: ``(I - mean) / std`` over a Gaussian neighbourhood.

    Equalises contrast across layers, so that a few very bright structures (fat septa, the
    aponeuroses) cannot outweigh the fascicle texture of a whole muscle in a spectrum.

    Parameters
    ----------
    work : ndarray, shape (rows, cols), float32
    sigma_px : float
        Size of the neighbourhood (:func:`box_gaussian`), pixels.

    Returns
    -------
    ndarray, shape (rows, cols), float32

    Examples
    --------
    >>> img = np.random.default_rng(0).random((64, 64)).astype(np.float32)
    >>> img[:32] *= 10
    >>> out = local_contrast(img, sigma_px=6)
    >>> bool(abs(out[:12].std() / out[52:].std() - 1) < 0.2)
    True
    """
    mean = box_gaussian(work, sigma_px=sigma_px)
    d = work - mean
    var = box_gaussian(d * d, sigma_px=sigma_px)
    floor = np.float32(1e-4 + 1e-3 * float(var.mean()))
    return (d / np.sqrt(var + floor)).astype(np.float32)


def box_gaussian(image: np.ndarray, *, sigma_px: float, border: int = cv2.BORDER_REFLECT_101) -> np.ndarray:
    """A Gaussian-like blur of about ``sigma_px``: two passes of a square box filter.

    Two box passes (a triangular kernel) approximate the Gaussian at a fraction of its cost,
    which is all a neighbourhood mean or a window's soft edge needs. The box side is
    ``max(3, round(1.7 sigma) | 1)`` pixels.

    Parameters
    ----------
    image : ndarray, shape (rows, cols), float32
    sigma_px : float
        The Gaussian's standard deviation it stands for, pixels.
    border : int
        OpenCV border mode: the default reflects the image; ``cv2.BORDER_CONSTANT`` takes
        zeros beyond it (a mask's window fades out at the border).

    Returns
    -------
    ndarray, shape (rows, cols), float32

    Examples
    --------
    >>> img = np.zeros((21, 21), np.float32); img[10, 10] = 1
    >>> out = box_gaussian(img, sigma_px=3)
    >>> round(float(out.sum()), 6), bool(out[10, 10] == out.max())
    (1.0, True)
    """
    k = max(3, int(round(1.7 * sigma_px)) | 1)
    return cv2.blur(cv2.blur(image, (k, k), borderType=border), (k, k), borderType=border)
