"""Synthetic scanner screenshots: an ultrasound field inside a device's screen, with a depth ruler.

Three layouts imitate the screenshots users save: ``telemed`` (grey interface, a ruler line
left of the field with a tick every centimetre, the depth's end labels, and a lateral ruler
below), ``philips`` (black screen, centimetre ticks at the right edge, the zero tick longer,
the depth written top left) and ``ge`` (black screen, long ticks at centimetres and short ones
at half centimetres, at the left edge and below the field) and ``logiq`` (a GE LOGIQ's own
screen: at the right edge long ticks at centimetres with their numbers and short ones every
2.5 mm, a centimetre ruler above the field). ``labels`` chooses the ruler's
labels: ``"ends"`` (0 and the depth), ``"every"`` (each centimetre) or ``"none"``. The
screenshot's true scale is ``10 / px_per_cm`` mm/px, for testing
:func:`pennaview.detection.ruler.read_ruler`.

Examples
--------
>>> from pennaview.phantom import make_phantom
>>> from pennaview.detection.ruler import read_ruler
>>> shot = make_screenshot(make_phantom(shape=(400, 480)).pixels, "telemed", px_per_cm=88.0)
>>> round(shot.mm_per_px, 5), round(read_ruler(shot.pixels).mm_per_px, 5)
(0.11364, 0.11364)
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from pennaview.types import Roi

__all__ = ["Screenshot", "make_screenshot", "LAYOUTS"]

LAYOUTS = ("telemed", "philips", "ge", "logiq")
_MARGIN = {"telemed": (60, 120, 220, 40), "philips": (70, 130, 110, 90), "ge": (130, 50, 200, 50),
           "logiq": (60, 110, 110, 60)}


@dataclass(frozen=True)
class Screenshot:
    """A synthetic screenshot, its true scale and where the field is.

    Attributes
    ----------
    pixels : ndarray, shape (rows, cols), float32
        The screen, grey 0..1.
    mm_per_px : float
        True scale, ``10 / px_per_cm``.
    field : Roi
        Where the ultrasound image lies on the screen.
    layout : str
        One of :data:`LAYOUTS`.
    """

    pixels: np.ndarray
    mm_per_px: float
    field: Roi
    layout: str


def make_screenshot(field: np.ndarray, layout: str = "telemed", *, px_per_cm: float = 100.0,
                    labels: str = "ends", lateral: bool = True) -> Screenshot:
    """Put the grey image ``field`` (rows, cols, 0..1) into a scanner's screen with a ruler.

    Parameters
    ----------
    field : ndarray, shape (rows, cols)
        The ultrasound image; its top row is depth 0.
    layout : {'telemed', 'philips', 'ge', 'logiq'}
    px_per_cm : float
        Ruler ticks' spacing per centimetre of depth, pixels (fractional spacings are drawn
        at the nearest pixel, as a scanner does).
    labels : {'ends', 'every', 'none'}
    lateral : bool
        Draw the lateral ruler below the field as well (``telemed`` and ``ge``).

    Returns
    -------
    Screenshot

    Raises
    ------
    ValueError
        An unknown ``layout`` or ``labels``.
    """
    if layout not in LAYOUTS:
        raise ValueError(f"`layout` must be one of {', '.join(LAYOUTS)}, got {layout!r}")
    if labels not in ("ends", "every", "none"):
        raise ValueError(f"`labels` must be 'ends', 'every' or 'none', got {labels!r}")
    rows, cols = field.shape
    top, left, right, bottom = _MARGIN[layout]
    bg = 0.22 if layout == "telemed" else 0.0
    canvas = np.full((top + rows + bottom, left + cols + right), bg, dtype=np.float32)
    canvas[top:top + rows, left:left + cols] = field
    img = np.round(canvas * 255).astype(np.uint8)
    tick = 0.66 if layout == "telemed" else 0.75
    grey = int(round(tick * 255))
    n_cm = int(rows / px_per_cm)
    ys = [top + int(round(k * px_per_cm)) for k in range(n_cm + 1)]
    font = cv2.FONT_HERSHEY_SIMPLEX
    if layout == "telemed":
        x = left - 40
        cv2.line(img, (x, top), (x, top + rows - 1), grey, 1)
        for k, y in enumerate(ys):
            cv2.line(img, (x, y), (x + 5, y), grey, 2 if k else 1)
            if labels == "every" or (labels == "ends" and k in (0, n_cm)):
                cv2.putText(img, str(10 * k), (x + 8, y + (14 if k == 0 else -4)), font, 0.4, grey, 1, cv2.LINE_AA)
        if lateral:
            yb = top + rows + 12
            cv2.line(img, (x, yb), (left + cols + 60, yb), grey, 1)
            for k in range(int((cols + 60) / px_per_cm) + 1):
                xt = left - 10 + int(round(k * px_per_cm))
                cv2.line(img, (xt, yb - 5), (xt, yb), grey, 2)
    elif layout == "philips":
        xr = img.shape[1] - 2
        for k, y in enumerate(ys):
            cv2.rectangle(img, (xr - (7 if k == 0 else 3), y), (xr, y + 1), grey, -1)
            if labels == "every" and k:
                cv2.putText(img, str(k), (xr - 22, y + 4), font, 0.35, grey, 1, cv2.LINE_AA)
        if labels != "none":
            cv2.putText(img, f"{n_cm}cm", (4, top + 60), font, 0.5, grey, 1, cv2.LINE_AA)
    elif layout == "logiq":
        xr = img.shape[1] - 1
        for k in range(4 * n_cm + 1):
            y = top + int(round(k * px_per_cm / 4))
            long = k % 4 == 0
            cv2.rectangle(img, (xr - 9, y), (xr if long else xr - 4, y + 1), grey, -1)
            if long and k and labels != "none":
                cv2.putText(img, str(k // 4), (xr - 26, y + 6), font, 0.55, grey, 2, cv2.LINE_AA)
        if lateral:
            for k in range(int(cols / px_per_cm) + 1):
                xt = left + int(round(k * px_per_cm))
                cv2.rectangle(img, (xt, top - 18), (xt + 1, top - 12), grey, -1)
    else:  # ge: long ticks at centimetres, short ones halfway
        for k in range(2 * n_cm + 1):
            y = top + int(round(k * px_per_cm / 2))
            cv2.line(img, (1 if k % 2 == 0 else 4, y), (6, y), grey, 1)
            if labels == "every" and k % 2 == 0 and k:
                cv2.putText(img, str(k // 2), (12, y + 4), font, 0.35, grey, 1, cv2.LINE_AA)
        if lateral:
            yb = top + rows + 3
            for k in range(int(2 * cols / px_per_cm) + 1):
                xt = left + int(round(k * px_per_cm / 2))
                cv2.line(img, (xt, yb), (xt, yb + (5 if k % 2 == 0 else 2)), grey, 1)
    return Screenshot(img.astype(np.float32) / 255.0, 10.0 / px_per_cm, Roi(left, top, cols, rows), layout)
