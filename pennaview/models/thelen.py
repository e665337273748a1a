"""``thelen``: a standard Hill-type muscle, OpenSim's ``Thelen2003Muscle`` (OpenSim 4.6).

Not one of the paper's models (``hill-zajac`` is the paper's, as printed): the muscle a user of
OpenSim, or of any Hill-type model, would expect. Following OpenSim's implementation
(``Thelen2003Muscle``, ``MuscleFirstOrderActivationDynamicModel``,
``MuscleFixedWidthPennationModel``; Thelen DG, J Biomech Eng 2003;125:70-77):

- activation ``a`` from the excitation ``u`` (first order, Thelen eq. 1 as OpenSim writes it):
  ``da/dt = (u - a) / tau`` with ``tau = tau_act (0.5 + 1.5 a)`` while ``u > a`` and
  ``tau_deact / (0.5 + 1.5 a)`` otherwise, ``a`` clamped to ``[a_min, 1]``;
- fibre ``F_M = F_max (a f_L(l) f_V + f_PE(l))`` with ``f_L = exp(-(l - 1)^2 / KshapeActive)``,
  ``f_PE = (exp(KshapePassive (l - 1) / FmaxMuscleStrain) - 1) / (exp(KshapePassive) - 1)``
  above the optimal length (Thelen eqs. 2-3);
- elastic tendon in series, ``F_T = F_max f_SE(strain)`` (Thelen eq. 4, OpenSim's exact toe
  constants), in force equilibrium with the fibre: ``F_T = F_M cos(alpha)``. That equation is
  solved for ``a f_L f_V``, and Thelen's force-velocity relation (eqs. 6-7, the maximum
  shortening velocity scaled by ``0.25 + 0.75 a``) inverted for the fibre velocity, linearly
  extended below zero force and above ``fv_linear_extrap_threshold * Flen`` (OpenSim's
  ``calcdlceN``);
- fixed-width pennation: ``l sin(alpha) = l_opt sin(alpha_opt)``; the run stops (terminal
  event) where the pennation reaches ``max_pennation_rad``, OpenSim's
  ``maximum_pennation_angle``.

Defaults are OpenSim 4.6's, read from ``opensim.Thelen2003Muscle()`` (``pip install opensim``,
4.6): ``FmaxTendonStrain 0.04``, ``FmaxMuscleStrain 0.6``, ``KshapeActive 0.45``,
``KshapePassive 5``, ``Af 0.25``, ``Flen 1.4``, ``fv_linear_extrap_threshold 0.95``,
``max_contraction_velocity 10`` (optimal lengths per second), ``activation_time_constant
0.015 s``, ``deactivation_time_constant 0.05 s``, ``minimum_activation 0.01``,
``maximum_pennation_angle 1.47063`` (= acos 0.1). ``table1()`` takes the muscle from Table 1:
``F_max = 572.1 N`` (PCSA 1.907e-3 m^2 x 0.3 MPa, as ``hill-zajac``), ``l_opt = 0.1524 m`` (the
belly: musculotendon 0.3429 m minus the 0.1905 m tendon slack length), ``l_slack = 0.1905 m``,
``alpha_opt = 15 deg``; the insertion is massless unless ``m_kg`` is given.

Problems (the insertion moves by ``x`` along the muscle axis, positive = shortening, so the
musculotendon length is ``l_MT = l_MT0 - x``; ``F_ext`` opposes shortening, and
``m xddot = F_T - F_ext``):

- 3, forward: excitation ``u(t)`` and ``F_ext(t)`` -> motion ``x(t)``, fibre length, pennation
  and forces (state ``a, l``, and ``x, xdot`` with an insertion mass);
- 2, forward on a prescribed length: ``u(t)`` and ``x(t)`` -> forces (state ``a, l``; with
  ``x = 0`` it is OpenSim's isometric forward simulation);
- 1, inverse: ``x(t)`` and ``F_ext(t)`` -> the activation and excitation that produce them
  (algebraic); :func:`x_from_fibre_length` turns a measured fibre length (or, through
  :func:`fibre_length_from_pennation_m`, a pennation) series into that ``x(t)``.

At ``t = 0`` the insertion is at rest at ``l_MT0`` and the fibre in static equilibrium with the
tendon at activation ``a0`` (OpenSim's ``computeInitialFiberEquilibrium``); loads start there.

Examples
--------
>>> from pennaview.models import Thelen2003, simulate
>>> m = Thelen2003.table1()
>>> r = simulate(m, problem=2, x_m=0.0, excitation=0.5)
>>> round(r.final["tendon_force_n"], 1), round(r.final["alpha_deg"], 2)
(274.9, 15.53)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from pennaview.errors import GeometricLimitError, ModelParameterError
from pennaview.models.base import (DEG, ModelKind, Problem, check_non_negative, check_pennation,
                                   check_positive, stiffness)
from pennaview.models.driver import Event, FastPath, Loads, RunStatus, Setup
from pennaview.models.loads import Sampled, as_signal

__all__ = ["Thelen2003", "fibre_state", "static_equilibrium", "x_from_fibre_length",
           "fibre_length_from_pennation_m", "DEFAULT_EXCITATION"]

#: The excitation when none is given: a step to OpenSim's ``default_activation``.
DEFAULT_EXCITATION = 0.05

_E3 = math.exp(3.0)


@dataclass(frozen=True, kw_only=True)
class Thelen2003:
    """OpenSim's ``Thelen2003Muscle`` with OpenSim 4.6's defaults (see the module docstring).

    Parameters
    ----------
    F_max_n : float
        Maximum isometric force, N.
    l_opt_m, l_slack_m : float
        Optimal fibre length and tendon slack length, m.
    alpha_opt_rad : float
        Pennation at the optimal fibre length, rad, in [0, 90) deg.
    v_max_lopt_per_s : float
        Maximum contraction velocity, optimal lengths per second.
    tau_act_s, tau_deact_s : float
        Activation and deactivation time constants, s.
    a_min : float
        Minimum activation, in (0, 1).
    FmaxTendonStrain, FmaxMuscleStrain : float
        Tendon and passive fibre strain at the maximum isometric force (OpenSim's names).
    KshapeActive, KshapePassive, Af, Flen, fv_linear_extrap_threshold : float
        Curve shape constants, OpenSim's names (``Flen > 1``; the threshold in ``(1/Flen, 1]``).
    max_pennation_rad : float
        The pennation at which a run stops, rad (above ``alpha_opt_rad``, below 90 deg).
    m_kg : float
        Insertion mass, kg; 0 (the default) is a massless insertion, the load carried by the
        tendon at once (an isotonic load); Table 1's 0.021 kg makes the tendon and the mass a
        stiff oscillator the integrator must follow (ten times the evaluations).
    l_mt0_m : float or None
        Musculotendon length at ``x = 0``, m; None: ``l_slack + l_opt cos(alpha_opt)``
        (tendon just slack, fibre at its optimal length).
    a0 : float or None
        Activation at ``t = 0``, in ``[a_min, 1]``; None: ``a_min``.

    States (problem 3): ``activation``, ``fibre_length_m``, and with ``m_kg > 0`` also
    ``x_m``, ``xdot_m_per_s``; problem 2 and a massless problem 3 integrate the first two.

    Raises
    ------
    ModelParameterError
        A parameter out of the ranges above (or not positive and finite).

    Examples
    --------
    >>> m = Thelen2003.table1()
    >>> m.F_max_n, m.l_opt_m, round(math.degrees(m.alpha_opt_rad), 3), round(m.lmt0_m, 6), m.kind.value
    (572.1, 0.1524, 15.0, 0.337707, 'thelen')
    >>> Thelen2003(F_max_n=500.0, l_opt_m=0.1, l_slack_m=0.2, alpha_opt_rad=0.2, m_kg=0.021).m_kg
    0.021
    """

    F_max_n: float
    l_opt_m: float
    l_slack_m: float
    alpha_opt_rad: float
    v_max_lopt_per_s: float = 10.0
    tau_act_s: float = 0.015
    tau_deact_s: float = 0.05
    a_min: float = 0.01
    FmaxTendonStrain: float = 0.04
    FmaxMuscleStrain: float = 0.6
    KshapeActive: float = 0.45
    KshapePassive: float = 5.0
    Af: float = 0.25
    Flen: float = 1.4
    fv_linear_extrap_threshold: float = 0.95
    max_pennation_rad: float = math.acos(0.1)
    m_kg: float = 0.0
    l_mt0_m: float | None = None
    a0: float | None = None

    kind = ModelKind.THELEN
    state_names = ("activation", "fibre_length_m", "x_m", "xdot_m_per_s")

    def __post_init__(self):
        for n in ("F_max_n", "l_opt_m", "l_slack_m", "v_max_lopt_per_s", "tau_act_s",
                  "tau_deact_s", "FmaxTendonStrain", "FmaxMuscleStrain", "KshapeActive",
                  "KshapePassive", "Af"):
            check_positive(n, getattr(self, n))
        check_non_negative("m_kg", self.m_kg)
        check_pennation("alpha_opt", self.alpha_opt_rad, allow_zero=True)
        check_pennation("max_pennation", self.max_pennation_rad)
        if not self.max_pennation_rad > self.alpha_opt_rad:
            raise ModelParameterError(
                f"`alpha_opt_rad` must be below `max_pennation_rad`, the pennation at which the "
                f"fibre can shorten no more ({math.degrees(self.max_pennation_rad):.2f} deg, OpenSim's "
                f"maximum_pennation_angle), got {math.degrees(self.alpha_opt_rad):.2f} deg")
        if not (isinstance(self.Flen, (int, float)) and self.Flen > 1.0):
            raise ModelParameterError(f"`Flen` must be greater than 1, got {self.Flen!r}")
        if not (1.0 / self.Flen < self.fv_linear_extrap_threshold <= 1.0):
            raise ModelParameterError("`fv_linear_extrap_threshold` must lie in (1/Flen, 1]")
        if not (0.0 < self.a_min < 1.0):
            raise ModelParameterError(f"`a_min` must lie in (0, 1), got {self.a_min!r}")
        if self.l_mt0_m is not None:
            check_positive("l_mt0_m", self.l_mt0_m)
        if self.a0 is not None and not (self.a_min <= self.a0 <= 1.0):
            raise ModelParameterError(f"`a0` must lie in [a_min, 1], got {self.a0!r}")

    @classmethod
    def table1(cls, *, alpha_opt_deg: float = 15.0, l_opt_m: float = 0.1524) -> "Thelen2003":
        """Table 1's muscle (see the module docstring); the tendon slack length keeps Table 1's
        ratio to the optimal fibre length (0.1905 / 0.1524 = 1.25).

        Parameters
        ----------
        alpha_opt_deg : float
            Pennation at the optimal fibre length, degrees.
        l_opt_m : float
            Optimal fibre length, m (default Table 1's belly, 0.1524).

        Returns
        -------
        Thelen2003
            ``F_max = 572.1 N``, ``l_slack = 1.25 l_opt``, OpenSim's other defaults.

        Raises
        ------
        ModelParameterError
            A pennation outside [0, 90) deg or a length that is not positive.
        """
        return cls(F_max_n=_F_MAX_N, l_opt_m=l_opt_m, l_slack_m=l_opt_m * _SLACK_PER_LOPT,
                   alpha_opt_rad=alpha_opt_deg * DEG)

    # ---- geometry -------------------------------------------------------------------------
    @property
    def height_m(self) -> float:
        """The fixed width of the pennation parallelogram, ``l_opt sin(alpha_opt)``."""
        return self.l_opt_m * math.sin(self.alpha_opt_rad)

    @property
    def l_min_m(self) -> float:
        """The fibre length at the maximum pennation (OpenSim's minimum fibre length)."""
        return max(self.height_m / math.sin(self.max_pennation_rad), 0.01 * self.l_opt_m)

    @property
    def lmt0_m(self) -> float:
        """Musculotendon length at ``x = 0``."""
        if self.l_mt0_m is not None:
            return self.l_mt0_m
        return self.l_slack_m + self.l_opt_m * math.cos(self.alpha_opt_rad)

    @property
    def activation0(self) -> float:
        """Activation at ``t = 0``: ``a0``, or ``a_min`` when it is None."""
        return self.a_min if self.a0 is None else self.a0

    # ---- the scalar core, written once ----------------------------------------------------
    def _core(self):
        """Scalar functions ``(fibre, dadt)`` with the constants bound (math, no numpy)."""
        return _make_core(self)

    def setup(self, problem, loads: Loads) -> Setup:
        """The driver's :class:`~pennaview.models.driver.Setup` of problem 1, 2 or 3.

        Problems 2 and 3 integrate the activation and fibre length (and, problem 3 with
        ``m_kg > 0``, ``x`` and ``xdot``) from static equilibrium, stopping with
        ``"geometric_limit"`` at ``max_pennation_rad``; problem 1 is algebraic (no states).

        Parameters
        ----------
        problem : Problem
            1, 2 or 3.
        loads : Loads
            ``excitation`` (default a step to 0.05) and ``f_ext_n`` (problem 3),
            ``excitation`` and ``x_m`` (problem 2), ``x_m`` and ``f_ext_n`` (problem 1).

        Returns
        -------
        Setup

        Raises
        ------
        ModelParameterError
            A missing ``x_m``, an excitation outside [0, 1] on the output times, a bad load or
            an unknown problem.
        GeometricLimitError
            No static equilibrium at the start (problems 2 and 3). Problem 1's ``outputs``
            raise it where ``x_m`` takes the fibre past the maximum pennation.
        """
        if problem == Problem.DISPLACEMENT:
            return self._setup_forward(loads, prescribed=False)
        if problem == Problem.EXTERNAL_FORCE:
            return self._setup_forward(loads, prescribed=True)
        if problem == Problem.INTERNAL_FORCE:
            return self._setup_inverse(loads)
        raise ModelParameterError(f"`problem` must be 1, 2 or 3, got {problem!r}")

    def _excitation(self, loads: Loads):
        u = loads.excitation
        if u is None:
            u = DEFAULT_EXCITATION
        sig = as_signal(u, name="excitation")
        vals = sig.sample(loads.t_eval)
        if not (np.all(np.isfinite(vals)) and vals.min() >= 0.0 and vals.max() <= 1.0):
            raise ModelParameterError("`excitation` must lie in [0, 1] on the time grid "
                                      f"(it spans {vals.min():.4g} to {vals.max():.4g})")
        return sig

    def _setup_forward(self, loads: Loads, *, prescribed: bool) -> Setup:
        fibre, dadt = self._core()
        us = self._excitation(loads)
        uv = us.value
        vscale = self.v_max_lopt_per_s * self.l_opt_m
        lmt0, l_min, m, fmax, ls = self.lmt0_m, self.l_min_m, self.m_kg, self.F_max_n, self.l_slack_m
        a0 = self.activation0
        fs = None if prescribed else as_signal(loads.f_ext_n, name="f_ext_n")
        if prescribed:
            if loads.x_m is None:
                raise ModelParameterError("problem 2 needs the displacement `x_m` (a signal; 0 "
                                          "holds the musculotendon length: isometric)")
            xs = as_signal(loads.x_m, name="x_m")
            xv = xs.value
            l0 = static_equilibrium(self, activation=a0, l_mt_m=lmt0 - xv(0.0))["fibre_length_m"]

            def rhs(t, y):
                a, lm = y.tolist()
                return [dadt(a, uv(t)), fibre(a, lm, lmt0 - xv(t))[0] * vscale]

            y0, names = np.array([a0, l0]), self.state_names[:2]
        elif m == 0.0:
            # massless insertion: the tendon carries F_ext (isotonic), its length from the
            # tendon curve; the musculotendon length follows
            fv = fs.value
            l0 = static_equilibrium(self, activation=a0, l_mt_m=lmt0)["fibre_length_m"]
            h2 = self.height_m ** 2
            strain = _make_tendon_strain(self)

            def rhs(t, y):
                a, lm = y.tolist()
                lmt = ls * (1.0 + strain(fv(t) / fmax)) + math.sqrt(max(lm * lm - h2, 0.0))
                return [dadt(a, uv(t)), fibre(a, lm, lmt)[0] * vscale]

            y0, names = np.array([a0, l0]), self.state_names[:2]
        else:
            fv = fs.value
            l0 = static_equilibrium(self, activation=a0, l_mt_m=lmt0)["fibre_length_m"]

            def rhs(t, y):
                a, lm, x, v = y.tolist()
                dlce_n, _, fse = fibre(a, lm, lmt0 - x)[:3]
                return [dadt(a, uv(t)), dlce_n * vscale, v, (fmax * fse - fv(t)) / m]

            y0, names = np.array([a0, l0, 0.0, 0.0]), self.state_names

        def limit(t, y):
            return y[1] - l_min

        def outputs(t, y):
            a, lm = y[0], y[1]
            if prescribed:
                x = xs.sample(t)
                lmt = lmt0 - x
            elif m == 0.0:
                lmt = ls * (1.0 + np.array([strain(f / fmax) for f in fs.sample(t).tolist()])) + np.sqrt(
                    np.clip(lm * lm - self.height_m ** 2, 0.0, None))
                x = lmt0 - lmt
            else:
                x = y[2]
                lmt = lmt0 - x
            out = self._series(t, a, lm, lmt, us.sample(t), l0)
            if prescribed:
                f_ext = out["extra"]["tendon_force_n"] - m * xs.derivative_array(t, 2)
            else:
                f_ext = fs.sample(t)
            return _result(out, x, f_ext)

        deg = math.degrees(self.max_pennation_rad)
        return Setup(
            state_names=names, y0=y0, rhs=lambda t, y: np.array(rhs(t, y)), outputs=outputs,
            fast=FastPath(rhs, None, lambda y: bool(y[1].min() > l_min)),
            events=(Event(limit, RunStatus.GEOMETRIC_LIMIT,
                          f"the pennation reached {deg:.2f} deg, OpenSim's maximum pennation angle (the "
                          "fibre is as short as the fixed width allows)", -1.0),))

    def _series(self, t, a, lm, lmt, u, l0):
        """Outputs along a trajectory (the scalar core on every sample)."""
        fibre, _ = self._core()
        cols = (np.broadcast_to(np.asarray(v, dtype=float), np.shape(t)).tolist() for v in (a, lm, lmt))
        vals = np.array([fibre(ak, lk, mk) for ak, lk, mk in zip(*cols)]).reshape(-1, 8)
        dlce_n, cos_a, fse, fal, fpe, afalfv, lt, _ = vals.T
        ac = np.clip(a, self.a_min, 1.0)
        fm = self.F_max_n * (afalfv + fpe)
        extra = {
            "activation": np.asarray(a, dtype=float), "excitation": np.asarray(u, dtype=float),
            "fibre_length_m": np.asarray(lm, dtype=float), "tendon_length_m": lt,
            "musculotendon_length_m": np.asarray(lmt, dtype=float),
            "tendon_force_n": self.F_max_n * fse, "fibre_force_n": fm,
            "fibre_velocity_m_per_s": dlce_n * self.v_max_lopt_per_s * self.l_opt_m,
            "norm_fibre_length": np.asarray(lm, dtype=float) / self.l_opt_m,
            "norm_fibre_velocity": dlce_n, "active_fl": fal, "passive_fl": fpe,
            "force_velocity": afalfv / (ac * fal),
        }
        return dict(t_s=t, x0_m=(l0 - np.asarray(lm, dtype=float))[None, :],
                    alpha_rad=np.arccos(np.clip(cos_a, -1.0, 1.0))[None, :], p_n=fm[None, :],
                    extra=extra, cos=cos_a)

    def _setup_inverse(self, loads: Loads) -> Setup:
        if loads.x_m is None:
            raise ModelParameterError(
                "problem 1 needs the displacement `x_m` (a signal); from a fibre length or "
                "pennation series, see thelen.x_from_fibre_length")
        xs = as_signal(loads.x_m, name="x_m")
        fs = as_signal(loads.f_ext_n, name="f_ext_n")

        def outputs(t, y):
            return _result(*inverse_series(self, t, xs, fs))

        return Setup(state_names=(), y0=np.zeros(0), rhs=lambda t, y: np.zeros(0),
                     outputs=outputs)


_F_MAX_N = 1.907e-3 * 0.3e6        # Table 1 PCSA x 0.3 MPa (as hill-zajac)
_SLACK_PER_LOPT = 0.1905 / 0.1524  # Table 1: tendon slack length / belly length


def _result(out: dict, x, f_ext) -> dict:
    c = out.pop("cos")
    x0 = out["x0_m"]
    out.update(x_m=np.asarray(x, dtype=float), f_ext_n=np.asarray(f_ext, dtype=float),
               stiffness_n_per_m=stiffness(f_ext, x0[0], c)[None, :])
    return out


def _make_core(m: Thelen2003):
    """The model's scalar functions: ``fibre(a, l, l_MT)`` and ``dadt(a, u)``.

    ``fibre`` returns ``(dlce_norm, cos_alpha, f_SE, f_L, f_PE, a f_L f_V, l_T, l_T_norm)``:
    the normalised fibre velocity the force equilibrium gives, and what it is made of.
    """
    exp, sqrt = math.exp, math.sqrt
    lopt, ls, h = m.l_opt_m, m.l_slack_m, m.height_m
    h2 = h * h
    ka, kp, e0m = m.KshapeActive, m.KshapePassive, m.FmaxMuscleStrain
    kp_den = exp(kp) - 1.0
    e0 = m.FmaxTendonStrain
    e_toe = 99.0 * e0 * _E3 / (166.0 * _E3 - 67.0)
    k_lin = 0.67 / (e0 - e_toe)
    toe_c = 0.33 / (_E3 - 1.0)
    af, flen, thr = m.Af, m.Flen, m.fv_linear_extrap_threshold
    amin, ta, td = m.a_min, m.tau_act_s, m.tau_deact_s
    ecc = (2.0 + 2.0 / af) / (flen - 1.0)

    def fibre(a, lm, lmt):
        ac = amin if a < amin else (1.0 if a > 1.0 else a)
        cos_a = sqrt(1.0 - h2 / (lm * lm)) if lm > h else 0.0
        lt = lmt - lm * cos_a
        x = lt / ls - 1.0
        if x > e_toe:
            fse = k_lin * (x - e_toe) + 0.33
        elif x > 0.0:
            fse = toe_c * (exp(3.0 * x / e_toe) - 1.0)
        else:
            fse = 0.0
        ln = lm / lopt
        fal = exp(-(ln - 1.0) ** 2 / ka)
        fpe = (exp(kp * (ln - 1.0) / e0m) - 1.0) / kp_den if ln > 1.0 else 0.0
        fm = fse / cos_a - fpe if cos_a > 0.0 else math.inf  # a f_L f_V, from equilibrium
        afl = ac * fal
        k = 0.25 + 0.75 * ac
        # Thelen eqs. 6-7 solved for the velocity, linear outside (0, thr * Flen * a f_L)
        if 0.0 < fm < thr * flen * afl:
            b = afl + fm / af if fm <= afl else ecc * (afl * flen - fm)
            dl = k * (fm - afl) / b
        else:
            if fm <= 0.0:
                f0, b, db = 0.0, afl, 1.0 / af
            else:
                f0 = thr * flen * afl
                b, db = ecc * (afl * flen - f0), -ecc
            # the force-length curve underflows to 0 far from l_opt (a fibre shortening with no
            # load to hold it): no velocity follows, and the integrator reports the state it left
            dl = (k * (f0 - afl) / b + (k / b - k * (f0 - afl) / (b * b) * db) * (fm - f0)) if b > 0.0 else math.nan
        return dl, cos_a, fse, fal, fpe, fm, lt, lt / ls

    def dadt(a, u):
        ac = amin if a < amin else (1.0 if a > 1.0 else a)
        if u > ac:
            return (u - ac) / (ta * (0.5 + 1.5 * ac))
        return (u - ac) * (0.5 + 1.5 * ac) / td

    return fibre, dadt


def fibre_state(model: Thelen2003, *, activation, fibre_length_m, musculotendon_length_m) -> dict:
    """The model's curves and equilibrium fibre velocity at given states (arrays broadcast).

    For checks against OpenSim: at activation ``a``, fibre length ``l`` and musculotendon
    length ``l_MT``, returns ``active_fl``, ``passive_fl``, ``tendon`` (normalised tendon
    force), ``norm_fibre_velocity`` (what the force equilibrium gives), ``pennation_rad``.

    Parameters
    ----------
    model : Thelen2003
    activation : float or array_like
        Activation, 0..1 (dimensionless).
    fibre_length_m : float or array_like
        Fibre length, m.
    musculotendon_length_m : float or array_like
        Musculotendon length, m. The three broadcast against each other.

    Returns
    -------
    dict of str to ndarray, shape (n,)
        The five quantities above, one value per broadcast state (``n`` = their size);
        forces normalised by ``F_max_n``, velocities in optimal lengths per second,
        ``pennation_rad`` in radians.

    Examples
    --------
    >>> m = Thelen2003.table1()
    >>> s = fibre_state(m, activation=1.0, fibre_length_m=m.l_opt_m, musculotendon_length_m=m.lmt0_m)
    >>> float(s["active_fl"][0]), float(s["tendon"][0]), round(float(s["pennation_rad"][0]), 6)
    (1.0, 0.0, 0.261799)
    """
    fibre, _ = _make_core(model)
    a, lm, lmt = np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, dtype=float)) for v in
                                       (activation, fibre_length_m, musculotendon_length_m)))
    r = np.array([fibre(*v) for v in zip(a.ravel(), lm.ravel(), lmt.ravel())]).reshape(-1, 8)
    return {"active_fl": r[:, 3], "passive_fl": r[:, 4], "tendon": r[:, 2],
            "norm_fibre_velocity": r[:, 0], "pennation_rad": np.arccos(np.clip(r[:, 1], -1, 1))}


def _make_tendon_strain(m: Thelen2003):
    """``strain(f)``: the inverse of the tendon curve at normalised force ``f`` (0 if slack)."""
    e0 = m.FmaxTendonStrain
    e_toe = 99.0 * e0 * _E3 / (166.0 * _E3 - 67.0)
    k_lin = 0.67 / (e0 - e_toe)
    c = (_E3 - 1.0) / 0.33
    log1p = math.log1p

    def strain(f):
        if f <= 0.0:
            return 0.0
        if f > 0.33:
            return e_toe + (f - 0.33) / k_lin
        return e_toe / 3.0 * log1p(f * c)

    return strain


def static_equilibrium(model: Thelen2003, *, activation: float, l_mt_m: float) -> dict:
    """Fibre length and forces in static equilibrium (fibre velocity 0) at ``l_mt_m``.

    Solves ``F_T(l_MT - l cos(alpha)) = F_max (a f_L(l) + f_PE(l)) cos(alpha)`` for ``l``
    (OpenSim's ``computeInitialFiberEquilibrium`` at zero lengthening speed).

    Parameters
    ----------
    model : Thelen2003
    activation : float
        Activation, clipped to ``a_min..1``.
    l_mt_m : float
        Musculotendon length, m.

    Returns
    -------
    dict of str to float
        ``fibre_length_m`` (m), ``tendon_force_n`` (N), ``alpha_deg`` (the pennation, degrees)
        and ``tendon_length_m`` (m).

    Raises
    ------
    GeometricLimitError
        No equilibrium before the maximum pennation (``l_mt_m`` too short for the fibre).

    Examples
    --------
    >>> m = Thelen2003.table1()
    >>> eq = static_equilibrium(m, activation=1.0, l_mt_m=m.lmt0_m)
    >>> {k: round(v, 4) for k, v in eq.items()}
    {'fibre_length_m': 0.1452, 'tendon_force_n': 547.8983, 'alpha_deg': 15.7588, 'tendon_length_m': 0.1979}
    """
    fibre, _ = _make_core(model)
    a = min(max(float(activation), model.a_min), 1.0)
    h, ls, lmin = model.height_m, model.l_slack_m, model.l_min_m

    def resid(lm):
        r = fibre(a, lm, l_mt_m)
        return r[5] - a * r[3]  # a f_L f_V - a f_L: zero when f_V = 1 (no velocity)

    hi = math.sqrt(max(l_mt_m - ls, 0.0) ** 2 + h * h)  # tendon just slack
    if hi <= lmin or resid(lmin) * resid(hi) > 0:
        raise GeometricLimitError(
            f"no static equilibrium for l_MT = {l_mt_m:.6g} m at activation {a:g}: the fibre "
            "would need a pennation past maximum_pennation_angle")
    lm = brentq(resid, lmin, hi, xtol=1e-15, rtol=1e-14, maxiter=200)
    r = fibre(a, lm, l_mt_m)
    return {"fibre_length_m": lm, "tendon_force_n": model.F_max_n * r[2],
            "alpha_deg": math.degrees(math.acos(r[1])), "tendon_length_m": r[6]}


def fibre_length_from_pennation_m(model: Thelen2003, alpha_rad):
    """Fibre length at pennation ``alpha_rad`` (fixed width: ``l = l_opt sin(alpha_opt) /
    sin(alpha)``), array in, array out.

    Parameters
    ----------
    model : Thelen2003
    alpha_rad : float or array_like
        Pennation angle, radians, in (0, pi/2).

    Returns
    -------
    ndarray
        Fibre length, m, the shape of ``alpha_rad``.

    Examples
    --------
    >>> m = Thelen2003.table1()
    >>> [round(float(v), 5) for v in fibre_length_from_pennation_m(m, np.radians([15.0, 20.0]))]  # l_opt at alpha_opt
    [0.1524, 0.11533]
    """
    return model.height_m / np.sin(np.asarray(alpha_rad, dtype=float))


def x_from_fibre_length(model: Thelen2003, t_s, fibre_length_m, f_ext_n, *, passes: int = 3):
    """Insertion displacement ``x(t)`` that goes with a measured fibre length series.

    The tendon carries ``F_T = F_ext + m xddot``; its length follows from the tendon curve, and
    ``x = l_MT0 - l_T - l cos(alpha)``. ``xddot`` is taken from the previous pass (the first
    uses ``F_T = F_ext``).

    Parameters
    ----------
    model : Thelen2003
    t_s : array_like, shape (n,)
        Sample times, s, strictly increasing.
    fibre_length_m : array_like, shape (n,)
        Fibre length at those times, m.
    f_ext_n : float, callable, (t_s, values) pair or Signal
        External force, N (anything :func:`~pennaview.models.loads.as_signal` takes).
    passes : int
        Passes of the ``xddot`` correction (at least 1).

    Returns
    -------
    Sampled
        ``x(t)``, m, the :class:`~pennaview.models.loads.Sampled` input of problem 1.

    Examples
    --------
    >>> m = Thelen2003.table1()
    >>> t = np.linspace(0.0, 0.2, 11)
    >>> x = x_from_fibre_length(m, t, fibre_length_from_pennation_m(m, np.radians(15.0 + 10.0 * t)), 0.0)
    >>> type(x).__name__, bool(abs(x.value(0.0)) < 1e-9), round(x.value(0.2), 5)  # x in m
    ('Sampled', True, 0.01819)
    """
    t = np.asarray(t_s, dtype=float)
    lm = np.asarray(fibre_length_m, dtype=float)
    fe = as_signal(f_ext_n, name="f_ext_n").sample(t)
    cos_a = np.sqrt(np.clip(1.0 - (model.height_m / lm) ** 2, 0.0, None))
    xdd = np.zeros_like(t)
    strain = _make_tendon_strain(model)
    for _ in range(max(int(passes), 1)):
        ft = fe + model.m_kg * xdd
        lt = model.l_slack_m * (1.0 + np.array([strain(f / model.F_max_n) for f in ft.tolist()]))
        x = model.lmt0_m - lt - lm * cos_a
        sig = Sampled.from_arrays(t, x)
        xdd = sig.derivative_array(t, 2)
    return sig


def inverse_series(model: Thelen2003, t, xs, fs):
    """Problem 1 on the output times: activation and excitation from ``x(t)``, ``F_ext(t)``."""
    fibre, _ = _make_core(model)
    t = np.asarray(t, dtype=float)
    x, xd, xdd, xddd = (xs.sample(t), xs.derivative_array(t, 1), xs.derivative_array(t, 2),
                        xs.derivative_array(t, 3))
    f_ext = fs.sample(t)
    ft = f_ext + model.m_kg * xdd
    dft = fs.derivative_array(t, 1) + model.m_kg * xddd
    lmt = model.lmt0_m - x
    fse = ft / model.F_max_n
    strain = _make_tendon_strain(model)
    lt = model.l_slack_m * (1.0 + np.array([strain(f) for f in fse.tolist()]))
    # d l_T / dt from the tendon curve's slope at that force (central difference)
    eps = 1e-7
    slope = np.array([(strain(f + eps) - strain(max(f - eps, 0.0))) / (f + eps - max(f - eps, 0.0))
                      for f in fse.tolist()])
    dlt = model.l_slack_m * slope * dft / model.F_max_n
    w = lmt - lt                       # fibre length along the tendon, l cos(alpha)
    h = model.height_m
    lm = np.sqrt(w * w + h * h)
    dlm = (-xd - dlt) * w / lm         # fixed width: l l' = w w'
    if np.any(w <= 0) or np.any(lm <= model.l_min_m):
        raise GeometricLimitError("`x_m` takes the fibre past maximum_pennation_angle")
    vn = dlm / (model.v_max_lopt_per_s * model.l_opt_m)
    act = np.array([_activation_for(model, fibre, lk, mk, vk)
                    for lk, mk, vk in zip(lm.tolist(), lmt.tolist(), vn.tolist())])
    warns = []
    bad = ~np.isfinite(act)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        warns.append(f"no activation in [a_min, 1] produces the tendon force at {int(bad.sum())} "
                     f"of {t.size} samples (first at t = {t[k]:.4g} s): the motion asks for more "
                     "than the muscle can do, or for a push")
    a_fill = np.where(bad, np.nan, act)
    ok = np.isfinite(a_fill)
    if ok.sum() >= 2:
        asig = Sampled.from_arrays(t[ok], a_fill[ok])
        dadt = asig.derivative_array(t, 1)
    else:
        dadt = np.zeros_like(t)
    ac = np.clip(a_fill, model.a_min, 1.0)
    up = dadt > 0
    u = np.where(up, ac + model.tau_act_s * (0.5 + 1.5 * ac) * dadt,
                 ac + model.tau_deact_s / (0.5 + 1.5 * ac) * dadt)
    l0 = float(lm[0])
    out = model._series(t, np.where(ok, a_fill, model.a_min), lm, lmt, u, l0)
    out["extra"]["activation"] = a_fill
    out["extra"]["tendon_force_n"] = ft
    out["warnings"] = tuple(warns)
    return out, x, f_ext


def _activation_for(model, fibre, lm, lmt, v_norm):
    """The activation at which the equilibrium gives fibre velocity ``v_norm`` (bisection)."""
    def g(a):
        return fibre(a, lm, lmt)[0] - v_norm

    lo, hi = model.a_min, 1.0
    glo, ghi = g(lo), g(hi)
    if glo * ghi > 0:
        return math.nan
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        gm = g(mid)
        if gm * glo > 0:
            lo, glo = mid, gm
        else:
            hi = mid
        if hi - lo < 1e-14:
            break
    return 0.5 * (lo + hi)
