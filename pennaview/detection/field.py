"""Find the ultrasound image field in a device screenshot.

Screenshots and exported frames carry the scanner's user interface around the B-mode image:
text, depth rulers, grey-scale and colour bars, logos and black margins. Inside the field every
pixel belongs to speckle, a fine random texture with a non-zero local variance even where the
tissue is dark; outside, the screen is flat (constant background) or holds sparse, structured
marks (text, ticks). The field is therefore the largest axis-aligned block whose rows and
columns are mostly "speckle-textured" pixels.

Method (no per-device tuning):

1. Speckle mask: local standard deviation in a 5x5 window above a small floor, local mean not
   saturated, and (for colour input) grey rather than coloured.
2. Row and column profiles of the mask fraction, computed alternately inside the current
   estimate; the longest contiguous run above half of the profile's robust peak gives the
   extent (two passes, so that a wide UI panel does not dilute the profiles).
3. Trim: shrink each edge while its row or column is less than mostly textured, so that the
   slanted sides of a steered (parallelogram) field and ragged borders are left out and the
   result lies inside the field.
"""

from __future__ import annotations

import cv2
import numpy as np

from pennaview.types import Roi

__all__ = ["find_ultrasound_field", "speckle_mask", "field_mask"]

# Local-statistics window (pixels): large enough for speckle, small enough for sharp edges.
_WINDOW_PX = 5
# A pixel is textured when its local standard deviation exceeds this fraction of full scale
# (about 1.3 grey levels of 255): flat UI backgrounds are exactly constant, dark speckle is not.
_STD_FLOOR = 0.005
# Saturated (white text, bright UI) and strongly coloured pixels are not speckle.
_SATURATED = 0.98
_CHROMA_MAX = 0.08
# Profile thresholds: a run is where the fraction exceeds half the peak; an edge row/column is
# kept when at least this fraction of it is textured.
_RUN_LEVEL = 0.5
_KEEP_LEVEL = 0.8
# Closing kernel for gaps inside the field, as a fraction of the shorter image side.
_CLOSE_FRACTION = 0.04
# Opening kernel removing thin lines and text, as a fraction of the shorter side.
_OPEN_FRACTION = 0.025
# Longest image side (pixels) the morphology works at.
_WORK_SIDE_PX = 400
# Smallest field worth reporting, as a fraction of each image side.
_MIN_SIDE = 0.1


def speckle_mask(pixels: np.ndarray) -> np.ndarray:
    """Boolean mask of speckle-textured pixels.

    Parameters
    ----------
    pixels : ndarray, shape (rows, cols) or (rows, cols, 3|4)
        Grey or colour (RGB/BGR, either order) image; float in 0..1 or integer.

    Returns
    -------
    ndarray of bool, shape (rows, cols)

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> img = np.zeros((40, 60), np.float32); img[10:30, 20:50] = rng.random((20, 30))
    >>> m = speckle_mask(img)
    >>> bool(m[20, 35]), bool(m[2, 2])
    (True, False)
    """
    grey, chroma = _grey_and_chroma(pixels)
    k = (_WINDOW_PX, _WINDOW_PX)
    mean = cv2.boxFilter(grey, cv2.CV_32F, k, borderType=cv2.BORDER_REFLECT)
    sq = cv2.boxFilter(grey * grey, cv2.CV_32F, k, borderType=cv2.BORDER_REFLECT)
    var = sq - mean * mean
    mask = (var > _STD_FLOOR * _STD_FLOOR) & (mean < _SATURATED)
    if chroma is not None:
        mask &= chroma < _CHROMA_MAX
    return mask


def find_ultrasound_field(pixels: np.ndarray) -> Roi:
    """Locate the B-mode image field in a screenshot or exported frame.

    Parameters
    ----------
    pixels : ndarray, shape (rows, cols) or (rows, cols, 3|4)
        Grey (for example :attr:`pennaview.types.Image.pixels`) or colour image, float in
        0..1 or integer.

    Returns
    -------
    Roi
        The field, device UI and margins left out; the whole image when the whole image is
        the field (or when no field stands out).

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> screen = np.full((300, 400), 0.2, np.float32)          # flat UI background
    >>> screen[40:260, 90:330] = rng.random((220, 240))       # the speckle field
    >>> find_ultrasound_field(screen)
    Roi(x=90, y=40, w=240, h=220)
    """
    a = np.asarray(pixels)
    if a.ndim not in (2, 3) or a.shape[0] < 2 or a.shape[1] < 2:
        raise ValueError(f"`pixels` must be an image of shape (rows, cols[, 3]), got {a.shape}")
    rows, cols = a.shape[:2]
    mask = speckle_mask(a)
    # Morphology and profiles run on a reduced mask: the field is large, and a pixel or two
    # of precision is worth far less than the time saved on big screenshots.
    step = max(1, int(np.ceil(max(rows, cols) / _WORK_SIDE_PX)))
    if step > 1:
        size = (-(-cols // step), -(-rows // step))
        small = cv2.resize(mask.astype(np.float32), size, interpolation=cv2.INTER_AREA) > 0.5
    else:
        small = mask
    m = field_mask(small).astype(np.float32)
    srows, scols = m.shape
    y0, y1, x0, x1 = 0, srows, 0, scols
    for _ in range(2):
        x0, x1 = _longest_run(m[y0:y1].mean(axis=0), _RUN_LEVEL)
        y0, y1 = _longest_run(m[:, x0:x1].mean(axis=1), _RUN_LEVEL)
    y0, y1, x0, x1 = _trim(m, y0, y1, x0, x1)
    fx, fy = cols / scols, rows / srows
    x0, x1 = int(round(x0 * fx)), min(cols, int(round(x1 * fx)))
    y0, y1 = int(round(y0 * fy)), min(rows, int(round(y1 * fy)))
    if (x1 - x0) < _MIN_SIDE * cols or (y1 - y0) < _MIN_SIDE * rows:
        return Roi.full((rows, cols))
    return Roi(x0, y0, x1 - x0, y1 - y0)


def field_mask(mask: np.ndarray) -> np.ndarray:
    """The field as a filled convex region: the largest textured component, gaps closed.

    Clipped-black tissue (deep attenuation, dark bands between fascicles) is flat like the
    screen background, but lies inside the field: the field's convex hull takes it back in,
    while text and UI marks, separated from the field by flat margins, stay out.

    Parameters
    ----------
    mask : ndarray of bool, shape (rows, cols)
        Speckle mask (:func:`speckle_mask`).

    Returns
    -------
    ndarray of bool, shape (rows, cols)
    """
    rows, cols = mask.shape
    k = max(3, int(round(min(rows, cols) * _CLOSE_FRACTION)) | 1)
    # Opening first removes thin UI lines and text strokes that would otherwise bridge the
    # UI to the field; closing then fills small flat gaps inside the field.
    ko = max(3, int(round(min(rows, cols) * _OPEN_FRACTION)) | 1)
    opened = cv2.morphologyEx(
        mask.astype(np.uint8), cv2.MORPH_OPEN, np.ones((ko, ko), np.uint8),
        borderType=cv2.BORDER_REPLICATE,
    )
    closed = cv2.morphologyEx(
        opened, cv2.MORPH_CLOSE, np.ones((k, k), np.uint8), borderType=cv2.BORDER_REPLICATE
    )
    n, labels, stats, _ = cv2.connectedComponentsWithStats(closed, connectivity=8)
    if n <= 1:
        return np.zeros_like(mask, dtype=bool)
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    component = (labels == biggest).astype(np.uint8)
    contours, _ = cv2.findContours(component, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    hull = cv2.convexHull(np.vstack(contours))
    filled = np.zeros_like(component)
    cv2.fillConvexPoly(filled, hull, 1)
    return filled.astype(bool)


def _grey_and_chroma(pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    a = np.asarray(pixels)
    if np.issubdtype(a.dtype, np.integer):
        scale = 1.0 / float(np.iinfo(a.dtype).max) if a.dtype.itemsize == 1 else None
        if scale is None:
            peak = float(a.max()) if a.size else 0.0
            scale = 1.0 / peak if peak > 0 else 1.0
        a = a.astype(np.float32) * np.float32(scale)
    else:
        a = a.astype(np.float32, copy=False)
    if a.ndim == 3:
        c = a[..., :3] if a.shape[2] >= 3 else np.repeat(a[..., :1], 3, axis=2)
        grey = c.mean(axis=2)
        chroma = c.max(axis=2) - c.min(axis=2)
        return np.ascontiguousarray(grey), chroma
    return np.ascontiguousarray(a), None


def _longest_run(profile: np.ndarray, level: float) -> tuple[int, int]:
    """Half-open bounds of the longest run of ``profile`` above ``level`` times its peak."""
    n = profile.size
    if n == 0:
        return 0, 0
    # A robust peak (95th percentile) so that a few fully textured lines do not set it.
    peak = float(np.percentile(profile, 95))
    if peak <= 0:
        return 0, n
    above = profile > level * peak
    if not above.any():
        return 0, n
    padded = np.concatenate(([False], above, [False]))
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    starts, ends = edges[0::2], edges[1::2]
    k = int(np.argmax(ends - starts))
    return int(starts[k]), int(ends[k])


def _trim(m: np.ndarray, y0: int, y1: int, x0: int, x1: int) -> tuple[int, int, int, int]:
    """Shrink the edges while the outermost row or column is not mostly textured."""
    for _ in range(4 * (m.shape[0] + m.shape[1])):
        if y1 - y0 < 2 or x1 - x0 < 2:
            break
        top = m[y0, x0:x1].mean()
        bottom = m[y1 - 1, x0:x1].mean()
        left = m[y0:y1, x0].mean()
        right = m[y0:y1, x1 - 1].mean()
        worst = min(top, bottom, left, right)
        if worst >= _KEEP_LEVEL:
            break
        # Peel the weakest side first: for a slanted field that converges to the largest
        # well-filled rectangle rather than cutting rows and columns in a fixed order.
        if worst == left:
            x0 += 1
        elif worst == right:
            x1 -= 1
        elif worst == top:
            y0 += 1
        else:
            y1 -= 1
    return y0, y1, x0, x1
