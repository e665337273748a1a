"""Shared by every reader: any decoded array -> grey float32 in 0..1, and short error reasons."""

from __future__ import annotations

import cv2
import numpy as np

from pennaview.errors import ImageReadError

__all__ = ["to_grey", "short_reason", "MAX_PIXELS"]

# Refuse absurd sizes before allocating (decompression bombs): 100 megapixels per frame.
MAX_PIXELS = 100_000_000

# ITU-R BT.601 luma weights, the ones OpenCV and PIL use.
_LUMA = np.array([0.299, 0.587, 0.114], dtype=np.float32)


def to_grey(arr: np.ndarray, *, channel_order: str = "rgb", source: str = "image") -> np.ndarray:
    """Convert a decoded image to grey float32 in 0..1.

    Parameters
    ----------
    arr : ndarray, shape (rows, cols) or (rows, cols, channels)
        Integer (any width) or floating-point pixels; 1, 2 (grey+alpha), 3 or 4 channels.
        Signed integers holding negative values are shifted so that their minimum is 0.
    channel_order : {"rgb", "bgr"}
        Order of colour channels (OpenCV decodes to BGR).
    source : str
        Name used in error messages.

    Returns
    -------
    ndarray, shape (rows, cols), float32

    Raises
    ------
    ImageReadError
        Not a 2-D image (after dropping the channels), or empty.

    Examples
    --------
    >>> to_grey(np.array([[0, 255]], dtype=np.uint8)).tolist()
    [[0.0, 1.0]]
    >>> to_grey(np.array([[-100, 0, 100]], dtype=np.int16)).tolist()
    [[0.0, 0.5, 1.0]]
    """
    a = _unsigned(np.asarray(arr))
    if a.ndim == 3 and a.shape[2] in (1, 2, 3, 4):
        if a.shape[2] <= 2:
            a = a[..., 0]
        else:
            weights = np.zeros(a.shape[2], np.float32)  # alpha, if any, weighs nothing
            weights[:3] = _LUMA if channel_order == "rgb" else _LUMA[::-1]
            m = (weights * np.float32(_scale(a)))[None, :]
            # cv2.transform is a fused per-pixel dot product over all channels: several times
            # faster than a matmul over a channel-reversed view, which matters for cine.
            grey = cv2.transform(a.astype(np.float32), m)
            return grey.reshape(a.shape[:2])
    if a.ndim != 2:
        raise ImageReadError(f"{source}: expected a 2-D image, got an array of shape {a.shape}")
    if a.size == 0:
        raise ImageReadError(f"{source}: the image is empty")
    return a.astype(np.float32) * np.float32(_scale(a))


def short_reason(exc: BaseException) -> str:
    """The first line of an exception's message (at most 200 characters), else its type name.

    Decoder libraries raise long, multi-line messages; error lines name the file and add this.

    Parameters
    ----------
    exc : BaseException

    Returns
    -------
    str

    Examples
    --------
    >>> short_reason(ValueError("bad header\\nmore detail")), short_reason(KeyError())
    ('bad header', 'KeyError')
    """
    text = str(exc).strip().splitlines()
    return text[0][:200] if text else type(exc).__name__


def _unsigned(a: np.ndarray) -> np.ndarray:
    # Signed pixels (some DICOM and TIFF) can be negative: shift them to start at 0, so that
    # the darkest value is black whatever the sign convention of the scanner.
    if np.issubdtype(a.dtype, np.signedinteger) and a.size:
        lo = int(a.min())
        if lo < 0:
            return (a.astype(np.float64) - lo).astype(np.float32)
    return a


def _scale(a: np.ndarray) -> float:
    if a.dtype == np.bool_:
        return 1.0
    if np.issubdtype(a.dtype, np.integer):
        info = np.iinfo(a.dtype)
        if info.min < 0:
            # signed data with no negative values (negatives were shifted): scale by range
            return 1.0 / float(info.max)
        if a.dtype.itemsize > 1:
            # 16-bit images often use only 10-14 bits: scale by the data's own maximum
            peak = float(a.max()) if a.size else 0.0
            return 1.0 / peak if peak > 0 else 1.0
        return 1.0 / float(info.max)
    peak = float(np.nanmax(a)) if a.size else 0.0
    return 1.0 / peak if peak > 1.0 else 1.0
