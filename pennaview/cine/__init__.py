"""Cine loops: streaming per-frame analysis, temporal tracking, and the per-frame CSV.

- :func:`analyse_cine` (:mod:`pennaview.cine.stream`): frames in, :class:`FrameResult` out, in
  order, on several cores, in bounded memory;
- :func:`loop_direction` (:mod:`pennaview.cine.direction`): one fascicle direction per loop;
- :func:`frame_motion` (:mod:`pennaview.cine.flow`): the muscle band's deformation between
  consecutive frames (optical flow), which the tracking follows where it sees the motion;
- :func:`smooth_series` (:mod:`pennaview.cine.tracking`): robust forward-backward smoothing that
  refuses jumps no muscle makes;
- :class:`CineSeries`, :func:`track_series` (:mod:`pennaview.cine.series`): the tracked values;
- :class:`CineCsvWriter` (:mod:`pennaview.cine.table`): the CSV, written so no frame is lost;
- :func:`write_cine_csv` (:mod:`pennaview.cine.run`): all of it, a loop into its finished CSV.
"""

from pennaview.cine.direction import LoopDirection, LoopDirectionParams, loop_direction
from pennaview.cine.flow import FlowParams, FrameMotion, frame_motion
from pennaview.cine.run import CineCsv, CineProgress, write_cine_csv
from pennaview.cine.series import CineSeries, TrackedSeries, TrackLimits, track_series
from pennaview.cine.stream import CineRun, FrameResult, Parallel, analyse_cine
from pennaview.cine.table import COLUMNS, CineCsvWriter
from pennaview.cine.tracking import Track, TrackParams, smooth_series

__all__ = [
    "analyse_cine",
    "CineRun",
    "FrameResult",
    "Parallel",
    "loop_direction",
    "FlowParams",
    "FrameMotion",
    "frame_motion",
    "LoopDirection",
    "LoopDirectionParams",
    "smooth_series",
    "Track",
    "TrackParams",
    "CineSeries",
    "TrackedSeries",
    "TrackLimits",
    "track_series",
    "CineCsvWriter",
    "COLUMNS",
    "write_cine_csv",
    "CineCsv",
    "CineProgress",
]
