"""What the page draws and shows for one measurement, as plain JSON-ready values.

The page draws the overlay itself (SVG over the image) from these numbers: the region, each
aponeurosis as a polyline across the region (its fitted curve, as the PNG overlay draws it),
the representative fascicle's end points and, when measured, the detected segments. Screen
pixels throughout, x right, y down.
"""

from __future__ import annotations

import math

import numpy as np

from pennaview.measurement.result import LineFit, Measurement

__all__ = ["overlay_geometry", "measurement_view", "POLYLINE_POINTS"]

#: Points of each aponeurosis polyline across the region.
POLYLINE_POINTS = 17


def _polyline(line: LineFit | None, x0: float, x1: float) -> list[list[float]] | None:
    if line is None:
        return None
    xs = np.linspace(x0, x1, POLYLINE_POINTS)
    ys = np.polyval(line.curve, xs - line.x_centre_px) if line.curve else line.y_at(xs)
    if not np.all(np.isfinite(ys)):
        return None
    return [[round(float(x), 1), round(float(y), 1)] for x, y in zip(xs, ys)]


def overlay_geometry(m: Measurement, *, segments: bool = True) -> dict:
    """The overlay of ``m``: ``roi``, ``superficial``, ``deep``, ``fascicle``, ``segments``.

    Screen pixels of the whole image (not of the region), x right, y down; coordinates are
    rounded to 0.1 px.

    Parameters
    ----------
    m : Measurement
        A measurement of one image (:func:`pennaview.measurement.measure`).
    segments : bool
        Include the detected fascicle segments (``x1, y1, x2, y2`` each, rounded to 0.1 px).

    Returns
    -------
    dict
        ``roi``: ``[x, y, w, h]`` (int); ``superficial``, ``deep``: each aponeurosis' fitted
        curve as :data:`POLYLINE_POINTS` points ``[x, y]`` from the region's left column ``x``
        to its right one ``x + w - 1``, or ``None`` when not found (or not finite there);
        ``fascicle``: the representative fascicle's end points ``[x1, y1, x2, y2]`` or
        ``None``; with ``segments``, ``segments``: a list of ``[x1, y1, x2, y2]`` (those with
        a non-finite coordinate left out; empty when ``m`` was measured without them).

    Examples
    --------
    >>> from pennaview.phantom import make_phantom
    >>> from pennaview.measurement import measure
    >>> g = overlay_geometry(measure(make_phantom(seed=1).pixels, roi="40,60,480,320"))
    >>> g["roi"], len(g["deep"]), len(g["fascicle"])
    ([40, 60, 480, 320], 17, 4)
    """
    x, y, w, h = m.roi.as_list()
    fas = m.fascicle_line_px
    out = {
        "roi": [x, y, w, h],
        "superficial": _polyline(m.superficial, x, x + w - 1),
        "deep": _polyline(m.deep, x, x + w - 1),
        "fascicle": None if fas is None or not all(math.isfinite(v) for v in fas)
        else [round(float(v), 1) for v in fas],
    }
    if segments:
        seg = np.asarray(m.segments_px, dtype=float).reshape(-1, 4)
        out["segments"] = np.round(seg[np.all(np.isfinite(seg), axis=1)], 1).tolist()
    return out


def measurement_view(m: Measurement, *, segments: bool = True) -> dict:
    """``m`` for the page: the ``angle --json`` fields, ``mm_per_px`` and its overlay geometry.

    Parameters
    ----------
    m : Measurement
        A measurement of one image.
    segments : bool
        Include the fascicle segments in ``geometry`` (:func:`overlay_geometry`).

    Returns
    -------
    dict
        :meth:`Measurement.to_dict() <pennaview.measurement.result.Measurement.to_dict>`
        (degrees, px and mm, ``None`` where not measured), plus ``mm_per_px`` (float or
        ``None``) and ``geometry`` (:func:`overlay_geometry`); JSON-ready.

    Examples
    --------
    >>> from pennaview.phantom import make_phantom
    >>> from pennaview.measurement import measure
    >>> v = measurement_view(measure(make_phantom(seed=1).pixels, mm_per_px=0.1), segments=False)
    >>> sorted(v)[:3], v["mm_per_px"], "segments" in v["geometry"]
    (['deep_aponeurosis_angle_deg', 'fascicle_angle_deg', 'fascicle_length_mm'], 0.1, False)
    """
    d = m.to_dict()
    d["mm_per_px"] = m.mm_per_px
    d["geometry"] = overlay_geometry(m, segments=segments)
    return d
