"""Hill-Zajac unipennate model (paper eq. 6-8), driven by the unipennate WW outputs.

As in the paper (section 3), the WW model solves problem 3 and hands ``x(t)``, ``alpha_p(t)``,
``F_ext(t)`` on; the Hill-Zajac model returns the contractile muscle force ``F_m``, the
contractile element force ``F_CE`` and the activation ``Act``:

    M xddot + K_t (x - x_t) = F_m cos(alpha_p),  K_t (x - x_t) = -F_ext      (6)
    F_m  = F_CE - K_PE x0 - L xdot0                                          (7)
    F_CE = Act * F_max * (f_L(l) f_V(v) - f_PE(l))                           (8)

Eq. (6) is read with WW's directions (``x`` positive in shortening, ``F_ext`` opposing it), so
that ``F_m = (M xddot + F_ext) / cos(alpha_p)`` is positive when the muscle pulls and equals
eq. (1)'s ``F_ext / cos(alpha_p)`` at rest. ``l`` is the fibre length ``l0 - x0`` normalised by
``l_opt_m`` and ``v = -xdot0`` (lengthening positive) by ``v_max_per_s * l_opt_m``; the velocity
factor ``f_V`` on the active part is the text's "velocity of muscle fibres contraction"
dependence (set ``use_force_velocity=False`` for eq. (8) verbatim).

Constants not in the paper (all parameters, defaults documented per field):

- ``M_kg = 0.308``: Table 1 volume 2.907e-4 m^3 times muscle density 1060 kg/m^3.
- ``K_PE_n_per_m = 937.5``, ``L_ns_per_m = 93.75``: the WW active fragment's ``K1``, ``L1``
  (Table 1), the same belly in the other model.
- ``K_t_n_per_m = 5000``: the WW passive (tendon) fragment's ``K0`` (Table 1); it only sets the
  reported tendon elongation ``F_ext / K_t`` of eq. (6).
- ``l_slack_m = 0.1905``: tendon slack length, Table 1 musculotendon minus belly length
  (0.3429 - 0.1524 m); with the Thelen tendon curve it gives the second, nonlinear tendon
  elongation output ``tendon_elongation_thelen_m``.
- ``F_max_n = 572.1``: Table 1 PCSA 1.907e-3 m^2 times a specific tension of 0.3 MPa (our
  choice; published values range about 0.2-1 MPa).
- ``l_opt_m = None``: the WW ``l0``, i.e. the fibres start at their optimal length (our choice).
- ``v_max_per_s = 10``: OpenSim ``Thelen2003Muscle`` default ``max_contraction_velocity``.
- curves: :class:`~pennaview.models.curves.ThelenCurves` (OpenSim defaults).

Examples
--------
>>> from pennaview.models import HillZajac, simulate
>>> r = simulate(HillZajac.table1())
>>> round(r.final["alpha_deg"], 2), round(r.final["F_m_n"], 2)
(16.92, 10.45)
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from pennaview.errors import ModelParameterError
from pennaview.models.base import ModelKind, Problem, check_non_negative, check_positive
from pennaview.models.curves import ThelenCurves
from pennaview.models.driver import Loads, Setup
from pennaview.models.ww import TABLE1_WW, UnipennateWW

__all__ = ["HillZajac", "hill_zajac_outputs", "hill_zajac_warnings"]

_VOLUME_M3 = 0.0002907        # Table 1
_DENSITY_KG_PER_M3 = 1060.0   # skeletal muscle density (Mendez & Keys 1960)
_PCSA_M2 = 1.907e-3           # Table 1 (BZ rows)
_SPECIFIC_TENSION_PA = 0.3e6  # our choice, see module docstring


@dataclass(frozen=True, kw_only=True)
class HillZajac:
    """Hill-Zajac unipennate model driven by a unipennate WW model (see module docstring).

    Parameters
    ----------
    ww : UnipennateWW
        The WW model whose motion drives eq. (6)-(8).
    M_kg : float
        Muscle mass, kg.
    K_PE_n_per_m, L_ns_per_m : float
        Parallel elastic stiffness (N/m) and damping (N s/m), >= 0.
    K_t_n_per_m, l_slack_m : float
        Tendon stiffness (N/m) and slack length (m).
    F_max_n, l_opt_m, v_max_per_s : float
        Maximal isometric force (N), optimal fibre length (m; None: the WW ``l0``) and
        maximal shortening velocity (optimal lengths per second).
    curves : ThelenCurves
        The force-length, force-velocity and tendon curves (any object with their methods).
    use_force_velocity : bool
        Divide the activation by the force-velocity factor.

    Raises
    ------
    ModelParameterError
        ``ww`` is not a :class:`~pennaview.models.ww.UnipennateWW`, or a constant is out of
        range (positive, or ``>= 0`` for ``K_PE_n_per_m`` and ``L_ns_per_m``).

    Examples
    --------
    >>> from pennaview.models import simulate
    >>> round(simulate(HillZajac.table1()).final["alpha_deg"], 2)          # as WW: Table 2
    16.92
    """

    ww: UnipennateWW
    M_kg: float = _VOLUME_M3 * _DENSITY_KG_PER_M3
    K_PE_n_per_m: float = TABLE1_WW["K_n_per_m"][1]
    L_ns_per_m: float = TABLE1_WW["L_ns_per_m"][1]
    K_t_n_per_m: float = TABLE1_WW["K_n_per_m"][0]
    l_slack_m: float = 0.3429 - 0.1524
    F_max_n: float = _PCSA_M2 * _SPECIFIC_TENSION_PA
    l_opt_m: float | None = None
    v_max_per_s: float = 10.0
    curves: object = field(default_factory=ThelenCurves)
    use_force_velocity: bool = True

    kind = ModelKind.HILL_ZAJAC

    def __post_init__(self):
        if not isinstance(self.ww, UnipennateWW):
            raise ModelParameterError("`ww` must be a UnipennateWW model (the driving model)")
        for n in ("M_kg", "K_t_n_per_m", "l_slack_m", "F_max_n", "v_max_per_s"):
            check_positive(n, getattr(self, n))
        for n in ("K_PE_n_per_m", "L_ns_per_m"):
            check_non_negative(n, getattr(self, n))
        if self.l_opt_m is not None:
            check_positive("l_opt_m", self.l_opt_m)

    @property
    def state_names(self) -> tuple[str, ...]:
        """The driving WW model's problem-3 states (eq. 6-8 add none)."""
        return self.ww.state_names

    def rhs(self, t, y, p_n=50.0, f_ext_n=10.0):
        """The driving WW model's right-hand side (eq. 6-8 are algebraic given its output).

        Parameters
        ----------
        t : float
            Time, s.
        y : array_like, shape (6,)
            State, ordered as :attr:`state_names` (m, m/s).
        p_n, f_ext_n : float, callable, (t_s, values) pair or Signal
            Internal and external forces, N (a number is a step at t = 0).

        Returns
        -------
        ndarray, shape (6,)
            ``dy/dt``, as :meth:`UnipennateWW.rhs <pennaview.models.ww.UnipennateWW.rhs>`.
        """
        return self.ww.rhs(t, y, p_n, f_ext_n)

    @classmethod
    def table1(cls, *, alpha_p0_deg: float = 15.0, l0_m: float = TABLE1_WW["l0_m"]) -> "HillZajac":
        """Driven by ``UnipennateWW.table1``; other constants as documented in the module.

        Parameters
        ----------
        alpha_p0_deg : float
            Initial pennation of the WW model, degrees.
        l0_m : float
            Initial length of the WW model, m (default 0.3429; also ``l_opt``).

        Returns
        -------
        HillZajac

        Raises
        ------
        ModelParameterError
            A pennation outside (0, 90) deg or a length that is not positive.
        """
        return cls(ww=UnipennateWW.table1(alpha_p0_deg=alpha_p0_deg, l0_m=l0_m))

    def setup(self, problem, loads: Loads) -> Setup:
        """The driving WW model's problem-3 :class:`~pennaview.models.driver.Setup`, its
        outputs extended by eq. (6)-(8) and the warnings on non-physical values.

        Parameters
        ----------
        problem : Problem
            Must be 3 (:attr:`~pennaview.models.base.Problem.DISPLACEMENT`).
        loads : Loads
            ``p_n`` and ``f_ext_n`` for the WW model.

        Returns
        -------
        Setup
            ``extra`` also holds :func:`hill_zajac_outputs`'s series.

        Raises
        ------
        ModelParameterError
            Problem 1 or 2, or a bad load.
        """
        if problem != Problem.DISPLACEMENT:
            raise ModelParameterError(
                "the Hill-Zajac model is driven by the WW solution of problem 3 only")
        ww = self.ww.setup(Problem.DISPLACEMENT, loads)
        rhs = self.ww.make_rhs(loads.p_n, loads.f_ext_n)

        def outputs(t, y):
            kw = ww.outputs(t, y)
            xdd = np.array([rhs(tk, y[:, k])[3] for k, tk in enumerate(t)])
            out = hill_zajac_outputs(self, x0_m=kw["x0_m"][0], xdot_m_per_s=y[3],
                                     xddot_m_per_s2=xdd, alpha_rad=kw["alpha_rad"][0],
                                     f_ext_n=kw["f_ext_n"])
            kw["extra"].update(out)
            kw["warnings"] = hill_zajac_warnings(t, out)
            return kw

        return replace(ww, outputs=outputs)


def hill_zajac_warnings(t_s, out: dict) -> tuple[str, ...]:
    """Warnings for eq. (6)-(8) outputs outside their physical range, naming the equation.

    ``out`` holds ``F_m_n``, ``F_CE_n`` and ``Act`` (as :func:`hill_zajac_outputs` returns);
    activation must lie in [0, 1] and the forces must not be negative (a muscle only pulls).

    Parameters
    ----------
    t_s : ndarray, shape (n_t,)
        Times, s.
    out : dict
        ``F_m_n``, ``F_CE_n`` (N) and ``Act``, each shape ``(n_t,)``.

    Returns
    -------
    tuple of str
        One message per violated range (with its worst value and time, and how many samples);
        empty when all are physical.

    Examples
    --------
    >>> hill_zajac_warnings(np.array([0.0, 1.0]), {"F_m_n": np.array([1.0, 2.0]),
    ...     "F_CE_n": np.array([-3.0, 2.0]), "Act": np.array([0.5, 1.2])})[0][:40]
    'eq. (7): the contractile element force F'
    """
    t = np.asarray(t_s, dtype=float)
    found = []

    def worst(values, bad, pick):
        k = int(np.flatnonzero(bad)[np.argmax(pick(values[bad]))])
        return f"{values[k]:.4g} at t = {t[k]:.4g} s; {int(bad.sum())} of {t.size} samples"

    f_m, f_ce, act = (np.asarray(out[k], dtype=float) for k in ("F_m_n", "F_CE_n", "Act"))
    if np.any(f_m < 0):
        found.append("eq. (6): the muscle force F_m = (M xddot + F_ext) / cos(alpha_p) is "
                     f"negative (the muscle would push): {worst(f_m, f_m < 0, np.negative)}")
    if np.any(f_ce < 0):
        found.append("eq. (7): the contractile element force F_CE = F_m + K_PE x0 + L xdot0 is "
                     f"negative: {worst(f_ce, f_ce < 0, np.negative)}")
    low, high = act < 0, act > 1
    if np.any(low | high):
        found.append("eq. (8): the activation Act = F_CE / (F_max (f_L f_V - f_PE)) is outside "
                     f"[0, 1]: {worst(act, low | high, lambda v: np.abs(v - 0.5))}")
    if np.any(np.isnan(act)):
        found.append("eq. (8): no activation where f_L f_V <= f_PE (the passive force exceeds the "
                     f"active capacity): {int(np.isnan(act).sum())} of {t.size} samples")
    return tuple(found)


#: cos(alpha_p) at or below which eq. (6)'s division is undefined: the 90 deg limit, whose
#: closed-form pennation leaves a cosine of 6e-17.
_COS_UNDEFINED = 1e-12


def hill_zajac_outputs(model: HillZajac, *, x0_m, xdot_m_per_s, xddot_m_per_s2, alpha_rad,
                       f_ext_n) -> dict:
    """Eq. (6)-(8) on given WW series.

    Parameters
    ----------
    model : HillZajac
    x0_m, xdot_m_per_s, xddot_m_per_s2, alpha_rad, f_ext_n : ndarray, shape (n_t,)
        The fibre shortening (m), the insertion's velocity (m/s) and acceleration (m/s^2), the
        pennation (rad) and the external force (N) over time.

    Returns
    -------
    dict
        ``F_m_n``, ``F_CE_n`` (N), ``Act`` (``nan`` where ``f_L f_V <= f_PE``; all three
        ``nan`` at a pennation of 90 deg, where eq. 6 divides by ``cos 90 deg``), the tendon
        elongation, m (``tendon_elongation_m``, linear ``K_t`` of eq. 6, and
        ``tendon_elongation_thelen_m``, Thelen's curve), and the normalised fibre length and
        velocity ``l_norm``, ``v_norm``, each shape ``(n_t,)``.

    Examples
    --------
    >>> import numpy as np
    >>> from pennaview.models import HillZajac, simulate
    >>> r = simulate(HillZajac.table1())
    >>> "Act" in r.extra, bool(np.all(np.isfinite(r.extra["F_m_n"])))
    (True, True)
    """
    c = np.cos(alpha_rad)
    x0dot = xdot_m_per_s * c
    # at the geometric limit (pennation 90 deg, where a run stops) eq. (6) divides by
    # cos 90 deg: undefined there, not the 1e17 N that cos's 6e-17 residue would make of it
    f_m = np.where(c > _COS_UNDEFINED, (model.M_kg * xddot_m_per_s2 + f_ext_n) / np.maximum(c, _COS_UNDEFINED),
                   np.nan)
    f_ce = f_m + model.K_PE_n_per_m * x0_m + model.L_ns_per_m * x0dot
    l_opt = model.ww.l0_m if model.l_opt_m is None else model.l_opt_m
    l_norm = (model.ww.l0_m - x0_m) / l_opt
    v_norm = -x0dot / (model.v_max_per_s * l_opt)
    cur = model.curves
    fv = cur.force_velocity(v_norm) if model.use_force_velocity else np.ones_like(l_norm)
    capacity = model.F_max_n * (cur.active_fl(l_norm) * fv - cur.passive_fl(l_norm))
    with np.errstate(divide="ignore", invalid="ignore"):
        act = np.where(capacity > 0, f_ce / np.where(capacity > 0, capacity, 1.0), np.nan)
    return {"F_m_n": f_m, "F_CE_n": f_ce, "Act": act,
            "tendon_elongation_m": f_ext_n / model.K_t_n_per_m,
            "tendon_elongation_thelen_m": model.l_slack_m * cur.tendon_strain(f_ext_n / model.F_max_n),
            "l_norm": l_norm, "v_norm": v_norm}
