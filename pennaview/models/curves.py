"""Hill-type muscle curves: Thelen (2003) as OpenSim's ``Thelen2003Muscle`` implements them.

All curves are normalised: fibre length by the optimal fibre length, velocity by
``v_max * l_opt`` (lengthening positive), forces by the maximum isometric force, tendon strain
``(l_t - l_slack) / l_slack``. Constants are OpenSim's ``Thelen2003Muscle`` defaults
(``constructProperties``: ``FmaxMuscleStrain = 0.6``, ``KshapeActive = 0.45``,
``KshapePassive = 5.0``, ``Af = 0.25``, ``Flen = 1.8``, ``FmaxTendonStrain = 0.033``), as in
Thelen DG, J Biomech Eng 2003;125:70-77, eqs. 1-7. The force-velocity curve is Thelen's eqs. 6-7
solved for the force at full activation (the ``0.25 + 0.75 a`` velocity scaling at ``a = 1``).

Any object with ``active_fl``, ``passive_fl``, ``force_velocity`` and ``tendon`` methods can be
passed to :class:`~pennaview.models.hill_zajac.HillZajac` instead.

Examples
--------
>>> c = ThelenCurves()
>>> float(c.active_fl(1.0)), float(c.passive_fl(0.9)), float(c.force_velocity(0.0))
(1.0, 0.0, 1.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["ThelenCurves"]


@dataclass(frozen=True, kw_only=True)
class ThelenCurves:
    """Thelen 2003 curves with OpenSim's default constants (names as in OpenSim).

    Attributes
    ----------
    KshapeActive, KshapePassive : float
        Shape factors of the active and passive force-length curves.
    FmaxMuscleStrain : float
        Passive muscle strain at maximal isometric force.
    Af, Flen : float
        Force-velocity shape factor and maximal lengthening force (normalised).
    FmaxTendonStrain : float
        Tendon strain at maximal isometric force.

    Examples
    --------
    >>> float(ThelenCurves().active_fl(1.0))
    1.0
    """

    KshapeActive: float = 0.45
    KshapePassive: float = 5.0
    FmaxMuscleStrain: float = 0.6
    Af: float = 0.25
    Flen: float = 1.8
    FmaxTendonStrain: float = 0.033

    def active_fl(self, l_norm):
        """Active force-length ``exp(-(l - 1)^2 / KshapeActive)`` (Thelen eq. 3).

        Parameters
        ----------
        l_norm : float or array_like
            Fibre length over the optimal fibre length.

        Returns
        -------
        ndarray
            Normalised active force, 1 at ``l_norm = 1``, the shape of ``l_norm``.
        """
        l_norm = np.asarray(l_norm, dtype=float)
        return np.exp(-((l_norm - 1.0) ** 2) / self.KshapeActive)

    def passive_fl(self, l_norm):
        """Passive force-length (Thelen eq. 2), zero at or below the optimal length.

        ``(exp(KshapePassive (l - 1) / FmaxMuscleStrain) - 1) / (exp(KshapePassive) - 1)``.

        Parameters
        ----------
        l_norm : float or array_like
            Fibre length over the optimal fibre length.

        Returns
        -------
        ndarray
            Normalised passive force, 1 at ``l_norm = 1 + FmaxMuscleStrain``.

        Examples
        --------
        >>> round(float(ThelenCurves().passive_fl(1.6)), 9)
        1.0
        """
        l_norm = np.asarray(l_norm, dtype=float)
        k, e0 = self.KshapePassive, self.FmaxMuscleStrain
        f = (np.exp(k * (l_norm - 1.0) / e0) - 1.0) / (math.exp(k) - 1.0)
        return np.where(l_norm > 1.0, f, 0.0)

    def force_velocity(self, v_norm):
        """Force-velocity multiplier at normalised fibre velocity (lengthening > 0).

        Shortening: ``(1 + v) / (1 - v / Af)``, zero below ``v = -1``; lengthening:
        ``(1 + v k Flen) / (1 + v k)`` with ``k = (2 + 2/Af) / (Flen - 1)``.

        Parameters
        ----------
        v_norm : float or array_like
            Fibre velocity over ``v_max * l_opt``, lengthening positive.

        Returns
        -------
        ndarray
            Force multiplier: 0 at ``v = -1`` (and below), 1 at rest, rising towards ``Flen``
            when lengthening.

        Examples
        --------
        >>> c = ThelenCurves()
        >>> [round(float(c.force_velocity(v)), 4) for v in (-1.0, 0.0, 10.0)]
        [0.0, 1.0, 1.7937]
        """
        v = np.asarray(v_norm, dtype=float)
        k = (2.0 + 2.0 / self.Af) / (self.Flen - 1.0)
        vs = np.minimum(v, 0.0)  # the shortening branch is only used for v <= 0
        short = np.clip((1.0 + vs) / (1.0 - vs / self.Af), 0.0, None)
        vv = np.maximum(v, 0.0)
        lengthen = (1.0 + vv * k * self.Flen) / (1.0 + vv * k)
        return np.where(v <= 0.0, np.where(v < -1.0, 0.0, short), lengthen)

    def tendon_strain(self, f_norm):
        """Inverse of :meth:`tendon`: the strain at normalised tendon force ``f_norm >= 0``.

        Parameters
        ----------
        f_norm : float or array_like
            Tendon force over the maximum isometric force; negative values count as 0.

        Returns
        -------
        ndarray
            Tendon strain ``(l_t - l_slack) / l_slack``, the shape of ``f_norm``.

        Examples
        --------
        >>> round(float(ThelenCurves().tendon_strain(1.0)), 9)   # FmaxTendonStrain
        0.033
        """
        f = np.maximum(np.asarray(f_norm, dtype=float), 0.0)
        e0 = self.FmaxTendonStrain
        k_toe, f_toe = 3.0, 0.33
        e3 = math.exp(3.0)
        e_toe = 99.0 * e0 * e3 / (166.0 * e3 - 67.0)
        k_lin = 0.67 / (e0 - e_toe)
        toe = e_toe / k_toe * np.log1p(f * (math.exp(k_toe) - 1.0) / f_toe)
        return np.where(f > f_toe, e_toe + (f - f_toe) / k_lin, toe)

    def tendon(self, strain):
        """Tendon force (Thelen eq. 4, OpenSim's exact toe constants), zero when slack.

        Parameters
        ----------
        strain : float or array_like
            Tendon strain ``(l_t - l_slack) / l_slack``.

        Returns
        -------
        ndarray
            Tendon force over the maximum isometric force: 0 for ``strain <= 0``,
            exponential in the toe region, linear above it; 1 at ``FmaxTendonStrain``.

        Examples
        --------
        >>> round(float(ThelenCurves().tendon(0.033)), 9), float(ThelenCurves().tendon(-0.01))
        (1.0, 0.0)
        """
        x = np.asarray(strain, dtype=float)
        e0 = self.FmaxTendonStrain
        k_toe, f_toe = 3.0, 0.33
        e3 = math.exp(3.0)
        e_toe = 99.0 * e0 * e3 / (166.0 * e3 - 67.0)
        k_lin = 0.67 / (e0 - e_toe)
        toe = f_toe / (math.exp(k_toe) - 1.0) * (np.exp(k_toe * x / e_toe) - 1.0)
        return np.where(x > e_toe, k_lin * (x - e_toe) + f_toe, np.where(x > 0.0, toe, 0.0))
