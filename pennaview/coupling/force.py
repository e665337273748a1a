"""From kinematics to force: the internal force the model needs to produce the observed motion.

The paper's problem 1 (given ``x(t)`` and ``F_ext(t)``, find ``P(t)``), fed with what the images
show. The fixed-thickness geometry turns each frame's measured pennation ``alpha`` into

    l = tt / sin(alpha),    x0 = l0 - l,    x = l0 cos(alpha_p0) - tt / tan(alpha),

(the insertion displacement ``x`` and fibre shortening ``x0``; ``x = 0`` at the start frame by
construction). Problem 1 needs ``x``'s first three derivatives, which a frame-by-frame series
cannot give directly: ``x`` is replaced by a cubic smoothing spline whose smoothness is chosen
by generalised cross-validation (:func:`scipy.interpolate.make_smoothing_spline`). The step
force is the median of ``P`` over the frames after the start (robust to the transient at the
step, which a spline through frame-rate samples cannot follow).

The model's thickness is constant; the measured one is not, and
:attr:`ForceEstimate.thickness_deviation_frac` says by how much, frame by frame.

Examples
--------
>>> import numpy as np
>>> from pennaview.coupling import MeasuredSeries, compare
>>> t = np.arange(51) / 50.0
>>> truth = compare(MeasuredSeries.from_arrays(time_s=t, pennation_deg=15 + 0 * t,
...                 thickness_mm=20 + 0 * t), p_n=50.0, f_ext_n=10.0)
>>> seen = MeasuredSeries.from_arrays(time_s=t,
...     pennation_deg=np.degrees(truth.parts[0].pennation_predicted_rad), thickness_mm=20 + 0 * t)
>>> est = estimate_force(seen, f_ext_n=10.0)
>>> bool(abs(est.step_force_n - 50.0) < 2.5)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import make_smoothing_spline

from pennaview.coupling.comparison import as_parts, start_conditions
from pennaview.coupling.engine import build_from_initial, parse_kind, run_inverse
from pennaview.coupling.initial import InitialConditions
from pennaview.coupling.series import MeasuredSeries
from pennaview.errors import MeasurementError, ModelParameterError
from pennaview.models import Function, ModelKind

__all__ = ["ForceEstimate", "estimate_force", "kinematics_from_pennation"]


@dataclass(frozen=True)
class ForceEstimate:
    """Problem 1 on the measured motion. Arrays ``(n_frames,)``, NaN where unknown.

    Attributes
    ----------
    initial : InitialConditions
        The start frame's initial conditions.
    from_frame : int
        Start position in the series.
    time_s : ndarray
        Frame times, seconds.
    x_m, x0_m : ndarray
        Insertion displacement and fibre shortening derived from the measured pennation, m
        (NaN before the start frame).
    x_smoothed_m : ndarray
        The smoothing spline of ``x`` fed to problem 1, m.
    p_n : ndarray
        The internal force ``P(t)``, N.
    step_force_n : float
        Median of ``P`` over the frames after the start, N.
    f_ext_n : float
        External force assumed (a step at the start frame), N.
    thickness_deviation_frac : ndarray
        ``(measured thickness - tt) / tt``.
    status, message : str
        Outcome of problem 1 (``status`` ``"ok"`` or why the run stopped early).

    Examples
    --------
    >>> t = np.arange(6) / 50.0
    >>> s = MeasuredSeries.from_arrays(time_s=t, pennation_deg=15.0 + 0 * t, thickness_mm=20.0 + 0 * t)
    >>> est = estimate_force(s, f_ext_n=10.0)
    >>> est.status == "ok", est.p_n.shape, est.from_frame, est.f_ext_n, est.thickness_max_abs_deviation_pct
    (True, (6,), 0, 10.0, 0.0)
    """

    initial: InitialConditions
    from_frame: int
    time_s: np.ndarray
    x_m: np.ndarray
    x0_m: np.ndarray
    x_smoothed_m: np.ndarray
    p_n: np.ndarray
    step_force_n: float
    f_ext_n: float
    thickness_deviation_frac: np.ndarray
    status: str
    message: str

    @property
    def thickness_max_abs_deviation_pct(self) -> float:
        """Largest ``|thickness_deviation_frac|`` from the start frame on, percent (NaN: none)."""
        v = np.abs(self.thickness_deviation_frac[self.from_frame:])
        v = v[np.isfinite(v)]
        return float(100 * v.max()) if v.size else float("nan")


def kinematics_from_pennation(alpha_rad, ic: InitialConditions) -> tuple[np.ndarray, np.ndarray]:
    """``(x, x0)`` from pennation by the fixed-thickness geometry (module docstring).

    Parameters
    ----------
    alpha_rad : array_like, shape (n,)
        Pennation angle of each frame.
    ic : InitialConditions
        The start: ``alpha_p0``, ``tt`` and ``l0``.

    Returns
    -------
    x_m, x0_m : ndarray, shape (n,)
        Insertion displacement and fibre shortening, m (positive = shortening); NaN where the
        angle lies outside (0, pi/2).

    Examples
    --------
    >>> from pennaview.coupling.initial import initial_conditions_from_values
    >>> ic = initial_conditions_from_values(pennation_rad=math.radians(20.0), thickness_m=0.02)
    >>> x, x0 = kinematics_from_pennation(np.radians([20.0, 25.0, 95.0]), ic)
    >>> [round(float(v), 5) for v in x[:2]], [round(float(v), 5) for v in x0[:2]], bool(np.isnan(x[2]))
    ([0.0, 0.01206], [0.0, 0.01115], True)
    """
    a = np.asarray(alpha_rad, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        x = ic.l0_m * math.cos(ic.alpha_p0_rad) - ic.tt_m / np.tan(a)
        x0 = ic.l0_m - ic.tt_m / np.sin(a)
    bad = ~((a > 0) & (a < math.pi / 2))
    x[bad] = np.nan
    x0[bad] = np.nan
    return x, x0


def estimate_force(
    series: MeasuredSeries,
    *,
    model: ModelKind | str = ModelKind.WW_UNI,
    f_ext_n: float = 10.0,
    from_frame: int = 0,
    model_params: dict | None = None,
    smoothing: float | None = None,
) -> ForceEstimate:
    """Estimate the internal force ``P(t)`` behind the measured pennation (problem 1).

    Parameters
    ----------
    series : MeasuredSeries
        One measured region (problem 1 is defined for the unipennate WW model: a bipennate
        insertion cannot split one motion into two forces).
    model : {'ww-uni'}
    f_ext_n : float
        The external force, a step at the start frame, N.
    from_frame : int
        Start frame position; its measurement gives ``alpha_p0``, ``tt`` and ``l0``.
    model_params : dict, optional
        Overrides of Table 1's mechanical parameters.
    smoothing : float, optional
        The smoothing spline's ``lam`` (seconds**3 units of
        :func:`~scipy.interpolate.make_smoothing_spline`); default chosen by cross-validation.

    Returns
    -------
    ForceEstimate

    Raises
    ------
    ModelParameterError
        For a model other than ``ww-uni``.
    MeasurementError
        Fewer than 5 measured frames from the start frame on.

    Examples
    --------
    >>> import numpy as np
    >>> from pennaview.coupling import measure_series
    >>> from pennaview.phantom import phantom_frames
    >>> stack = np.stack([p.pixels for p in phantom_frames(np.linspace(16, 20, 6), thickness_px=200.0, seed=2)])
    >>> series = measure_series(stack, fps_hz=10.0, mm_per_px=0.1)
    >>> est = estimate_force(series)
    >>> est.p_n.shape, est.status in ("ok", "poor")
    ((6,), True)
    """
    kind = parse_kind(model)
    if kind is not ModelKind.WW_UNI:
        raise ModelParameterError(
            f"force estimation (problem 1) is available for ww-uni only, not {kind.value}: "
            "a bipennate insertion cannot split one measured motion into two internal forces")
    (s,) = as_parts(series, kind)
    (ic,) = start_conditions((s,), from_frame)
    mdl = build_from_initial(kind, (ic,), **(model_params or {}))
    n = s.n_frames
    k = int(from_frame)
    t_all = s.time_s - s.time_s[k]
    x_all, x0_all = kinematics_from_pennation(s.pennation_rad, ic)
    x_all[:k] = np.nan
    x0_all[:k] = np.nan
    have = np.isfinite(x_all)  # false before the start frame too (NaN there)
    if have.sum() < 5:
        raise MeasurementError(
            f"force estimation needs at least 5 measured frames from the start frame on; got {int(have.sum())}")
    tk, xk = t_all[have], x_all[have]
    spline = make_smoothing_spline(tk, xk, lam=smoothing)
    # The start frame defines x = 0 (alpha = alpha_p0): pin it so the spline cannot shift it.
    offset = float(spline(0.0))
    sig = Function(lambda t: float(spline(min(max(t, 0.0), tk[-1]))) - offset,
                   derivatives=tuple(_deriv(spline, nu, tk[-1]) for nu in (1, 2, 3)))
    t_model = t_all[k:]
    last = int(np.flatnonzero(have)[-1])
    t_run = t_model[: last - k + 1]
    res = run_inverse(mdl, t_s=t_run, x_m=sig, f_ext_n=f_ext_n)
    p = np.full(n, np.nan)
    p[k:k + res.t_s.size] = res.p_n[0]
    p[~have] = np.nan
    xs = np.full(n, np.nan)
    xs[k:k + t_run.size] = spline(np.clip(t_run, 0.0, tk[-1])) - offset  # = sig.value at each t
    after = p[k + 1:]
    after = after[np.isfinite(after)]
    step = float(np.median(after)) if after.size else float("nan")
    dev = (s.thickness_m - ic.tt_m) / ic.tt_m
    return ForceEstimate(ic, k, s.time_s, x_all, x0_all, xs, p, step, float(f_ext_n), dev,
                         res.status, res.message)


def _deriv(spline, nu: int, t_end: float):
    d = spline.derivative(nu)
    return lambda t: float(d(t)) if 0.0 <= t <= t_end else 0.0
