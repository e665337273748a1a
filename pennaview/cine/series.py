"""Per-frame scalar series of a cine run, and their tracked (smoothed) versions.

Only the few numbers per frame that are smoothed are kept (a 10,000-frame loop costs well under
a megabyte), so a run never holds its measurements in memory.

Tracked quantities: the fascicle angle, both aponeurosis angles, thickness and fascicle length
are smoothed each on its own; the tracked pennation angle is the tracked fascicle angle minus
the tracked deep-aponeurosis angle, so the tracked values keep the identity
``pennation = fascicle - deep`` of the raw ones. Millimetre values are the pixel values times
each frame's scale.

Image motion: each frame's :attr:`FrameResult.motion` (the muscle band's deformation gradient
``F`` from the frame before, :mod:`pennaview.cine.flow`) predicts every quantity's change
between the two frames: a fascicle or aponeurosis line at ``alpha`` turns to the angle of
``F d(alpha)``, the fascicle length stretches by ``|F d|``, the thickness by
:func:`pennaview.cine.flow.thickness_ratio`. These increments go to the smoother
(:func:`pennaview.cine.tracking.smooth_series`, ``increments``), which keeps them only where they
explain the measurements better than the smoothing alone; a pair whose speckle decorrelated
(``FrameMotion.usable`` false) gives none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pennaview.cine.flow import analysis_gradient, length_ratio, line_angle_change, thickness_ratio
from pennaview.cine.stream import FrameResult
from pennaview.cine.tracking import TrackParams, smooth_series

__all__ = ["SMOOTHED", "TrackLimits", "CineSeries", "TrackedSeries", "track_series", "too_sparse"]

# Quantities smoothed independently, in the analysis frame; angles in radians.
SMOOTHED = ("fascicle_angle_rad", "superficial_angle_rad", "deep_angle_rad", "thickness_px",
            "fascicle_length_px")
_NON_NEGATIVE = ("fascicle_angle_rad", "thickness_px", "fascicle_length_px")
_ANGLES = ("fascicle_angle_rad", "superficial_angle_rad", "deep_angle_rad")
# how a refused value is named in its warning, and the CSV column that keeps it
_WORDS = {"fascicle_angle_rad": ("fascicle angle", "fascicle_angle_raw_deg"),
          "superficial_angle_rad": ("superficial aponeurosis angle", "superficial_aponeurosis_angle_raw_deg"),
          "deep_angle_rad": ("deep aponeurosis angle", "deep_aponeurosis_angle_raw_deg"),
          "thickness_px": ("thickness", "thickness_raw_px"),
          "fascicle_length_px": ("fascicle length", "fascicle_length_raw_px")}


@dataclass(frozen=True)
class TrackLimits:
    """How fast a muscle's architecture can change.

    A frame's value further from the track than these rates allow in one frame interval is
    refused (:func:`track_series`).

    Attributes
    ----------
    angle_deg_per_s : float
        Fascicle and aponeurosis angles. A maximal contraction turns fascicles by about 20 deg in
        0.3 s (about 100 deg/s at its fastest); 300 deg/s is three times that.
    length_per_s : float
        Thickness and fascicle length, as a share of their median over the loop per second.
        Fascicles shorten by up to about half in 0.3 s in the fastest contractions (about
        250 %/s at the fastest); 400 %/s is well beyond it.
    max_interval_s : float
        Frames further apart than this (seconds, median interval) are not tracked at all: a
        contraction changes pennation by 20 deg in 0.3 s, so frames 0.1 s or more apart (a loop
        below 10 Hz, or frames sampled from a recording) can differ by anything a muscle does,
        and smoothing them would only blur real changes (:func:`too_sparse`).

    Examples
    --------
    >>> TrackLimits().angle_deg_per_s, TrackLimits().max_interval_s
    (300.0, 0.1)
    >>> TrackLimits(max_interval_s=0)
    Traceback (most recent call last):
    ...
    ValueError: `max_interval_s` must be a positive number, got 0
    """

    angle_deg_per_s: float = 300.0
    length_per_s: float = 4.0
    max_interval_s: float = 0.1

    def __post_init__(self) -> None:
        for name in ("angle_deg_per_s", "length_per_s", "max_interval_s"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"`{name}` must be a positive number, got {v!r}")


class CineSeries:
    """Accumulates the smoothed quantities, quality, time, scale and direction evidence per frame.

    Frames are appended in order; ``len()`` is the number appended. Every attribute is a new
    array, one entry per frame, NaN where the frame had no value.

    Attributes
    ----------
    frame_index : ndarray of int, shape (n,)
    direction_evidence : ndarray, shape (n,)
        ``Measurement.direction_evidence``.
    times_s : ndarray, shape (n,)
        Frame times, seconds.
    quality : ndarray, shape (n,)
    mm_per_px : ndarray, shape (n,)
        Each frame's scale.
    values : dict of str to ndarray, shape (n,)
        The raw value of each quantity of :data:`SMOOTHED` (analysis frame, radians and px).
    motion : ndarray, shape (n, 2, 2)
        Usable deformation gradients from the frame before, analysis frame.
    motion_sd : ndarray, shape (n,)
        Their standard errors.

    Examples
    --------
    >>> s = CineSeries()
    >>> s.append(FrameResult(0, 0.0, None, ("frame 0: unreadable",)))
    >>> len(s), bool(np.isnan(s.values["fascicle_angle_rad"][0]))
    (1, True)
    """

    def __init__(self) -> None:
        self._i: list[int] = []
        self._e: list[float] = []
        self._t: list[float] = []
        self._q: list[float] = []
        self._mm: list[float] = []
        self._v: dict[str, list[float]] = {k: [] for k in SMOOTHED}
        self._g: list[tuple[float, float, float, float]] = []  # usable motion's F, row by row
        self._gsd: list[float] = []  # and its standard error
        # each frame's direction (None: no fascicle angle measured) and the latest one measured:
        # frames before the loop's reference are measured alone (a blank one says "right")
        self._r: list[str | None] = []
        self._rise: str | None = None

    def __len__(self) -> int:
        return len(self._t)

    def append(self, result: FrameResult) -> None:
        """Add the next frame's numbers.

        Parameters
        ----------
        result : FrameResult
            A frame without a measurement adds NaN values; its motion counts only when
            ``usable``.
        """
        m = result.measurement
        self._i.append(int(result.index))
        self._e.append(float(m.direction_evidence) if m is not None else math.nan)
        self._t.append(math.nan if result.time_s is None else float(result.time_s))
        self._q.append(float(m.quality) if m is not None else math.nan)
        mm = m.mm_per_px if m is not None else None
        self._mm.append(math.nan if mm is None else float(mm))
        for k in SMOOTHED:
            v = getattr(m, k, None) if m is not None else None
            self._v[k].append(math.nan if v is None else float(v))
        mo = getattr(result, "motion", None)
        if mo is not None and mo.usable:
            (a, b), (c, d) = mo.gradient
            self._g.append((float(a), float(b), float(c), float(d)))
            self._gsd.append(float(getattr(mo, "gradient_sd", 0.0)))
        else:
            self._g.append((math.nan,) * 4)
            self._gsd.append(math.nan)
        r = None
        if m is not None and m.fascicle_angle_rad is not None:
            r = self._rise = getattr(m.fascicles_rise, "value", str(m.fascicles_rise))
        self._r.append(r)

    @property
    def frame_index(self) -> np.ndarray:
        """Each frame's index in the source."""
        return np.asarray(self._i, dtype=int)

    @property
    def direction_evidence(self) -> np.ndarray:
        """Each frame's ``Measurement.direction_evidence`` (NaN: none)."""
        return np.asarray(self._e, dtype=float)

    @property
    def times_s(self) -> np.ndarray:
        """Each frame's time, seconds (NaN: unknown)."""
        return np.asarray(self._t, dtype=float)

    @property
    def quality(self) -> np.ndarray:
        """Each frame's ``Measurement.quality`` (NaN: not measured)."""
        return np.asarray(self._q, dtype=float)

    @property
    def mm_per_px(self) -> np.ndarray:
        """Each frame's scale (NaN: none)."""
        return np.asarray(self._mm, dtype=float)

    @property
    def values(self) -> dict[str, np.ndarray]:
        """Each quantity of :data:`SMOOTHED`, one raw value per frame (NaN: not measured)."""
        return {k: np.asarray(v, dtype=float) for k, v in self._v.items()}

    @property
    def motion(self) -> np.ndarray:
        """Each frame's usable deformation gradient from the frame before, in the analysis frame
        (mirrored when the fascicles rise to the left), shape (n, 2, 2); NaN where none."""
        g = np.asarray(self._g, dtype=float).reshape(-1, 2, 2)
        # a frame's own direction where it has a fascicle angle, else the loop's (the latest)
        return analysis_gradient(g, [r or self._rise or "right" for r in self._r])

    @property
    def motion_sd(self) -> np.ndarray:
        """The standard error of each frame's :attr:`motion` entries, shape (n,); NaN where none."""
        return np.asarray(self._gsd, dtype=float)


@dataclass(frozen=True)
class TrackedSeries:
    """Tracked values, one per frame (NaN where the frame had no raw value).

    Angles are in degrees and lengths in pixels or millimetres, as in the CSV; ``fascicle_angle_sd_deg``
    is the smoother's posterior standard deviation of the fascicle angle. ``warnings`` has one
    string per frame (empty when none): the single-frame values that were refused as jumps no
    muscle makes (:class:`TrackLimits`); the raw value stays in the CSV's ``*_raw_*`` column.
    ``refused`` maps each quantity of :data:`SMOOTHED` to its boolean per-frame mask of them.

    Attributes
    ----------
    fascicle_angle_deg, pennation_angle_deg : ndarray, shape (n,)
        Degrees; pennation is the tracked fascicle angle minus the tracked deep-aponeurosis angle.
    superficial_aponeurosis_angle_deg, deep_aponeurosis_angle_deg : ndarray, shape (n,)
        Degrees, analysis frame, counter-clockwise positive.
    thickness_px, fascicle_length_px : ndarray, shape (n,)
        Pixels.
    thickness_mm, fascicle_length_mm : ndarray, shape (n,)
        Millimetres (the pixel values times each frame's scale; NaN without one).
    fascicle_angle_sd_deg : ndarray, shape (n,)
        Posterior standard deviation of the tracked fascicle angle, degrees.
    warnings : tuple of str, length n
    refused : dict of str to ndarray of bool, shape (n,)

    Examples
    --------
    >>> from pennaview.phantom import make_phantom
    >>> from pennaview.cine.stream import analyse_cine
    >>> loop = np.stack([make_phantom(shape=(240, 280), thickness_px=120, fascicle_angle_deg=a, seed=1).pixels
    ...                  for a in (18.0, 20.0, 22.0)])
    >>> s = CineSeries()
    >>> with analyse_cine(loop, fps_hz=30.0, workers=1) as run:
    ...     for fr in run:
    ...         s.append(fr)
    >>> tracked = track_series(s)
    >>> tracked.fascicle_angle_deg.shape, bool(np.all(np.abs(tracked.fascicle_angle_deg - 20.0) < 3.0))
    ((3,), True)
    >>> "pennation_angle_deg" in tracked.as_dict(), tracked.warnings
    (True, ('', '', ''))
    """

    fascicle_angle_deg: np.ndarray
    pennation_angle_deg: np.ndarray
    superficial_aponeurosis_angle_deg: np.ndarray
    deep_aponeurosis_angle_deg: np.ndarray
    thickness_px: np.ndarray
    fascicle_length_px: np.ndarray
    thickness_mm: np.ndarray
    fascicle_length_mm: np.ndarray
    fascicle_angle_sd_deg: np.ndarray
    warnings: tuple[str, ...] = ()
    refused: dict = field(default_factory=dict)

    def as_dict(self) -> dict[str, np.ndarray]:
        """The per-frame value arrays by CSV column (``warnings`` and ``refused`` apart).

        Returns
        -------
        dict of str to ndarray, shape (n,)
            Keyed by field name, in field order.
        """
        return {f: getattr(self, f) for f in self.__dataclass_fields__ if f not in ("warnings", "refused")}


def too_sparse(series: CineSeries, limits: TrackLimits = TrackLimits()) -> str | None:
    """Why a run's frames are too far apart in time to be tracked, or ``None`` when they are not.

    Parameters
    ----------
    series : CineSeries
    limits : TrackLimits
        ``max_interval_s`` is compared with the median positive interval.

    Returns
    -------
    str or None
        The warning; None also when fewer than two frames or any time unknown.

    Examples
    --------
    >>> s = CineSeries()
    >>> for k in range(3):
    ...     s.append(FrameResult(k, float(k), None))
    >>> too_sparse(s)
    'frames are 1 s apart (slower than 10 Hz): too far apart to track, the single-frame values are kept'
    >>> at_10_hz = CineSeries()
    >>> for k in range(30):
    ...     at_10_hz.append(FrameResult(k, k * 0.1, None))
    >>> too_sparse(at_10_hz) is None
    True
    """
    t = series.times_s
    if len(t) < 2 or not np.all(np.isfinite(t)):
        return None
    gaps = np.diff(t)
    gaps = gaps[gaps > 0]
    # a hair of slack: times k / rate differ by the interval plus rounding (0.3 - 0.2 > 0.1)
    if not gaps.size or float(np.median(gaps)) <= limits.max_interval_s * (1 + 1e-9):
        return None
    return (f"frames are {float(np.median(gaps)):.3g} s apart (slower than {1 / limits.max_interval_s:.3g} Hz): "
            f"too far apart to track, the single-frame values are kept")


def track_series(series: CineSeries, *, params: TrackParams = TrackParams(),
                 limits: TrackLimits = TrackLimits()) -> TrackedSeries:
    """Smooth every tracked quantity of a run (see the module docstring).

    Parameters
    ----------
    series : CineSeries
    params : TrackParams
    limits : TrackLimits
        The fastest each quantity can change; faster single-frame jumps are refused.

    Returns
    -------
    TrackedSeries

    Examples
    --------
    >>> s = CineSeries()
    >>> len(track_series(s).fascicle_angle_deg)
    0
    """
    t, q, vals = series.times_s, series.quality, series.values
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        t = np.arange(len(t), dtype=float)  # no usable times: frames are evenly spaced
    out: dict[str, np.ndarray] = {}
    sd = np.full(len(t), np.nan)
    notes: list[list[str]] = [[] for _ in range(len(t))]
    refused: dict[str, np.ndarray] = {}
    motion = series.motion if len(t) else np.empty((0, 2, 2))
    has_motion = bool(np.isfinite(motion[:, 0, 0]).any()) if len(motion) else False
    for k in SMOOTHED:
        if k in _ANGLES:
            rate = math.radians(limits.angle_deg_per_s)
        else:
            typical = np.nanmedian(vals[k]) if np.isfinite(vals[k]).any() else math.nan
            rate = limits.length_per_s * typical if typical > 0 else None
        inc = _increments(k, motion, series.motion_sd, vals) if has_motion else None
        tr = smooth_series(t, vals[k], quality=q, max_rate=rate, params=params, increments=inc)
        refused[k] = tr.refused
        for i in np.flatnonzero(tr.refused):
            notes[i].append(_refused_words(k, vals[k][i], tr.value[i]))
        # the analysis frame makes the fascicle angle positive, and a length is one: a track
        # carried past its last confident frames must not cross zero
        out[k] = np.maximum(tr.value, 0.0) if k in _NON_NEGATIVE else tr.value
        if k == "fascicle_angle_rad":
            sd = tr.sd
    mm = series.mm_per_px
    return TrackedSeries(
        fascicle_angle_deg=np.degrees(out["fascicle_angle_rad"]),
        pennation_angle_deg=np.degrees(out["fascicle_angle_rad"] - out["deep_angle_rad"]),
        superficial_aponeurosis_angle_deg=np.degrees(out["superficial_angle_rad"]),
        deep_aponeurosis_angle_deg=np.degrees(out["deep_angle_rad"]),
        thickness_px=out["thickness_px"],
        fascicle_length_px=out["fascicle_length_px"],
        thickness_mm=out["thickness_px"] * mm,
        fascicle_length_mm=out["fascicle_length_px"] * mm,
        fascicle_angle_sd_deg=np.degrees(sd),
        warnings=tuple("; ".join(n) for n in notes),
        refused=refused,
    )


def _increments(k: str, motion: np.ndarray, motion_sd: np.ndarray, raw: dict[str, np.ndarray]):
    """The flow's predicted change of quantity ``k`` at each frame and its standard error,
    shape (2, n), as a function of the track.

    Frame ``i``'s increment is the change from frame ``i-1``, evaluated at the track's value of
    frame ``i-1`` (for the thickness, at the aponeuroses' raw angles nearest in time: the
    thickness' ratio depends on them only through their cosine). An entry of ``F`` off by ``e``
    turns a line by at most about ``e`` radians and changes a length by about ``e`` of it.
    """
    n = len(motion)
    gsd = np.where(np.isfinite(motion_sd), motion_sd, 0.0)

    def shifted(v: np.ndarray) -> np.ndarray:
        # each frame's previous value, bridging frames without one by the last known value
        v = np.asarray(v, dtype=float)
        idx = np.where(np.isfinite(v), np.arange(n), -1)
        last = np.maximum.accumulate(idx)
        prev = np.full(n, np.nan)
        prev[1:] = np.where(last[:-1] >= 0, v[np.maximum(last[:-1], 0)], np.nan)
        return prev

    if k in _ANGLES:
        def inc(track: np.ndarray) -> np.ndarray:
            a = shifted(track)
            out = np.full(n, np.nan)
            for i in np.flatnonzero(np.isfinite(a) & np.isfinite(motion[:, 0, 0])):
                out[i] = line_angle_change(motion[i], a[i])
            return np.stack([out, gsd])
        return inc

    if k == "fascicle_length_px":
        fascicle = shifted(raw["fascicle_angle_rad"])

        def ratio(i: int) -> float:
            return length_ratio(motion[i], fascicle[i]) if math.isfinite(fascicle[i]) else math.nan
    else:
        sup, deep = shifted(raw["superficial_angle_rad"]), shifted(raw["deep_angle_rad"])

        def ratio(i: int) -> float:
            if not (math.isfinite(sup[i]) and math.isfinite(deep[i])):
                return math.nan
            return thickness_ratio(motion[i], sup[i], deep[i])

    def inc_length(track: np.ndarray) -> np.ndarray:
        v = shifted(track)
        out = np.full(n, np.nan)
        for i in np.flatnonzero(np.isfinite(v) & np.isfinite(motion[:, 0, 0])):
            out[i] = v[i] * (ratio(i) - 1.0)
        return np.stack([out, np.abs(v) * gsd])
    return inc_length


def _refused_words(k: str, raw: float, tracked: float) -> str:
    what, column = _WORDS[k]
    if k in _ANGLES:
        values = f"{math.degrees(raw):.1f} deg, {abs(math.degrees(raw - tracked)):.1f} deg off the track"
    else:
        values = f"{raw:.1f} px, {abs(raw - tracked):.1f} px off the track"
    return (f"single-frame {what} refused ({values}: no muscle moves that fast between frames); "
            f"tracked value used, single-frame one kept in {column}")
