"""Overlay pictures: the analysed region, both aponeuroses and the fascicles over the image.

The picture is the image with its lines drawn, and below it a solid strip that holds the text,
so the values never sit on bright tissue or on the scanner's own text: the values (millimetres
when the scale is known, pixels otherwise), a legend of the line colours and the warnings. A
cine frame shows its tracked values (``values=``); a comparison draws the model's predicted
fascicle beside the measured one (``predicted=``). The file format follows the name: PNG or
JPEG (:func:`overlay_format`).

Examples
--------
>>> from pennaview.phantom import make_phantom
>>> from pennaview.measurement import measure
>>> ph = make_phantom()
>>> img = render_overlay(ph.pixels, measure(ph.pixels, mm_per_px=0.1))
>>> img.shape[1] == ph.pixels.shape[1] and img.shape[0] > ph.pixels.shape[0], img.shape[2]
(True, 3)
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from pennaview.io.atomic import atomic_write_bytes
from pennaview.measurement.result import LineFit, Measurement, Rise

__all__ = ["OverlayValues", "Predicted", "overlay_format", "render_overlay", "encode_overlay",
           "write_overlay", "strip_lines", "strip_rows_for", "render_message", "OVERLAY_SUFFIXES"]

# BGR colours
_ROI = (0, 215, 255)
_SUPERFICIAL = (80, 220, 80)
_DEEP = (255, 200, 0)
_SEGMENT = (0, 140, 255)
_FASCICLE = (40, 40, 255)
_PREDICTED = (255, 80, 255)
_STRIP = (32, 32, 32)
_TEXT = (240, 240, 240)
_WARN = (60, 200, 255)

OVERLAY_SUFFIXES = {".png": ".png", ".jpg": ".jpg", ".jpeg": ".jpg"}
_FONT = cv2.FONT_HERSHEY_SIMPLEX


@dataclass(frozen=True)
class OverlayValues:
    """Values shown in the strip instead of the measurement's own (a cine frame's tracked ones).

    A value left None is the measurement's own; NaN shows as ``n/a``.

    Attributes
    ----------
    fascicle_angle_deg, pennation_angle_deg : float or None
        Degrees.
    thickness_px, fascicle_length_px : float or None
        Pixels.
    thickness_mm, fascicle_length_mm : float or None
        Millimetres (shown instead of the pixels when finite).
    heading : str
        Put before the first line (``"frame 12  t = 0.400 s  tracked:"``, say).
    """

    fascicle_angle_deg: float | None = None
    pennation_angle_deg: float | None = None
    thickness_px: float | None = None
    fascicle_length_px: float | None = None
    thickness_mm: float | None = None
    fascicle_length_mm: float | None = None
    heading: str = ""


@dataclass(frozen=True)
class Predicted:
    """A model's predicted fascicle for the same frame.

    Attributes
    ----------
    pennation_angle_deg : float or None
        Against the measured deep aponeurosis, degrees; None or NaN draws no line.
    fascicle_length_mm : float or None
        Its length; without it (or without a scale) the line is as long as the measured one.
    """

    pennation_angle_deg: float | None
    fascicle_length_mm: float | None = None


def overlay_format(path: str | os.PathLike) -> str:
    """The image suffix OpenCV encodes for an overlay path (``.png`` or ``.jpg``), or ValueError.

    Parameters
    ----------
    path : path-like
        Ending in ``.png``, ``.jpg`` or ``.jpeg`` (any case).

    Returns
    -------
    {'.png', '.jpg'}

    Raises
    ------
    ValueError
        Any other ending.

    Examples
    --------
    >>> overlay_format("a.JPEG"), overlay_format("b.png")
    ('.jpg', '.png')
    >>> overlay_format("c.pdf")
    Traceback (most recent call last):
    ...
    ValueError: overlay c.pdf: unsupported picture format '.pdf'; use a name ending in .png, .jpg or .jpeg
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in OVERLAY_SUFFIXES:
        raise ValueError(f"overlay {p}: unsupported picture format {suffix or '(none)'!r}; "
                         "use a name ending in .png, .jpg or .jpeg")
    return OVERLAY_SUFFIXES[suffix]


def _font_scale(cols: int) -> float:
    return max(0.4, min(0.9, cols / 1300))


def strip_lines(m: Measurement, values: OverlayValues | None = None, predicted: Predicted | None = None) -> list[tuple[str, tuple]]:
    """The strip's text lines, ``(text, BGR colour)``: values, then warnings.

    Parameters
    ----------
    m : Measurement
    values : OverlayValues, optional
        Shown instead of ``m``'s own (each field left None falls back to ``m``'s).
    predicted : Predicted, optional
        Adds the predicted pennation and length.

    Returns
    -------
    list of (str, tuple of int)
        The angles and quality, then the lengths and scale, then one line per warning of
        ``m``; not yet wrapped to the image's width.

    Examples
    --------
    >>> from pennaview.phantom import make_phantom
    >>> from pennaview.measurement import measure
    >>> m = measure(make_phantom(seed=1).pixels, mm_per_px=0.1)
    >>> [text.split()[0] for text, colour in strip_lines(m)[:2]]
    ['fascicle', 'thickness']
    """
    d = m.to_dict()
    own = OverlayValues(d["fascicle_angle_deg"], d["pennation_angle_deg"], d["thickness_px"], d["fascicle_length_px"],
                        d["thickness_mm"], d["fascicle_length_mm"])
    # a value not given (not tracked, not compared) is the frame's own
    v = own if values is None else OverlayValues(
        *(getattr(values, f) if getattr(values, f) is not None else getattr(own, f)
          for f in ("fascicle_angle_deg", "pennation_angle_deg", "thickness_px", "fascicle_length_px",
                    "thickness_mm", "fascicle_length_mm")), heading=values.heading)
    head = f"{v.heading}  " if v.heading else ""
    first = (f"{head}fascicle {_deg(v.fascicle_angle_deg)}   pennation {_deg(v.pennation_angle_deg)}   "
             f"quality {d['quality']:.2f}")
    if predicted is not None:
        first += f"   predicted pennation {_deg(predicted.pennation_angle_deg)}"
    second = f"thickness {_len(v.thickness_px, v.thickness_mm)}   fascicle length {_len(v.fascicle_length_px, v.fascicle_length_mm)}"
    if m.mm_per_px is not None:
        second += f"   scale {m.mm_per_px:.4f} mm/px ({d['scale_source'] or 'given'})"
    if predicted is not None and predicted.fascicle_length_mm is not None and math.isfinite(predicted.fascicle_length_mm):
        second += f"   predicted length {predicted.fascicle_length_mm:.1f} mm"
    lines = [(first, _TEXT), (second, _TEXT)]
    lines += [(f"warning: {w}", _WARN) for w in m.warnings]
    return lines


def render_overlay(pixels: np.ndarray, m: Measurement, *, values: OverlayValues | None = None,
                   predicted: Predicted | None = None, strip_rows: int | None = None) -> np.ndarray:
    """Draw ``m`` over the grey image ``pixels`` (rows, cols, 0..1), text in a strip below.

    Parameters
    ----------
    pixels : ndarray, shape (rows, cols)
    m : Measurement
    values : OverlayValues, optional
        Shown instead of ``m``'s own values (a cine frame's tracked values).
    predicted : Predicted, optional
        A model's prediction: its fascicle is drawn through the measured one's midpoint.
    strip_rows : int, optional
        Height of the text strip, pixels; default: as tall as the text needs. Frames of one
        video take one height (text that does not fit is cut, with ``...``).

    Returns
    -------
    ndarray, shape (rows + strip, cols, 3), uint8, BGR
    """
    # Truncates rather than rounds (the background up to one grey level darker), as before.
    grey = np.clip(pixels * 255.0, 0, 255).astype(np.uint8)
    img = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
    cols = img.shape[1]
    thick = max(1, round(max(img.shape[:2]) / 500))
    x, y, w, h = m.roi.as_list()
    cv2.rectangle(img, (x, y), (x + w - 1, y + h - 1), _ROI, thick)
    for seg in np.asarray(m.segments_px, dtype=float).reshape(-1, 4):
        x1, y1, x2, y2 = np.round(seg).astype(int)
        cv2.line(img, (x1, y1), (x2, y2), _SEGMENT, thick, cv2.LINE_AA)
    for line, colour in ((m.superficial, _SUPERFICIAL), (m.deep, _DEEP)):
        if line is not None:
            _draw_aponeurosis(img, line, x, x + w - 1, colour, thick + 1)
    if m.fascicle_line_px is not None:
        x1, y1, x2, y2 = (int(round(v)) for v in m.fascicle_line_px)
        cv2.line(img, (x1, y1), (x2, y2), _FASCICLE, thick + 1, cv2.LINE_AA)
    pred = _predicted_line(m, predicted)
    if pred is not None:
        x1, y1, x2, y2 = (int(round(v)) for v in pred)
        _dashed(img, (x1, y1), (x2, y2), _PREDICTED, thick + 1)

    scale = _font_scale(cols)
    step = int(round(26 * scale)) + 6
    lines = _wrap(strip_lines(m, values, predicted), cols - 12, scale)
    legend = _legend_items(m, predicted)
    n_legend_rows = _legend_rows(legend, cols, scale)
    need = (len(lines) + n_legend_rows) * step + 10
    rows = need if strip_rows is None else int(strip_rows)
    strip = np.empty((rows, cols, 3), np.uint8)
    strip[:] = _STRIP
    yy = step - 4
    fits = max(0, (rows - 10) // step - n_legend_rows)
    shown = lines if len(lines) <= fits else lines[:max(0, fits - 1)] + [("...", _WARN)] * (fits > 0)
    for text, colour in shown:
        cv2.putText(strip, text, (6, yy), _FONT, scale, colour, 1, cv2.LINE_AA)
        yy += step
    _draw_legend(strip, legend, yy, step, scale, thick)
    return np.vstack([img, strip])


def render_message(pixels: np.ndarray, lines: list[str], *, strip_rows: int | None = None) -> np.ndarray:
    """The image without lines and ``lines`` of text below it (a frame that was not measured).

    Parameters
    ----------
    pixels : ndarray, shape (rows, cols)
        Grey, 0..1.
    lines : list of str
        The first in the text colour, the rest in the warning colour; wrapped to the width.
    strip_rows : int, optional
        Height of the text strip, pixels; default: as tall as the text needs (lines that do
        not fit are left out).

    Returns
    -------
    ndarray, shape (rows + strip, cols, 3), uint8, BGR

    Examples
    --------
    >>> render_message(np.zeros((40, 300), np.float32), ["frame 3", "unreadable"], strip_rows=50).shape
    (90, 300, 3)
    """
    img = cv2.cvtColor(np.clip(pixels * 255.0, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    cols = img.shape[1]
    scale = _font_scale(cols)
    step = int(round(26 * scale)) + 6
    wrapped = _wrap([(t, _TEXT if k == 0 else _WARN) for k, t in enumerate(lines)], cols - 12, scale)
    rows = len(wrapped) * step + 10 if strip_rows is None else int(strip_rows)
    strip = np.empty((rows, cols, 3), np.uint8)
    strip[:] = _STRIP
    for k, (text, colour) in enumerate(wrapped[:max(1, (rows - 10) // step)]):
        cv2.putText(strip, text, (6, step - 4 + k * step), _FONT, scale, colour, 1, cv2.LINE_AA)
    return np.vstack([img, strip])


def strip_rows_for(cols: int, n_lines: int, with_predicted: bool = False) -> int:
    """A strip height holding ``n_lines`` text lines and the legend (for frames of one video).

    Parameters
    ----------
    cols : int
        Image width, pixels (sets the font size and the legend's rows).
    n_lines : int
        Text lines to hold.
    with_predicted : bool
        The legend has the predicted fascicle too.

    Returns
    -------
    int
        Pixels.
    """
    scale = _font_scale(cols)
    step = int(round(26 * scale)) + 6
    items = ["region", "superficial aponeurosis", "deep aponeurosis", "fascicle"]
    items += ["predicted fascicle"] if with_predicted else []
    return (n_lines + _legend_rows([(t, _TEXT, False) for t in items], cols, scale)) * step + 10


def encode_overlay(image_bgr: np.ndarray, suffix: str = ".png") -> bytes:
    """The picture's bytes in the format of ``suffix`` (``.png`` or ``.jpg``).

    Parameters
    ----------
    image_bgr : ndarray, shape (rows, cols, 3), uint8
        From :func:`render_overlay`.
    suffix : {'.png', '.jpg'}
        As :func:`overlay_format` gives; JPEG at quality 92.

    Returns
    -------
    bytes

    Examples
    --------
    >>> encode_overlay(np.zeros((4, 4, 3), np.uint8))[:4]
    b'\\x89PNG'
    """
    params = [cv2.IMWRITE_JPEG_QUALITY, 92] if suffix == ".jpg" else []
    ok, buf = cv2.imencode(suffix, image_bgr, params)
    if not ok:  # pragma: no cover - encoding a uint8 BGR array does not fail
        raise OSError(f"could not encode the overlay as {suffix}")
    return buf.tobytes()


def write_overlay(path: str | os.PathLike, pixels: np.ndarray, m: Measurement, **kwargs) -> Path:
    """Render the overlay and write it atomically, PNG or JPEG after the name's suffix.

    Parameters
    ----------
    path : path-like
        ``.png``, ``.jpg`` or ``.jpeg``.
    pixels : ndarray, shape (rows, cols)
        Grey, 0..1.
    m : Measurement
    **kwargs
        ``values``, ``predicted``, ``strip_rows`` of :func:`render_overlay`.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        A name of another format; no file is written (:func:`overlay_format`: check it before
        a long run).
    """
    suffix = overlay_format(path)
    atomic_write_bytes(path, encode_overlay(render_overlay(pixels, m, **kwargs), suffix))
    return Path(path)


def _draw_aponeurosis(out: np.ndarray, line: LineFit, x0: int, x1: int, colour, thick: int) -> None:
    xs = np.arange(x0, x1 + 1, 4, dtype=float)
    ys = np.polyval(line.curve, xs - line.x_centre_px) if line.curve else line.y_at(xs)
    pts = np.stack([xs, ys], axis=1).round().astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(out, [pts], False, colour, thick, cv2.LINE_AA)


def _predicted_line(m: Measurement, p: Predicted | None):
    """The predicted fascicle in screen pixels, through the measured fascicle's midpoint."""
    if p is None or m.fascicle_line_px is None or m.deep is None or p.pennation_angle_deg is None \
            or not math.isfinite(p.pennation_angle_deg):
        return None
    x1, y1, x2, y2 = m.fascicle_line_px
    cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
    length = math.hypot(x2 - x1, y2 - y1)
    if p.fascicle_length_mm is not None and math.isfinite(p.fascicle_length_mm) and m.mm_per_px:
        length = p.fascicle_length_mm / m.mm_per_px
    a = m.deep.angle_rad + math.radians(p.pennation_angle_deg)  # analysis frame, against horizontal
    sx = 1.0 if m.fascicles_rise is Rise.RIGHT else -1.0  # the analysis frame is mirrored for left
    dx, dy = sx * math.cos(a) * length / 2, -math.sin(a) * length / 2
    return cx - dx, cy - dy, cx + dx, cy + dy


def _dashed(img, p0, p1, colour, thick: int, dash: int = 12) -> None:
    n = max(1, int(math.hypot(p1[0] - p0[0], p1[1] - p0[1]) // dash))
    xs, ys = np.linspace(p0[0], p1[0], n + 1), np.linspace(p0[1], p1[1], n + 1)
    for k in range(0, n, 2):
        cv2.line(img, (int(xs[k]), int(ys[k])), (int(xs[k + 1]), int(ys[k + 1])), colour, thick, cv2.LINE_AA)


def _legend_items(m: Measurement, predicted: Predicted | None):
    items = [("region", _ROI, False), ("superficial aponeurosis", _SUPERFICIAL, False),
             ("deep aponeurosis", _DEEP, False), ("fascicle", _FASCICLE, False)]
    if len(m.segments_px):
        items.append(("fascicle segments", _SEGMENT, False))
    if predicted is not None:
        items.append(("predicted fascicle", _PREDICTED, True))
    return items


def _item_width(text: str, scale: float) -> int:
    return 28 + cv2.getTextSize(text, _FONT, scale, 1)[0][0] + 18


def _legend_rows(items, cols: int, scale: float) -> int:
    rows, x = 1, 6
    for text, _, _ in items:
        wd = _item_width(text, scale)
        if x + wd > cols and x > 6:
            rows, x = rows + 1, 6
        x += wd
    return rows


def _draw_legend(strip, items, y: int, step: int, scale: float, thick: int) -> None:
    x = 6
    for text, colour, dashed in items:
        wd = _item_width(text, scale)
        if x + wd > strip.shape[1] and x > 6:
            x, y = 6, y + step
        mid = y - int(8 * scale)
        if dashed:
            _dashed(strip, (x, mid), (x + 22, mid), colour, thick + 1, dash=6)
        else:
            cv2.line(strip, (x, mid), (x + 22, mid), colour, thick + 1, cv2.LINE_AA)
        cv2.putText(strip, text, (x + 28, y), _FONT, scale, _TEXT, 1, cv2.LINE_AA)
        x += wd


def _wrap(lines, width: int, scale: float):
    out = []
    for text, colour in lines:
        words, cur = text.split(" "), ""
        for word in words:
            trial = word if not cur else f"{cur} {word}"
            if cur and cv2.getTextSize(trial, _FONT, scale, 1)[0][0] > width:
                out.append((cur, colour))
                cur = "  " + word if colour == _WARN else word
            else:
                cur = trial
        out.append((cur, colour))
    return out


def _deg(v) -> str:
    return "n/a" if v is None or not math.isfinite(v) else f"{v:.1f} deg"


def _len(px, mm) -> str:
    if mm is not None and math.isfinite(mm):
        return f"{mm:.1f} mm"
    return "n/a" if px is None or not math.isfinite(px) else f"{px:.0f} px"
