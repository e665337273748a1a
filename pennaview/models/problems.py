"""``simulate``: run any model on one of the three dynamics problems of paper section 2.1.

Examples
--------
>>> from pennaview.models import UnipennateWW, Problem, simulate
>>> m = UnipennateWW.table1()
>>> fwd = simulate(m, problem=Problem.DISPLACEMENT, p_n=50.0, f_ext_n=10.0)
>>> round(fwd.final["x_m"], 5)
0.03952
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from pennaview.errors import ModelParameterError
from pennaview.models.base import ModelKind, Problem, SimulationResult, final_dict
from pennaview.models.driver import Loads, integrate

__all__ = ["simulate", "fibre_range_warnings", "sign_warnings", "tendon_strain_warnings", "FIBRE_RANGE",
           "REST_X0_M"]

#: Fibre lengths, as multiples of the length at the start, over which muscle fibres develop active
#: force: a human sarcomere (actin 1.27 um, myosin 1.6 um, optimum about 2.7 um) overlaps its
#: filaments between about 0.5 and 1.6 of its optimum (Gordon, Huxley and Julian 1966; Walker and
#: Schrodt 1974). A model driven beyond that by its loads is outside any muscle's range, which the
#: paper models' linear fragments do not know.
FIBRE_RANGE = (0.5, 1.6)
#: Fibre shortenings ``|x0|`` up to this (m) are the rounding of a muscle at rest, where the
#: stiffness ``F_ext / (x0 cos(alpha_p))`` has no sign to judge.
REST_X0_M = 1e-12


#: The integrators ``method`` may name: solve_ivp's.
_METHODS = ("LSODA", "BDF", "Radau", "RK45", "RK23", "DOP853")


def _real(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def simulate(
    model,
    *,
    problem: Problem | int = Problem.DISPLACEMENT,
    t_end_s: float = 1.0,
    p_n=50.0,
    f_ext_n=10.0,
    x_m=None,
    excitation=None,
    n_samples: int = 201,
    t_eval_s=None,
    rtol: float = 1e-7,
    atol: float = 1e-10,
    method: str | None = None,
) -> SimulationResult:
    """Simulate ``model`` from rest on ``[0, t_end_s]``.

    Parameters
    ----------
    model : any model of :mod:`pennaview.models` (``UnipennateWW``, ``BipennateWW``, ...,
        ``Thelen2003``): a :class:`~pennaview.models.driver.MuscleModel`.
    problem : 1 (find ``P`` from ``x``, ``F_ext``), 2 (find ``F_ext`` from ``x``, ``P``) or
        3 (find ``x`` from ``F_ext``, ``P``; the paper's case and the default).
    t_end_s : end time, s.
    p_n : internal force: a number (step at t = 0, the paper's 50 N), a callable ``f(t)``, a
        ``(t_s, values)`` pair or a :class:`~pennaview.models.loads.Signal`; for a bipennate model
        also a pair ``(P1, P2)`` of those.
    f_ext_n : external force, same forms (the paper's step of 10 N).
    x_m : prescribed insertion displacement (problems 1 and 2), same forms.
    excitation : the ``thelen`` model's neural excitation in [0, 1] (problems 2 and 3; it
        takes the place of ``p_n``), same forms; default a step to 0.05.
    n_samples : number of equally spaced output times (ignored with ``t_eval_s``).
    t_eval_s : explicit output times, increasing, from 0 or later (the run starts from rest at
        the first).
    rtol, atol : integrator tolerances (relative; absolute in m and m/s). With the defaults the
        1 s state of Table 2's WW cases is within 1e-9 (relative) of an ``rtol = 1e-12`` run,
        and their whole run within 1e-7 of ``x``'s largest value and 3e-7 deg in pennation
        (the tests hold them within twice that; the compiled path of the one-part models,
        below, 1.2e-9 and 5e-9 deg), far inside Table 2's printed digits. Looser
        tolerances trade accuracy for evaluations (through LSODA ``rtol = 1e-5``,
        ``atol = 1e-8``: half of them in the paper's case, at 25 times the error), and the
        round trips through
        problems 1 and 2 need the defaults' accuracy of the forward run (docs/models.md,
        "Speed").
    method : None (the default): compiled Rodas4, two to three times faster than LSODA,
        for a one-part WW model (``ww-uni``, ``fusiform``, and the WW run inside
        ``hill-zajac``) under step loads when numba is installed (``pennaview[fast]``), else
        LSODA; or a ``solve_ivp`` method (``"LSODA"`` itself, through ``odeint`` where the
        model allows; ``"BDF"``, ``"Radau"``, ...).

    Returns
    -------
    SimulationResult
        ``status == "geometric_limit"`` with a ``message`` when a terminal event (pennation
        reaching 90 deg) stopped the run early; ``nfev`` the right-hand-side evaluations;
        ``warnings`` the outputs outside their physical range.

    Raises
    ------
    ModelParameterError
        Bad options or inputs (tolerances among them: ``rtol`` from 1e-13 to below 1, ``atol``
        positive and finite), or a problem the model does not have.
    IntegratorError
        The integrator failed (distinct from reaching a geometric limit, which is a result).

    Examples
    --------
    >>> from pennaview.models import UnipennateWW
    >>> fwd = simulate(UnipennateWW.table1())                        # problem 3: find x(t)
    >>> inv = simulate(UnipennateWW.table1(), problem=1, x_m=(fwd.t_s, fwd.x_m))   # find P(t)
    >>> round(float(inv.p_n[0][-1]), 1)                              # the 50 N step recovered
    50.0
    """
    try:
        problem = Problem(int(problem))
    except (ValueError, TypeError):
        raise ModelParameterError(f"`problem` must be 1, 2 or 3, got {problem!r}") from None
    if not (_real(t_end_s) and math.isfinite(t_end_s) and t_end_s > 0):
        raise ModelParameterError(f"`t_end_s` must be a positive number of seconds, got {t_end_s!r}")
    if method is not None and method not in _METHODS:
        raise ModelParameterError(f"`method` must be None (the default) or one of {', '.join(_METHODS)} "
                                  f"(scipy.integrate.solve_ivp's), got {method!r}")
    if not (_real(rtol) and 1e-13 <= rtol < 1):
        raise ModelParameterError(f"`rtol` must be a relative tolerance from 1e-13 to below 1 (below "
                                  f"1e-13 rounding decides, not the integrator), got {rtol!r}")
    if not (_real(atol) and 0 < atol < math.inf):
        raise ModelParameterError(f"`atol` must be a positive, finite absolute tolerance (the models "
                                  f"start at rest, where no relative tolerance can be met), got {atol!r}")
    if t_eval_s is None:
        if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) or n_samples < 2:
            raise ModelParameterError(f"`n_samples` must be a whole number of at least 2, got {n_samples!r}")
        t_eval = _grid(float(t_end_s), int(n_samples))
    else:
        t_eval = np.asarray(t_eval_s, dtype=float).ravel()
        if t_eval.size < 2 or np.any(np.diff(t_eval) <= 0) or not np.all(np.isfinite(t_eval)):
            raise ModelParameterError("`t_eval_s` must be at least 2 finite, increasing times")
        if t_eval[0] < 0:
            raise ModelParameterError(f"`t_eval_s` must start at 0 or later (the run starts from rest "
                                      f"at its first time, and step loads at 0), got {t_eval[0]!r}")
    # the protocol's two members, checked directly (isinstance on a Protocol costs more than
    # the 1 s run of the paper's case is allowed to)
    if not (hasattr(model, "setup") and hasattr(model, "kind")):
        raise ModelParameterError(f"`model` must be a pennaview model, got {type(model).__name__}")
    setup = model.setup(problem, Loads(p_n=p_n, f_ext_n=f_ext_n, x_m=x_m, excitation=excitation,
                                       t_eval=t_eval))
    run = integrate(setup, t_eval, rtol=rtol, atol=atol, method=method)
    kw = setup.outputs(run.t, run.y)
    for name in ("t_s", "x_m", "f_ext_n"):
        kw[name] = np.asarray(kw[name], dtype=float)
    for name in ("x0_m", "alpha_rad", "stiffness_n_per_m", "p_n"):
        kw[name] = np.atleast_2d(np.asarray(kw[name], dtype=float))
    kw["warnings"] = tuple(kw.get("warnings", ()))
    if model.kind is not ModelKind.THELEN:
        # the paper models' fragments are linear at any length; thelen's fibres carry their own
        # force-length relation, whose force falls off outside it
        kw["warnings"] += fibre_range_warnings(kw["t_s"], kw["alpha_rad"])
        # thelen's P is its fibre force (an output), and its stiffness changes sign while the
        # fibre settles against the tendon; its loads are judged by the tendon's strain
        kw["warnings"] += sign_warnings(kw["t_s"], kw["p_n"] if problem is not Problem.INTERNAL_FORCE else None,
                                        kw["x0_m"], kw["stiffness_n_per_m"])
    else:
        kw["warnings"] += tendon_strain_warnings(kw["t_s"], kw["extra"]["tendon_length_m"],
                                                 model.l_slack_m, model.FmaxTendonStrain)
    return SimulationResult(model=model.kind, problem=problem, final=final_dict(kw),
                            status=run.status, message=run.message, nfev=run.nfev, **kw)


def _grid(t_end_s: float, n: int) -> np.ndarray:
    """``np.linspace(0, t_end_s, n)`` bit for bit (numpy computes ``k * step`` and sets the last
    time to ``t_end_s``), without linspace's general argument handling: three times the cost
    of this, on a run of the paper's case that has little else to trim.

    Examples
    --------
    >>> bool(np.array_equal(_grid(1.0, 201), np.linspace(0.0, 1.0, 201)))
    True
    """
    t = np.arange(n, dtype=float) * (t_end_s / (n - 1))
    t[-1] = t_end_s
    return t


def fibre_range_warnings(t_s, alpha_rad) -> tuple[str, ...]:
    """A warning per part whose fibre length leaves :data:`FIBRE_RANGE` of its starting length.

    At fixed thickness (eq. 4A) the fibre length is ``tt / sin(alpha_p)``, so its ratio to the
    start is ``sin(alpha_p(0)) / sin(alpha_p)``; a part starting within 0.06 deg of the
    horizontal (a fusiform muscle) has no pennation to read it from and is not judged.

    Parameters
    ----------
    t_s : ndarray, shape (n_t,)
        Times, s.
    alpha_rad : ndarray, shape (n_parts, n_t)
        Pennation of each part, rad.

    Returns
    -------
    tuple of str
        One message per offending part (its ratio and time at the first sample outside the
        range); empty when every part stays inside.

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 5)
    >>> fibre_range_warnings(t, np.radians([[15.0, 18.0, 25.0, 40.0, 60.0]]))[0][:48]
    'fibre length (eq. 4A: tt / sin(alpha_p)) reaches'
    >>> fibre_range_warnings(t, np.radians([[15.0, 16.0, 17.0, 18.0, 19.0]]))
    ()
    >>> fibre_range_warnings(t, np.radians([[30.0, 25.0, 20.0, 17.0, 15.0]]))[0][40:60]
    ' reaches 1.71 times '
    """
    t = np.asarray(t_s, dtype=float)
    a = np.atleast_2d(np.asarray(alpha_rad, dtype=float))
    lo, hi = FIBRE_RANGE
    found = []
    for i, part in enumerate(a):
        if part.size == 0 or not abs(part[0]) > 1e-3:
            continue
        s0 = abs(math.sin(part[0]))
        a_min, a_max = float(part.min()), float(part.max())
        # the run's common case, cheaply: sin rises over [0, 90] deg, so there the extremes of
        # sin(alpha_p) are those of alpha_p (with a margin for the rounding of np.sin)
        if (0.0 <= a_min and a_max <= math.pi / 2 and s0 <= hi * math.sin(a_min) * (1 - 1e-12)
                and s0 >= lo * math.sin(a_max) * (1 + 1e-12)):
            continue
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = s0 / np.abs(np.sin(part))
        bad = np.flatnonzero(~np.isfinite(ratio) | (ratio < lo) | (ratio > hi))
        if bad.size == 0:
            continue
        k = int(bad[0])
        which = f" of part {i + 1}" if a.shape[0] > 1 else ""
        found.append(f"fibre length (eq. 4A: tt / sin(alpha_p)){which} reaches {ratio[k]:.3g} times its "
                     f"length at the start at t = {t[k]:.4g} s: outside the {lo}-{hi} range over which "
                     "muscle fibres develop force (the loads are likely too large for this muscle)")
    return tuple(found)


def sign_warnings(t_s, p_n, x0_m, stiffness_n_per_m) -> tuple[str, ...]:
    """A warning per part whose given internal force ``P`` or whose stiffness is negative.

    ``P`` is the contractile element's force, which only pulls. The stiffness
    ``F_ext / (x0 cos(alpha_p))`` is negative when the muscle's shortening ``x0`` and ``F_ext``
    have opposite signs: the muscle does not hold the load (an ``F_ext`` beyond what ``P``
    holds stretches it, a negative ``F_ext`` pushes it). It is judged at the end of the run
    (a step load lengthens the fibre by microns for a few ms before it shortens), and not at
    all when ``|x0| <=`` :data:`REST_X0_M` there (at rest).

    Parameters
    ----------
    t_s : ndarray, shape (n_t,)
        Times, s.
    p_n : ndarray, shape (n_parts, n_t), or None
        The internal force given to the run, N (None: found by the run, not judged).
    x0_m, stiffness_n_per_m : ndarray, shape (n_parts, n_t)
        Each part's fibre shortening (m) and stiffness (N/m).

    Returns
    -------
    tuple of str
        One message per offending part and quantity, at its first negative sample; empty
        when none is negative.

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 3)
    >>> sign_warnings(t, np.full((1, 3), 50.0), np.array([[0.0, 0.01, 0.02]]), np.array([[np.nan, 500.0, 250.0]]))
    ()
    >>> sign_warnings(t, np.full((1, 3), -50.0), np.array([[0.0, -0.01, -0.02]]), np.array([[np.nan, -500.0, -250.0]]))[1][:58]
    'stiffness F_ext / (x0 cos(alpha_p)) is negative from t = 0'
    """
    t = np.asarray(t_s, dtype=float)
    k = np.atleast_2d(np.asarray(stiffness_n_per_m, dtype=float))
    x0 = np.atleast_2d(np.asarray(x0_m, dtype=float))
    found = []
    for i in range(k.shape[0]):
        which = f" of part {i + 1}" if k.shape[0] > 1 else ""
        if p_n is not None and (p := np.atleast_2d(np.asarray(p_n, dtype=float))[i]).min() < 0:
            j = int(np.flatnonzero(p < 0)[0])
            found.append(f"internal force P{which} is negative from t = {t[j]:.4g} s ({p[j]:.4g} N): P is "
                         "the contractile element's force, which only pulls (P >= 0); give a `p_n` of 0 or more")
        # judged where the run ends: right after a step load the fibre lengthens for a few ms (x0
        # dips below zero by microns) before it shortens, a transient that any dense output grid
        # samples; a muscle that does not hold its load ends with the wrong sign
        if k[i, -1] < 0 and abs(x0[i, -1]) > REST_X0_M:
            ok = np.flatnonzero(~(k[i] < 0))
            j = int(ok[-1]) + 1 if ok.size else 0
            found.append(f"stiffness F_ext / (x0 cos(alpha_p)){which} is negative from t = {t[j]:.4g} s to the "
                         f"end ({k[i, -1]:.4g} N/m at t = {t[-1]:.4g} s): the fibre shortening x0 "
                         f"({x0[i, -1]:.3g} m) and F_ext have opposite signs, so the muscle does not hold "
                         "the load (F_ext beyond what P holds, or negative)")
    return tuple(found)


def tendon_strain_warnings(t_s, tendon_length_m, l_slack_m: float, max_strain: float) -> tuple[str, ...]:
    """A warning when the ``thelen`` tendon is stretched beyond the strain its curve is made for.

    Thelen's tendon curve (Thelen 2003 eq. 4; OpenSim's ``Thelen2003Muscle::calcfse``) is an
    exponential toe and a linear part fitted up to ``FmaxTendonStrain``, "tendon strain at
    maximum isometric muscle force" (OpenSim's property; 0.04 in OpenSim 4.6, 0.033 in
    Thelen's paper). OpenSim draws the curve (``printCurveToCSVFile``) over the strains 0 to
    ``FmaxTendonStrain`` and only extends the line beyond it: a strain above it is a tendon
    force beyond ``F_max`` that no data behind the curve describe.

    Parameters
    ----------
    t_s : ndarray, shape (n_t,)
        Times, s.
    tendon_length_m : ndarray, shape (n_t,)
        Tendon length, m.
    l_slack_m : float
        Tendon slack length, m.
    max_strain : float
        The model's ``FmaxTendonStrain``.

    Returns
    -------
    tuple of str
        One message (the largest strain, and when it first passed ``max_strain``), or empty.

    Examples
    --------
    >>> tendon_strain_warnings(np.array([0.0, 1.0]), np.array([0.2, 0.205]), 0.2, 0.04)
    ()
    >>> tendon_strain_warnings(np.array([0.0, 1.0]), np.array([0.2, 0.3]), 0.2, 0.04)[0][:31]
    'tendon strain reaches 0.5 (from'
    """
    strain = np.asarray(tendon_length_m, dtype=float) / l_slack_m - 1.0
    over = np.flatnonzero(strain > max_strain)
    if over.size == 0:
        return ()
    t = float(np.asarray(t_s, dtype=float)[over[0]])
    return ((f"tendon strain reaches {np.nanmax(strain):.3g} (from t = {t:.4g} s): beyond FmaxTendonStrain = "
             f"{max_strain:g}, the strain at the maximum isometric force, where Thelen's tendon curve "
             "ends (OpenSim only extends it as a line), so the tendon and fibre values past it are "
             "extrapolated; the loads are likely too large for this muscle"),)
