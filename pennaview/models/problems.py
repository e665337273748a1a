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

import numpy as np

from pennaview.errors import ModelParameterError
from pennaview.models.base import Problem, SimulationResult, final_dict
from pennaview.models.driver import Loads, integrate

__all__ = ["simulate"]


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
    method: str = "LSODA",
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
    t_eval_s : explicit output times, increasing, starting at 0.
    rtol, atol : integrator tolerances (relative; absolute in m and m/s). With the defaults the
        1 s state of the WW models is within 3e-10 (relative) of an ``rtol = 1e-11`` run,
        far inside Table 2's printed digits.
    method : ``solve_ivp`` method; LSODA suits these stiff systems.

    Returns
    -------
    SimulationResult
        ``status == "geometric_limit"`` with a ``message`` when a terminal event (pennation
        reaching 90 deg) stopped the run early; ``nfev`` the right-hand-side evaluations;
        ``warnings`` the outputs outside their physical range.

    Raises
    ------
    ModelParameterError
        Bad options or inputs, or a problem the model does not have.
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
    if not (isinstance(t_end_s, (int, float)) and math.isfinite(t_end_s) and t_end_s > 0):
        raise ModelParameterError(f"`t_end_s` must be a positive number of seconds, got {t_end_s!r}")
    if t_eval_s is None:
        if int(n_samples) < 2:
            raise ModelParameterError(f"`n_samples` must be at least 2, got {n_samples!r}")
        t_eval = np.linspace(0.0, float(t_end_s), int(n_samples))
    else:
        t_eval = np.asarray(t_eval_s, dtype=float).ravel()
        if t_eval.size < 2 or np.any(np.diff(t_eval) <= 0) or not np.all(np.isfinite(t_eval)):
            raise ModelParameterError("`t_eval_s` must be at least 2 finite, increasing times")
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
    return SimulationResult(model=model.kind, problem=problem, final=final_dict(kw),
                            status=run.status, message=run.message, nfev=run.nfev, **kw)
