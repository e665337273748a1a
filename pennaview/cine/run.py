"""A cine loop into the per-frame CSV, start to end: measure, write, track, finish or keep.

:func:`write_cine_csv` is the one loop behind ``pennaview cine`` and the batch's loops: each
frame's row is written (and flushed) as soon as the frame is measured, the series is tracked
once the frames end, and the complete table replaces ``out`` in one step
(:class:`pennaview.cine.table.CineCsvWriter`). A run that stops early (an exception, Ctrl-C,
a SIGTERM the caller turned into ``KeyboardInterrupt``) keeps the rows done so far at ``out``
and re-raises; a frame that cannot be read or measured is a row with a warning, not a stop.

Nothing here prints: a caller that shows progress passes a :class:`CineProgress`, and one
that reports what an interrupted run kept passes ``on_stop``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from pennaview.cine.flow import FlowParams
from pennaview.cine.direction import LoopDirection, can_read_again, run_direction
from pennaview.cine.series import CineSeries, TrackedSeries, too_sparse, track_series
from pennaview.cine.stream import FrameResult, Parallel, analyse_cine
from pennaview.cine.table import CineCsvWriter
from pennaview.errors import UnsupportedFormatError
from pennaview.io.tables import table_format
from pennaview.types import Roi

__all__ = ["CineCsv", "CineProgress", "write_cine_csv"]


class CineProgress(Protocol):
    """What :func:`write_cine_csv` reports while it runs (a progress line, for example).

    Methods
    -------
    start(n_frames)
        Once, when the input is open.
    step(result)
        After each frame's row is written.
    done()
        Once, when the frames end (before the series is tracked) or the run stops.

    Examples
    --------
    Any object with these three methods will do:

    >>> import tempfile, pathlib
    >>> import numpy as np
    >>> from pennaview.phantom import make_phantom
    >>> class Dots:
    ...     def start(self, n_frames): print("start", end=" ")
    ...     def step(self, result): print(".", end="")
    ...     def done(self): print(" done")
    >>> loop = np.stack([make_phantom(shape=(240, 280), thickness_px=120, seed=1).pixels] * 2)
    >>> _ = write_cine_csv(loop, pathlib.Path(tempfile.mkdtemp()) / "loop.csv", fps_hz=30.0, workers=1,
    ...                    progress=Dots())
    start .. done
    """

    def start(self, n_frames: int | None) -> None:
        """The input is open.

        Parameters
        ----------
        n_frames : int or None
            The frames it announces (None: unknown).
        """
        ...

    def step(self, result: FrameResult) -> None:
        """A frame's row was written.

        Parameters
        ----------
        result : FrameResult
        """
        ...

    def done(self) -> None:
        """The frames ended, or the run stopped."""
        ...


@dataclass(frozen=True)
class CineCsv:
    """A finished run of :func:`write_cine_csv`.

    Attributes
    ----------
    path : Path
        The complete CSV (``out``).
    rows : int
        Frames written, one row each.
    series : CineSeries
        The per-frame values that were tracked, in frame order (for figures).
    tracked : TrackedSeries or None
        The tracked values merged into the CSV; ``None`` with ``track=False`` or no frame.
    warnings : tuple of str
        Run-level warnings (also appended to the last row's ``warning``).
    direction : LoopDirection or None
        The one direction every frame was measured with and how it was decided; ``None`` when
        no frame could set it. When none was decided (``None``, or not ``decided``: no frame
        was measured), the rows' ``fascicles_rise`` and ``rise_source`` are empty.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import numpy as np
    >>> from pennaview.phantom import make_phantom
    >>> loop = np.stack([make_phantom(shape=(240, 280), thickness_px=120, fascicle_angle_deg=a, seed=1).pixels
    ...                  for a in (18.0, 19.0, 20.0)])
    >>> done = write_cine_csv(loop, pathlib.Path(tempfile.mkdtemp()) / "loop.csv", fps_hz=30.0, workers=1)
    >>> done.path.name, done.rows, len(done.series), done.tracked is not None, done.direction.rise, done.warnings
    ('loop.csv', 3, 3, True, 'right', ())
    """

    path: Path
    rows: int
    series: CineSeries
    tracked: TrackedSeries | None
    warnings: tuple[str, ...]
    direction: LoopDirection | None = None

    @property
    def frames_without_fascicle_angle(self) -> int:
        """Frames whose fascicle angle could not be measured."""
        return sum(1 for v in self.series.values["fascicle_angle_rad"] if not math.isfinite(v))


def write_cine_csv(
    source_or_path,
    out: str | os.PathLike,
    *,
    roi: Roi | str | None = None,
    fps_hz: float | None = None,
    mm_per_px: float | None = None,
    workers: int = 2,
    parallel: Parallel | str = Parallel.PROCESSES,
    track: bool = True,
    params=None,
    measure_fn: Callable | None = None,
    rise: str | None = None,
    progress: CineProgress | None = None,
    on_stop: Callable[[Path | None, int, BaseException], None] | None = None,
    flow: FlowParams | None = FlowParams(),
    wording: Callable[[str], str] | None = None,
) -> CineCsv:
    """Measure every frame of a loop into the ``pennaview cine`` CSV at ``out``.

    Parameters
    ----------
    source_or_path : str, Path or frame source
        As for :func:`pennaview.cine.stream.analyse_cine`: a video, multi-frame DICOM, TIFF
        stack or frame folder, or an open frame source (an iterable of frames with ``index``,
        ``time_s``, ``image``, ``error``; left open).
    out : str or Path
        The CSV, named ``*.csv`` (columns in :mod:`pennaview.cine.table`). Rows are streamed
        to ``out.part``; ``out`` is replaced in one step when the table is complete; missing
        folders on the way to it are made. For ``.xlsx`` or ``.json``, convert the finished CSV
        (:func:`pennaview.io.tables.convert_csv`).
    roi, fps_hz, mm_per_px, workers, parallel, params, measure_fn, rise, flow
        Passed to :func:`~pennaview.cine.stream.analyse_cine` (``roi`` in pixels, ``fps_hz``
        in frames per second, ``mm_per_px`` in millimetres per pixel).
    track : bool
        Merge the tracked (smoothed) values into the angle fields; ``False`` keeps the raw ones,
        and so does a loop whose frames are too far apart in time to track
        (:func:`pennaview.cine.series.too_sparse`, with a run warning).
    progress : CineProgress, optional
        Told when the run starts, after each frame and when the frames end.
    wording : callable, optional
        Applied to every warning, the frames' and the run's, before it is written, given to
        ``progress`` or returned (the command line names its options there:
        ``pennaview.cli.option_words``).
    on_stop : callable, optional
        ``on_stop(kept, rows, exc)`` when the run stops early, once the ``rows`` frames done
        are kept at ``kept`` (``out``; ``None`` when no frame was done and nothing was left);
        ``exc`` is then re-raised.

    Returns
    -------
    CineCsv

    Raises
    ------
    UnsupportedFormatError
        ``out`` not named ``.csv`` (raised before any work).
    TimingError, ImageReadError, UnsupportedFormatError
        The input cannot be opened (``out`` is left as it was).
    RoiError
        ``roi`` lies outside the frames (no file is left behind).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from pennaview.io.frames import Frame
    >>> from pennaview.phantom import phantom_frames
    >>> from pennaview.types import Image
    >>> loop = [Frame(k, k / 25, Image(p.pixels)) for k, p in
    ...         enumerate(phantom_frames([18.0, 18.5, 19.0], shape=(240, 280), thickness_px=120))]
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "loop.csv"
    >>> done = write_cine_csv(loop, out, workers=1)
    >>> done.rows, done.frames_without_fascicle_angle, len(out.read_text().splitlines())
    (3, 0, 4)
    """
    if table_format(out, option="out") != "csv":
        raise UnsupportedFormatError(
            f"`out` {Path(out).name}: write_cine_csv streams a CSV; name it .csv (convert the finished "
            "table with pennaview.io.tables.convert_csv for .xlsx or .json)")
    kw = dict(roi=roi, fps_hz=fps_hz, mm_per_px=mm_per_px, workers=workers, parallel=parallel,
              params=params, measure_fn=measure_fn, flow=flow)
    first = _one_pass(source_or_path, out, kw, rise, "given", progress, wording)
    verdict = first.direction
    if first.error is not None:
        return _stopped(first, on_stop)
    if verdict is not None and verdict.flip and can_read_again(source_or_path):
        # most frames lean against the reference frame's direction: measure the loop again the
        # other way; until that pass is complete, `out` holds the first pass's rows
        kept = first.writer.abandon()
        second = _one_pass(source_or_path, out, kw, verdict.other, "loop", progress, wording, revised=True)
        if second.error is not None:
            second.writer.discard()
            if on_stop is not None:
                on_stop(kept, first.writer.rows, second.error)
            raise second.error
        first = second
    return _finished(first, track, on_stop, wording)


@dataclass
class _Pass:
    """One pass over the loop: its rows streamed to ``writer``, not finished yet."""

    writer: CineCsvWriter
    series: CineSeries
    warnings: list
    direction: LoopDirection | None
    error: BaseException | None = None


def _one_pass(source, out, kw: dict, rise: str | None, rise_source: str, progress, wording,
              *, revised: bool = False) -> _Pass:
    with analyse_cine(source, rise=rise, rise_source=rise_source, **kw) as run:
        writer = CineCsvWriter(out)
        series = CineSeries()
        counting = progress is not None
        try:
            if counting:
                progress.start(run.n_frames)
            for fr in run:
                fr = fr.worded(wording)
                writer.write(fr)
                series.append(fr)
                if counting:
                    progress.step(fr)
        except BaseException as exc:  # kept and re-raised by the caller
            return _Pass(writer, series, list(run.warnings), None, exc)
        finally:
            if counting:
                progress.done()
        direction = run_direction(run, series, revised=revised)
        return _Pass(writer, series, list(run.warnings), direction)


def _stopped(done: _Pass, on_stop):
    # A run that failed before its first frame leaves no file (and `out` as it was).
    kept = done.writer.abandon(keep_empty=False)
    if on_stop is not None:
        on_stop(kept, done.writer.rows, done.error)
    raise done.error


def _finished(done: _Pass, track: bool, on_stop, wording=None) -> CineCsv:
    warnings = list(done.warnings)
    d = done.direction
    if d is not None:
        warnings += d.warnings
        if d.flip:  # frames that cannot be read again: say so, do not flip silently
            warnings.append(f"most frames ({d.frames_against} of {d.frames_measured}) look as if their fascicles "
                            f"rise to the {d.other}, against the first frame: give `rise` {d.other} if they do")
    sparse = too_sparse(done.series) if track else None
    if sparse is not None:
        warnings.append(sparse)
    if wording is not None:
        warnings = [wording(w) for w in warnings]
    try:
        tracked = track_series(done.series) if track and len(done.series) and sparse is None else None
        path = done.writer.finish(tracked, run_warnings=tuple(warnings), rise_undecided=d is None or not d.decided)
    except BaseException as exc:
        done.error = exc
        _stopped(done, on_stop)
    return CineCsv(path, done.writer.rows, done.series, tracked, tuple(warnings), d)
