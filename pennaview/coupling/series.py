"""Per-frame measured series of a cine loop, in SI units, ready to set against a model.

Examples
--------
>>> import numpy as np
>>> s = MeasuredSeries.from_arrays(time_s=[0.0, 0.02, 0.04], pennation_deg=[15.0, 15.5, 16.0],
...                                thickness_mm=[20.0, 20.1, 19.9], mm_per_px=0.1)
>>> s.n_frames, [round(float(v), 3) for v in np.degrees(s.pennation_rad)]
(3, [15.0, 15.5, 16.0])
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from pennaview.arguments import check_stack
from pennaview.coupling.initial import resolve_scale
from pennaview.errors import MeasurementError
from pennaview.types import Roi, read_only

__all__ = ["MeasuredSeries", "measure_series"]


@dataclass(frozen=True)
class MeasuredSeries:
    """What the images show, frame by frame (NaN where a frame could not be measured).

    Attributes
    ----------
    frame : ndarray of int, shape (n,)
        Frame numbers in the source.
    time_s : ndarray, shape (n,)
        Frame times, seconds.
    pennation_rad : ndarray, shape (n,)
        Pennation (fascicle against deep aponeurosis).
    thickness_m, fascicle_length_m : ndarray, shape (n,)
        Metres.
    warnings : tuple of tuple of str
        Per frame, its warnings.
    mm_per_px : float
        Scale used (NaN when the series was given in mm).
    roi : Roi or None
        The region measured (None when unknown).
    tracked : bool
        Whether the values are the temporally smoothed (tracked) ones.
    run_warnings : tuple of str
        The run's own warnings (an ``fps_hz`` the source's timing overrides, a truncated
        source), also appended to the last frame's.
    direction : :class:`pennaview.cine.direction.LoopDirection` or None
        The one fascicle direction the frames were measured with, and how it was decided.
    scale_source : {'given', 'dicom', 'file', 'ruler'} or None
        Where ``mm_per_px`` came from (as ``pennaview.measurement.scale.find_scale`` says).

    Examples
    --------
    >>> s = MeasuredSeries.from_arrays(time_s=[0.0, 0.02], pennation_deg=[15.0, None], thickness_mm=[20.0, 20.0])
    >>> s.n_frames, s.tracked, s.roi, [round(float(v), 4) for v in s.pennation_rad]
    (2, False, None, [0.2618, nan])
    >>> round(float(s.fascicle_length_m[0]), 4)  # thickness / sin(pennation) when not given
    0.0773
    """

    frame: np.ndarray
    time_s: np.ndarray
    pennation_rad: np.ndarray
    thickness_m: np.ndarray
    fascicle_length_m: np.ndarray
    warnings: tuple[tuple[str, ...], ...]
    mm_per_px: float
    roi: Roi | None = None
    tracked: bool = False
    run_warnings: tuple[str, ...] = ()
    direction: object = None
    scale_source: str | None = None

    def __post_init__(self):
        for name in ("frame", "time_s", "pennation_rad", "thickness_m", "fascicle_length_m"):
            object.__setattr__(self, name, read_only(getattr(self, name)))

    @property
    def n_frames(self) -> int:
        """Number of frames, ``n``."""
        return int(self.time_s.size)

    @classmethod
    def from_arrays(cls, *, time_s, pennation_deg, thickness_mm, fascicle_length_mm=None,
                    frame=None, warnings=None, mm_per_px: float = float("nan"),
                    roi: Roi | None = None, tracked: bool = False) -> "MeasuredSeries":
        """Build a series from degrees and millimetres (``None`` entries become NaN).

        Parameters
        ----------
        time_s : array_like, shape (n,)
            Frame times, seconds, strictly increasing.
        pennation_deg, thickness_mm : array_like, shape (n,)
            Pennation (degrees) and thickness (mm) of each frame.
        fascicle_length_mm : array_like, shape (n,), optional
            Default: the fixed-thickness length ``thickness / sin(pennation)``.
        frame : array_like of int, shape (n,), optional
            Frame numbers (default ``0..n-1``).
        warnings : sequence of sequence of str, optional
            Each frame's warnings.
        mm_per_px, roi, tracked
            As the attributes.

        Returns
        -------
        MeasuredSeries

        Raises
        ------
        ValueError
            A per-frame argument of another length than ``time_s``, or times not finite and
            increasing.
        """
        t = _arr(time_s)
        n = t.size
        pen = np.radians(_arr(pennation_deg))
        th = _arr(thickness_mm) * 1e-3
        fl = th / np.sin(pen) if fascicle_length_mm is None else _arr(fascicle_length_mm) * 1e-3
        fr = np.arange(n) if frame is None else np.asarray(frame, dtype=int).ravel()
        w = tuple(() for _ in range(n)) if warnings is None else tuple(tuple(x) for x in warnings)
        for name, a in (("pennation_deg", pen), ("thickness_mm", th), ("fascicle_length_mm", fl),
                        ("frame", fr), ("warnings", w)):
            if len(a) != n:
                raise ValueError(f"`{name}` has {len(a)} values for {n} frame times")
        if not np.all(np.isfinite(t)) or n and np.any(np.diff(t) <= 0):
            raise ValueError("`time_s` must be finite and strictly increasing")
        return cls(fr, t, pen, th, fl, w, float(mm_per_px), roi, tracked)


def _arr(v) -> np.ndarray:
    return np.array(v, dtype=float).ravel()  # None -> NaN


def measure_series(
    path: str | os.PathLike,
    *,
    roi: Roi | str | None = None,
    fps_hz: float | None = None,
    mm_per_px: float | None = None,
    tracked: bool = True,
    workers: int = 1,
    progress=None,
    rise: str | None = None,
) -> MeasuredSeries:
    """Measure every frame of a cine input (:func:`pennaview.cine.stream.analyse_cine`).

    Parameters
    ----------
    path : path-like or ndarray
        Video, multi-frame DICOM, TIFF stack or folder of frames, or a loop in memory, an
        array ``(frames, rows, cols)`` (with ``fps_hz``).
    roi : Roi or str, optional
        Region measured in every frame (default: the field found on the first frame).
    fps_hz : float, optional
        Frame rate when the source records none.
    mm_per_px : float, optional
        Pixel size; default the source's own (or the first frame's depth ruler). One of them
        is required.
    tracked : bool
        Smooth each series over time (robust Kalman/RTS, :mod:`pennaview.cine.tracking`);
        ``False`` keeps the single-frame values.
    workers : int
        Processes measuring frames (1: in this process; more processes are forked, which can
        hang if this process has already run OpenCV, so 1 is the safe default).
    rise : {'right', 'left'}, optional
        The fascicles' direction when known; default: one direction for the loop,
        decided as ``pennaview cine`` decides it.
    progress : :class:`pennaview.cine.CineProgress`, optional
        Told when the frames start (with their number), after each frame and when they end.

    Returns
    -------
    MeasuredSeries
        Per frame: time, pennation (rad), thickness and fascicle length (m), warnings.

    Raises
    ------
    ScaleRequiredError
        Neither ``mm_per_px`` nor the source (nor the first frame's depth ruler) gives a scale.
    TimingError, ImageReadError, UnsupportedFormatError
        From the frame reader.
    ArgumentError
        ``path`` an array that is not ``(frames, rows, cols)``, or ``mm_per_px`` not a positive
        number.

    Examples
    --------
    >>> import numpy as np
    >>> from pennaview.phantom import phantom_frames
    >>> stack = np.stack([p.pixels for p in phantom_frames(np.linspace(16, 20, 6), thickness_px=200.0, seed=2)])
    >>> series = measure_series(stack, fps_hz=10.0, mm_per_px=0.1)
    >>> series.n_frames, float(series.time_s[-1]), round(float(series.thickness_m[0]), 3)
    (6, 0.5, 0.02)
    """
    from pennaview.cine.direction import can_read_again, run_direction
    from pennaview.cine.series import CineSeries, too_sparse, track_series
    from pennaview.cine.stream import analyse_cine

    check_stack(path, "path")
    if mm_per_px is not None:
        resolve_scale(mm_per_px)  # validates it (the rest, `roi` and `fps_hz`, analyse_cine checks)
    def one_pass(rise=rise, rise_source="given", revised=False):
        series, frames, warns = CineSeries(), [], []
        scale = source = None
        with analyse_cine(path, roi=roi, fps_hz=fps_hz, mm_per_px=mm_per_px, workers=workers, rise=rise,
                          rise_source=rise_source) as run:
            if progress is not None:
                progress.start(run.n_frames)
            for fr in run:
                if scale is None:
                    # Known once the first frame is read: stop at once rather than after the loop.
                    scale = resolve_scale(mm_per_px, run.mm_per_px)
                    source = "given" if mm_per_px is not None else run.scale_source
                series.append(fr)
                frames.append(fr.index)
                warns.append(tuple(fr.all_warnings))
                if progress is not None:
                    progress.step(fr)
            if progress is not None:
                progress.done()
            return (series, frames, warns, (scale, source), run.roi, list(run.warnings),
                    run_direction(run, series, revised=revised))

    # one direction for the loop, decided as `pennaview cine` decides it (a second pass when most
    # frames lean against the first frame's), so both measure the same frames alike
    series, frames, warns, scale, used_roi, run_warnings, direction = one_pass()
    if direction is not None and direction.flip and can_read_again(path):
        series, frames, warns, scale, used_roi, run_warnings, direction = one_pass(direction.other, "loop", True)
    if direction is not None:
        run_warnings = [*run_warnings, *direction.warnings]
    if run_warnings and warns:
        warns[-1] = warns[-1] + tuple(run_warnings)
    scale, scale_source = scale
    if scale is None:
        raise MeasurementError(f"{path}: no frames to measure")
    m_per_px = scale * 1e-3
    sparse = too_sparse(series) if tracked else None
    if sparse is not None:
        run_warnings.append(sparse)
        if warns:
            warns[-1] = warns[-1] + (sparse,)
    if tracked and len(series) >= 3 and sparse is None:
        # the same smoothing as `pennaview cine`, so both report the same tracked values
        tr = track_series(series)
        pen_a = np.radians(tr.pennation_angle_deg)
        th_a, fl_a = tr.thickness_px * m_per_px, tr.fascicle_length_px * m_per_px
    else:
        v = series.values
        pen_a = v["fascicle_angle_rad"] - v["deep_angle_rad"]
        th_a, fl_a = v["thickness_px"] * m_per_px, v["fascicle_length_px"] * m_per_px
    return MeasuredSeries(np.asarray(frames, dtype=int), series.times_s, pen_a, th_a, fl_a,
                          tuple(warns), float(scale), used_roi, bool(tracked and len(series) >= 3 and sparse is None),
                          tuple(run_warnings), direction, scale_source)
