"""The BZ models: unipennate (eq. 5) and bipennate (eq. 11), nonlinear stiffness and damping.

Reading of the nonlinearity (paper section 2.3, Table 1 and its footnote **): every elastic and
viscous element ``j`` carries the force

    F_K = (K_j + k_j * d_j**2) * d_j,      F_C = (C_j + c_j * ddot_j**2) * ddot_j,

where ``d_j`` is the element's deformation (``x_z - x1`` for the tendon, ``x_w``, ``x2``, ``x3``
for the fibres), ``K_j``, ``C_j`` are Table 1's coefficients and ``k_j = 3e4 N/m^3``,
``c_j = 3e3 N s^3/m^3`` (printed N s^2/m^3) the footnote's correction factors: the stiffness is
``K_j + k_j d_j**2``, Table 1's value corrected by ``k_j d_j**2``. ``BZLaw`` selects the two
other readings (``CUBIC``: ``K_j = k_j d_j**2`` alone, Table 1's ``K``, ``C`` unused;
``LINEAR``: Table 1's constants alone) for comparison; see ``docs/models.md``.

Sign of the tendon force: eq. (5) prints ``m_z xddot_z - S = -F_ext`` with
``S = C_z (xdot_z - xdot_1) + K_z (x_z - x1)``, eq. (11) prints ``m_z xddot_z + S = -F_ext``.
With the fibre equation ``m_w xddot_w + ... - S / cos(alpha) = P`` only the eq. (11) sign obeys
action and reaction; the eq. (5) sign makes the static equilibrium a saddle (one positive
eigenvalue for any positive ``K``), so the printed form diverges. Both models use the eq. (11)
sign; ``printed_tendon_sign=True`` restores eq. (5)'s for the record.

Bipennate: the internal forces ``F1``, ``F2`` are eliminated, not integrated: the constraint
``x1 = x2 cos(alpha) = x3 cos(beta)`` is differentiated twice (index reduction) and, with the
fourth line of eq. (11), gives a linear 2x2 system for ``F1``, ``F2`` at every right-hand-side
call; Baumgarte stabilisation (``omega_c``) holds the constraint against drift. No root solve.

Examples
--------
>>> from pennaview.models import UnipennateBZ, simulate
>>> r = simulate(UnipennateBZ.table1())
>>> r.status.value
'ok'
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from pennaview.errors import ModelParameterError
from pennaview.models import geometry
from pennaview.models.base import (DEG, ModelKind, Problem, check_non_negative, check_pennation,
                                   check_positive, stiffness)
from pennaview.models.driver import Event, Loads, RunStatus, Setup
from pennaview.models.loads import as_signal, per_part_signals

__all__ = ["BZLaw", "UnipennateBZ", "BipennateBZ", "TABLE1_BZ"]

#: Table 1 rows "Unipennate/Bipennate muscle model BZ" and footnote **.
TABLE1_BZ = {
    "l0_m": 0.4029,          # musculotendon length, BZ rows
    "l0_right_15_20_m": 0.2822,  # right part of the 15/20 bipennate BZ case
    "m_z_kg": 0.021,
    "m_w_kg": 0.307,          # also m2 = m3 of the bipennate model
    "K_z_n_per_m": 5000.0,
    "K_w_n_per_m": 900.0,     # also K2 = K3
    "C_z_ns_per_m": 1000.0,
    "C_w_ns_per_m": 1000.0,   # also C2 = C3
    "k_n_per_m3": 3e4,        # footnote **: correction factor of stiffness
    "c_ns3_per_m3": 3e3,      # footnote **: correction factor of damping
}


class BZLaw(str, enum.Enum):
    """Readings of ``K_j = k_j x_j**2``, ``C_j = c_j xdot_j**2`` used by ``table1()``.

    Attributes
    ----------
    LINEAR_PLUS_CUBIC : str
        ``"linear+cubic"`` (default): ``(K_j + k_j d**2) d``, Table 1's ``K``, ``C`` corrected
        by footnote **'s ``k_j``, ``c_j``.
    CUBIC : str
        ``"cubic"``: ``k_j d**3`` and ``c_j ddot**3`` only (Table 1's ``K``, ``C`` unused).
    LINEAR : str
        ``"linear"``: Table 1's ``K``, ``C`` only.

    Examples
    --------
    >>> from pennaview.models import simulate
    >>> BZLaw("cubic") is BZLaw.CUBIC, BZLaw.LINEAR_PLUS_CUBIC.value
    (True, 'linear+cubic')
    >>> r = simulate(UnipennateBZ.table1(law=BZLaw.LINEAR))  # problem 3, Table 1 loads, 1 s
    >>> r.status == "ok", round(r.final["alpha_deg"], 2)
    (True, 16.07)
    """

    LINEAR_PLUS_CUBIC = "linear+cubic"  # default: Table 1 K, C corrected by k d^2, c ddot^2
    CUBIC = "cubic"                      # K = k d^2, C = c ddot^2 only
    LINEAR = "linear"                    # Table 1 K, C only


def _law_coeffs(law: BZLaw, K: float, C: float):
    law = BZLaw(law)
    k, c = TABLE1_BZ["k_n_per_m3"], TABLE1_BZ["c_ns3_per_m3"]
    if law is BZLaw.CUBIC:
        return 0.0, k, 0.0, c
    if law is BZLaw.LINEAR:
        return K, 0.0, C, 0.0
    return K, k, C, c


def _check_element(name: str, lin: float, cub: float) -> None:
    check_non_negative(name, lin)
    check_non_negative(name + " correction", cub)
    if lin + cub <= 0:
        raise ModelParameterError(f"`{name}`: linear and cubic coefficients cannot both be 0")


def _geom(x, l0, tt):
    """``phi = x cos(alpha)``, its first two derivatives in ``x``, and ``cos``, ``sin``."""
    u = l0 - x
    s = tt / u
    c = math.sqrt(1.0 - s * s)
    dc = -s * s / (u * c)                       # d cos(alpha) / dx
    d2c = -tt * tt * (3.0 / (u**4 * c) - dc / (u**3 * c * c))
    return x * c, c + x * dc, 2.0 * dc + x * d2c, c, s


_COS_STOP = 0.01  # cos(alpha) at which the unipennate BZ run stops (89.43 deg)


def _deg_of(x0_m, l0_m, alpha_p0_rad) -> float:
    """Pennation in degrees at fibre shortening ``x0_m`` (90 past the limit), for messages."""
    return math.degrees(float(geometry.pennation_from_x0_rad(x0_m, l0_m=l0_m,
                                                             alpha_p0_rad=alpha_p0_rad)))


@dataclass(frozen=True, kw_only=True)
class UnipennateBZ:
    """Unipennate muscle model BZ (paper eq. 5, geometry 4A-4D with ``x0 = x_w``).

    Parameters
    ----------
    alpha_p0_rad : float
        Initial pennation, rad, in (0, 90) deg.
    l0_m : float
        Initial fibre length, m (Table 1: 0.4029 m).
    m_z_kg, m_w_kg : float
        Tendon and fibre masses, kg.
    K_z_n_per_m, K_w_n_per_m : float
        Linear stiffness of the tendon and fibre elements, N/m (Table 1).
    C_z_ns_per_m, C_w_ns_per_m : float
        Linear damping, N s/m (Table 1).
    k_z_n_per_m3, k_w_n_per_m3 : float
        Cubic stiffness corrections, N/m^3 (0: none).
    c_z_ns3_per_m3, c_w_ns3_per_m3 : float
        Cubic damping corrections, N s^3/m^3 (0: none).
    printed_tendon_sign : bool
        Use eq. (5)'s sign of the tendon force on ``m_z`` (the rest state is a saddle: diverges).

    State ``x_w_m, x_z_m, x_wdot_m_per_s, x_zdot_m_per_s``; ``x1 = x_w cos(alpha_p)`` is
    reported as ``x_m``, ``x_w`` as ``x0_m``.

    Raises
    ------
    ModelParameterError
        A pennation outside (0, 90) deg, a length or mass that is not positive, a negative
        coefficient, or an element whose linear and cubic coefficients are both 0.

    Examples
    --------
    >>> from pennaview.models import simulate
    >>> simulate(UnipennateBZ.table1()).status.value
    'ok'
    """

    alpha_p0_rad: float
    l0_m: float
    m_z_kg: float
    m_w_kg: float
    K_z_n_per_m: float
    K_w_n_per_m: float
    C_z_ns_per_m: float
    C_w_ns_per_m: float
    k_z_n_per_m3: float = 0.0
    k_w_n_per_m3: float = 0.0
    c_z_ns3_per_m3: float = 0.0
    c_w_ns3_per_m3: float = 0.0
    printed_tendon_sign: bool = False

    kind = ModelKind.BZ_UNI
    state_names = ("x_w_m", "x_z_m", "x_wdot_m_per_s", "x_zdot_m_per_s")

    def __post_init__(self):
        check_pennation("alpha_p0", self.alpha_p0_rad)
        if not math.cos(self.alpha_p0_rad) > _COS_STOP:  # the run would stop where it starts
            raise ModelParameterError(
                f"`alpha_p0_rad` must be below {math.degrees(math.acos(_COS_STOP)):.2f} deg for the "
                f"unipennate BZ model, where its run stops (cos(alpha) = {_COS_STOP}), got "
                f"{math.degrees(self.alpha_p0_rad):.2f} deg")
        for n in ("l0_m", "m_z_kg", "m_w_kg"):
            check_positive(n, getattr(self, n))
        _check_element("K_z_n_per_m", self.K_z_n_per_m, self.k_z_n_per_m3)
        _check_element("K_w_n_per_m", self.K_w_n_per_m, self.k_w_n_per_m3)
        _check_element("C_z_ns_per_m", self.C_z_ns_per_m, self.c_z_ns3_per_m3)
        _check_element("C_w_ns_per_m", self.C_w_ns_per_m, self.c_w_ns3_per_m3)

    @property
    def tt_m(self) -> float:
        """Constant thickness ``l0 sin(alpha_p0)``."""
        return float(geometry.thickness_m(self.l0_m, self.alpha_p0_rad))

    @classmethod
    def table1(cls, *, alpha_p0_deg: float = 15.0, l0_m: float = TABLE1_BZ["l0_m"],
               law: BZLaw = BZLaw.LINEAR_PLUS_CUBIC) -> "UnipennateBZ":
        """Table 1's BZ row with the stiffness/damping reading ``law``.

        Parameters
        ----------
        alpha_p0_deg : float
            Initial pennation, degrees.
        l0_m : float
            Initial fibre length, m (default 0.4029).
        law : BZLaw or str
            Reading of the nonlinearity: Table 1's ``K``, ``C`` corrected by the footnote's
            ``k d**2``, ``c ddot**2`` (the default), the cubic terms alone or the linear alone.

        Returns
        -------
        UnipennateBZ
            ``m_z, m_w = 0.021, 0.307 kg``, ``K_z, K_w = 5000, 900 N/m``,
            ``C_z = C_w = 1000 N s/m``, ``k = 3e4 N/m^3``, ``c = 3e3 N s^3/m^3``.

        Raises
        ------
        ModelParameterError
            A pennation outside (0, 90) deg or a length that is not positive.
        ValueError
            An unknown ``law``.
        """
        T = TABLE1_BZ
        Kz, kz, Cz, cz = _law_coeffs(law, T["K_z_n_per_m"], T["C_z_ns_per_m"])
        Kw, kw, Cw, cw = _law_coeffs(law, T["K_w_n_per_m"], T["C_w_ns_per_m"])
        return cls(alpha_p0_rad=alpha_p0_deg * DEG, l0_m=l0_m, m_z_kg=T["m_z_kg"],
                   m_w_kg=T["m_w_kg"], K_z_n_per_m=Kz, K_w_n_per_m=Kw, C_z_ns_per_m=Cz,
                   C_w_ns_per_m=Cw, k_z_n_per_m3=kz, k_w_n_per_m3=kw, c_z_ns3_per_m3=cz,
                   c_w_ns3_per_m3=cw)

    def make_rhs(self, p_n, f_ext_n):
        """Right-hand side ``f(t, y)`` of problem 3 (eq. 5, with eq. 11's tendon sign by default).

        Parameters
        ----------
        p_n : float, callable, (t_s, values) pair or Signal
            Internal force ``P_w``, N (a number is a step at t = 0).
        f_ext_n : float, callable, (t_s, values) pair or Signal
            External force ``F_ext``, N.

        Returns
        -------
        callable
            ``f(t, y) -> dy/dt`` in ``solve_ivp``'s contract: ``t`` in s, ``y`` of shape (4,)
            ordered as :attr:`state_names`, a fresh array each call.

        Raises
        ------
        ModelParameterError
            A load :func:`~pennaview.models.loads.as_signal` rejects.
        """
        P = as_signal(p_n, name="p_n").value
        F = as_signal(f_ext_n, name="f_ext_n").value
        l0, tt = self.l0_m, self.tt_m
        mz, mw = self.m_z_kg, self.m_w_kg
        Kz, kz, Cz, cz = self.K_z_n_per_m, self.k_z_n_per_m3, self.C_z_ns_per_m, self.c_z_ns3_per_m3
        Kw, kw, Cw, cw = self.K_w_n_per_m, self.k_w_n_per_m3, self.C_w_ns_per_m, self.c_w_ns3_per_m3
        sgn = 1.0 if self.printed_tendon_sign else -1.0

        def rhs(t, y):
            xw, xz, vw, vz = y
            phi, dphi, _, c, _ = _geom(xw, l0, tt)
            d, dd = xz - phi, vz - dphi * vw
            S = (Kz + kz * d * d) * d + (Cz + cz * dd * dd) * dd
            Fw = (Kw + kw * xw * xw) * xw + (Cw + cw * vw * vw) * vw
            return np.array([vw, vz, (P(t) - Fw + S / c) / mw, (sgn * S - F(t)) / mz])

        return rhs

    def rhs(self, t, y, p_n=50.0, f_ext_n=10.0):
        """Problem-3 right-hand side at ``(t, y)``: one call of :meth:`make_rhs`'s function.

        Parameters
        ----------
        t : float
            Time, s.
        y : array_like, shape (4,)
            State, ordered as :attr:`state_names` (m, m/s).
        p_n : float, callable, (t_s, values) pair or Signal
            Internal force ``P_w``, N (a number is a step at t = 0).
        f_ext_n : float, callable, (t_s, values) pair or Signal
            External force ``F_ext``, N.

        Returns
        -------
        ndarray, shape (4,)
            ``dy/dt``.

        Examples
        --------
        At rest only the accelerations ``P / m_w`` and ``-F_ext / m_z`` are nonzero:

        >>> np.round(UnipennateBZ.table1().rhs(0.0, np.zeros(4)), 2).tolist()
        [0.0, 0.0, 162.87, -476.19]
        """
        return self.make_rhs(p_n, f_ext_n)(t, np.asarray(y, dtype=float))

    def setup(self, problem, loads: Loads) -> Setup:
        """The driver's :class:`~pennaview.models.driver.Setup` (problem 3 only).

        The run stops with ``"geometric_limit"`` at ``cos(alpha_p) = 0.01`` (89.4 deg) and with
        ``"diverged"`` where a displacement exceeds ``l0``; a state that stops being finite
        raises :class:`~pennaview.errors.GeometricLimitError` from the integration.

        Parameters
        ----------
        problem : Problem
            Must be 3 (:attr:`~pennaview.models.base.Problem.DISPLACEMENT`).
        loads : Loads
            ``p_n`` and ``f_ext_n``.

        Returns
        -------
        Setup

        Raises
        ------
        ModelParameterError
            Problem 1 or 2, or a bad load.
        """
        _problem3_only(problem)
        p_n, f_ext_n = loads.p_n, loads.f_ext_n
        l0, tt, a0 = self.l0_m, self.tt_m, self.alpha_p0_rad
        xlim = geometry.limit_x0_m(l0, a0)

        def limit(t, y):
            # The fibre force S / cos(a) grows without bound as a -> 90 deg and the solver
            # crawls; stop at cos(a) = 0.01 (a = 89.43 deg), the geometric limit in practice.
            if y[0] >= xlim:
                return -1.0
            return math.sqrt(1.0 - (tt / (l0 - y[0])) ** 2) - _COS_STOP

        def runaway(t, y):
            return l0 - max(abs(y[0]), abs(y[1]))

        def outputs(t, y):
            xw, xz = y[0], y[1]
            al = geometry.pennation_from_x0_rad(xw, l0_m=l0, alpha_p0_rad=a0)
            c = np.cos(al)
            fe = as_signal(f_ext_n, name="f_ext_n").sample(t)
            return dict(t_s=t, x_m=xw * c, x0_m=xw[None, :], alpha_rad=al[None, :],
                        stiffness_n_per_m=stiffness(fe, xw, c)[None, :],
                        p_n=as_signal(p_n, name="p_n").sample(t)[None, :], f_ext_n=fe,
                        extra={"x1_m": xw * c, "x_w_m": xw, "x_z_m": xz})

        return Setup(
            state_names=self.state_names, y0=np.zeros(4), rhs=self.make_rhs(p_n, f_ext_n),
            outputs=outputs,
            events=(Event(limit, RunStatus.GEOMETRIC_LIMIT,
                          "the pennation reached 89.4 deg (cos(alpha) = 0.01; the fibre shortening "
                          "x_w approaches l0 - tt, the 90 deg limit)", -1.0),
                    Event(runaway, RunStatus.DIVERGED,
                          "a displacement exceeded l0: the solution diverges"
                          + (" (eq. 5's printed tendon sign makes the rest state a saddle)"
                             if self.printed_tendon_sign else ""))),
            runaway=lambda y: f"pennation {_deg_of(y[0], l0, a0):.1f} deg",
            runaway_text=_RUNAWAY.format(what="unipennate BZ"))


@dataclass(frozen=True, kw_only=True)
class BipennateBZ:
    """Bipennate muscle model BZ (paper eq. 11).

    Parameters
    ----------
    alpha_rad, beta_rad : float
        Initial pennation of the left and right parts, rad, in (0, 90) deg.
    l0_left_m, l0_right_m : float
        Their initial fibre lengths, m.
    m_z_kg, m2_kg, m3_kg : float
        Tendon mass and the two fibre masses, kg.
    K_z_n_per_m, K2_n_per_m, K3_n_per_m : float
        Linear stiffness of the tendon and the two fibres, N/m (Table 1).
    C_z_ns_per_m, C2_ns_per_m, C3_ns_per_m : float
        Linear damping, N s/m (Table 1).
    k_z_n_per_m3, k2_n_per_m3, k3_n_per_m3 : float
        Cubic stiffness corrections, N/m^3 (footnote **; 0: none).
    c_z_ns3_per_m3, c2_ns3_per_m3, c3_ns3_per_m3 : float
        Cubic damping corrections, N s^3/m^3 (0: none).
    omega_c_per_s : float
        Baumgarte rate, 1/s, holding ``x2 cos(alpha) = x3 cos(beta)``.

    State ``x2_m, x3_m, x_z_m`` and their velocities; ``x_z`` is reported as ``x_m``,
    ``x2``, ``x3`` as ``x0_m``, the eliminated ``F1``, ``F2`` as ``extra["F1_n"]``, ``["F2_n"]``.

    Raises
    ------
    ModelParameterError
        A pennation outside (0, 90) deg, a length, mass or rate that is not positive, a
        negative coefficient, or an element whose linear and cubic coefficients are both 0.

    Examples
    --------
    >>> from pennaview.models import simulate
    >>> r = simulate(BipennateBZ.table1())
    >>> r.n_parts, r.status.value
    (2, 'ok')
    """

    alpha_rad: float
    beta_rad: float
    l0_left_m: float
    l0_right_m: float
    m_z_kg: float
    m2_kg: float
    m3_kg: float
    K_z_n_per_m: float
    K2_n_per_m: float
    K3_n_per_m: float
    C_z_ns_per_m: float
    C2_ns_per_m: float
    C3_ns_per_m: float
    k_z_n_per_m3: float = 0.0
    k2_n_per_m3: float = 0.0
    k3_n_per_m3: float = 0.0
    c_z_ns3_per_m3: float = 0.0
    c2_ns3_per_m3: float = 0.0
    c3_ns3_per_m3: float = 0.0
    omega_c_per_s: float = 200.0

    kind = ModelKind.BZ_BI
    state_names = ("x2_m", "x3_m", "x_z_m", "x2dot_m_per_s", "x3dot_m_per_s", "x_zdot_m_per_s")

    def __post_init__(self):
        check_pennation("alpha", self.alpha_rad)
        check_pennation("beta", self.beta_rad)
        for n in ("l0_left_m", "l0_right_m", "m_z_kg", "m2_kg", "m3_kg", "omega_c_per_s"):
            check_positive(n, getattr(self, n))
        for j in ("z", "2", "3"):
            sep = "_" if j == "z" else ""
            _check_element(f"K{sep}{j}_n_per_m", getattr(self, f"K{sep}{j}_n_per_m"),
                           getattr(self, f"k{sep}{j}_n_per_m3"))
            _check_element(f"C{sep}{j}_ns_per_m", getattr(self, f"C{sep}{j}_ns_per_m"),
                           getattr(self, f"c{sep}{j}_ns3_per_m3"))

    @classmethod
    def table1(cls, *, alpha_deg: float = 15.0, beta_deg: float = 15.0,
               l0_left_m: float | None = None, l0_right_m: float | None = None,
               law: BZLaw = BZLaw.LINEAR_PLUS_CUBIC) -> "BipennateBZ":
        """Table 1's bipennate BZ rows: 0.4029 m both parts, except the 15/20 case's right part
        (0.2822 m) when ``beta_deg`` is 20 and no length is given.

        Parameters
        ----------
        alpha_deg, beta_deg : float
            Initial pennation of the left and right parts, degrees.
        l0_left_m, l0_right_m : float or None
            Initial fibre lengths, m; None: Table 1's, as above.
        law : BZLaw or str
            Reading of the nonlinearity: Table 1's ``K``, ``C`` corrected by the footnote's
            ``k d**2``, ``c ddot**2`` (the default), the cubic terms alone or the linear alone.

        Returns
        -------
        BipennateBZ
            The unipennate BZ coefficients for the tendon and both fibres
            (``m2 = m3 = 0.307 kg``, ``K2 = K3 = 900 N/m``, ``C2 = C3 = 1000 N s/m``).

        Raises
        ------
        ModelParameterError
            A pennation outside (0, 90) deg or a length that is not positive.
        ValueError
            An unknown ``law``.
        """
        T = TABLE1_BZ
        l0l = T["l0_m"] if l0_left_m is None else l0_left_m
        if l0_right_m is None:
            l0_right_m = T["l0_right_15_20_m"] if math.isclose(beta_deg, 20.0) else T["l0_m"]
        Kz, kz, Cz, cz = _law_coeffs(law, T["K_z_n_per_m"], T["C_z_ns_per_m"])
        Kw, kw, Cw, cw = _law_coeffs(law, T["K_w_n_per_m"], T["C_w_ns_per_m"])
        return cls(alpha_rad=alpha_deg * DEG, beta_rad=beta_deg * DEG, l0_left_m=l0l,
                   l0_right_m=l0_right_m, m_z_kg=T["m_z_kg"], m2_kg=T["m_w_kg"], m3_kg=T["m_w_kg"],
                   K_z_n_per_m=Kz, K2_n_per_m=Kw, K3_n_per_m=Kw, C_z_ns_per_m=Cz,
                   C2_ns_per_m=Cw, C3_ns_per_m=Cw, k_z_n_per_m3=kz, k2_n_per_m3=kw,
                   k3_n_per_m3=kw, c_z_ns3_per_m3=cz, c2_ns3_per_m3=cw, c3_ns3_per_m3=cw)

    @property
    def tt_left_m(self) -> float:
        """Constant thickness of the left part."""
        return float(geometry.thickness_m(self.l0_left_m, self.alpha_rad))

    @property
    def tt_right_m(self) -> float:
        """Constant thickness of the right part."""
        return float(geometry.thickness_m(self.l0_right_m, self.beta_rad))

    def _pieces(self, p_n, f_ext_n):
        """Signals ``(P2, P3, F_ext)`` and the ``(l0, tt)`` of both parts for :meth:`_forces`."""
        p2, p3 = per_part_signals(p_n, 2, parts="P2, P3")
        # the thicknesses once here, not per right-hand-side call
        geo = (self.l0_left_m, self.tt_left_m, self.l0_right_m, self.tt_right_m)
        return p2, p3, as_signal(f_ext_n, name="f_ext_n"), geo

    def _forces(self, t, y, P2, P3, F, geo):
        """Accelerations and the eliminated internal forces ``F1``, ``F2`` at ``(t, y)``."""
        x2, x3, xz, v2, v3, vz = y
        l2, t2, l3, t3 = geo
        p2, dp2, ddp2, ca, _ = _geom(x2, l2, t2)
        p3, dp3, ddp3, cb, _ = _geom(x3, l3, t3)
        d, dd = xz - p2, vz - dp2 * v2
        S = ((self.K_z_n_per_m + self.k_z_n_per_m3 * d * d) * d
             + (self.C_z_ns_per_m + self.c_z_ns3_per_m3 * dd * dd) * dd)
        R2 = (P2(t) - (self.K2_n_per_m + self.k2_n_per_m3 * x2 * x2) * x2
              - (self.C2_ns_per_m + self.c2_ns3_per_m3 * v2 * v2) * v2)
        R3 = (P3(t) - (self.K3_n_per_m + self.k3_n_per_m3 * x3 * x3) * x3
              - (self.C3_ns_per_m + self.c3_ns3_per_m3 * v3 * v3) * v3)
        m2, m3 = self.m2_kg, self.m3_kg
        w = self.omega_c_per_s
        cons, dcons = p2 - p3, dp2 * v2 - dp3 * v3
        b = ddp3 * v3 * v3 - ddp2 * v2 * v2 - 2.0 * w * dcons - w * w * cons
        # dp2*a2 - dp3*a3 = b,  a2 = (R2 + F1)/m2,  a3 = (R3 + F2)/m3,  F1 ca + F2 cb = S
        F1 = (b - dp2 * R2 / m2 + dp3 * (R3 + S / cb) / m3) / (dp2 / m2 + dp3 * ca / (m3 * cb))
        F2 = (S - F1 * ca) / cb
        az = (-S - F(t)) / self.m_z_kg
        return (R2 + F1) / m2, (R3 + F2) / m3, az, F1, F2, dp2, dp3

    def make_rhs(self, p_n, f_ext_n):
        """Right-hand side ``f(t, y)`` of problem 3 (eq. 11, ``F1``, ``F2`` eliminated).

        Parameters
        ----------
        p_n : float, callable, (t_s, values) pair or Signal, or a pair of those
            Internal forces ``P2``, ``P3``, N: one load for both parts or ``(P2, P3)``.
        f_ext_n : float, callable, (t_s, values) pair or Signal
            External force ``F_ext``, N.

        Returns
        -------
        callable
            ``f(t, y) -> dy/dt`` in ``solve_ivp``'s contract: ``t`` in s, ``y`` of shape (6,)
            ordered as :attr:`state_names`, a fresh array each call.

        Raises
        ------
        ModelParameterError
            A load :func:`~pennaview.models.loads.as_signal` rejects, or a ``p_n`` list that
            is not two loads.
        """
        p2, p3, fe, geo = self._pieces(p_n, f_ext_n)
        P2, P3, F = p2.value, p3.value, fe.value

        def rhs(t, y):
            a2, a3, az, *_ = self._forces(t, y, P2, P3, F, geo)
            return np.array([y[3], y[4], y[5], a2, a3, az])

        return rhs

    def rhs(self, t, y, p_n=50.0, f_ext_n=10.0):
        """Problem-3 right-hand side at ``(t, y)``: one call of :meth:`make_rhs`'s function.

        Parameters
        ----------
        t : float
            Time, s.
        y : array_like, shape (6,)
            State, ordered as :attr:`state_names` (m, m/s).
        p_n : float, callable, (t_s, values) pair or Signal, or a pair of those
            Internal forces ``P2``, ``P3``, N: one load for both parts or ``(P2, P3)``.
        f_ext_n : float, callable, (t_s, values) pair or Signal
            External force ``F_ext``, N.

        Returns
        -------
        ndarray, shape (6,)
            ``dy/dt``.

        Examples
        --------
        >>> np.round(BipennateBZ.table1().rhs(0.0, np.zeros(6)), 2).tolist()
        [0.0, 0.0, 0.0, 162.87, 162.87, -476.19]
        """
        return self.make_rhs(p_n, f_ext_n)(t, np.asarray(y, dtype=float))

    def setup(self, problem, loads: Loads) -> Setup:
        """The driver's :class:`~pennaview.models.driver.Setup` (problem 3 only).

        The run stops with ``"geometric_limit"`` where a part's projected shortening
        ``x cos(alpha)`` stops growing (before 90 deg) and with ``"diverged"`` where a
        displacement exceeds ``l0``; a state that stops being finite raises
        :class:`~pennaview.errors.GeometricLimitError` from the integration.

        Parameters
        ----------
        problem : Problem
            Must be 3 (:attr:`~pennaview.models.base.Problem.DISPLACEMENT`).
        loads : Loads
            ``p_n`` and ``f_ext_n``.

        Returns
        -------
        Setup

        Raises
        ------
        ModelParameterError
            Problem 1 or 2, or a bad load.
        """
        _problem3_only(problem)
        p2, p3, fe, geo = self._pieces(loads.p_n, loads.f_ext_n)
        parts = ((self.l0_left_m, self.tt_left_m, self.alpha_rad),
                 (self.l0_right_m, self.tt_right_m, self.beta_rad))

        def make_event(k):
            l0, tt, a0 = parts[k]
            xlim = geometry.limit_x0_m(l0, a0)

            def ev(t, y):
                # d(x cos a)/dx > 0: beyond its zero the constraint x1 = x cos(a) has no
                # unique solution; this comes before the 90 deg limit itself.
                if y[k] >= xlim:
                    return -1.0
                return _geom(y[k], l0, tt)[1]

            return ev

        def runaway(t, y):
            return min(parts[0][0], parts[1][0]) - max(abs(y[0]), abs(y[1]), abs(y[2]))

        def outputs(t, y):
            x2, x3, xz = y[0], y[1], y[2]
            al = geometry.pennation_from_x0_rad(x2, l0_m=self.l0_left_m, alpha_p0_rad=self.alpha_rad)
            be = geometry.pennation_from_x0_rad(x3, l0_m=self.l0_right_m, alpha_p0_rad=self.beta_rad)
            f12 = np.array([self._forces(tk, y[:, k], p2.value, p3.value, fe.value, geo)[3:5]
                            for k, tk in enumerate(t)]).T
            f = fe.sample(t)
            return dict(t_s=t, x_m=xz, x0_m=np.array([x2, x3]), alpha_rad=np.array([al, be]),
                        stiffness_n_per_m=np.array([stiffness(f, x2, np.cos(al)),
                                                    stiffness(f, x3, np.cos(be))]),
                        p_n=np.array([p2.sample(t), p3.sample(t)]), f_ext_n=f,
                        extra={"x_z_m": xz, "x2_m": x2, "x3_m": x3,
                               "x1_m": x2 * np.cos(al), "F1_n": f12[0], "F2_n": f12[1],
                               "constraint_residual_m": x2 * np.cos(al) - x3 * np.cos(be)})

        msg = ("a part's projected shortening x cos(alpha) stopped growing (near-90 deg "
               "pennation): the constraint x1 = x2 cos(alpha) = x3 cos(beta) breaks down")
        return Setup(
            state_names=self.state_names, y0=np.zeros(6), rhs=self.make_rhs(loads.p_n, loads.f_ext_n),
            outputs=outputs,
            events=(Event(make_event(0), RunStatus.GEOMETRIC_LIMIT, msg),
                    Event(make_event(1), RunStatus.GEOMETRIC_LIMIT, msg),
                    Event(runaway, RunStatus.DIVERGED,
                          "a displacement exceeded l0: the solution diverges")),
            runaway=lambda y: "pennation " + " / ".join(
                f"{_deg_of(y[k], l0, a0):.1f}" for k, (l0, _, a0) in enumerate(parts)) + " deg",
            runaway_text=_RUNAWAY.format(what="bipennate BZ"))


def _problem3_only(problem) -> None:
    if problem != Problem.DISPLACEMENT:
        raise ModelParameterError(
            "the BZ models are implemented for problem 3 only (the paper's use of them)")


_RUNAWAY = ("the integrator cannot follow the {what} solution (the tendon force S / cos(alpha) "
            "grows without bound as the pennation approaches 90 deg); lower the loads")
