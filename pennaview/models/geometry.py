"""Fixed-thickness pennation geometry, in closed form, with the paper's (4A)-(4D) as an oracle.

A unipennate part of initial fibre length ``l0`` at initial pennation ``alpha_p0`` keeps its
thickness ``tt = l0 * sin(alpha_p0)`` (paper section 2.1). When the insertion moves by ``x``
(positive = shortening) the fibre length is

    l = sqrt((l0*cos(alpha_p0) - x)**2 + tt**2),     l * sin(alpha_p) = tt,

the fibre shortening is ``x0 = l0 - l`` and its rate is ``xdot0 = xdot * cos(alpha_p)``. These are
(4A)-(4D) solved once by hand, so no root finding is needed inside an ODE right-hand side.
The pennation reaches 90 degrees (``l = tt``) at ``x = l0*cos(alpha_p0)``: the geometric limit.
Models whose state is the fibre shortening itself (BZ, ``x0 = x_w``) use the same geometry read
from ``x0``: ``sin(alpha_p) = tt / (l0 - x0)`` (4A), 90 degrees at ``x0 = l0 - tt``.

Examples
--------
>>> import math
>>> g = fibre_state(0.03952, l0_m=0.3429, alpha_p0_rad=math.radians(15.0))
>>> round(math.degrees(g.alpha_rad), 2), round(g.x0_m, 5)
(16.92, 0.038)
>>> round(math.degrees(pennation_from_x0_rad(0.038, l0_m=0.3429, alpha_p0_rad=math.radians(15.0))), 2)
16.92
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "FibreState",
    "thickness_m",
    "limit_x_m",
    "limit_x0_m",
    "fibre_state",
    "fibre_length_m",
    "pennation_rad",
    "pennation_from_x0_rad",
    "x0_from_x",
    "x_from_x0",
    "x0_rate",
    "paper_alpha_4a",
    "paper_x0_4b",
    "paper_x0dot_4c",
    "paper_a_4d",
]


@dataclass(frozen=True)
class FibreState:
    """Geometry of one part at insertion displacement ``x_m``.

    Attributes
    ----------
    l_m : fibre length.
    x0_m : fibre shortening ``l0 - l``.
    alpha_rad : pennation angle.
    cos_alpha, sin_alpha : its cosine and sine.
    """

    l_m: float
    x0_m: float
    alpha_rad: float
    cos_alpha: float
    sin_alpha: float


def thickness_m(l0_m, alpha_p0_rad):
    """Constant muscle thickness ``tt = l0 * sin(alpha_p0)`` (eq. 2).

    Parameters
    ----------
    l0_m : float or array_like
        Initial fibre (part) length, m.
    alpha_p0_rad : float or array_like
        Initial pennation, rad.

    Returns
    -------
    float or ndarray
        Thickness, m, the broadcast shape of the inputs.

    Examples
    --------
    >>> round(float(thickness_m(0.3429, math.radians(15.0))), 6)
    0.088749
    """
    return l0_m * np.sin(alpha_p0_rad)


def limit_x_m(l0_m: float, alpha_p0_rad: float) -> float:
    """Insertion displacement at which the pennation reaches 90 degrees (``l = tt``).

    Parameters
    ----------
    l0_m : float
        Initial fibre (part) length ``l0``, m.
    alpha_p0_rad : float
        Initial pennation ``alpha_p0``, rad.

    Returns
    -------
    float
        ``l0 cos(alpha_p0)``, m.

    Examples
    --------
    >>> round(limit_x_m(0.3429, math.radians(15.0)), 6)
    0.331216
    """
    return l0_m * math.cos(alpha_p0_rad)


def limit_x0_m(l0_m: float, alpha_p0_rad: float) -> float:
    """Fibre shortening at which the pennation reaches 90 degrees: ``l0 - tt``.

    Parameters
    ----------
    l0_m : float
        Initial fibre (part) length ``l0``, m.
    alpha_p0_rad : float
        Initial pennation ``alpha_p0``, rad.

    Returns
    -------
    float
        ``l0 (1 - sin(alpha_p0))``, m.

    Examples
    --------
    >>> round(limit_x0_m(0.3429, math.radians(15.0)), 6)
    0.254151
    """
    return l0_m - l0_m * math.sin(alpha_p0_rad)


def fibre_state(x_m: float, *, l0_m: float, alpha_p0_rad: float) -> FibreState:
    """Scalar closed-form geometry at insertion displacement ``x_m`` (see module docstring).

    Parameters
    ----------
    x_m : float
        Insertion displacement ``x``, m, positive = shortening.
    l0_m : float
        Initial fibre (part) length ``l0``, m.
    alpha_p0_rad : float
        Initial pennation ``alpha_p0``, rad.

    Returns
    -------
    FibreState
        Fibre length, shortening and pennation at ``x_m`` (90 deg at ``x = l0 cos(alpha_p0)``,
        past 90 deg beyond it).
    """
    d = l0_m * math.cos(alpha_p0_rad) - x_m
    tt = l0_m * math.sin(alpha_p0_rad)
    l = math.hypot(d, tt)
    c = d / l
    s = tt / l
    return FibreState(l, l0_m - l, math.atan2(tt, d), c, s)


def fibre_length_m(x_m, *, l0_m, alpha_p0_rad):
    """Fibre length ``l = sqrt((l0 cos(alpha_p0) - x)**2 + tt**2)`` at insertion displacement.

    Parameters
    ----------
    x_m : float or array_like
        Insertion displacement ``x``, m, positive = shortening.
    l0_m : float
        Initial fibre (part) length ``l0``, m.
    alpha_p0_rad : float
        Initial pennation ``alpha_p0``, rad.

    Returns
    -------
    ndarray
        Fibre length, m, the shape of ``x_m``.

    Examples
    --------
    >>> round(float(fibre_length_m(0.0, l0_m=0.3429, alpha_p0_rad=math.radians(15.0))), 6)
    0.3429
    """
    d = l0_m * np.cos(alpha_p0_rad) - np.asarray(x_m, dtype=float)
    return np.hypot(d, l0_m * np.sin(alpha_p0_rad))


def pennation_rad(x_m, *, l0_m, alpha_p0_rad):
    """Pennation angle at insertion displacement ``x_m``; 90 deg exactly at the limit.

    Parameters
    ----------
    x_m : float or array_like
        Insertion displacement ``x``, m, positive = shortening.
    l0_m : float
        Initial fibre (part) length ``l0``, m.
    alpha_p0_rad : float
        Initial pennation ``alpha_p0``, rad.

    Returns
    -------
    ndarray
        Pennation ``alpha_p``, rad, the shape of ``x_m``.
    """
    d = l0_m * np.cos(alpha_p0_rad) - np.asarray(x_m, dtype=float)
    return np.arctan2(l0_m * np.sin(alpha_p0_rad), d)


def pennation_from_x0_rad(x0_m, *, l0_m, alpha_p0_rad):
    """Pennation angle at fibre shortening ``x0_m``: (4A), ``arcsin(tt / (l0 - x0))``.

    90 deg at and past the limit ``x0 = l0 - tt`` (where (4A) has no solution), so a state
    that overshoots it in an integrator's last step still reports a finite angle.

    Parameters
    ----------
    x0_m : float or array_like
        Fibre shortening ``x0``, m.
    l0_m : float
        Initial fibre (part) length ``l0``, m.
    alpha_p0_rad : float
        Initial pennation ``alpha_p0``, rad.

    Returns
    -------
    ndarray
        Pennation ``alpha_p``, rad, the shape of ``x0_m``.
    """
    x0 = np.asarray(x0_m, dtype=float)
    tt = l0_m * math.sin(alpha_p0_rad)
    past = x0 >= l0_m - tt
    ratio = tt / np.where(past, tt, l0_m - x0)
    return np.where(past, math.pi / 2, np.arcsin(np.minimum(ratio, 1.0)))


def x0_from_x(x_m, *, l0_m, alpha_p0_rad):
    """Fibre shortening ``x0 = l0 - l`` from insertion displacement ``x``.

    Parameters
    ----------
    x_m : float or array_like
        Insertion displacement ``x``, m, positive = shortening.
    l0_m : float
        Initial fibre (part) length ``l0``, m.
    alpha_p0_rad : float
        Initial pennation ``alpha_p0``, rad.

    Returns
    -------
    ndarray
        Fibre shortening, m, the shape of ``x_m``.
    """
    return l0_m - fibre_length_m(x_m, l0_m=l0_m, alpha_p0_rad=alpha_p0_rad)


def x_from_x0(x0_m, *, l0_m, alpha_p0_rad):
    """Insertion displacement from fibre shortening (the branch before the 90 deg limit).

    The inverse of :func:`x0_from_x` for ``x <= l0 cos(alpha_p0)``; ``nan`` past the limit
    ``x0 > l0 - tt``.

    Parameters
    ----------
    x0_m : float or array_like
        Fibre shortening ``x0``, m.
    l0_m : float
        Initial fibre (part) length ``l0``, m.
    alpha_p0_rad : float
        Initial pennation ``alpha_p0``, rad.

    Returns
    -------
    ndarray
        Insertion displacement ``x``, m, the shape of ``x0_m``.

    Examples
    --------
    >>> kw = dict(l0_m=0.3429, alpha_p0_rad=math.radians(15.0))
    >>> round(float(x_from_x0(x0_from_x(0.02, **kw), **kw)), 12)
    0.02
    """
    l = l0_m - np.asarray(x0_m, dtype=float)
    tt = l0_m * np.sin(alpha_p0_rad)
    return l0_m * np.cos(alpha_p0_rad) - np.sqrt(l**2 - tt**2)


def x0_rate(x_m, xdot_m_per_s, *, l0_m, alpha_p0_rad):
    """``xdot0 = xdot * cos(alpha_p)``: the closed form of (4C).

    Parameters
    ----------
    x_m : float or array_like
        Insertion displacement ``x``, m.
    xdot_m_per_s : float or array_like
        Insertion velocity ``xdot``, m/s.
    l0_m : float
        Initial fibre (part) length ``l0``, m.
    alpha_p0_rad : float
        Initial pennation ``alpha_p0``, rad.

    Returns
    -------
    ndarray
        Fibre shortening rate ``xdot0``, m/s, the broadcast shape of ``x_m`` and
        ``xdot_m_per_s``.
    """
    d = l0_m * np.cos(alpha_p0_rad) - np.asarray(x_m, dtype=float)
    return xdot_m_per_s * d / np.hypot(d, l0_m * np.sin(alpha_p0_rad))


# --- The paper's printed relations, kept verbatim as a test oracle -------------------------

def paper_alpha_4a(x0_m, *, l0_m, alpha_p0_rad):
    """(4A): ``alpha_p = arcsin(l0 sin(alpha_p0) / (l0 - x0))``, as printed.

    Parameters
    ----------
    x0_m : float or array_like
        Fibre shortening ``x0``, m.
    l0_m : float
        Initial fibre (part) length ``l0``, m.
    alpha_p0_rad : float
        Initial pennation ``alpha_p0``, rad.

    Returns
    -------
    ndarray
        Pennation ``alpha_p``, rad (``nan`` past the 90 deg limit).
    """
    return np.arcsin(l0_m * np.sin(alpha_p0_rad) / (l0_m - x0_m))


def paper_x0_4b(x_m, alpha_rad, *, l0_m, alpha_p0_rad):
    """(4B): ``x0 = l0 + (x cos(alpha_p0) - l0) / cos(alpha_p - alpha_p0)``, as printed.

    Parameters
    ----------
    x_m : float or array_like
        Insertion displacement ``x``, m.
    alpha_rad : float or array_like
        Pennation ``alpha_p`` at ``x``, rad.
    l0_m : float
        Initial fibre (part) length ``l0``, m.
    alpha_p0_rad : float
        Initial pennation ``alpha_p0``, rad.

    Returns
    -------
    ndarray
        Fibre shortening ``x0``, m.

    Examples
    --------
    The printed relation agrees with the closed form:

    >>> a0 = math.radians(15.0)
    >>> al = pennation_rad(0.03952, l0_m=0.3429, alpha_p0_rad=a0)
    >>> bool(np.isclose(paper_x0_4b(0.03952, al, l0_m=0.3429, alpha_p0_rad=a0),
    ...                 x0_from_x(0.03952, l0_m=0.3429, alpha_p0_rad=a0)))
    True
    """
    return l0_m + (x_m * np.cos(alpha_p0_rad) - l0_m) / np.cos(alpha_rad - alpha_p0_rad)


def paper_a_4d(x0_m, *, l0_m, alpha_p0_rad):
    """(4D): ``A(x0)``, the derivative of (4A) with respect to ``x0``, as printed.

    Parameters
    ----------
    x0_m : float or array_like
        Fibre shortening ``x0``, m.
    l0_m : float
        Initial fibre (part) length ``l0``, m.
    alpha_p0_rad : float
        Initial pennation ``alpha_p0``, rad.

    Returns
    -------
    ndarray
        ``d alpha_p / d x0``, rad/m.
    """
    r = l0_m * np.sin(alpha_p0_rad) / (l0_m - x0_m)
    return l0_m * np.sin(alpha_p0_rad) / (l0_m - x0_m) ** 2 / np.sqrt(1.0 - r**2)


def paper_x0dot_4c(xdot_m_per_s, x0_m, alpha_rad, *, l0_m, alpha_p0_rad):
    """(4C): ``xdot0 = xdot cos(alpha_p0) / (cos(da) - A(x0) sin(da) (x0 - l0))``, as printed,
    with ``da = alpha_p - alpha_p0`` and ``A`` of (4D).

    Parameters
    ----------
    xdot_m_per_s : float or array_like
        Insertion velocity ``xdot``, m/s.
    x0_m : float or array_like
        Fibre shortening ``x0``, m.
    alpha_rad : float or array_like
        Pennation ``alpha_p``, rad.
    l0_m : float
        Initial fibre (part) length ``l0``, m.
    alpha_p0_rad : float
        Initial pennation ``alpha_p0``, rad.

    Returns
    -------
    ndarray
        Fibre shortening rate ``xdot0``, m/s.
    """
    da = alpha_rad - alpha_p0_rad
    a = paper_a_4d(x0_m, l0_m=l0_m, alpha_p0_rad=alpha_p0_rad)
    return xdot_m_per_s * np.cos(alpha_p0_rad) / (np.cos(da) - a * np.sin(da) * (x0_m - l0_m))
