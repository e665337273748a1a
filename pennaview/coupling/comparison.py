"""Model against measurement across frames: start the model from frame K, predict the rest.

The model starts at rest at frame ``K`` (model time 0 = that frame's time) with the geometry of
:mod:`pennaview.coupling.initial`, the loads step on at that instant (the paper's case), and its
pennation, fibre length and (constant) thickness are set beside what every later frame shows.

The start frame's measured pennation is one sample with its measurement error, and a large
pennation change amplifies that error in the prediction (``sin(alpha) = tt / (l0 - x0)``). With
``initial_frames = m > 1`` the initial pennation is instead the one with which the model, under
the given loads, best follows (least squares) the first ``m`` frames from the start: a short
assimilation window, after which the rest of the loop is predicted. ``tt`` stays the start
frame's. Frames inside the window still count in the errors.

Examples
--------
>>> import numpy as np
>>> from pennaview.coupling.series import MeasuredSeries
>>> t = np.arange(6) / 50.0
>>> s = MeasuredSeries.from_arrays(time_s=t, pennation_deg=15.0 + 40 * t, thickness_mm=20.0 + 0 * t)
>>> c = compare(s, model="ww-uni", p_n=50.0, f_ext_n=10.0)
>>> round(c.initial[0].alpha_p0_deg, 2), c.parts[0].pennation_predicted_rad.shape
(15.0, (6,))
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from pennaview.coupling.engine import build_from_initial, n_parts_of, parse_kind, run_forward
from pennaview.coupling.initial import InitialConditions, initial_conditions_from_values
from pennaview.coupling.series import MeasuredSeries
from pennaview.errors import GeometricLimitError, MeasurementError, ModelParameterError
from pennaview.models import ModelKind

__all__ = ["PartComparison", "Comparison", "compare", "as_parts", "check_loads", "start_conditions",
           "settle_start", "predict", "THICKNESS_WARN_FRAC"]

#: Measured thickness further than this (fraction of ``tt``) from the model's constant
#: thickness gets a per-frame warning.
THICKNESS_WARN_FRAC = 0.05
#: Model samples drawn between the frames (figures only; the comparison uses the frame times).
DENSE_SAMPLES = 400


@dataclass(frozen=True)
class PartComparison:
    """One model part against one measured region; arrays ``(n_frames,)``, NaN where unknown.

    Attributes
    ----------
    pennation_measured_rad, pennation_predicted_rad : ndarray
        Measured and predicted pennation (predicted: NaN before the start frame and after a
        geometric-limit stop).
    fascicle_length_measured_m, fascicle_length_predicted_m : ndarray
        Measured fascicle length and the model's fibre length ``l0 - x0``.
    thickness_measured_m : ndarray
    thickness_model_m : float
        The model's constant thickness ``tt``.

    Examples
    --------
    >>> import numpy as np
    >>> pc = PartComparison(np.array([0.30]), np.array([0.31]), np.array([0.07]), np.array([0.07]),
    ...                     np.array([0.021]), 0.020)
    >>> round(float(pc.pennation_diff_rad[0]), 3), round(float(pc.thickness_deviation_frac[0]), 3)
    (0.01, 0.05)
    """

    pennation_measured_rad: np.ndarray
    pennation_predicted_rad: np.ndarray
    fascicle_length_measured_m: np.ndarray
    fascicle_length_predicted_m: np.ndarray
    thickness_measured_m: np.ndarray
    thickness_model_m: float

    @property
    def pennation_diff_rad(self) -> np.ndarray:
        """Predicted minus measured."""
        return self.pennation_predicted_rad - self.pennation_measured_rad

    @property
    def thickness_deviation_frac(self) -> np.ndarray:
        """``(measured - tt) / tt``: how far the image strays from the constant thickness."""
        return (self.thickness_measured_m - self.thickness_model_m) / self.thickness_model_m


@dataclass(frozen=True)
class Comparison:
    """A model's prediction beside a measured cine loop.

    Attributes
    ----------
    model : ModelKind
    initial : tuple of InitialConditions
        One per part (from frame ``from_frame``).
    from_frame : int
        Position (0-based, in the series) of the start frame.
    frame, time_s : ndarray, shape (n,)
        Frame numbers and times, seconds.
    model_time_s : ndarray, shape (n,)
        Time since the start frame, seconds (NaN before it).
    parts : tuple of PartComparison
        One per part (left, right for a bipennate model).
    p_n, f_ext_n : float
        The step loads used, N.
    warnings : tuple of tuple of str
        Per frame, its warnings.
    status, message : str
        The simulation's outcome (``"ok"`` or ``"geometric_limit"``) and why it stopped.
    pennation_mae_deg, pennation_max_abs_diff_deg : float
        Over every frame from the start frame on with both values (all parts together); NaN
        when there is none.
    simulation : SimulationResult
        The run behind the prediction.
    dense : tuple or None
        ``(time_s (m,), alpha_rad (n_parts, m), fibre_length_m (n_parts, m))``: the model
        sampled densely between the frames, for drawing.
    initial_frames : int
        Frames from the start whose measured pennation set ``alpha_p0`` (1: the start frame
        alone; more: :func:`settle_start`).

    Examples
    --------
    >>> t = np.arange(6) / 50.0
    >>> s = MeasuredSeries.from_arrays(time_s=t, pennation_deg=15.0 + 0 * t, thickness_mm=20.0 + 0 * t)
    >>> c = compare(s, model="ww-uni", p_n=50.0, f_ext_n=10.0)
    >>> c.model.value, c.from_frame, c.status == "ok", len(c.parts), c.frame.tolist()
    ('ww-uni', 0, True, 1, [0, 1, 2, 3, 4, 5])
    >>> round(c.initial[0].alpha_p0_deg, 2), bool(c.pennation_mae_deg > 0), c.summary()["frames"]
    (15.0, True, 6)
    """

    model: ModelKind
    initial: tuple[InitialConditions, ...]
    from_frame: int
    frame: np.ndarray
    time_s: np.ndarray
    model_time_s: np.ndarray
    parts: tuple[PartComparison, ...]
    p_n: float
    f_ext_n: float
    warnings: tuple[tuple[str, ...], ...]
    status: str
    message: str
    pennation_mae_deg: float
    pennation_max_abs_diff_deg: float
    simulation: object = field(default=None, compare=False, repr=False)
    dense: tuple | None = field(default=None, compare=False, repr=False)
    initial_frames: int = 1

    def summary(self) -> dict:
        """The ``compare --json`` summary fields (``docs/design.md``).

        Returns
        -------
        dict
            ``model``, ``initial`` (``alpha_p0_deg``, ``l0_m``, ``tt_m``; lists of two for a
            bipennate model), the pennation errors, ``from_frame`` (the source's frame
            number), ``initial_frames``, ``frames``, the loads, the measured fascicle length
            and its difference from ``l0``, ``thickness_max_abs_deviation_pct``, ``status``
            and, when the run stopped early, ``message``; ``warnings``, the model's own (outputs
            outside their physical range), when it has any. Non-finite numbers are None.
        """
        ic = self.initial
        first = ic[0].to_dict()
        initial = {k: first[k] for k in ("alpha_p0_deg", "l0_m", "tt_m")}
        if len(ic) == 2:
            initial = {k: [d[k] for d in (c.to_dict() for c in ic)] for k in initial}
        out = {
            "model": self.model.value,
            "initial": initial,
            "pennation_mae_deg": _num(self.pennation_mae_deg),
            "pennation_max_abs_diff_deg": _num(self.pennation_max_abs_diff_deg),
            "from_frame": int(self.frame[self.from_frame]),
            "initial_frames": int(self.initial_frames),
            "frames": int(self.frame.size),
            "p_n": _num(self.p_n),
            "f_ext_n": _num(self.f_ext_n),
            "fascicle_length_measured_m": _lst([c.fascicle_length_measured_m for c in ic]),
            "fascicle_length_diff_m": _lst([c.fascicle_length_diff_m for c in ic]),
            "thickness_max_abs_deviation_pct": _num(self.thickness_max_abs_deviation_pct),
            "status": getattr(self.status, "value", self.status),  # the word, also where str() shows the enum
        }
        if self.message:
            out["message"] = self.message
        if warnings := getattr(self.simulation, "warnings", ()):
            out["warnings"] = list(warnings)
        return out

    @property
    def thickness_max_abs_deviation_pct(self) -> float:
        """Largest ``|measured - tt| / tt`` over the compared frames, percent."""
        vals = np.concatenate([np.abs(p.thickness_deviation_frac[self.from_frame:]) for p in self.parts])
        vals = vals[np.isfinite(vals)]
        return float(100.0 * vals.max()) if vals.size else float("nan")


def _num(v, nd: int = 4):
    return None if v is None or not math.isfinite(v) else round(float(v), nd)


def _lst(vals):
    r = [None if v is None else round(float(v), 7) for v in vals]
    return r[0] if len(r) == 1 else r


def as_parts(series: MeasuredSeries | Sequence[MeasuredSeries], kind: ModelKind) -> tuple[MeasuredSeries, ...]:
    """The measured series as one per model part, checked to share frames and times.

    Parameters
    ----------
    series : MeasuredSeries or sequence of MeasuredSeries
        One region, or two (left, right) for a bipennate model.
    kind : ModelKind

    Returns
    -------
    tuple of MeasuredSeries

    Raises
    ------
    TypeError
        Not a MeasuredSeries or a sequence of them (an array, for example).
    ModelParameterError
        Another number of series than the model has parts.
    MeasurementError
        Fewer than 2 frames.
    ValueError
        Two series of different frames or times.
    """
    parts = (series,) if isinstance(series, MeasuredSeries) else (
        tuple(series) if isinstance(series, (list, tuple)) else ())
    if not parts or not all(isinstance(p, MeasuredSeries) for p in parts):
        got = type(series).__name__ if not isinstance(series, (list, tuple)) else (
            f"a {type(series).__name__} of {', '.join(sorted({type(p).__name__ for p in series})) or 'nothing'}")
        raise TypeError(f"`series` must be a MeasuredSeries (one per region: two for a bipennate model), "
                        f"got {got}; measure the loop first with pennaview.measure_series(source, "
                        "fps_hz=..., mm_per_px=...)")
    n = n_parts_of(kind)
    if len(parts) != n:
        what = "two measured regions (one per part: left, right)" if n == 2 else "one measured region"
        raise ModelParameterError(f"the {kind.value} model needs {what}; got {len(parts)}")
    ref = parts[0]
    if ref.n_frames < 2:
        raise MeasurementError(f"a comparison needs at least 2 frames; the input has {ref.n_frames}")
    for p in parts[1:]:
        if p.n_frames != ref.n_frames or not np.allclose(p.time_s, ref.time_s):
            raise ValueError("the two regions' series must come from the same frames")
    return parts


def check_loads(**loads_n) -> None:
    """Refuse a load (keyword = its name) that is not a finite force in N.

    Parameters
    ----------
    **loads_n : float
        Each load by its name.

    Raises
    ------
    ModelParameterError
        Naming the load, e.g. "`p_n` must be a finite force in N, got nan".

    Examples
    --------
    >>> check_loads(p_n=50.0, f_ext_n=10.0)
    >>> check_loads(p_n=50.0, f_ext_n=float("inf"))
    Traceback (most recent call last):
    ...
    pennaview.errors.ModelParameterError: `f_ext_n` must be a finite force in N, got inf
    """
    for name, v in loads_n.items():
        if not math.isfinite(float(v)):
            raise ModelParameterError(f"`{name}` must be a finite force in N, got {v!r}")


def start_conditions(parts: Sequence[MeasuredSeries], from_frame: int) -> tuple[InitialConditions, ...]:
    """Initial conditions of each part from position ``from_frame`` of its series.

    Parameters
    ----------
    parts : sequence of MeasuredSeries
        From :func:`as_parts`.
    from_frame : int
        Position in the series, ``0 .. n - 2`` (a later frame must follow).

    Returns
    -------
    tuple of InitialConditions
        One per part.

    Raises
    ------
    ValueError
        ``from_frame`` not an integer in range.
    MeasurementError
        The start frame has no pennation or thickness in some part, or one outside the
        model's range.
    """
    n = parts[0].n_frames
    if isinstance(from_frame, bool) or not isinstance(from_frame, (int, np.integer)) or not 0 <= from_frame < n - 1:
        raise ValueError(f"`from_frame` must be an integer in [0, {n - 2}] (a later frame must "
                         f"follow it), got {from_frame!r}")
    out = []
    for i, s in enumerate(parts):
        k = int(from_frame)
        pen, th = s.pennation_rad[k], s.thickness_m[k]
        if not (math.isfinite(pen) and math.isfinite(th)):
            where = "" if len(parts) == 1 else f" in region {i + 1}"
            why = "; ".join(s.warnings[k]) or "no value"
            raise MeasurementError(
                f"frame {int(s.frame[k])}{where} has no pennation or thickness to start the model "
                f"from ({why}); choose another start with `from_frame`")
        fl = s.fascicle_length_m[k]
        out.append(initial_conditions_from_values(
            pennation_rad=float(pen), thickness_m=float(th),
            fascicle_length_m=float(fl) if math.isfinite(fl) else None, mm_per_px=s.mm_per_px))
    return tuple(out)


def settle_start(kind: ModelKind, parts: Sequence[MeasuredSeries], initial: Sequence[InitialConditions],
                 from_frame: int, initial_frames: int, *, p_n, f_ext_n,
                 model_params: dict | None = None) -> tuple[InitialConditions, ...]:
    """Initial pennation(s) fitted to the first ``initial_frames`` frames under the given loads.

    Least squares (:func:`scipy.optimize.least_squares`) of predicted minus measured pennation,
    in degrees, over frames ``from_frame .. from_frame + initial_frames - 1`` of every part; the
    unknowns are each part's ``alpha_p0`` (started at the start frame's value), ``tt`` stays
    the start frame's and ``l0 = tt / sin(alpha_p0)`` follows. With ``initial_frames == 1`` the
    start frame's conditions are returned unchanged.

    Parameters
    ----------
    kind : ModelKind
    parts : sequence of MeasuredSeries
        From :func:`as_parts`.
    initial : sequence of InitialConditions
        The start frame's (:func:`start_conditions`).
    from_frame : int
        Position of the start frame in the series.
    initial_frames : int
        Length of the window fitted.
    p_n, f_ext_n
        The loads, N (any form :func:`~pennaview.coupling.engine.run_forward` takes).
    model_params : dict, optional
        Overrides of Table 1's mechanical parameters.

    Returns
    -------
    tuple of InitialConditions
        One per part, ``alpha_p0`` fitted.

    Raises
    ------
    ValueError
        ``initial_frames`` is not an integer from 1 on, or leaves no frame to predict.

    Examples
    --------
    >>> import math, numpy as np
    >>> t = np.arange(11) / 50.0
    >>> truth = compare(MeasuredSeries.from_arrays(time_s=t, pennation_deg=15 + 0 * t,
    ...                 thickness_mm=20 + 0 * t))
    >>> seen = np.degrees(truth.parts[0].pennation_predicted_rad)
    >>> seen[0] += 0.3  # an error at the start frame only
    >>> s = MeasuredSeries.from_arrays(time_s=t, pennation_deg=seen, thickness_mm=20 + 0 * t)
    >>> ics = settle_start(ModelKind.WW_UNI, (s,), start_conditions((s,), 0), 0, 6,
    ...                    p_n=50.0, f_ext_n=10.0)
    >>> bool(abs(ics[0].alpha_p0_deg - 15.0) < 0.1)
    True
    """
    m, k = initial_frames, int(from_frame)
    n = parts[0].n_frames
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1 or k + m > n - 1:
        raise ValueError(f"`initial_frames` must be an integer in [1, {n - 1 - k}] (at least one "
                         f"frame after the window is predicted), got {m!r}")
    if m == 1:
        return tuple(initial)
    time_s = parts[0].time_s[k:k + m] - parts[0].time_s[k]
    meas = np.array([s.pennation_rad[k:k + m] for s in parts])
    use = np.isfinite(meas)
    lo, hi = 1e-3, math.pi / 2 - 1e-3

    def starts(theta):
        # The bounds keep every alpha inside (0, 90) deg, so the mapping never refuses one.
        return tuple(initial_conditions_from_values(
            pennation_rad=float(a), thickness_m=ic.tt_m,
            fascicle_length_m=ic.fascicle_length_measured_m, mm_per_px=ic.mm_per_px)
            for ic, a in zip(initial, theta))

    def residual(theta):
        ics = starts(theta)
        mdl = build_from_initial(kind, ics, **(model_params or {}))
        try:
            alpha = predict(mdl, ics, time_s, 0, p_n=p_n, f_ext_n=f_ext_n)[0]
        except GeometricLimitError:
            alpha = np.full(meas.shape, math.pi / 2)
        alpha = np.where(np.isfinite(alpha), alpha, math.pi / 2)
        return np.degrees(alpha - meas)[use]

    theta0 = np.clip([ic.alpha_p0_rad for ic in initial], lo, hi)
    sol = least_squares(residual, theta0, bounds=(lo, hi), diff_step=1e-6, xtol=1e-12, ftol=1e-12)
    return starts(sol.x)


def predict(model, initial: Sequence[InitialConditions], time_s: np.ndarray, from_frame: int, *,
            p_n, f_ext_n, dense_samples: int = 0):
    """Run problem 3 over the frames from ``from_frame``; per-part predicted series (NaN-padded).

    Parameters
    ----------
    model
        Built from ``initial`` (:func:`~pennaview.coupling.engine.build_from_initial`).
    initial : sequence of InitialConditions
        One per part.
    time_s : ndarray, shape (n,)
        The series' frame times, seconds.
    from_frame : int
        Position of the start frame (model time 0).
    p_n, f_ext_n
        The loads, N (any form :func:`~pennaview.coupling.engine.run_forward` takes).
    dense_samples : int
        Also sample the model that many times evenly between the frames (for drawing: a step
        response can be faster than the frame interval); 0: not.

    Returns
    -------
    alpha : ndarray, shape (n_parts, n)
        Predicted pennation, rad; NaN before the start and after a geometric-limit stop.
    length : ndarray, shape (n_parts, n)
        Predicted fibre length ``l0 - x0``, m; NaN likewise.
    simulation : SimulationResult
    dense : tuple or None
        ``(time_s (m,), alpha (n_parts, m), length (n_parts, m))`` in the series' time, or
        None without ``dense_samples``.

    Raises
    ------
    ModelParameterError, GeometricLimitError, IntegratorError
        From the simulation.
    """
    n = time_s.size
    t_model = time_s[from_frame:] - time_s[from_frame]
    grid = t_model
    if dense_samples:
        grid = np.unique(np.concatenate([t_model, np.linspace(0.0, t_model[-1], int(dense_samples))]))
    sim = run_forward(model, t_s=grid, p_n=p_n, f_ext_n=f_ext_n)
    reached = np.isin(grid, t_model) & (np.arange(grid.size) < sim.t_s.size)
    at_frames = np.flatnonzero(reached)  # positions in the simulation of the frames it reached
    m = at_frames.size
    alpha = np.full((len(initial), n), np.nan)
    length = np.full((len(initial), n), np.nan)
    for i, ic in enumerate(initial):
        alpha[i, from_frame:from_frame + m] = sim.alpha_rad[i][at_frames]
        length[i, from_frame:from_frame + m] = ic.l0_m - sim.x0_m[i][at_frames]
    dense = None
    if dense_samples:
        dense = (sim.t_s + time_s[from_frame], sim.alpha_rad.copy(),
                 np.array([ic.l0_m - sim.x0_m[i] for i, ic in enumerate(initial)]))
    return alpha, length, sim, dense


def compare(
    series: MeasuredSeries | Sequence[MeasuredSeries],
    *,
    model: ModelKind | str = ModelKind.WW_UNI,
    p_n: float = 50.0,
    f_ext_n: float = 10.0,
    from_frame: int = 0,
    initial_frames: int = 1,
    model_params: dict | None = None,
) -> Comparison:
    """Start ``model`` from frame ``from_frame`` of the measured series and predict the rest.

    Parameters
    ----------
    series : MeasuredSeries or sequence of MeasuredSeries
        One region, or two (left, right part) for a bipennate model.
    model : ModelKind or str
        Model kind (``ww-uni``, ``ww-bi``, ...).
    p_n, f_ext_n : float
        Step loads switched on at the start frame, N (the paper's 50 and 10).
    from_frame : int
        Position of the start frame in the series (0-based).
    initial_frames : int
        Frames from the start frame whose measured pennation sets ``alpha_p0``: 1 (default)
        takes the start frame's; more fits it to those frames under the given loads
        (:func:`settle_start`), which tempers the start frame's measurement error.
    model_params : dict, optional
        Overrides of Table 1's mechanical parameters.

    Returns
    -------
    Comparison

    Raises
    ------
    MeasurementError
        The start frame has no pennation or thickness.
    ModelParameterError
        Unknown model, wrong number of regions, bad loads.
    ValueError
        ``from_frame`` or ``initial_frames`` out of range.

    Examples
    --------
    >>> import numpy as np
    >>> from pennaview.coupling import measure_series
    >>> from pennaview.phantom import phantom_frames
    >>> stack = np.stack([p.pixels for p in phantom_frames(np.linspace(16, 20, 6), thickness_px=200.0, seed=2)])
    >>> series = measure_series(stack, fps_hz=10.0, mm_per_px=0.1)
    >>> c = compare(series, model="ww-uni")
    >>> s = c.summary()
    >>> s["frames"], s["model"], round(s["initial"]["tt_m"], 3)
    (6, 'ww-uni', 0.02)
    """
    kind = parse_kind(model)
    parts = as_parts(series, kind)
    check_loads(p_n=p_n, f_ext_n=f_ext_n)
    initial = start_conditions(parts, from_frame)
    initial = settle_start(kind, parts, initial, from_frame, initial_frames, p_n=float(p_n),
                           f_ext_n=float(f_ext_n), model_params=model_params)
    mdl = build_from_initial(kind, initial, **(model_params or {}))
    ref = parts[0]
    alpha, length, sim, dense = predict(mdl, initial, ref.time_s, from_frame, p_n=p_n,
                                        f_ext_n=f_ext_n, dense_samples=DENSE_SAMPLES)
    return _assemble(kind, parts, initial, from_frame, alpha, length, sim, dense, p_n=float(p_n),
                     f_ext_n=float(f_ext_n), initial_frames=int(initial_frames))


def _assemble(kind, parts, initial, from_frame, alpha, length, sim, dense, *, p_n, f_ext_n,
              initial_frames: int = 1) -> Comparison:
    ref = parts[0]
    n = ref.n_frames
    pcs = tuple(
        PartComparison(s.pennation_rad, alpha[i], s.fascicle_length_m, length[i], s.thickness_m,
                       initial[i].tt_m)
        for i, s in enumerate(parts)
    )
    model_t = np.full(n, np.nan)
    model_t[from_frame:] = ref.time_s[from_frame:] - ref.time_s[from_frame]
    diffs = np.concatenate([np.degrees(p.pennation_diff_rad[from_frame:]) for p in pcs])
    diffs = np.abs(diffs[np.isfinite(diffs)])
    mae = float(diffs.mean()) if diffs.size else float("nan")
    mx = float(diffs.max()) if diffs.size else float("nan")
    warns = []
    stop_at = from_frame + int(np.sum(np.isfinite(alpha[0, from_frame:])))
    names = [""] if len(parts) == 1 else ["left part: ", "right part: "]
    for k in range(n):
        w = list(dict.fromkeys(x for s in parts for x in s.warnings[k]))
        if k < from_frame:
            w.append(f"before the model's start frame {int(ref.frame[from_frame])}")
        elif k >= stop_at:
            w.append("no prediction: " + (sim.message or "the simulation stopped early"))
        for i, p in enumerate(pcs):
            if not math.isfinite(p.pennation_measured_rad[k]):
                w.append(f"{names[i]}pennation not measured")
            dev = p.thickness_deviation_frac[k]
            if k >= from_frame and math.isfinite(dev) and abs(dev) > THICKNESS_WARN_FRAC:
                w.append(f"{names[i]}measured thickness {100 * dev:+.1f}% off the model's constant "
                         f"thickness")
        warns.append(tuple(w))
    return Comparison(kind, tuple(initial), int(from_frame), ref.frame, ref.time_s, model_t, pcs,
                      p_n, f_ext_n, tuple(warns), sim.status, sim.message, mae, mx, sim, dense,
                      int(initial_frames))
