"""Shared by every reader: any decoded array -> grey float32 in 0..1, and short error reasons.

:func:`grey_pixels` is the same rule for an array a user passes (``pennaview.measure``,
``pennaview.Image``, a cine stack): checked once, then :func:`to_grey`.
"""

from __future__ import annotations

import cv2
import numpy as np

from pennaview.errors import ArgumentError, ImageReadError

__all__ = ["to_grey", "grey_pixels", "short_reason", "MAX_PIXELS"]

# Refuse absurd sizes before allocating (decompression bombs): 100 megapixels per frame.
MAX_PIXELS = 100_000_000

# ITU-R BT.601 luma weights, the ones OpenCV and PIL use.
_LUMA = np.array([0.299, 0.587, 0.114], dtype=np.float32)

# Floats up to this are taken as 0..1 (rounding); beyond it they are divided by their maximum.
_FLOAT_ONE = 1.0 + 1e-5


def to_grey(arr: np.ndarray, *, channel_order: str = "rgb", source: str = "image") -> np.ndarray:
    """Convert a decoded image to grey float32 in 0..1.

    Parameters
    ----------
    arr : ndarray, shape (rows, cols) or (rows, cols, channels)
        Integer (any width) or floating-point pixels; 1, 2 (grey+alpha), 3 or 4 channels.
        Signed integers holding negative values are shifted so that their minimum is 0.
        8-bit data and signed 16-bit data are scaled by their type's range, wider integers by
        the data's maximum, floats above 1 by their maximum.
    channel_order : {"rgb", "bgr"}
        Order of colour channels (OpenCV decodes to BGR).
    source : str
        Name used in error messages.

    Returns
    -------
    ndarray, shape (rows, cols), float32
        ``arr`` itself when it already is float32 in 0..1 (nothing to convert).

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
    scale = _scale(a)
    if a.dtype == np.float32 and scale == 1.0:
        return a  # multiplying by 1 would only copy it
    return a.astype(np.float32) * np.float32(scale)


def grey_pixels(pixels, *, name: str = "pixels", takes: str = "a 2-D array of grey levels") -> np.ndarray:
    """A user's 2-D grey image, checked, as :func:`to_grey` converts it (float32 in 0..1).

    Integers are scaled by their type's range (16-bit and wider by the data's maximum), floats
    above 1 by their maximum (an image in 0..255 is divided by its brightest pixel), exactly as
    the readers and the cine path do.

    Parameters
    ----------
    pixels : array-like, shape (rows, cols)
        Real numbers or booleans.
    name : str
        The argument's name in messages.
    takes : str
        What the argument takes, for the message when it is no array at all.

    Returns
    -------
    ndarray, shape (rows, cols), float32

    Raises
    ------
    ArgumentError
        Not an array, not 2-D, empty, not real numbers, or holding NaN or infinite values.

    Examples
    --------
    >>> grey_pixels(np.array([[0.0, 127.5, 255.0]])).tolist()
    [[0.0, 0.5, 1.0]]
    >>> grey_pixels(np.array([[0.0, np.nan]]))
    Traceback (most recent call last):
    ...
    pennaview.errors.ArgumentError: `pixels` holds 1 NaN or infinite values; replace them (np.nan_to_num) or crop them off
    """
    if pixels is None or isinstance(pixels, (str, bytes, bytearray)) or np.ndim(pixels) == 0:
        hint = "; decode a path given as bytes with os.fsdecode" if isinstance(pixels, (bytes, bytearray)) else ""
        raise ArgumentError(f"`{name}` must be {takes}, got {type(pixels).__name__}{hint}")
    a = np.asarray(pixels)
    if a.dtype.kind not in "biuf":
        what = {"c": "complex numbers", "U": "strings", "S": "bytes", "O": "Python objects"}.get(a.dtype.kind, a.dtype)
        raise ArgumentError(f"`{name}` must hold real numbers (grey levels), got an array of {what}"
                            + ("; take np.abs or .real" if a.dtype.kind == "c" else ""))
    if a.ndim != 2:
        hint = (": a colour image (read it with pennaview.load_image, or convert it with pennaview.io.convert.to_grey)"
                if a.ndim == 3 and a.shape[2] in (3, 4) else "")
        raise ArgumentError(f"`{name}` must be a 2-D grey image, got an array of shape {a.shape}{hint}")
    if a.size == 0:
        raise ArgumentError(f"`{name}` is empty (shape {a.shape})")
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        bad = a.size - int(np.count_nonzero(np.isfinite(a)))
        raise ArgumentError(f"`{name}` holds {bad} NaN or infinite values; replace them (np.nan_to_num) or crop them off")
    return to_grey(a, source=f"`{name}`")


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
        if info.min < 0 and a.dtype.itemsize <= 2:
            # signed 8/16-bit data with no negative values (negatives were shifted): by range
            return 1.0 / float(info.max)
        if a.dtype.itemsize > 1:
            # 16-bit images often use only 10-14 bits, and 32/64-bit integers (an array of
            # Python ints) never fill their range: scale by the data's own maximum
            peak = float(a.max()) if a.size else 0.0
            return 1.0 / peak if peak > 0 else 1.0
        return 1.0 / float(info.max)
    peak = float(np.nanmax(a)) if a.size else 0.0
    # float32 rounding leaves a converted white a few ulps above 1 (the luma weights sum to
    # 1 + 6e-8): that is 0..1 already, and converting it again must change nothing
    return 1.0 / peak if peak > _FLOAT_ONE else 1.0
