"""Fit the load so the model's pennation follows the measured one (least squares).

The unknowns are the step internal force ``P`` and, optionally, the step external force
``F_ext``; the residual of each frame after the start is ``predicted - measured`` pennation in
degrees, over every part. Near static equilibrium the pennation fixes only one combination of
``P`` and ``F_ext`` (about ``P - F_ext / cos(alpha)``), so fitting both leans on the transient
and is poorly determined; :attr:`FitResult.p_sd_n` / ``f_ext_sd_n`` (from the Jacobian) say how
well. A frame the model cannot reach (it stopped at the geometric limit) counts as predicted
90 degrees, which steers the search back.

Examples
--------
>>> import numpy as np
>>> from pennaview.coupling import MeasuredSeries, compare
>>> t = np.arange(26) / 25.0
>>> c = compare(MeasuredSeries.from_arrays(time_s=t, pennation_deg=15 + 0 * t,
...             thickness_mm=20 + 0 * t), p_n=40.0, f_ext_n=10.0)
>>> seen = MeasuredSeries.from_arrays(time_s=t,
...     pennation_deg=np.degrees(c.parts[0].pennation_predicted_rad), thickness_mm=20 + 0 * t)
>>> round(fit(seen, p_n=60.0, f_ext_n=10.0).p_n, 2)
40.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from pennaview.coupling.comparison import (DENSE_SAMPLES, Comparison, _assemble, as_parts, check_loads,
                                           predict, start_conditions)
from pennaview.coupling.engine import build_from_initial, parse_kind
from pennaview.coupling.series import MeasuredSeries
from pennaview.errors import GeometricLimitError, MeasurementError
from pennaview.models import ModelKind

__all__ = ["FitResult", "fit"]


@dataclass(frozen=True)
class FitResult:
    """Fitted step loads and how well the model then follows the measured pennation.

    Attributes
    ----------
    p_n, f_ext_n : float
        Fitted loads, N (``f_ext_n`` as given unless ``fitted_f_ext``).
    fitted_f_ext : bool
        Whether ``F_ext`` was fitted too.
    p_sd_n, f_ext_sd_n : float
        Standard errors from the Jacobian, N (NaN when not available).
    residual_rms_deg, residual_max_abs_deg : float
        Predicted minus measured pennation over the frames used, degrees.
    initial_residual_rms_deg : float
        The same with the starting loads.
    n_frames : int
        Residuals used.
    success : bool
    message : str
    nfev : int
        From :func:`scipy.optimize.least_squares`.
    comparison : Comparison
        The comparison with the fitted loads.

    Examples
    --------
    >>> from pennaview.coupling.series import MeasuredSeries
    >>> t = np.arange(6) / 50.0
    >>> s = MeasuredSeries.from_arrays(time_s=t, pennation_deg=15.0 + 0 * t, thickness_mm=20.0 + 0 * t)
    >>> f = fit(s, p_n=50.0, f_ext_n=10.0)
    >>> f.success, f.fitted_f_ext, f.n_frames, f.f_ext_n, bool(f.residual_rms_deg < f.initial_residual_rms_deg)
    (True, False, 5, 10.0, True)
    >>> sorted(f.to_dict())[:3], f.comparison.frame.size
    (['f_ext_n', 'f_ext_sd_n', 'fitted_f_ext'], 6)
    """

    p_n: float
    f_ext_n: float
    fitted_f_ext: bool
    p_sd_n: float
    f_ext_sd_n: float
    residual_rms_deg: float
    residual_max_abs_deg: float
    initial_residual_rms_deg: float
    n_frames: int
    success: bool
    message: str
    nfev: int
    comparison: Comparison

    def to_dict(self) -> dict:
        """The ``fitted`` object of ``compare --json``.

        Returns
        -------
        dict
            The attributes but ``message`` and ``comparison``; numbers to 4 decimals,
            non-finite ones None.
        """
        r = lambda v, nd=4: None if not math.isfinite(v) else round(float(v), nd)  # noqa: E731
        return {
            "p_n": r(self.p_n), "f_ext_n": r(self.f_ext_n), "fitted_f_ext": self.fitted_f_ext,
            "p_sd_n": r(self.p_sd_n), "f_ext_sd_n": r(self.f_ext_sd_n),
            "residual_rms_deg": r(self.residual_rms_deg),
            "residual_max_abs_deg": r(self.residual_max_abs_deg),
            "initial_residual_rms_deg": r(self.initial_residual_rms_deg),
            "n_frames": self.n_frames, "success": self.success, "nfev": self.nfev,
        }


def fit(
    series: MeasuredSeries | tuple[MeasuredSeries, MeasuredSeries],
    *,
    model: ModelKind | str = ModelKind.WW_UNI,
    p_n: float = 50.0,
    f_ext_n: float = 10.0,
    fit_f_ext: bool = False,
    from_frame: int = 0,
    model_params: dict | None = None,
) -> FitResult:
    """Least-squares step load(s) so that predicted pennation follows the measured one.

    Parameters
    ----------
    series : MeasuredSeries or pair of MeasuredSeries
        One measured region, or two (left, right) for a bipennate model (one ``P`` drives
        both parts, as in the paper's simulations).
    model : ModelKind or str
    p_n, f_ext_n : float
        Starting values (``f_ext_n`` stays fixed unless ``fit_f_ext``), N.
    fit_f_ext : bool
        Fit ``F_ext`` too.
    from_frame : int
        Start frame position.
    model_params : dict, optional
        Overrides of Table 1's mechanical parameters.

    Returns
    -------
    FitResult

    Raises
    ------
    MeasurementError
        Fewer measured frames after the start than unknowns.

    Examples
    --------
    >>> import numpy as np
    >>> from pennaview.coupling import measure_series
    >>> from pennaview.phantom import phantom_frames
    >>> stack = np.stack([p.pixels for p in phantom_frames(np.linspace(16, 20, 6), thickness_px=200.0, seed=2)])
    >>> series = measure_series(stack, fps_hz=10.0, mm_per_px=0.1)
    >>> f = fit(series)
    >>> f.p_n > 0, f.comparison.frame.size
    (True, 6)
    """
    kind = parse_kind(model)
    parts = as_parts(series, kind)
    initial = start_conditions(parts, from_frame)
    mdl = build_from_initial(kind, initial, **(model_params or {}))
    k = int(from_frame)
    time_s = parts[0].time_s
    meas = np.array([s.pennation_rad for s in parts])[:, k + 1:]
    use = np.isfinite(meas)
    n_unknown = 2 if fit_f_ext else 1
    if int(use.sum()) < n_unknown + 1:
        raise MeasurementError(
            f"fitting {n_unknown} load(s) needs at least {n_unknown + 1} measured frames after "
            f"the start frame; got {int(use.sum())}")
    check_loads(p_n=p_n, f_ext_n=f_ext_n)

    def loads(theta):
        return float(theta[0]), float(theta[1]) if fit_f_ext else float(f_ext_n)

    def residual(theta):
        p, f = loads(theta)
        try:
            alpha = predict(mdl, initial, time_s, k, p_n=p, f_ext_n=f)[0]
        except GeometricLimitError:
            alpha = np.full((len(parts), time_s.size), math.pi / 2)
        pred = alpha[:, k + 1:]
        pred = np.where(np.isfinite(pred), pred, math.pi / 2)
        return np.degrees(pred - meas)[use]

    theta0 = np.array([p_n, f_ext_n] if fit_f_ext else [p_n], dtype=float)
    r0 = residual(theta0)
    scale = np.maximum(np.abs(theta0), 1.0)
    sol = least_squares(residual, theta0, x_scale=scale, diff_step=1e-4, xtol=1e-10, ftol=1e-10)
    p_fit, f_fit = loads(sol.x)
    sd = _standard_errors(sol, n_unknown)
    alpha, length, sim, dense = predict(mdl, initial, time_s, k, p_n=p_fit, f_ext_n=f_fit,
                                        dense_samples=DENSE_SAMPLES)
    comp = _assemble(kind, parts, initial, k, alpha, length, sim, dense, p_n=p_fit, f_ext_n=f_fit)
    res = sol.fun
    return FitResult(
        p_fit, f_fit, bool(fit_f_ext), sd[0], sd[1] if fit_f_ext else float("nan"),
        float(np.sqrt(np.mean(res**2))), float(np.max(np.abs(res))),
        float(np.sqrt(np.mean(r0**2))), int(res.size), bool(sol.success), str(sol.message),
        int(sol.nfev), comp)


def _standard_errors(sol, n_unknown: int) -> list[float]:
    m = sol.fun.size
    if m <= n_unknown:
        return [float("nan")] * n_unknown
    s2 = float(np.sum(sol.fun**2)) / (m - n_unknown)
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
    except np.linalg.LinAlgError:
        return [float("nan")] * n_unknown
    return [float(math.sqrt(max(v, 0.0))) for v in np.diag(cov)]
