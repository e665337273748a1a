"""Overlay pictures: the analysed region, both aponeuroses and the fascicles over the image."""

from __future__ import annotations

import os

import cv2
import numpy as np

from pennaview.io.atomic import atomic_write_bytes
from pennaview.measurement.result import LineFit, Measurement

__all__ = ["render_overlay", "write_overlay"]

# BGR colours
_ROI = (0, 215, 255)
_SUPERFICIAL = (80, 220, 80)
_DEEP = (255, 200, 0)
_SEGMENT = (0, 140, 255)
_FASCICLE = (40, 40, 255)


def render_overlay(pixels: np.ndarray, m: Measurement) -> np.ndarray:
    """Draw ``m`` over the grey image ``pixels`` (rows, cols, 0..1); return BGR uint8 (rows, cols, 3).

    Examples
    --------
    >>> from pennaview.phantom import make_phantom
    >>> from pennaview.measurement import measure
    >>> ph = make_phantom()
    >>> render_overlay(ph.pixels, measure(ph.pixels)).shape[2]
    3
    """
    # Truncates rather than rounds (the background up to one grey level darker): kept so
    # overlays stay byte-identical to those already written.
    grey = np.clip(pixels * 255.0, 0, 255).astype(np.uint8)
    out = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
    thick = max(1, round(max(out.shape[:2]) / 500))
    x, y, w, h = m.roi.as_list()
    cv2.rectangle(out, (x, y), (x + w - 1, y + h - 1), _ROI, thick)
    for seg in np.asarray(m.segments_px, dtype=float).reshape(-1, 4):
        x1, y1, x2, y2 = np.round(seg).astype(int)
        cv2.line(out, (x1, y1), (x2, y2), _SEGMENT, thick, cv2.LINE_AA)
    for line, colour in ((m.superficial, _SUPERFICIAL), (m.deep, _DEEP)):
        if line is not None:
            _draw_aponeurosis(out, line, x, x + w - 1, colour, thick + 1)
    if m.fascicle_line_px is not None:
        x1, y1, x2, y2 = (int(round(v)) for v in m.fascicle_line_px)
        cv2.line(out, (x1, y1), (x2, y2), _FASCICLE, thick + 1, cv2.LINE_AA)
    d = m.to_dict()
    label = (
        f"fascicle {_deg(d['fascicle_angle_deg'])}  pennation {_deg(d['pennation_angle_deg'])}  "
        f"thickness {_num(d['thickness_px'])} px  quality {d['quality']:.2f}"
    )
    scale = max(0.4, out.shape[1] / 1400)
    org = (x + 6, y + int(22 * scale) + 4)
    cv2.putText(out, label, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), thick + 2, cv2.LINE_AA)
    cv2.putText(out, label, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), thick, cv2.LINE_AA)
    return out


def write_overlay(path: str | os.PathLike, pixels: np.ndarray, m: Measurement) -> None:
    """Render the overlay and write it as a PNG, atomically."""
    ok, buf = cv2.imencode(".png", render_overlay(pixels, m))
    if not ok:  # pragma: no cover - PNG encoding of a uint8 array does not fail
        raise OSError(f"could not encode the overlay for {path}")
    atomic_write_bytes(path, buf.tobytes())


def _draw_aponeurosis(out: np.ndarray, line: LineFit, x0: int, x1: int, colour, thick: int) -> None:
    xs = np.arange(x0, x1 + 1, 4, dtype=float)
    ys = np.polyval(line.curve, xs - line.x_centre_px) if line.curve else line.y_at(xs)
    pts = np.stack([xs, ys], axis=1).round().astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(out, [pts], False, colour, thick, cv2.LINE_AA)


def _deg(v) -> str:
    return "n/a" if v is None else f"{v:.1f} deg"


def _num(v) -> str:
    return "n/a" if v is None else f"{v:.0f}"
