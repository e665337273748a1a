"""Derived quantities exactly as ``docs/design.md`` defines them, in full-image screen pixels."""

from __future__ import annotations

import math

import numpy as np

from pennaview.measurement.result import LineFit, Rise

__all__ = ["line_fit", "thickness_px", "representative_fascicle"]


def line_fit(
    *, x_centre_px: float, y_centre_px: float, slope: float, rise: Rise, curve: tuple[float, ...] = (), score: float = 0.0
) -> LineFit:
    """A :class:`LineFit` from a screen line ``y = y_c + slope (x - x_c)`` (y down).

    The angle is in the analysis frame: counter-clockwise positive on screen, mirrored
    left-right when the fascicles rise to the left.

    Parameters
    ----------
    x_centre_px, y_centre_px : float
        A point of the line, full-image screen pixels.
    slope : float
        Screen slope ``dy/dx`` (y down).
    rise : Rise
        The fascicles' direction, which sets the analysis frame.
    curve : tuple of float
        Polynomial coefficients in ``x - x_centre_px`` kept for drawing.
    score : float
        The band's line score.

    Returns
    -------
    LineFit

    Examples
    --------
    >>> round(math.degrees(line_fit(x_centre_px=0, y_centre_px=0, slope=-1.0, rise=Rise.RIGHT).angle_rad), 6)
    45.0
    >>> round(math.degrees(line_fit(x_centre_px=0, y_centre_px=0, slope=-1.0, rise=Rise.LEFT).angle_rad), 6)
    -45.0
    """
    screen = math.atan(-slope)
    angle = screen if rise is Rise.RIGHT else -screen
    return LineFit(
        x_centre_px=float(x_centre_px),
        y_centre_px=float(y_centre_px),
        slope=float(slope),
        angle_rad=float(angle),
        curve=tuple(float(c) for c in curve),
        score=float(score),
    )


def thickness_px(superficial: LineFit, deep: LineFit, x_px: float) -> float:
    """Vertical distance between the two lines at screen ``x_px``.

    Parameters
    ----------
    superficial, deep : LineFit
    x_px : float
        Screen x, pixels (the region's horizontal centre, by ``docs/design.md``).

    Returns
    -------
    float
        Pixels; negative when ``deep`` lies above ``superficial`` there.

    Examples
    --------
    >>> s = line_fit(x_centre_px=0, y_centre_px=10, slope=0.0, rise=Rise.RIGHT)
    >>> d = line_fit(x_centre_px=0, y_centre_px=90, slope=0.5, rise=Rise.RIGHT)
    >>> thickness_px(s, d, 20.0)
    90.0
    """
    return float(deep.y_at(x_px) - superficial.y_at(x_px))


def representative_fascicle(
    superficial: LineFit, deep: LineFit, *, fascicle_angle_rad: float, rise: Rise, x_px: float
) -> tuple[float, tuple[float, float, float, float]] | None:
    """Length and end points of the representative fascicle (``docs/design.md``).

    The line at the fascicle angle through the point midway between the aponeuroses at
    ``x_px``, cut by both aponeurosis lines (extrapolated as needed).

    Parameters
    ----------
    superficial, deep : LineFit
        The aponeurosis lines, full-image screen pixels.
    fascicle_angle_rad : float
        Fascicle angle, analysis frame (positive).
    rise : Rise
        The fascicles' direction on screen.
    x_px : float
        Screen x of the midpoint, pixels.

    Returns
    -------
    (length_px, (x_sup, y_sup, x_deep, y_deep)) or None
        Length and end points in screen pixels; None when a line is parallel to the fascicle.

    Examples
    --------
    >>> s = line_fit(x_centre_px=0, y_centre_px=0, slope=0.0, rise=Rise.RIGHT)
    >>> d = line_fit(x_centre_px=0, y_centre_px=100, slope=0.0, rise=Rise.RIGHT)
    >>> L, _ = representative_fascicle(s, d, fascicle_angle_rad=math.radians(30), rise=Rise.RIGHT, x_px=0)
    >>> round(L, 6)
    200.0
    """
    screen = fascicle_angle_rad if rise is Rise.RIGHT else math.pi - fascicle_angle_rad
    dx, dy = math.cos(screen), -math.sin(screen)
    px = float(x_px)
    py = 0.5 * (float(superficial.y_at(px)) + float(deep.y_at(px)))
    ends = []
    for ln in (superficial, deep):
        # P + t d on y = y0 + m (x - xc)
        den = dy - ln.slope * dx
        if abs(den) < 1e-9:
            return None
        t = (float(ln.y_at(px)) - py) / den
        ends.append((px + t * dx, py + t * dy))
    (x1, y1), (x2, y2) = ends
    length = float(np.hypot(x2 - x1, y2 - y1))
    return length, (x1, y1, x2, y2)
