"""Find the ultrasound image field in a device screenshot.

Screenshots and exported frames carry the scanner's user interface around the B-mode image:
text, depth rulers, grey-scale and colour bars, logos and black margins. Inside the field
nearly every pixel belongs to speckle, a fine random texture with a non-zero local variance;
outside, the screen is flat (a constant background) or holds sparse, thin marks (text, ticks,
lines). Tissue too dark for texture is still drawn in a grey distinct from a flat background.

Method (no per-device tuning; about 3-5 ms on a 1234x688 screenshot):

1. Speckle mask: local standard deviation in a 5x5 window above a small floor, local mean not
   saturated, and (for colour input) grey rather than coloured.
2. Field region, on a mask reduced to at most 400 px a side: an opening removes thin lines and
   text strokes, a closing fills small flat gaps, the largest component's convex hull is the
   textured field, and each of its columns grows up and down through dark off-background
   pixels (textureless deep tissue).
3. Row and column profiles of that region; the longest contiguous run above half the
   profile's robust peak gives its extent (two passes, so that UI panels do not dilute them).
4. The largest axis-aligned rectangle inside the region: for a steered (parallelogram) field
   the slanted sides are left out and the result lies inside the field.
5. Thin black strips beside a field that spans the whole height (or width) of the image are
   kept: the image is an export cropped to the field, and is analysed whole.
"""

from __future__ import annotations

import cv2
import numpy as np

from pennaview.types import Roi

__all__ = ["find_ultrasound_field", "speckle_mask", "field_mask", "region_outside_field", "starts_at_probe",
           "OUTSIDE_FIELD_SHARE", "PROBE_STRIP_PX"]

# Local-statistics window (pixels): large enough for speckle, small enough for sharp edges.
_WINDOW_PX = 5
# A pixel is textured when its local standard deviation exceeds this fraction of full scale
# (about 1.3 grey levels of 255): flat UI backgrounds are exactly constant, dark speckle is not.
_STD_FLOOR = 0.005
# Saturated (white text, bright UI) and strongly coloured pixels are not speckle.
_SATURATED = 0.98
_CHROMA_MAX = 0.08
# Profile threshold: a run is where the field fraction exceeds half the profile's peak.
_RUN_LEVEL = 0.5
# Closing kernel for gaps inside the field, as a fraction of the shorter image side.
_CLOSE_FRACTION = 0.02
# Opening kernel removing thin lines and text, as a fraction of the shorter side.
_OPEN_FRACTION = 0.04
# Darkest tissue grey (0..1) a textureless field continuation may have.
_DARK_MAX = 0.06
# A flat background must cover this share of the image border to be used.
_BACKGROUND_SHARE = 0.3
# Longest image side (pixels) the morphology works at.
_WORK_SIDE_PX = 400
# Black strips thinner than this share of a side are kept when the field spans the other way.
_SNAP_FRACTION = 0.08
# Smallest field worth reporting, as a fraction of each image side.
_MIN_SIDE = 0.1
# ... and in pixels (the smallest region `Roi.validate` accepts by default).
_MIN_SIDE_PX = 8


#: A user's region with more of its area outside the ultrasound field found than this is warned.
#: Regions drawn on the image stay inside it: on the labelled sets' 599 regions the largest share
#: outside the field found is 9 % (the steered Philips field, whose edges slant), but for one
#: image whose field the finder cuts short.
OUTSIDE_FIELD_SHARE = 0.15


def region_outside_field(pixels: np.ndarray, roi: Roi) -> str | None:
    """A warning when ``roi`` reaches well beyond the ultrasound field into the scanner's screen.

    The scanner's margins, text and screen edges hold bright lines that are not tissue: a region
    drawn over them can take one for an aponeurosis. The field is found as without a region
    (:func:`find_ultrasound_field`, a few milliseconds), so this is for still images, not for
    every frame of a loop.

    Parameters
    ----------
    pixels : ndarray, shape (rows, cols) or (rows, cols, 3|4)
        The whole image.
    roi : Roi
        The region the user gave.

    Returns
    -------
    str or None
        The warning, naming the field and how much of the region lies outside it, when that is
        more than :data:`OUTSIDE_FIELD_SHARE`; None otherwise.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> screen = np.full((300, 400), 0.2, np.float32)
    >>> screen[40:260, 90:330] = rng.random((220, 240))
    >>> region_outside_field(screen, Roi(100, 50, 200, 200)) is None
    True
    >>> region_outside_field(screen, Roi(0, 0, 400, 300))  # doctest: +ELLIPSIS
    'the region reaches beyond the ultrasound image: 56 % of it lies outside the field found at 90,40,240,220 ...'
    """
    f = find_ultrasound_field(pixels)
    outside = 1.0 - roi.overlap_px(f) / float(roi.w * roi.h)
    if outside <= OUTSIDE_FIELD_SHARE:
        return None
    return (f"the region reaches beyond the ultrasound image: {100 * outside:.0f} % of it lies outside the field "
            f"found at {f.x},{f.y},{f.w},{f.h} (scanner margins and screen edges are not tissue, and a line "
            "there can pass for an aponeurosis); draw `roi` inside the image, or leave it out to use that field")


#: Rows above a region that :func:`starts_at_probe` reads: two local-statistics windows, so that
#: the field's own top edge, which a window blurs over half its width, cannot fill them.
PROBE_STRIP_PX = 2 * _WINDOW_PX
# ... in which more than this share of the pixels must be flat: the screen's text, ticks and
# markers are sparse, tissue is speckle nearly everywhere
_SCREEN_SHARE = 0.5


def starts_at_probe(pixels: np.ndarray, roi: Roi) -> bool:
    """Whether ``roi`` begins at the top of the ultrasound field, under the probe.

    It does when the :data:`PROBE_STRIP_PX` rows just above it (over its columns) are the
    scanner's screen: more than half of their pixels are not speckle (:func:`speckle_mask`). Above
    the field's top there is no tissue, so the bright band there is the skin's echo, never an
    aponeurosis (skin and fat lie above every muscle). A region beginning a few pixels into the
    field still counts (2 px on a sharp edge, more under a blurred one). One beginning at the
    image's top row is not known to begin at the probe (an export cropped to the field, or to
    the muscle: both start in tissue as far as anything shows), and neither is one whose rows
    above hold text or ticks over half their pixels.

    Parameters
    ----------
    pixels : ndarray, shape (rows, cols) or (rows, cols, 3|4)
        The whole image, grey or colour, as :func:`speckle_mask` takes it.
    roi : Roi
        The region, inside the image.

    Returns
    -------
    bool

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> screen = np.full((300, 400), 0.2, np.float32)
    >>> screen[40:260, 90:330] = rng.random((220, 240))
    >>> starts_at_probe(screen, Roi(100, 40, 200, 100)), starts_at_probe(screen, Roi(100, 60, 200, 100))
    (True, False)
    >>> starts_at_probe(screen, Roi(100, 0, 200, 100))  # nothing above
    False
    """
    top = max(0, roi.y - PROBE_STRIP_PX)
    if top == roi.y:
        return False
    # the rows above alone (reflected at the strip's edges): the region's own texture must not
    # reach into them through the window
    grey, chroma = _grey_and_chroma(np.asarray(pixels)[top:roi.y, roi.x:roi.x + roi.w])
    return float((~_speckle(grey, chroma)).mean()) > _SCREEN_SHARE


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
    return _speckle(grey, chroma)


def _speckle(grey: np.ndarray, chroma: np.ndarray | None) -> np.ndarray:
    k = (_WINDOW_PX, _WINDOW_PX)
    mean = cv2.boxFilter(grey, cv2.CV_32F, k, borderType=cv2.BORDER_REFLECT)
    sq = cv2.sqrBoxFilter(grey, cv2.CV_32F, k, borderType=cv2.BORDER_REFLECT)
    var = cv2.subtract(sq, cv2.multiply(mean, mean))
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
    grey, chroma = _grey_and_chroma(a)
    grey_full = grey
    # Morphology and profiles run on reduced masks: the field is large, and a pixel or two
    # of precision is worth far less than the time saved on big screenshots. Texture is
    # measured at up to half that reduction (area averaging keeps flat areas flat).
    step = max(1, int(np.ceil(max(rows, cols) / _WORK_SIDE_PX)))
    pre = max(1, step // 2)
    if pre > 1:
        psize = (-(-cols // pre), -(-rows // pre))
        grey = cv2.resize(grey, psize, interpolation=cv2.INTER_AREA)
        if chroma is not None:
            chroma = cv2.resize(chroma, psize, interpolation=cv2.INTER_AREA)
    mask = _speckle(grey, chroma)
    signal = _off_background(grey)
    if step > 1:
        size = (-(-cols // step), -(-rows // step))
        mask = _shrink(mask, size)
        if signal is not None:
            signal = _shrink(signal, size)
    m = field_mask(mask, signal).astype(np.float32)
    srows, scols = m.shape
    y0, y1, x0, x1 = 0, srows, 0, scols
    for _ in range(2):
        x0, x1 = _longest_run(m[y0:y1].mean(axis=0), _RUN_LEVEL)
        y0, y1 = _longest_run(m[:, x0:x1].mean(axis=1), _RUN_LEVEL)
    y0, y1, x0, x1 = _largest_inner_rectangle(m > 0.5, y0, y1, x0, x1)
    fx, fy = cols / scols, rows / srows
    x0, x1 = int(round(x0 * fx)), min(cols, int(round(x1 * fx)))
    y0, y1 = int(round(y0 * fy)), min(rows, int(round(y1 * fy)))
    # The texture window reaches half its width past the field's edge; give that halo back
    # wherever the edge is not the image border.
    halo = (_WINDOW_PX // 2) * pre
    x0, x1 = (x0 + halo if x0 > 0 else 0), (x1 - halo if x1 < cols else cols)
    y0, y1 = (y0 + halo if y0 > 0 else 0), (y1 - halo if y1 < rows else rows)
    # An export cropped to the field reaches two opposite borders; thin black strips left
    # at the other two are crop slack (the scanner's black edge, perhaps with a label on it),
    # not a UI panel: keep them, so that such an export is analysed whole.
    def slack(strip: np.ndarray, width: int, side: int) -> bool:
        return 0 < width <= _SNAP_FRACTION * side and float(np.median(strip)) <= _DARK_MAX

    if y0 == 0 and y1 == rows:
        x0 = 0 if slack(grey_full[:, :x0], x0, cols) else x0
        x1 = cols if slack(grey_full[:, x1:], cols - x1, cols) else x1
    if x0 == 0 and x1 == cols:
        y0 = 0 if slack(grey_full[:y0], y0, rows) else y0
        y1 = rows if slack(grey_full[y1:], rows - y1, rows) else y1
    if (x1 - x0) < max(_MIN_SIDE * cols, _MIN_SIDE_PX) or (
        y1 - y0
    ) < max(_MIN_SIDE * rows, _MIN_SIDE_PX):
        return Roi.full((rows, cols))
    return Roi(x0, y0, x1 - x0, y1 - y0)


def _off_background(grey: np.ndarray) -> np.ndarray | None:
    """Dark pixels that differ from a flat screen background, when the screen has one.

    The background is the most common value on the image border, if it covers a good part
    of it. Scanners map the weakest echoes to a low grey level distinct from the exactly
    flat background, so clipped-dark tissue deep in the field counts as signal here even
    though it has no texture. Only dark pixels count: the growth is meant for such tissue,
    not for UI panels drawn in another flat grey.
    """
    border = np.concatenate([grey[0], grey[-1], grey[:, 0], grey[:, -1]])
    values, counts = np.unique(border, return_counts=True)
    k = int(np.argmax(counts))
    if counts[k] < _BACKGROUND_SHARE * border.size:
        return None
    return (grey != values[k]) & (grey <= _DARK_MAX)


def field_mask(mask: np.ndarray, signal: np.ndarray | None = None) -> np.ndarray:
    """The field as a filled convex region: the largest textured component, gaps closed.

    Clipped-black tissue (deep attenuation, dark bands between fascicles) is flat like the
    screen background, but lies inside the field: the field's convex hull takes it back in,
    while text and UI marks, separated from the field by flat margins, stay out.

    Parameters
    ----------
    mask : ndarray of bool, shape (rows, cols)
        Speckle mask (:func:`speckle_mask`).
    signal : ndarray of bool, shape (rows, cols), optional
        Pixels off the flat screen background; they extend the field's columns over tissue
        too dark to show texture (see :func:`_extend_vertically`).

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
    if signal is not None:
        filled = _extend_vertically(filled.astype(bool), signal)
    return filled.astype(bool)


def _extend_vertically(field: np.ndarray, signal: np.ndarray) -> np.ndarray:
    """Grow each column of ``field`` up and down through contiguous ``signal`` pixels.

    Depth runs down the columns: tissue too dark for texture continues the field below (or
    above) its textured part until the flat background starts. A flat gap stops the growth,
    so UI panels beyond a margin are never reached.
    """
    out = field.copy()
    for y in range(1, out.shape[0]):
        out[y] |= signal[y] & out[y - 1]
    for y in range(out.shape[0] - 2, -1, -1):
        out[y] |= signal[y] & out[y + 1]
    return out


def _shrink(mask: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Reduce a boolean mask to ``size`` (cols, rows) by majority over each area."""
    scaled = mask.view(np.uint8) * np.uint8(255)
    return cv2.resize(scaled, size, interpolation=cv2.INTER_AREA) > 127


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


def _largest_inner_rectangle(
    field: np.ndarray, y0: int, y1: int, x0: int, x1: int
) -> tuple[int, int, int, int]:
    """The largest axis-aligned rectangle inside a (nearly convex) field, within bounds.

    Each row of the field is an interval ``[left, right)``; a rectangle spanning rows
    ``a..b`` can be as wide as ``min(right) - max(left)`` over those rows. All ``(a, b)`` are
    tried with running maxima and minima, one vector operation per first row.
    """
    sub = field[y0:y1, x0:x1]
    n, w = sub.shape
    if n == 0 or w == 0:
        return y0, y1, x0, x1
    has = sub.any(axis=1)
    left = np.where(has, np.argmax(sub, axis=1), w)
    right = np.where(has, w - np.argmax(sub[:, ::-1], axis=1), 0)
    def from_row(a: int) -> tuple[int, int, int, int, int]:
        lmax = np.maximum.accumulate(left[a:])
        rmin = np.minimum.accumulate(right[a:])
        area = np.clip(rmin - lmax, 0, None) * np.arange(1, n - a + 1)
        k = int(np.argmax(area))
        return int(area[k]), a, a + k + 1, int(lmax[k]), int(rmin[k])

    # Coarse pass over first rows, then every row near the best one: the area changes
    # smoothly with the first row for a convex field.
    stride = max(1, n // 64)
    best = max(from_row(a) for a in range(0, n, stride))
    near = range(max(0, best[1] - stride + 1), min(n, best[1] + stride))
    best = max([best, *(from_row(a) for a in near)])
    if best[0] == 0:
        return y0, y1, x0, x1
    _, a, b, lo, hi = best
    return y0 + a, y0 + b, x0 + lo, x0 + hi
