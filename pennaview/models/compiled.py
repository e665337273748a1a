"""Problem 3 of the unipennate WW model, compiled: Rodas4 in numba, when numba is installed.

The driver's fastest path for the paper's own case (one part, step loads): the right-hand side,
its Jacobian and the integrator all run as machine code, so a 1 s run takes a few hundred
microseconds where LSODA through ``odeint`` spends about a millisecond calling back into Python
(docs/models.md, "Speed"). numba is an optional dependency (``pip install "pennaview[fast]"``);
without it :data:`AVAILABLE` is False and the models use ``odeint`` as before.

The integrator is Rodas4 (Hairer & Wanner 1996, *Solving Ordinary Differential Equations II*,
sec. IV.7): six stages, order 4 with an embedded order-3 estimate, L-stable and stiffly accurate,
so the 42 us insertion mode of Table 1's muscle is damped at any step size and the steps follow
the accuracy asked for, not the stiffness. The coefficients are RODAS's, in the form of Sandu et
al. (1997, *Atmos. Environ.* 31, 3459-3472): with ``G = I / (h gamma) - J``, stage ``i`` solves
``G k_i = f(y + sum_j a_ij k_j) + sum_j c_ij k_j / h``, and the step is ``y + sum_j m_j k_j``,
whose last stage ``k_6`` is the error estimate, measured as ``solve_ivp`` measures it: the root
mean square of ``k_6 / (atol + rtol max(|y_n|, |y_n+1|))``. The output times between steps
are filled by RODAS's continuous extension (order 3), so the cost does not grow with the
number of output times.

Examples
--------
>>> import numpy as np
>>> from pennaview.models import UnipennateWW
>>> from pennaview.models import compiled
>>> m = UnipennateWW.table1()
>>> y, nfev = compiled.rodas4_unipennate(compiled.unipennate_params(m, 50.0, 10.0), np.zeros(6),
...                                      np.linspace(0.0, 1.0, 201), 1e-7, 1e-10)
>>> round(float(y[0, -1]) * 1000, 3), y.shape  # x at 1 s (mm), and the states on the grid
(39.52, (6, 201))
"""

from __future__ import annotations

import math

import numpy as np

from pennaview.errors import IntegratorError, ModelParameterError

try:  # optional: the models fall back to odeint without it
    from numba import njit
except ImportError:  # pragma: no cover - exercised where numba is not installed
    njit = None

#: Whether numba is installed, and so the compiled path in use.
AVAILABLE = njit is not None

__all__ = ["AVAILABLE", "unipennate_params", "rodas4_unipennate"]


def _jit(**options):
    # compiled once per machine and cached beside the module (or in the user's cache); where
    # neither can be written numba refuses to cache, and each process compiles again (seconds).
    # numpy's error model: a division by zero is inf or nan (a rejected step), not an exception.
    def wrap(f):
        if njit is None:
            return f  # plain Python: importable and correct, never used for speed
        try:
            return njit(cache=True, error_model="numpy", **options)(f)
        except RuntimeError:  # "no locator available": nowhere to write the cache
            return njit(error_model="numpy", **options)(f)

    return wrap


# The helpers are inlined into the integrator: a call passing arrays costs more than a stage's
# arithmetic (a quarter of the run's time), and one cached function loads faster than eight.
_compiled = _jit()
_inlined = _jit(inline="always")

#: Rodas4's ``gamma`` (every stage's diagonal) and the strictly lower triangles of ``a`` and
#: ``c``, row by row: ``a[i, j]`` is ``_A[i (i - 1) / 2 + j]`` for stages ``i = 1..5``.
_GAMMA = 0.25
_A = np.array([
    1.544,
    0.9466785280815826, 0.2557011698983284,
    3.314825187068521, 2.896124015972201, 0.9986419139977817,
    1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950,
    1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 1.0])
_C = np.array([
    -5.6688,
    -2.430093356833875, -0.2063599157091915,
    -0.1073529058151375, -9.594562251023355, -20.47028614809616,
    7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160,
    8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136,
    -6.058818238834054])
#: Rodas4's continuous extension (RODAS's ``D2j``, ``D3j``): between ``y_n`` and ``y_n+1`` at
#: ``s = (t - t_n) / h``, ``y = (1 - s) y_n + s (y_n+1 + (1 - s) (d2 + s d3))`` with
#: ``d2 = sum_j D[0, j] k_j`` and ``d3 = sum_j D[1, j] k_j`` over the first five stages.
_D = np.array([
    [10.12623508344586, -7.487995877610167, -34.80091861555747, -7.992771707568823, 1.025137723295662],
    [-0.6762803392801253, 6.087714651680015, 16.43084320892478, 24.76722511418386, -6.594389125716872]])
_STAGES = 6
# step-size control as in Hairer & Wanner's codes: a safety factor on the optimal step, within
# a fifth to six times the last one (none larger right after a rejection); the error estimate
# is of order 3, so the optimal step goes as err ** (-1/4)
_SAFETY, _FAC_MIN, _FAC_MAX, _ORDER_EST = 0.9, 0.2, 6.0, 3
_MAX_STEPS = 500_000

_FAILURES = {
    1: f"more than {_MAX_STEPS:,} step attempts",
    2: "the step size fell below the time's resolution, or stopped being finite",
}


def unipennate_params(model, p_n: float, f_ext_n: float) -> np.ndarray:
    """The compiled right-hand side's constants for a one-part WW model under step loads.

    Parameters
    ----------
    model : UnipennateWW or FusiformWW
        A one-part WW model.
    p_n, f_ext_n : float
        The internal and external forces, N (steps at ``t = 0``).

    Returns
    -------
    ndarray, shape (14,)
        ``l0, l0 cos(alpha_p0), tt^2`` (m, m, m^2), the inverse masses ``1/m0, 1/m1, 1/m2``
        (1/kg), the stiffnesses ``K0, K1, K2`` (N/m), the dampings ``L0, L1, L2`` (N s/m),
        ``P`` and ``F_ext`` (N).
    """
    (part,) = model.parts
    ((l0, l0c, tt),) = model._geo
    return np.array([l0, l0c, tt * tt, 1.0 / model.m_ins_kg, 1.0 / part.m1_kg, 1.0 / part.m2_kg,
                     part.K0_n_per_m, part.K1_n_per_m, part.K2_n_per_m,
                     part.L0_ns_per_m, part.L1_ns_per_m, part.L2_ns_per_m, p_n, f_ext_n])


@_inlined
def _rhs(y, p, out):
    # eq. 3 with the closed-form geometry, as WW._fast_uni_steps writes it
    d = p[1] - y[0]
    ll = math.sqrt(d * d + p[2])
    c = d / ll
    s0 = p[9] * (y[3] * c - y[4]) + p[6] * (p[0] - ll - y[1])
    s1 = p[10] * (y[4] - y[5]) + p[7] * (y[1] - y[2])
    out[0] = y[3]
    out[1] = y[4]
    out[2] = y[5]
    out[3] = (-p[13] - s0 * c) * p[3]
    out[4] = (p[12] + s0 - s1) * p[4]
    out[5] = (s1 - p[12] - p[11] * y[5] - p[8] * y[2]) * p[5]


@_inlined
def _accel_jac(y, p, Ja):
    # the accelerations' rows of the Jacobian, d(xddot, x1ddot, x2ddot) / d(x, x1, x2, v, v1, v2):
    # the positions' rows are [0 | I], which _factor and _stage_solve use without storing them
    im0, im1, im2, k0, k1, k2, c0, c1, c2 = p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11]
    d = p[1] - y[0]
    ll = math.sqrt(d * d + p[2])
    c = d / ll
    dc = -p[2] / (ll * ll * ll)  # d cos(alpha) / dx
    s0 = c0 * (y[3] * c - y[4]) + k0 * (p[0] - ll - y[1])
    ds0_dx = c0 * y[3] * dc + k0 * c
    Ja[:, :] = 0.0
    Ja[0, 0] = -(dc * s0 + c * ds0_dx) * im0
    Ja[0, 1] = c * k0 * im0
    Ja[0, 3] = -c * c0 * c * im0
    Ja[0, 4] = c * c0 * im0
    Ja[1, 0] = ds0_dx * im1
    Ja[1, 1] = -(k0 + k1) * im1
    Ja[1, 2] = k1 * im1
    Ja[1, 3] = c0 * c * im1
    Ja[1, 4] = -(c0 + c1) * im1
    Ja[1, 5] = c1 * im1
    Ja[2, 1] = k1 * im2
    Ja[2, 2] = -(k1 + k2) * im2
    Ja[2, 4] = c1 * im2
    Ja[2, 5] = -(c1 + c2) * im2


@_inlined
def _factor(Ja, g, S, piv):
    """LU of the iteration matrix's Schur complement ``g I - Jv - Jq / g``, in place.

    With positions ``q`` and velocities ``v`` (``q' = v``), ``G = I g - J`` is
    ``[[g I, -I], [-Jq, g I - Jv]]``: eliminating ``k_q = (b_q + k_v) / g`` leaves a system of
    half the size in ``k_v`` (:func:`_stage_solve`). False where it is singular.
    """
    nq = S.shape[0]
    for i in range(nq):
        for j in range(nq):
            S[i, j] = -Ja[i, nq + j] - Ja[i, j] / g
        S[i, i] += g
    return _lu(S, piv)


@_inlined
def _stage_solve(Ja, g, S, piv, b, w):
    # G k = b in place, through the Schur complement factored by _factor
    nq = S.shape[0]
    for i in range(nq):
        acc = b[nq + i]
        for j in range(nq):
            acc += Ja[i, j] * b[j] / g
        w[i] = acc
    _lu_solve(S, piv, w)
    for i in range(nq):
        b[i] = (b[i] + w[i]) / g
        b[nq + i] = w[i]


@_inlined
def _lu(M, piv):
    """LU with partial pivoting in place; False when a pivot is zero."""
    n = M.shape[0]
    for k in range(n):
        r = k
        for i in range(k + 1, n):
            if abs(M[i, k]) > abs(M[r, k]):
                r = i
        piv[k] = r
        if M[r, k] == 0.0:
            return False
        if r != k:
            for j in range(n):
                M[k, j], M[r, j] = M[r, j], M[k, j]
        for i in range(k + 1, n):
            M[i, k] /= M[k, k]
            for j in range(k + 1, n):
                M[i, j] -= M[i, k] * M[k, j]
    return True


@_inlined
def _lu_solve(M, piv, b):
    n = M.shape[0]
    for k in range(n):
        r = piv[k]
        if r != k:
            b[k], b[r] = b[r], b[k]
    for i in range(n):
        for j in range(i):
            b[i] -= M[i, j] * b[j]
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, n):
            b[i] -= M[i, j] * b[j]
        b[i] /= M[i, i]


@_inlined
def _rms_scaled(v, y, y1, rtol, atol):
    s = 0.0
    for i in range(v.size):
        e = v[i] / (atol + rtol * max(abs(y[i]), abs(y1[i])))
        s += e * e
    return math.sqrt(s / v.size)


@_inlined
def _first_step(y, f, p, rtol, atol, span):
    # Hairer, Norsett & Wanner (1993), sec. II.4, as solve_ivp chooses it
    n = y.size
    y1, f1 = np.empty(n), np.empty(n)
    d0 = _rms_scaled(y, y, y, rtol, atol)
    d1 = _rms_scaled(f, y, y, rtol, atol)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, span)
    for i in range(n):
        y1[i] = y[i] + h0 * f[i]
    _rhs(y1, p, f1)
    d2 = _rms_scaled(f1 - f, y, y, rtol, atol) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / (_ORDER_EST + 1))
    return min(100.0 * h0, h1, span)


@_inlined
def _attempt(y, f0, p, Ja, hs, rtol, atol, A, C, K, ys, f, y1, S, piv, w):
    """One Rodas4 step of ``hs`` from ``y`` (``f0 = f(y)``): the stages into ``K``, the step's
    end into ``y1``; returns the error norm (inf where the iteration matrix is singular)."""
    n = y.size
    g = 1.0 / (hs * _GAMMA)
    if not _factor(Ja, g, S, piv):
        return np.inf
    row = 0
    for s in range(_STAGES):
        for i in range(n):
            acc = y[i]
            for j in range(s):
                acc += A[row + j] * K[j, i]
            ys[i] = acc
        if s == 0:
            f[:] = f0
        else:
            _rhs(ys, p, f)
        for i in range(n):
            acc = f[i]
            for j in range(s):
                acc += C[row + j] / hs * K[j, i]
            K[s, i] = acc
        _stage_solve(Ja, g, S, piv, K[s], w)
        row += s
    for i in range(n):  # stiffly accurate: the step is the last stage's point plus k_6
        y1[i] = ys[i] + K[_STAGES - 1, i]
    return _rms_scaled(K[_STAGES - 1], y, y1, rtol, atol)


@_inlined
def _dense(y, y1, K, D, s, out, k):
    # the continuous extension at s in [0, 1] into column k of out
    for i in range(y.size):
        d2 = d3 = 0.0
        for j in range(_STAGES - 1):
            d2 += D[0, j] * K[j, i]
            d3 += D[1, j] * K[j, i]
        out[i, k] = (1.0 - s) * y[i] + s * (y1[i] + (1.0 - s) * (d2 + s * d3))


@_compiled
def _rodas4(y0, t_eval, p, rtol, atol, A, C, D):
    n, m = y0.size, t_eval.size
    out = np.empty((n, m))
    out[:, 0] = y0
    y = y0.copy()
    K = np.empty((_STAGES, n))
    f0, ys, f, y1 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    nq = n // 2
    Ja, S = np.empty((nq, n)), np.empty((nq, nq))
    piv, w = np.empty(nq, np.int64), np.empty(nq)
    t, t_end = t_eval[0], t_eval[-1]
    _rhs(y, p, f0)
    h = _first_step(y, f0, p, rtol, atol, t_end - t)
    nfev, attempts, k = 2, 0, 1
    while k < m:
        last = t + 1.0001 * h >= t_end  # the last step ends on the last output time
        hs = t_end - t if last else h
        _accel_jac(y, p, Ja)
        rejected = False
        while True:
            attempts += 1
            if attempts > _MAX_STEPS:
                return out, nfev, 1
            if not hs > 1e-15 * max(abs(t), abs(t_end)):  # a nan step fails here too
                return out, nfev, 2
            err = _attempt(y, f0, p, Ja, hs, rtol, atol, A, C, K, ys, f, y1, S, piv, w)
            nfev += _STAGES - 1
            if err <= 1.0:
                break
            rejected, last = True, False
            # a non-finite error (a trial state past the equations' range) shrinks the most
            hs *= max(_FAC_MIN, _SAFETY * err ** (-1.0 / (_ORDER_EST + 1))) if err < np.inf else _FAC_MIN
        t1 = t_end if last else t + hs
        while k < m and t_eval[k] <= t1:  # the output times this step passed
            _dense(y, y1, K, D, (t_eval[k] - t) / hs, out, k)
            k += 1
        t = t1
        y[:] = y1
        _rhs(y, p, f0)
        nfev += 1
        fac = _FAC_MAX if err == 0.0 else max(_FAC_MIN, _SAFETY * err ** (-1.0 / (_ORDER_EST + 1)))
        h = hs * min(fac, 1.0 if rejected else _FAC_MAX)
    return out, nfev, 0


def rodas4_unipennate(params: np.ndarray, y0: np.ndarray, t_eval: np.ndarray, rtol: float,
                      atol: float) -> tuple[np.ndarray, int]:
    """Integrate problem 3 of a one-part WW model under step loads with compiled Rodas4.

    Parameters
    ----------
    params : ndarray, shape (14,)
        The model's constants, from :func:`unipennate_params`.
    y0 : ndarray, shape (6,)
        Initial state, ordered as ``UnipennateWW.state_names`` (m, m/s).
    t_eval : ndarray, shape (n,)
        Output times, s, increasing; the run starts at ``t_eval[0]``.
    rtol, atol : float
        Relative and absolute tolerances (``solve_ivp``'s meaning).

    Returns
    -------
    y : ndarray, shape (6, n)
        The states at ``t_eval``.
    nfev : int
        Right-hand-side evaluations.

    Raises
    ------
    ModelParameterError
        ``params``, ``y0`` or ``t_eval`` of the wrong shape, not finite, or ``t_eval`` not
        increasing (the compiled code checks no bounds).
    IntegratorError
        Too many step attempts, or a step size that underflows or stops being finite.
    """
    params, y0, t_eval = (np.ascontiguousarray(a, dtype=float) for a in (params, y0, t_eval))
    if params.shape != (14,) or y0.shape != (6,) or t_eval.ndim != 1 or t_eval.size < 2:
        raise ModelParameterError("rodas4_unipennate needs params of shape (14,), y0 of shape (6,) "
                                  f"and at least 2 output times, got {params.shape}, {y0.shape}, "
                                  f"{t_eval.shape}")
    if not (np.isfinite(params).all() and np.isfinite(y0).all() and np.isfinite(t_eval).all()
            and (np.diff(t_eval) > 0).all()):
        raise ModelParameterError("rodas4_unipennate needs finite params and y0 and finite, "
                                  "increasing output times")
    y, nfev, code = _rodas4(y0, t_eval, params, float(rtol), float(atol), _A, _C, _D)
    if code:
        raise IntegratorError(f"Rodas4 stopped: {_FAILURES[code]}; loosen the tolerances, "
                              "shorten the run or lower the loads")
    return y, int(nfev)
