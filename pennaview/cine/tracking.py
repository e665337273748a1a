"""Temporal smoothing of per-frame estimates: a robust constant-velocity Kalman/RTS smoother.

Each frame's Hough estimate is an independent, noisy, sometimes wild measurement of a quantity
that moves smoothly in time. The smoother models the quantity as a constant-velocity state with
white-noise acceleration, runs a Kalman filter forward and a Rauch-Tung-Striebel pass backward,
and returns the posterior mean at every frame.

Why this cannot drift: every frame's own measurement enters the estimate; nothing is carried
from frame to frame except the state's uncertainty, so an error at one frame decays away
instead of accumulating (unlike frame-to-frame tracking of image features).

Three things make it usable without tuning:

- **Weights.** A frame's measurement variance is ``r / (quality * w)``: low-``quality`` frames
  count less, and ``w`` (robust weight, 0..1) downweights outliers.
- **Robustness.** Iteratively reweighted: residuals (first against a running median, then
  against each smoothing pass) are scaled by a robust (MAD) noise estimate and given Huber
  weights; a frame far off the track barely pulls it.
- **Smoothness chosen by the data.** The ratio ``lambda = q * dt**3 / r`` (process against
  measurement noise, at the median frame spacing ``dt``) is chosen by maximising the filter's
  marginal likelihood of the measurements (the noise scale ``r`` concentrated out), unless
  given. A loop that barely moves gets a stiff track, a fast contraction a loose one.

Examples
--------
>>> import numpy as np
>>> t = np.arange(200) / 50.0
>>> truth = 20 + 3 * np.sin(t)
>>> z = truth + np.random.default_rng(0).normal(0, 1.0, t.size)
>>> tr = smooth_series(t, z)
>>> bool(np.mean(np.abs(tr.value - truth)) < np.mean(np.abs(z - truth)))
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["TrackParams", "Track", "smooth_series"]

# Normal-consistency factor of the median absolute deviation.
_MAD_TO_SD = 1.4826
# A frame's quality (the probability that it is not grossly wrong) weighs it at least this much:
# a "likely wrong" frame still counts a twentieth of a sure one, so the track cannot be carried
# by a few confident frames past long stretches of doubtful ones.
_MIN_QUALITY = 0.05


@dataclass(frozen=True)
class TrackParams:
    """Options of :func:`smooth_series`.

    Attributes
    ----------
    smoothness : float or None
        ``lambda = q * dt**3 / r``, dimensionless; small = stiffer track. ``None`` chooses it by
        maximum likelihood in ``[smoothness_min, smoothness_max]``.
    huber_k : float
        Residuals beyond ``huber_k`` robust standard deviations are downweighted (Huber);
        ``math.inf`` turns outlier handling off.
    iterations : int
        Reweighting passes (1 = plain weighted smoother, no outlier handling).
    smoothness_min, smoothness_max : float
        Search bounds of the maximum-likelihood ``lambda``.
    flow_relative_error, flow_window_s, flow_agreement : float
        How the image motion is trusted and checked (``increments`` of :func:`smooth_series`;
        reasons beside their definitions).
    refuse_k : float
        A frame is *refused* (weight 0, its value kept as the raw one only) when it lies more
        than ``refuse_k`` robust standard deviations from the track **and** further than the
        quantity can move in one frame interval (``max_rate`` of :func:`smooth_series`). Four
        standard deviations: a Gaussian measurement error reaches it once in 16,000 frames.

    Examples
    --------
    >>> TrackParams().huber_k, TrackParams().smoothness is None
    (2.0, True)
    >>> TrackParams(iterations=0)
    Traceback (most recent call last):
    ...
    ValueError: `iterations` must be at least 1, got 0
    """

    smoothness: float | None = None
    huber_k: float = 2.0
    iterations: int = 4
    smoothness_min: float = 1e-9
    smoothness_max: float = 1e3
    refuse_k: float = 4.0
    # Image motion (``increments`` of smooth_series). A flow step is trusted to its own
    # standard error plus a tenth of its size: the flow fitted strains up to 4 % low on the
    # steepened real loops (pennaview.cine.flow), and a muscle band deforms not quite affinely
    # from aponeurosis to aponeurosis.
    flow_relative_error: float = 0.1
    # The flow and the track without it are compared over windows this long: several frames
    # at any rate a loop is tracked at (10 Hz and up), so the per-frame noise averages out,
    # yet shorter than a contraction's fastest phase (20 deg in 0.3 s).
    flow_window_s: float = 0.1
    # ... and the flow is used when it misses at most half of the change the track sees
    # (median over the windows): a flow that sees the tissue move sees most of it; where the
    # windows cannot tell, when its track's residuals are at most 1 / flow_agreement of those
    # without it.
    flow_agreement: float = 0.5

    def __post_init__(self) -> None:
        if self.smoothness is not None and not (self.smoothness > 0 and math.isfinite(self.smoothness)):
            raise ValueError(f"`smoothness` must be a positive number, got {self.smoothness!r}")
        if not self.huber_k > 0:
            raise ValueError(f"`huber_k` must be positive, got {self.huber_k!r}")
        if self.iterations < 1:
            raise ValueError(f"`iterations` must be at least 1, got {self.iterations!r}")
        if not self.refuse_k > 0:
            raise ValueError(f"`refuse_k` must be positive, got {self.refuse_k!r}")
        for name in ("flow_relative_error", "flow_window_s", "flow_agreement"):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ValueError(f"`{name}` must be a non-negative number, got {v!r}")


@dataclass(frozen=True)
class Track:
    """A smoothed series.

    Attributes
    ----------
    value : ndarray, shape (n,)
        Posterior mean at each frame; NaN where the input was NaN (no value is invented).
    sd : ndarray, shape (n,)
        Posterior standard deviation, same units; NaN where the input was NaN.
    weight : ndarray, shape (n,)
        Final robust weight of each measurement, 0..1 (NaN where missing).
    smoothness : float
        The ``lambda`` used (see :class:`TrackParams`).
    noise_sd : float
        Estimated measurement noise (standard deviation) of a quality-1 frame, same units.
    refused : ndarray of bool, shape (n,)
        Frames whose value was refused as a jump no muscle makes (see ``TrackParams.refuse_k``);
        they do not pull the track (weight 0).
    flow_steps : int
        Steps between measured frames taken from the image motion (``increments`` of
        :func:`smooth_series`); 0 when none were given or the track without them explained the
        measurements better.

    Examples
    --------
    >>> tr = smooth_series(np.arange(10) / 30.0, np.full(10, 5.0), params=TrackParams(smoothness=0.01))
    >>> tr.value.shape, float(tr.value[3]), tr.smoothness, bool(tr.refused.any())
    ((10,), 5.0, 0.01, False)
    """

    value: np.ndarray
    sd: np.ndarray
    weight: np.ndarray
    smoothness: float
    noise_sd: float
    refused: np.ndarray | None = None
    flow_steps: int = 0

    def __post_init__(self) -> None:
        if self.refused is None:
            object.__setattr__(self, "refused", np.zeros(self.value.shape, dtype=bool))


def smooth_series(
    times_s: np.ndarray,
    values: np.ndarray,
    *,
    quality: np.ndarray | None = None,
    max_rate: float | None = None,
    params: TrackParams = TrackParams(),
    increments=None,
) -> Track:
    """Robustly smooth one per-frame series forward and backward (Kalman + RTS).

    Parameters
    ----------
    times_s : array_like, shape (n,)
        Frame times, seconds, non-decreasing (uneven spacing is fine).
    values : array_like, shape (n,)
        Per-frame estimates in any unit; NaN for frames without one.
    quality : array_like, shape (n,), optional
        Per-frame trust 0..1 (``Measurement.quality``); default all 1.
    max_rate : float, optional
        The fastest the quantity can change, units per second: a frame further from the
        track than that rate allows in one frame interval (and than ``refuse_k`` standard
        deviations) is refused. ``None``: nothing is refused.
    params : TrackParams
    increments : array_like, shape (n,), or callable, optional
        The image motion's prediction of each frame's change from the frame before,
        ``values[k] - values[k-1]`` (NaN: none, e.g. decorrelated speckle), or a function that
        returns them from the track's values (shape (n,), NaN at missing frames), for a change
        that depends on the value (an angle's turn under a deformation). See "Image motion"
        below.

    Returns
    -------
    Track

    Notes
    -----
    Image motion. The measurements are explained as ``path + offset + noise``: ``path`` the sum of
    the flow's increments (a step the flow does not know, or one faster than ``max_rate``, is
    the track's own step without flow), ``offset`` the flow's accumulated error, a random walk
    whose steps are as large as the flow's errors (``TrackParams.flow_relative_error`` and the
    increments' own standard errors), smoothed robustly. Where the flow is right the track has
    the flow's shape, anchored by every measurement, and a run of frames that locked onto another
    structure is outvoted instead of followed; the offset cannot drift further than the flow's
    errors allow. The flow is used only when its path changes as the track without it does
    (``flow_agreement`` over windows of ``flow_window_s``); otherwise the track without it is
    returned, so a flow that misses the motion costs nothing.

    Examples
    --------
    >>> t = np.arange(30) / 30.0
    >>> z = 10.0 + 3.0 * t + 0.1 * np.cos(7.0 * np.arange(30))  # a rise with some jitter
    >>> z[12] = 25.0  # one wild frame
    >>> tr = smooth_series(t, z)
    >>> bool(abs(tr.value[12] - (10.0 + 3.0 * t[12])) < 0.3), bool(tr.weight[12] < 0.1)
    (True, True)
    """
    t = np.asarray(times_s, dtype=float).ravel()
    z = np.asarray(values, dtype=float).ravel()
    if t.shape != z.shape:
        raise ValueError(f"`times_s` and `values` differ in length ({t.size} and {z.size})")
    if not np.all(np.isfinite(t)):
        raise ValueError("`times_s` must be finite")
    if t.size > 1 and np.any(np.diff(t) < 0):
        raise ValueError("`times_s` must be non-decreasing")
    if quality is None:
        qual = np.ones_like(z)
    else:
        qual = np.asarray(quality, dtype=float).ravel()
        if qual.shape != z.shape:
            raise ValueError(f"`quality` has {qual.size} values for {z.size} frames")
        qual = np.where(np.isfinite(qual), np.clip(qual, 0.0, 1.0), 0.0)

    n = z.size
    have = np.isfinite(z)
    nan = np.full(n, np.nan)
    m = int(have.sum())
    if m == 0:
        return Track(nan, nan.copy(), nan.copy(), float("nan"), float("nan"))
    if m < 3:
        # Too few points to learn noise or motion from: return them as they are.
        return Track(np.where(have, z, np.nan), nan.copy(), np.where(have, 1.0, np.nan),
                     float("nan"), float("nan"))

    # Work on the measured frames only (missing frames carry no information and get NaN).
    tt, zz, qq = t[have], z[have], np.maximum(qual[have], _MIN_QUALITY)
    dts = np.diff(tt)
    dt = float(np.median(dts[dts > 0])) if np.any(dts > 0) else 1.0
    floor = 1e-12 * max(1.0, float(np.var(zz)))

    # Start from weights against a running median, so that wild frames do not steer the
    # choice of smoothness (a Gaussian likelihood would follow them).
    k = min(7, m if m % 2 else m - 1)
    w0 = _huber(zz - _running_median(zz, k), qq, params.huber_k)

    fit = _fit(tt, zz, qq, w0, dt, floor, max_rate, params)
    used = 0
    if increments is not None:
        inc = increments(_at_all(have, fit.mean, n)) if callable(increments) else increments
        inc = np.asarray(inc, dtype=float)
        if inc.shape not in (z.shape, (2,) + z.shape):
            raise ValueError(f"`increments` must have shape ({z.size},) or (2, {z.size}), got {inc.shape}")
        inc_sd = inc[1] if inc.ndim == 2 else np.zeros(inc.shape)
        inc = inc[0] if inc.ndim == 2 else inc
        moved = _flow_fit(have, inc, inc_sd, tt, zz, qq, fit, floor, max_rate, params)
        if moved is not None:
            fit, used = moved

    value, post_sd, weight, out_refused = nan.copy(), nan.copy(), nan.copy(), np.zeros(n, dtype=bool)
    value[have] = fit.mean
    post_sd[have] = np.sqrt(np.maximum(fit.post_var, 0.0))
    weight[have] = fit.w
    out_refused[have] = fit.refused
    return Track(value, post_sd, weight, float(fit.lam), float(math.sqrt(fit.sigma2)), out_refused,
                 flow_steps=int(used))


@dataclass(frozen=True)
class _Fit:
    mean: np.ndarray
    post_var: np.ndarray
    w: np.ndarray
    lam: float
    sigma2: float
    refused: np.ndarray


def _fit(tt, zz, qq, w0, dt, floor, max_rate, params: TrackParams) -> _Fit:
    """The robust smoother on the measured frames: reweighting, smoothness, refusal."""
    m = zz.size
    w = w0
    lam = params.smoothness
    sigma2 = None
    for it in range(params.iterations):
        unit_var = 1.0 / (qq * np.maximum(w, 1e-6))
        if params.smoothness is None and it < 2:
            lam, sigma2 = _max_likelihood(tt, zz, unit_var, dt, params)
        elif sigma2 is None:
            sigma2 = _scale_at(tt, zz, unit_var, lam / dt**3)
        sigma2 = max(sigma2, floor)
        mean, post_var = _rts(tt, zz, sigma2 * unit_var, lam * sigma2 / dt**3)
        if it == params.iterations - 1:
            break
        w = _huber(zz - mean, qq, params.huber_k)

    refused = np.zeros(m, dtype=bool)
    if max_rate is not None:
        refused = _jumps(tt, zz - mean, math.sqrt(sigma2), max_rate, params.refuse_k)
        if refused.any():
            # the track again without them (a refused frame is a missing one)
            w = np.where(refused, 1e-9, w)
            mean, post_var = _rts(tt, zz, sigma2 / (qq * w), lam * sigma2 / dt**3)
            w = np.where(refused, 0.0, w)
    return _Fit(mean, post_var, w, float(lam), float(sigma2), refused)


def _at_all(have: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    out = np.full(n, np.nan)
    out[have] = values
    return out


def _flow_fit(have, inc, inc_sd, tt, zz, qq, plain: _Fit, floor, max_rate, params: TrackParams):
    """The track that follows the flow's path, anchored by the measurements; ``None`` when the
    flow does not see the motion the measurements see (then the track without it stands).

    Model: ``z = path + offset + noise``. ``path`` sums the flow's steps between consecutive
    measured frames (a step with an increment missing, or faster than ``max_rate`` allows, is
    the plain track's step instead); ``offset`` is the flow's accumulated error, a random walk
    whose step has the flow step's own standard error plus ``flow_relative_error`` of its
    size (and the plain track's step uncertainty where the path took the plain step). The offset is
    smoothed by a robust local-level Kalman/RTS smoother (Huber weights, refusal as in the track
    without flow).
    """
    m = zz.size
    if m < 3:
        return None
    idx = np.flatnonzero(have)
    csum = np.concatenate([[0.0], np.cumsum(np.where(np.isfinite(inc), inc, 0.0))])
    vsum = np.concatenate([[0.0], np.cumsum(np.where(np.isfinite(inc_sd), inc_sd, 0.0) ** 2)])
    bad = np.concatenate([[0], np.cumsum(~np.isfinite(inc))])
    a, b = idx[:-1] + 1, idx[1:] + 1  # the increments of frames idx[j-1]+1 .. idx[j]
    flow_step = csum[b] - csum[a]
    flow_var = vsum[b] - vsum[a]
    ok = (bad[b] - bad[a]) == 0
    gaps = np.diff(tt)
    if max_rate is not None:
        ok &= np.abs(flow_step) <= max_rate * gaps
    track_step = np.diff(plain.mean)
    seen = _flow_sees_motion(flow_step, ok, plain, gaps, params)
    if seen is None:
        return None
    step = np.where(ok, flow_step, track_step)
    path = np.concatenate([[0.0], np.cumsum(step)])
    y = zz - path

    # how far the offset may move at each step: the flow's error; where the path took the track's
    # own step, that step's uncertainty (so there the track without flow stands, with its own
    # robustness: a frame isolated between two steps without flow is not followed freely)
    err = params.flow_relative_error * np.abs(flow_step) + np.sqrt(np.maximum(flow_var, 0.0))
    track_var = np.maximum(plain.post_var[:-1], 0.0) + np.maximum(plain.post_var[1:], 0.0)
    q = np.maximum(np.where(ok, err * err, track_var), floor)

    sigma2 = max(plain.sigma2, floor)
    w = _huber(y - _level_median(y, q, sigma2), qq, params.huber_k)
    for it in range(params.iterations):
        mean, post_var = _level_rts(y, sigma2 / (qq * np.maximum(w, 1e-6)), q)
        resid = y - mean
        if it == params.iterations - 1:
            break
        w = _huber(resid, qq, params.huber_k)
        sd = _MAD_TO_SD * float(np.median(np.abs(resid * np.sqrt(qq))))
        sigma2 = max(sd * sd, floor)
    refused = np.zeros(m, dtype=bool)
    if max_rate is not None:
        refused = _jumps(tt, resid, math.sqrt(sigma2), max_rate, params.refuse_k)
        if refused.any():
            w = np.where(refused, 1e-9, w)
            mean, post_var = _level_rts(y, sigma2 / (qq * w), q)
            w = np.where(refused, 0.0, w)
    fit = _Fit(mean + path, post_var, w, plain.lam, sigma2, refused)
    if seen == "unresolved" and not (params.flow_agreement * _robust_scale(zz - fit.mean, refused)
                                     <= _robust_scale(zz - plain.mean, plain.refused)):
        # the windows could not tell; the frames can: with the flow, most of them must lie about
        # as close to the track as without it (a flow blind to a slow change leaves them a trend)
        return None
    return fit, int(ok.sum())


def _flow_sees_motion(flow_step, ok, plain: _Fit, gaps, params: TrackParams) -> str | None:
    """Whether the flow's path changes as the track without it does, over windows of
    ``flow_window_s``: ``"seen"`` when the median disagreement is at most ``flow_agreement`` of
    the track's median change, ``"unresolved"`` when it is not but lies within the track's own
    uncertainty (twice its standard deviation: a loop that moves little between windows, or a
    track made uncertain by frames that locked onto another structure), else ``None``.

    A flow that follows a texture that does not move with the fascicles (or nothing at all)
    fails it; a flow that is right most of the time passes it even where the per-frame
    measurements lock onto another structure for a few frames (what it is there to correct).
    The flow's path is not rescaled to the track's: where the two differ steadily, the
    per-frame estimate's own bias (which changes with the angle) is as likely the cause as the
    flow's, and the flow's is bounded (``flow_relative_error``).
    """
    dt = float(np.median(gaps[gaps > 0])) if np.any(gaps > 0) else 1.0
    width = max(2, int(round(params.flow_window_s / dt)))
    n_steps = flow_step.size
    if n_steps < width:
        return None
    c_flow = np.concatenate([[0.0], np.cumsum(np.where(ok, flow_step, 0.0))])
    c_bad = np.concatenate([[0], np.cumsum(~ok)])
    start = np.arange(n_steps - width + 1)
    end = start + width
    whole = (c_bad[end] - c_bad[start]) == 0
    if whole.sum() < 3:
        return None
    d_flow = (c_flow[end] - c_flow[start])[whole]
    d_track = (plain.mean[end] - plain.mean[start])[whole]
    sd = np.sqrt(np.maximum(plain.post_var, 0.0))
    unsure = float(np.median(np.hypot(sd[end], sd[start])[whole]))
    disagree = float(np.median(np.abs(d_flow - d_track)))
    if disagree <= params.flow_agreement * float(np.median(np.abs(d_track))):
        return "seen"
    if disagree <= 2.0 * unsure:
        return "unresolved"
    return None


def _robust_scale(resid: np.ndarray, refused: np.ndarray) -> float:
    """Robust (MAD) standard deviation of the residuals of the frames not refused."""
    keep = ~refused
    return _MAD_TO_SD * float(np.median(np.abs(resid[keep]))) if keep.any() else math.inf


# The offset's robust start looks at most this many frames each side: its median is robust
# long before, and an unbounded window (a still loop, whose flow steps are exactly zero) made
# the start quadratic in the loop's length.
_LEVEL_MEDIAN_HALF = 50


def _level_median(y, q, sigma2) -> np.ndarray:
    """A robust start for the offset: the median of ``y`` over the frames around each one
    within which the offset's random walk moves less than the measurement noise (at most
    ``_LEVEL_MEDIAN_HALF`` frames each side)."""
    n, h = y.size, _LEVEL_MEDIAN_HALF
    cq = np.concatenate([[0.0], np.cumsum(q)])
    at = np.arange(n)
    lo = np.maximum(np.searchsorted(cq, cq - sigma2, side="left"), at - h)
    hi = np.minimum(np.maximum(np.searchsorted(cq, cq + sigma2, side="right"), lo + 1), at + h + 1)
    # every frame's window of 2h+1, the frames outside its own span blanked (NaN), in blocks
    padded = np.concatenate([np.full(h, np.nan), np.asarray(y, dtype=float), np.full(h, np.nan)])
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * h + 1)
    out = np.empty(n)
    for s in range(0, n, 2048):
        e = min(n, s + 2048)
        win = windows[s:e].copy()
        pos = at[s:e, None] - h + np.arange(2 * h + 1)[None, :]
        win[(pos < lo[s:e, None]) | (pos >= hi[s:e, None])] = np.nan
        out[s:e] = np.nanmedian(win, axis=1)
    return out


def _level_rts(y, var, q):
    """Local-level (random-walk) Kalman filter and RTS smoother; step ``k`` has variance ``q[k-1]``.

    The first state is diffuse (its measurement's variance); returns mean and variance.
    """
    n = y.size
    yl, vl, ql = y.tolist(), var.tolist(), q.tolist()
    fa, fp = [0.0] * n, [0.0] * n
    a, p = yl[0], vl[0]
    fa[0], fp[0] = a, p
    for i in range(1, n):
        p = p + ql[i - 1]
        k = p / (p + vl[i])
        a = a + k * (yl[i] - a)
        p = (1.0 - k) * p
        fa[i], fp[i] = a, p
    mean, pvar = [0.0] * n, [0.0] * n
    mean[-1], pvar[-1] = fa[-1], fp[-1]
    for i in range(n - 2, -1, -1):
        pred = fp[i] + ql[i]
        g = fp[i] / pred if pred > 0 else 0.0
        mean[i] = fa[i] + g * (mean[i + 1] - fa[i])
        pvar[i] = fp[i] + g * g * (pvar[i + 1] - pred)
    return np.asarray(mean), np.asarray(pvar)


def _jumps(t, resid, noise_sd, max_rate: float, k: float) -> np.ndarray:
    """Frames further from the track than ``k`` standard deviations (of a quality-1 frame: a doubtful
    frame gets no wider tolerance) and than ``max_rate`` allows in the interval to their nearer
    neighbour frame."""
    gaps = np.diff(t)
    left = np.concatenate([[np.inf], gaps])
    right = np.concatenate([gaps, [np.inf]])
    step = np.minimum(left, right)
    step = np.where(np.isfinite(step) & (step > 0), step, float(np.median(gaps[gaps > 0])) if np.any(gaps > 0) else 1.0)
    far = np.abs(resid) > k * noise_sd
    return far & (np.abs(resid) > max_rate * step)


def _huber(resid: np.ndarray, quality: np.ndarray, k: float) -> np.ndarray:
    """Huber weights of residuals in robust (MAD) standard deviations of a quality-1 frame."""
    scaled = resid * np.sqrt(quality)
    sd = _MAD_TO_SD * float(np.median(np.abs(scaled)))
    if not sd > 0:
        return np.ones_like(resid)
    u = np.abs(scaled) / sd
    return np.where(u <= k, 1.0, k / np.maximum(u, 1e-12))


def _max_likelihood(t, z, unit_var, dt, params: TrackParams) -> tuple[float, float]:
    """``lambda`` maximising the marginal likelihood, with the noise scale concentrated out.

    With measurement variances ``sigma2 * unit_var`` and process noise ``lambda * sigma2 / dt**3``,
    the best ``sigma2`` for a given ``lambda`` is the mean squared standardised innovation, so
    only ``lambda`` is searched (bounded, on a log scale).
    """

    # The noise scale of every point tried, so the winner's need not be filtered again.
    scale: dict[float, float] = {}

    def nll(log_lam: float) -> float:
        logdet, ss, n, _ = _forward(t, z, unit_var, math.exp(log_lam) / dt**3)
        scale[log_lam] = ss / n
        return 0.5 * (logdet + n * math.log(max(ss / n, 1e-300)))

    lo, hi = math.log(params.smoothness_min), math.log(params.smoothness_max)
    log_lam = _minimise_1d(nll, lo, hi, tol=0.2)
    return float(math.exp(log_lam)), scale[log_lam]


def _minimise_1d(f, lo: float, hi: float, *, tol: float, grid: int = 9) -> float:
    """Minimise ``f`` on ``[lo, hi]``: the best of a coarse grid, then golden-section around it.

    (Plain Python: importing scipy.optimize would cost the command line half a second.)
    """
    xs = [lo + (hi - lo) * i / (grid - 1) for i in range(grid)]
    fs = [f(x) for x in xs]
    i = min(range(grid), key=fs.__getitem__)
    a, b = xs[max(i - 1, 0)], xs[min(i + 1, grid - 1)]
    g = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    while b - a > tol:
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)
    best = min([(fs[i], xs[i]), (fc, c), (fd, d)])
    return best[1]


def _running_median(z: np.ndarray, k: int) -> np.ndarray:
    """Median over a centred window of ``k`` (odd) frames, edges repeated."""
    h = k // 2
    padded = np.pad(z, h, mode="edge")
    return np.median(np.lib.stride_tricks.sliding_window_view(padded, k), axis=1)


def _scale_at(t, z, unit_var, q_unit) -> float:
    """The concentrated noise scale: mean squared standardised innovation at ``q_unit``."""
    _, ss, n, _ = _forward(t, z, unit_var, q_unit)
    return ss / n


def _transition(dt: float, q: float):
    """``F`` (constant velocity) and ``Q`` (white-noise acceleration) entries for a step ``dt``."""
    return dt, q * dt**3 / 3.0, q * dt**2 / 2.0, q * dt


def _init_state(t, z, var):
    # The state after the first measurement from a diffuse prior: position = that measurement
    # with its variance; velocity unknown, bounded by the series' own spread over its duration.
    span = float(t[-1] - t[0]) or 1.0
    spread = float(np.ptp(z)) or math.sqrt(float(var[0]))
    return float(z[0]), 0.0, float(var[0]), (10.0 * spread / span) ** 2


def _forward(t, z, var, q, *, keep: bool = False):
    """Kalman filter forward from the first measurement.

    Returns ``(logdet, ss, count, filtered)``. Without ``keep``: the sums of the log innovation
    variances and of the squared standardised innovations, their count, and ``filtered=None``
    (all the likelihood needs). With ``keep``: ``logdet = ss = 0`` and ``filtered`` the filtered
    state and covariance at every frame, lists ``(a, v, p00, p01, p11)`` (what the smoother needs).
    """
    n = z.size
    a, v, p00, p11 = _init_state(t, z, var)  # already the state given the first measurement
    p01 = 0.0
    # The first measurement initialises the state; its innovation is not counted.
    logdet = ss = 0.0
    filtered = None
    if keep:
        fa, fv = [0.0] * n, [0.0] * n  # filtered state
        f00, f01, f11 = [0.0] * n, [0.0] * n, [0.0] * n  # filtered covariance
        fa[0], fv[0], f00[0], f01[0], f11[0] = a, v, p00, p01, p11
        filtered = (fa, fv, f00, f01, f11)
    tl, zl, vl = t.tolist(), z.tolist(), var.tolist()
    for i in range(1, n):
        dt, q00, q01, q11 = _transition(tl[i] - tl[i - 1], q)
        a = a + dt * v
        p00, p01, p11 = (p00 + 2 * dt * p01 + dt * dt * p11 + q00, p01 + dt * p11 + q01, p11 + q11)
        s = p00 + vl[i]
        e = zl[i] - a
        if not keep:
            logdet += math.log(s)
            ss += e * e / s
        k0, k1 = p00 / s, p01 / s
        a, v = a + k0 * e, v + k1 * e
        p00, p01, p11 = (1 - k0) * p00, (1 - k0) * p01, p11 - k1 * p01
        if keep:
            fa[i], fv[i], f00[i], f01[i], f11[i] = a, v, p00, p01, p11
    return logdet, ss, max(n - 1, 1), filtered


def _rts(t, z, var, q):
    """Kalman filter forward, Rauch-Tung-Striebel backward; position mean and variance."""
    n = z.size
    tl = t.tolist()
    fa, fv, f00, f01, f11 = _forward(t, z, var, q, keep=True)[3]

    mean, pvar = [0.0] * n, [0.0] * n
    sa, sv, s00, s01, s11 = fa[-1], fv[-1], f00[-1], f01[-1], f11[-1]
    mean[-1], pvar[-1] = sa, s00
    for i in range(n - 2, -1, -1):
        dt, q00, q01, q11 = _transition(tl[i + 1] - tl[i], q)
        c00, c01, c11 = f00[i], f01[i], f11[i]
        # Predicted covariance of step i+1 from the filtered state at i.
        m00 = c00 + 2 * dt * c01 + dt * dt * c11 + q00
        m01 = c01 + dt * c11 + q01
        m11 = c11 + q11
        det = m00 * m11 - m01 * m01
        if det <= 0:
            det = 1e-300
        i00, i01, i11 = m11 / det, -m01 / det, m00 / det
        # Smoother gain G = C F^T M^-1, with C F^T = [[c00 + dt c01, c01], [c01 + dt c11, c11]].
        x00, x01 = c00 + dt * c01, c01
        x10, x11 = c01 + dt * c11, c11
        g00, g01 = x00 * i00 + x01 * i01, x00 * i01 + x01 * i11
        g10, g11 = x10 * i00 + x11 * i01, x10 * i01 + x11 * i11
        pa, pv = fa[i] + dt * fv[i], fv[i]
        da, dv = sa - pa, sv - pv
        na, nv = fa[i] + g00 * da + g01 * dv, fv[i] + g10 * da + g11 * dv
        # P_s = C + G (S_next - M) G^T
        e00, e01, e11 = s00 - m00, s01 - m01, s11 - m11
        h00, h01 = g00 * e00 + g01 * e01, g00 * e01 + g01 * e11
        h10, h11 = g10 * e00 + g11 * e01, g10 * e01 + g11 * e11
        n00 = c00 + h00 * g00 + h01 * g01
        n01 = c01 + h00 * g10 + h01 * g11
        n11 = c11 + h10 * g10 + h11 * g11
        sa, sv, s00, s01, s11 = na, nv, n00, n01, n11
        mean[i], pvar[i] = sa, s00
    return np.asarray(mean), np.asarray(pvar)
