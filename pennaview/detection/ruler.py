"""The scale of a scanner screenshot, read off its depth ruler (tick marks beside the image).

Screenshots saved from ultrasound scanners carry a depth ruler: short tick marks at whole
centimetres along one side of the ultrasound field (Telemed: ticks on a thin ruler line with
the depth's end labels; Philips: ticks at the screen's edge, the zero tick longer; GE: long
ticks at centimetres and short ones at half centimetres, or on the LOGIQ's own screen at every
2.5 mm beside the centimetre labels). :func:`read_ruler` finds such a ticked line and turns its
spacing into millimetres per pixel:

- evenly spaced ticks of one length (one or two may be longer: an end tick): one interval is 10 mm;
- long ticks (three or more) on every n-th position, short ones between: long to long is 10 mm,
  the short ones divide it in n (n = 2, 4, 5 or 10);
- long ticks in any other arrangement: unreadable.

Ticks are short bright bars, 1 to 4 px thick, on a flat background (not speckle), that share
the edge where they meet the ruler line. A ruler needs at least four ticks in an arithmetic
progression (a missing tick is allowed); every other arrangement is unreadable and gives
``mm_per_px = None`` with the reason, never a guess. The bottom (lateral) ruler, when there is
one, must agree with the depth ruler (square pixels), or the result is unreadable too.

Examples
--------
>>> import numpy as np
>>> img = np.full((400, 500), 0.2, dtype=np.float32)
>>> for y in range(20, 381, 60):           # a tick every 60 px on a line at x = 30
...     img[y, 24:30] = 0.9
>>> img[20:381, 30] = 0.9
>>> r = read_ruler(img)
>>> round(r.mm_per_px, 4), r.tick_mm, r.n_ticks, r.reason
(0.1667, 10.0, 7, None)
>>> read_ruler(np.random.default_rng(0).random((200, 200))).mm_per_px is None
True
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["RulerScale", "read_ruler", "MIN_TICKS"]

MIN_TICKS = 4
_CONTRAST = 40  # grey levels (0..255) a tick stands above its background
_MAX_TICK_THICK_PX = 4
_MAX_TICK_LEN_PX = 40
_MIN_SPACING_PX = 15
_MM_PER_PX_RANGE = (0.02, 0.5)  # a linear probe screenshot: 2 cm to 25 cm over ~500 px
_AGREE = 0.03  # depth and lateral rulers agree within 3 %


@dataclass(frozen=True)
class RulerScale:
    """A depth ruler read off a screenshot, or the reason none was.

    Attributes
    ----------
    mm_per_px : float or None
        Pixel size from the ruler; None when no ruler could be read (``reason`` says why).
    tick_spacing_px : float or None
        Distance between neighbouring ticks, pixels (least-squares over all ticks).
    tick_mm : float or None
        What one tick interval is worth, millimetres (10, or 5 between alternating long ticks).
    n_ticks : int
        Ticks found on the ruler.
    ticks_px : tuple of float
        Tick centres along the ruler (screen y for a depth ruler), pixels.
    position_px : float or None
        Where the ruler runs across (screen x of the ticks' shared edge).
    lateral_spacing_px : float or None
        Tick spacing of the lateral (bottom) ruler when there is one; it agrees with the depth
        ruler's (equal, half or double).
    reason : str or None
        Why no scale was read; None on success.
    """

    mm_per_px: float | None
    tick_spacing_px: float | None = None
    tick_mm: float | None = None
    n_ticks: int = 0
    ticks_px: tuple[float, ...] = ()
    position_px: float | None = None
    lateral_spacing_px: float | None = None
    reason: str | None = None


@dataclass(frozen=True)
class _Tick:
    along: float  # centre along the ruler (y for a depth ruler)
    near: int  # the edge shared with the ruler line (x), one per side
    far: int
    length: int


def read_ruler(pixels: np.ndarray) -> RulerScale:
    """Read the mm/px scale off a screenshot's depth ruler.

    Parameters
    ----------
    pixels : ndarray, shape (rows, cols)
        The whole screenshot (not a region of it), grey levels: floats 0..1, or integers 0..255.

    Returns
    -------
    RulerScale
        ``mm_per_px`` None with a ``reason`` when no ruler can be read.

    Examples
    --------
    >>> import numpy as np
    >>> read_ruler(np.zeros((100, 100))).reason
    'no depth ruler found (no evenly spaced tick marks beside the image)'
    """
    grey = _as_uint8(pixels)
    if grey.ndim != 2 or min(grey.shape) < 4 * _MIN_SPACING_PX:
        return RulerScale(None, reason="image too small to hold a depth ruler")
    depth = _best_ruler(_ticks(grey))
    if depth is None:
        return RulerScale(None, reason="no depth ruler found (no evenly spaced tick marks beside the image)")
    spacing, tick_mm, ticks, position = depth
    if tick_mm is None:
        return RulerScale(None, spacing, None, len(ticks), ticks, position,
                          reason="the ruler's long and short ticks follow no known pattern")
    mm = tick_mm / spacing
    if not _MM_PER_PX_RANGE[0] <= mm <= _MM_PER_PX_RANGE[1]:
        return RulerScale(None, spacing, tick_mm, len(ticks), ticks, position,
                          reason=f"ticks every {spacing:.1f} px would mean {mm:.4f} mm/px, not a B-mode scale")
    lateral = _best_ruler(_ticks(grey.T))
    lateral_px = None if lateral is None else lateral[0]
    # the lateral ruler must give the same scale, read the same way, or (its long and short
    # ticks less distinct than the depth ruler's) tick 1/2, 1 or 2 times as often
    lateral_mm = None if lateral is None or lateral[1] is None else lateral[1] / lateral[0]
    same_mm = lateral_mm is not None and abs(lateral_mm / mm - 1.0) <= _AGREE
    if lateral_px is not None and not same_mm and min(abs(lateral_px / spacing - r) / r for r in (0.5, 1.0, 2.0)) > _AGREE:
        return RulerScale(None, spacing, tick_mm, len(ticks), ticks, position, lateral_px,
                          reason=f"the depth ruler's ticks (every {spacing:.1f} px) and the lateral "
                                 f"ruler's (every {lateral_px:.1f} px) disagree")
    return RulerScale(mm, spacing, tick_mm, len(ticks), ticks, position, lateral_px)


def _as_uint8(pixels: np.ndarray) -> np.ndarray:
    a = np.asarray(pixels)
    if a.dtype == np.uint8:
        return a
    if np.issubdtype(a.dtype, np.integer):
        return np.clip(a, 0, 255).astype(np.uint8)
    return np.clip(np.nan_to_num(a.astype(np.float32)) * 255.0 + 0.5, 0, 255).astype(np.uint8)


def _ticks(grey: np.ndarray) -> list[_Tick]:
    """Short horizontal bright bars on a flat background (ticks of a vertical ruler)."""
    # Bars thinner than the kernel survive the top-hat; vertical ruler lines and flat UI do not.
    k = cv2.getStructuringElement(cv2.MORPH_RECT, (1, 2 * _MAX_TICK_THICK_PX + 1))
    tophat = cv2.morphologyEx(grey, cv2.MORPH_TOPHAT, k)
    mask = (tophat >= _CONTRAST).astype(np.uint8)
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((1, 3), np.uint8))  # at least 3 px long
    n, _, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    rows = grey.shape[0]
    out = []
    for x, y, w, h, _area in stats[1:n]:
        if h > _MAX_TICK_THICK_PX or w > _MAX_TICK_LEN_PX or w < h + 1:
            continue
        # a tick lies on a flat background: speckle above and below it is not flat
        above = grey[max(0, y - 5):max(0, y - 2), x:x + w]
        below = grey[min(rows, y + h + 2):min(rows, y + h + 5), x:x + w]
        around = np.concatenate([above.ravel(), below.ravel()]).astype(float)
        # (robustly: the ruler's own line may run through one end of it)
        if around.size == 0 or (around.std() > 8.0 and np.mean(np.abs(around - np.median(around)) <= 10) < 0.7):
            continue
        bar = grey[y:y + h, x:x + w].astype(float)
        weights = bar.mean(axis=1) - around.mean()
        if weights.min() <= 0:
            weights = np.ones(h)
        centre = y + float(np.sum(np.arange(h) * weights) / np.sum(weights))
        out.append(_Tick(centre, x, x + w - 1, w))
    return out


def _best_ruler(ticks: list[_Tick]):
    """The longest evenly spaced run of ticks sharing an edge: (spacing, tick_mm, ys, x) or None."""
    best = None
    for side in ("near", "far"):
        groups: dict[int, list[_Tick]] = {}
        for t in ticks:
            groups.setdefault(getattr(t, side), []).append(t)
        for edge in sorted(groups):
            members = groups[edge] + groups.get(edge + 1, [])  # one pixel of slack
            if len(members) < MIN_TICKS:
                continue
            found = _progression(sorted(members, key=lambda t: t.along))
            if found is None:
                continue
            spacing, chosen = found
            if best is None or len(chosen) > len(best[1]):
                best = (spacing, chosen, float(edge))
    if best is None:
        return None
    spacing, chosen, edge = best
    per_cm = _ticks_per_cm(chosen, spacing)
    tick_mm = None if per_cm is None else 10.0 / per_cm
    return spacing, tick_mm, tuple(round(float(t.along), 2) for t in chosen), edge


def _progression(members: list[_Tick]):
    """The arithmetic progression explaining most ticks (a hole of one missing tick allowed)."""
    ys = np.array([t.along for t in members])
    best = None
    for i in range(len(ys) - 1):
        s = ys[i + 1] - ys[i]
        if s < _MIN_SPACING_PX:
            continue
        # a first guess from two neighbours (their rounding makes it up to 2 px off), refined
        # by a fit over the ticks it explains, then kept to the ticks within 1.5 px of the fit
        k = np.round((ys - ys[i]) / s)
        inl = np.abs(ys - ys[i] - k * s) <= 1.0 + 0.03 * np.abs(k) * s / max(1.0, np.abs(k).max())
        if inl.sum() < MIN_TICKS:
            continue
        slope, icpt = np.polyfit(k[inl], ys[inl], 1)
        k = np.round((ys - icpt) / slope)
        inl = np.abs(ys - icpt - k * slope) <= 1.5
        if best is None or inl.sum() > best[1].sum():
            best = (slope, inl)
    if best is None or best[1].sum() < MIN_TICKS:
        return None
    s0, inl = best
    chosen = [t for t, ok in zip(members, inl) if ok]
    # one tick per position: keep the first of near-duplicates (a tick split in two)
    y = np.array([t.along for t in chosen])
    k = np.round((y - y[0]) / s0).astype(int)
    _, first = np.unique(k, return_index=True)
    chosen = [chosen[j] for j in first]
    k = k[first]
    if len(chosen) < MIN_TICKS or np.any(np.diff(k) > 2):
        return None  # too few, or a hole of two ticks or more: not one ruler
    y = np.array([t.along for t in chosen])
    slope, icpt = np.polyfit(k, y, 1)
    if np.max(np.abs(y - (icpt + slope * k))) > 1.5:
        return None
    return float(slope), chosen


def _ticks_per_cm(chosen: list[_Tick], spacing: float) -> int | None:
    """How many tick intervals make a centimetre, from the ticks' lengths; None: no known pattern.

    All ticks one length, or at most two longer ones (Philips's zero tick, or a tick that a
    screen marker touches): one per centimetre. Three or more long ticks on every n-th position and short
    ones between: n per centimetre (GE's half centimetres, n = 2; LOGIQ's 2.5 mm, n = 4; 5, 10).
    """
    lengths = np.array([t.length for t in chosen])
    k = np.round((np.array([t.along for t in chosen]) - chosen[0].along) / spacing).astype(int)
    if lengths.max() < 1.5 * lengths.min():
        return 1
    long = lengths >= (lengths.max() + lengths.min()) / 2
    if long.sum() <= 2:
        # an end tick drawn longer (Philips's zero), or a tick a screen marker touches; a
        # ruler of centimetres and subdivisions shows three long ticks or more (2 cm deep)
        return 1
    if long.sum() >= 3:
        for n in (2, 4, 5, 10):
            r = k[long][0] % n
            if np.all((k % n == r) == long):
                return n
    return None


