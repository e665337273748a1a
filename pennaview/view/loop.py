"""A loop measured in the background, as ``pennaview cine`` measures it, while the page is open.

:class:`LoopAnalysis` runs :func:`pennaview.cine.stream.analyse_cine` (the same streaming,
bounded-memory analysis as ``cine``: a reference frame, worker processes, results in frame
order) in a thread and keeps, per finished frame, only what the page and the exports need:
its JSON record for the page (values, warnings, overlay geometry; a few hundred bytes), its
``cine`` CSV row, and the few numbers the tracker smooths (:class:`~pennaview.cine.series.CineSeries`).
No whole measurement is kept: the overlay PNG and the detected segments of a frame the page
shows are measured again exactly as the run measured it (:meth:`LoopAnalysis.measure_frame`: its
region, scale, direction and reference frame), with the segments the run does not keep. A new
region or direction stops the run and starts another (a new ``generation``).
"""

from __future__ import annotations

import copy
import csv
import io
import json
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from pennaview.cine.series import CineSeries, TrackedSeries, track_series
from pennaview.cine.direction import can_read_again, run_direction
from pennaview.cine.stream import FrameResult, analyse_cine, usable_reference
from pennaview.cine.table import CineCsvWriter, frame_row
from pennaview.measurement.result import Measurement
from pennaview.types import Roi
from pennaview.view.geometry import measurement_view

__all__ = ["LoopAnalysis", "frame_record"]

# While frames arrive, the series is tracked again only after this many times what tracking it
# last cost (smoothing 10,000 frames takes seconds): at most a tenth of a core goes to it.
_TRACK_DUTY = 10.0


def frame_record(fr: FrameResult) -> dict:
    """The page's record of one frame: ``frame``, ``time_s``, ``m`` (or ``None``), ``warnings``.

    Parameters
    ----------
    fr : FrameResult
        One frame of a :func:`~pennaview.cine.stream.analyse_cine` run.

    Returns
    -------
    dict
        ``frame`` (int), ``time_s`` (float or ``None``), ``m``:
        :func:`~pennaview.view.geometry.measurement_view` of the frame's measurement without
        its segments and its ``warnings`` key (``None`` when the frame was not measured), and
        ``warnings``: the frame's and its measurement's warnings (``FrameResult.all_warnings``),
        as a list.

    Examples
    --------
    >>> frame_record(FrameResult(4, 0.16, None, ("frame 4: unreadable",)))
    {'frame': 4, 'time_s': 0.16, 'm': None, 'warnings': ['frame 4: unreadable']}
    """
    m = None if fr.measurement is None else measurement_view(fr.measurement, segments=False)
    if m is not None:
        del m["warnings"]  # the frame's warnings, the measurement's among them, are below
    return {"frame": int(fr.index), "time_s": fr.time_s, "m": m, "warnings": list(fr.all_warnings)}


@dataclass(frozen=True)
class _HowMeasured:
    """How a pass measures its frames (:func:`~pennaview.cine.stream.analyse_cine`): the frames up
    to the reference frame alone, with the pass's direction; the later ones with the reference
    frame's measurement as their prior and the loop's direction."""

    roi: Roi
    scale_source: str | None
    reference: int
    prior: Measurement | None
    rise: str | None
    rise_source: str
    first_rise: str | None
    first_rise_source: str


class LoopAnalysis:
    """Measure every frame of a loop in a background thread; read what is done at any time.

    Parameters
    ----------
    path : Path
        The loop (any input ``cine`` reads).
    roi : Roi or None
        Region of every frame; ``None``: the field found on the first frame.
    rise : {'right', 'left'} or None
        Direction, or ``None`` to detect it.
    fps_hz, mm_per_px : float or None
        As ``cine``'s ``--fps`` and ``--mm-per-px``.
    workers : int
        Processes measuring frames.
    generation : int
        This run's number (the page discards records of an older one).
    wording : callable, optional
        Applied to every warning, the frames' and the run's (the command line's ``option_words``).

    Attributes
    ----------
    path : Path
    roi, rise, fps_hz, mm_per_px, workers
        As given.
    generation : int
        As given, plus 1 once the loop is measured again the other way (most frames lean
        against the first frame's direction, as ``cine`` decides it): the records so far are
        dropped and the run starts over.
    n_frames : int or None
        The loop's frames, once the run has opened it (``None`` before, or when the container
        does not say).
    warnings : list of str
        The run's own warnings (source, direction), set when it has finished.
    error : str or None
        Why the run stopped early, on one line; the frames done stay readable.
    done : bool
        The run has ended (finished, stopped or failed).

    Notes
    -----
    ``len(analysis)`` is the number of frames done (records kept), in frame order from 0.
    """

    def __init__(self, path: Path, *, roi: Roi | None, rise: str | None, fps_hz: float | None,
                 mm_per_px: float | None, workers: int = 2, generation: int = 0,
                 wording: Callable[[str], str] | None = None) -> None:
        self.path = Path(path)
        self._wording = wording  # the warnings in the command line's words
        self.roi, self.rise, self.fps_hz, self.mm_per_px = roi, rise, fps_hz, mm_per_px
        self.workers = workers
        self.generation = generation
        self.n_frames: int | None = None
        self.warnings: list[str] = []
        self.error: str | None = None
        self.done = False
        self._records: list[bytes] = []
        self._rows: list[str] = []  # CSV lines, one string each (a list of cells costs much more)
        self._series = CineSeries()
        self._how: _HowMeasured | None = None
        self._tracked: tuple[int, TrackedSeries] | None = None
        self._tracked_next_s = 0.0
        self._track_lock = threading.Lock()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"pennaview-view-loop-{generation}", daemon=True)

    def start(self) -> "LoopAnalysis":
        """Start the run in its (daemon) thread; once only.

        Returns
        -------
        LoopAnalysis
            ``self``, for ``LoopAnalysis(...).start()``.

        Raises
        ------
        RuntimeError
            Started already.
        """
        self._thread.start()
        return self

    def _run(self) -> None:
        try:
            flip = self._pass(self.rise, "given", revised=False)
            if flip is not None:
                # most frames lean against the first frame's direction: measured again the other
                # way, as `pennaview cine` does; the page sees a new generation and starts over
                with self._lock:
                    self._records, self._rows, self._series = [], [], CineSeries()
                    self._how = None
                    self._tracked = None
                    self.generation += 1
                self._pass(flip, "loop", revised=True)
        except Exception as exc:  # shown on the page; the frames done stay
            self.error = " ".join(str(exc).split()) or type(exc).__name__
        finally:
            self.done = True

    def _pass(self, rise: str | None, rise_source: str, *, revised: bool) -> str | None:
        """One pass over the loop; the other direction when it should be measured again that way."""
        with analyse_cine(self.path, roi=self.roi, fps_hz=self.fps_hz, mm_per_px=self.mm_per_px,
                          workers=self.workers, rise=rise, rise_source=rise_source) as run:
            self.n_frames = run.n_frames
            for fr in run:
                if self._stop.is_set():
                    return None
                if self._how is None and run.rise is not None:
                    # the reference frame: the run's direction and prior are fixed from here on
                    m = fr.measurement
                    how = _HowMeasured(run.roi, run.scale_source, fr.index, m if usable_reference(m) else None,
                                       run.rise, run.rise_source, rise, rise_source)
                    with self._lock:
                        self._how = how
                self._add(fr)
            with self._lock:
                d = run_direction(run, self._series, revised=revised)
            if d is not None and d.flip and can_read_again(self.path):
                return d.other
            self.warnings = [w if self._wording is None else self._wording(w)
                             for w in list(run.warnings) + (list(d.warnings) if d is not None else [])]
            return None

    def _add(self, fr: FrameResult) -> None:
        fr = fr.worded(self._wording)
        record = json.dumps(frame_record(fr), allow_nan=False, separators=(",", ":")).encode()
        with self._lock:
            self._records.append(record)
            self._rows.append(_csv_line(frame_row(fr)))
            self._series.append(fr)

    def stop(self, timeout_s: float = 10.0) -> None:
        """Stop after the frame in hand; the worker pool and the source are released.

        The frames done stay readable. Safe to call more than once, or before :meth:`start`.

        Parameters
        ----------
        timeout_s : float
            Longest wait for the run's thread to end, seconds (it is a daemon thread: one
            still running past that does not keep the process alive).
        """
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)

    def wait(self, timeout_s: float | None = None) -> bool:
        """Wait for the run to end.

        Parameters
        ----------
        timeout_s : float or None
            Longest wait, seconds; ``None``: as long as it takes.

        Returns
        -------
        bool
            ``True`` when the run's thread has ended.

        Raises
        ------
        RuntimeError
            The run was not started (:meth:`start`).
        """
        self._thread.join(timeout_s)
        return not self._thread.is_alive()

    def __len__(self) -> int:
        return len(self._records)

    def records_json(self, since: int = 0) -> bytes:
        """The records of frames ``since`` onwards, as one JSON array.

        Parameters
        ----------
        since : int
            The first record wanted: the number the caller has already (records come in frame
            order from frame 0, one per frame; a negative value counts as 0).

        Returns
        -------
        bytes
            UTF-8 JSON ``[record, ...]`` of :func:`frame_record` objects (``[]`` when none).
        """
        with self._lock:
            part = self._records[max(0, since):]
        return b"[" + b",".join(part) + b"]"

    def measure_frame(self, index: int, pixels: np.ndarray) -> Measurement | None:
        """Frame ``index`` (its ``pixels``) measured again exactly as this run measured it, with
        the fascicle segments the run does not keep: what the page shows of that frame.

        The run's region, scale and reference frame are used: a frame after the reference frame
        is measured with the reference frame's measurement as its prior and the loop's
        direction; the others alone, with the direction the pass was given (detected when none).

        Parameters
        ----------
        index : int
            0-based frame number.
        pixels : ndarray, shape (rows, cols)
            That frame, grey float in 0..1 (:meth:`FrameReader.pixels
            <pennaview.view.frames.FrameReader.pixels>`).

        Returns
        -------
        Measurement or None
            ``None`` while the frame is not done (or the reference frame is not reached yet),
            or when the run has no measurement of it.
        """
        from pennaview.measurement import measure

        with self._lock:
            how = self._how
            record = self._records[index] if 0 <= index < len(self._records) else None
        if how is None or record is None:
            return None
        r = json.loads(record)
        if r["frame"] != index or r["m"] is None:
            return None
        later = index > how.reference
        rise = how.rise if later else how.first_rise
        rise_source = how.rise_source if later else how.first_rise_source
        extra = {} if rise is None else {"rise": rise, "rise_source": rise_source}
        m = measure(pixels, roi=how.roi, mm_per_px=r["m"]["mm_per_px"], prior=how.prior if later else None,
                    scale_source=how.scale_source, **extra)
        if index == how.reference and how.first_rise is None:
            m = replace(m, rise_source="loop")  # the reference frame's direction became the loop's
        return m.worded(self._wording)

    def tracked(self) -> TrackedSeries | None:
        """The tracked series of the frames done so far.

        While the run goes on, an earlier (shorter) tracking is returned until tracking again is
        due (:data:`_TRACK_DUTY`); once the run is done, the complete one.

        Returns
        -------
        TrackedSeries or None
            One value per frame tracked (:func:`~pennaview.cine.series.track_series`; possibly
            fewer than ``len(self)`` while the run goes on); ``None`` before the first frame is
            done.
        """
        with self._track_lock:  # one tracking at a time
            with self._lock:
                n, done = len(self._series), self.done
                last = self._tracked
                if n == 0:
                    return None
                if last is not None and (last[0] == n or (not done and time.monotonic() < self._tracked_next_s)):
                    return last[1]
                series = copy.deepcopy(self._series)  # tracked outside the lock: frames keep coming
            t0 = time.monotonic()
            tr = track_series(series)
            cost = time.monotonic() - t0
            with self._lock:
                self._tracked = (n, tr)
                self._tracked_next_s = time.monotonic() + _TRACK_DUTY * cost
            return tr

    def csv_bytes(self) -> bytes:
        """The ``pennaview cine`` CSV of the frames done: tracked values merged in once finished.

        Returns
        -------
        bytes
            UTF-8 CSV, the columns ``pennaview cine --out x.csv`` writes; while the run goes on
            the raw values only, once it is done the tracked ones and the run's warnings too.
        """
        done = self.done
        with self._lock:
            rows = list(self._rows)
        tracked = self.tracked() if done else None
        if tracked is not None and len(tracked.fascicle_angle_deg) != len(rows):
            tracked = None
        with tempfile.TemporaryDirectory(prefix="pennaview-view-") as tmp:
            out = Path(tmp) / "results.csv"
            writer = CineCsvWriter(out)
            for row in csv.reader(io.StringIO("".join(rows))):
                writer.write_row(row)
            writer.finish(tracked, run_warnings=tuple(self.warnings) if done else ())
            return out.read_bytes()



def _csv_line(cells: list[str]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(cells)
    return buf.getvalue()
