"""Streaming per-frame analysis of a cine loop, in order, on several cores, in bounded memory.

How a loop is analysed (:func:`analyse_cine`):

1. **Reference frame.** The first readable frame fixes the region (``roi`` if given, else the
   ultrasound field found on it, kept for every frame) and is measured fully, with no prior.
2. **Prior for the rest.** The reference measurement (its region, aponeurosis positions and
   angle) is the ``prior`` of every later frame, and its direction (unless ``rise`` is given) is
   the loop's: every frame is measured with it (:mod:`pennaview.cine.direction`). Chaining each frame's result
   into the next would serialise the loop (frame *k* could not start before *k-1* ended) and
   would let one bad frame mislead all that follow; a single good reference keeps the frames
   independent, so they run in parallel, and the temporal smoother
   (:mod:`pennaview.cine.tracking`) then does what a frame-to-frame prior would do, forward and
   backward, without drift. If the first frames cannot be measured, the first one that can
   becomes the reference (frames before it are measured alone).

   Measured (13 Dec 2026, the measurement of that day): on the 17 real ``vl-ge-logiq``
   9-frame series, mean absolute difference from the observers, single-frame / tracked:
   no prior 1.53 / 1.30 deg, reference prior 1.52 / 1.32 deg, chained prior 1.49 / 1.28 deg;
   on a 90-frame phantom loop all three gave 0.341 / 0.334 deg. Chaining buys at most a few
   hundredths of a degree and costs the second core, so the reference prior is used.
3. **Parallel, ordered, bounded.** Later frames go to a pool of ``workers`` processes in chunks
   of ``chunk_frames``; at most ``max_in_flight`` chunks are queued, so memory does not grow with
   the loop, and results come back in frame order. Only the region of each frame travels to a
   worker (the measurement reads nothing outside it), through a ring of shared-memory slots.
4. **Image motion.** With ``flow`` (the default), each frame also gets the deformation of the
   muscle band from the frame before (:attr:`FrameResult.motion`, :mod:`pennaview.cine.flow`),
   computed in the worker that measures it: a worker keeps the working image of each frame it
   measured for the next one, and each chunk carries the working image of the frame before its
   first (made here once per chunk, so only a small 8-bit image travels). The band is the
   frame's own aponeuroses' (the reference frame's when its own are missing). The tracking
   uses it (:mod:`pennaview.cine.series`); measured cost about 3-4 ms a frame of one core at
   a real recording's size (DIS flow 1-2 ms, the working image 0.5-1.5 ms, the fit and its
   check the rest).
5. **Never stop for one frame.** A frame that cannot be read or measured yields a
   :class:`FrameResult` with ``measurement=None`` and a warning; a source that ends early adds a
   run warning (:attr:`CineRun.warnings`). If a worker process dies, the frames it held get a
   warning and the rest of the loop is measured in this process.

Processes versus threads: the measurement is numpy/OpenCV work on a small working image with
much pure Python and many small-array numpy calls in between, which hold the GIL: two threads
measuring the same frames were no faster than one (measured: 14-15 ms a frame against 12-13 ms
serially), while processes share nothing. Processes cost the main process about 1 ms a frame
more (the shared-memory copy and the results coming back). End to end on the 600-frame
480x560 loop of ``scripts/benchmark_cine.py`` (2 cores, shared with other jobs): two processes
110-130 frames/s, two threads 77-80, one process 71-78. ``parallel=Parallel.THREADS``
remains available.

Workers are forked (where the platform can) when the run starts, before the source is opened,
with OpenCV set to one thread around the fork: every worker is one core's worth of work, and
calling ``cv2.setNumThreads`` inside a forked child can deadlock (seen in testing).
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import enum
import multiprocessing
import os
import signal
from concurrent.futures import BrokenExecutor, Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from pennaview.arguments import as_roi, check_stack, choice, frame_rate, in_memory_loop
from pennaview.cine.flow import FlowParams, FrameMotion, WorkingImage, frame_motion, working_image
from pennaview.detection.field import PROBE_STRIP_PX
from pennaview.errors import ArgumentError, PennaviewError, RoiError
from pennaview.measurement.result import Measurement
from pennaview.types import Roi, check_mm_per_px

__all__ = ["Parallel", "FrameResult", "CineRun", "analyse_cine", "usable_reference"]

# A frame must yield a usable measurement among the first frames to serve as reference.
_MAX_REFERENCE_TRIES = 10


class Parallel(str, enum.Enum):
    """How frames are spread over cores.

    Attributes
    ----------
    PROCESSES
        Worker processes, fed the region through shared memory (the faster, the default).
    THREADS
        Worker threads in this process (the measurement holds the GIL much of the time).

    Examples
    --------
    >>> Parallel("threads") is Parallel.THREADS, Parallel.PROCESSES.value
    (True, 'processes')
    """

    PROCESSES = "processes"
    THREADS = "threads"


@dataclass(frozen=True)
class FrameResult:
    """The analysis of one frame.

    Attributes
    ----------
    index : int
        Frame number in the source, from 0.
    time_s : float or None
        Frame time, seconds (the source's own timestamps, else ``index / fps``); ``None`` only
        when the source could not say.
    measurement : Measurement or None
        ``None`` when the frame could not be read or measured.
    warnings : tuple of str
        Frame-level problems (unreadable, measurement failed); the measurement's own warnings
        are in ``measurement.warnings``. :attr:`all_warnings` joins both.
    motion : FrameMotion or None
        The image motion from the previous frame to this one (:mod:`pennaview.cine.flow`);
        ``None`` for the first frame, after a frame that could not be read, or without flow.

    Examples
    --------
    A frame that could not be read:

    >>> fr = FrameResult(3, 0.1, None, ("frame 3: unreadable",))
    >>> fr.measurement is None, fr.all_warnings
    (True, ('frame 3: unreadable',))
    """

    index: int
    time_s: float | None
    measurement: Measurement | None
    warnings: tuple[str, ...] = ()
    motion: FrameMotion | None = dataclasses.field(default=None, compare=False)

    @property
    def all_warnings(self) -> tuple[str, ...]:
        """The measurement's warnings, then the frame's own."""
        own = self.measurement.warnings if self.measurement is not None else ()
        return tuple(own) + tuple(self.warnings)

    def worded(self, wording: Callable[[str], str] | None) -> "FrameResult":
        """The frame with each warning, its measurement's too, passed through ``wording``.

        Parameters
        ----------
        wording : callable or None
            As for :meth:`Measurement.worded <pennaview.measurement.result.Measurement.worded>`;
            None keeps the frame as it is.

        Returns
        -------
        FrameResult
            A copy; ``self`` for None.
        """
        if wording is None:
            return self
        m = self.measurement.worded(wording) if self.measurement is not None else None
        return dataclasses.replace(self, measurement=m, warnings=tuple(wording(w) for w in self.warnings))


@dataclass(frozen=True)
class _Context:
    """What every worker needs besides the pixels; small, sent with each chunk."""

    roi: Roi
    mm_per_px: float | None
    prior: Measurement | None
    params: Any
    measure_fn: Callable | None
    rise: str | None = None
    rise_source: str = "given"
    scale_source: str | None = None
    flow: FlowParams | None = None


class CineRun:
    """An open, running analysis: an iterator of :class:`FrameResult` in frame order.

    Use it as a context manager (or call :meth:`close`) so the source and the worker pool are
    released when the caller stops early.

    Attributes
    ----------
    n_frames : int or None
        Frames the source announces (``None`` when unknown).
    frame_rate_hz : float or None
        The source's nominal rate (its own, else ``fps_hz``; a loop in memory: ``fps_hz``).
    kind : str
        The source's kind (video, dicom, tiff, folder), from the frame reader.
    roi : Roi or None
        The region analysed in every frame; known once the first frame is read.
    mm_per_px : float or None
        Scale used (the given one, else the source's, else the depth ruler read off the first
        frame of a screen recording); known once the first frame is read.
    scale_source : str or None
        Where ``mm_per_px`` came from (``given``, ``dicom``, ``file``, ``ruler``).
    rise : str or None
        The fascicles' direction every frame is measured with (``"right"``/``"left"``): the
        given one, else the reference frame's (see :func:`analyse_cine`); known once the
        reference frame is measured.
    rise_source : str
        ``"given"`` or ``"loop"``.
    warnings : list of str
        Run-level warnings (a truncated source, a field not found).

    Examples
    --------
    >>> from pennaview.phantom import make_phantom
    >>> loop = np.stack([make_phantom(shape=(240, 280), thickness_px=120, fascicle_angle_deg=a, seed=1).pixels
    ...                  for a in (18.0, 20.0)])  # (frames, rows, cols)
    >>> with analyse_cine(loop, fps_hz=10.0, workers=1) as run:
    ...     results = list(run)
    ...     print(run.rise, run.rise_source, run.roi is not None)
    right loop True
    >>> [(fr.index, fr.time_s, round(float(np.degrees(fr.measurement.fascicle_angle_rad)))) for fr in results]
    [(0, 0.0, 18), (1, 0.1, 20)]
    """

    def __init__(self, gen_factory, source, *, owns_source: bool, executor: Executor | None,
                 n_slots: int = 0):
        self._source = source
        self._owns_source = owns_source
        self._executor = executor
        self.n_frames: int | None = getattr(source, "n_frames", None)
        self.frame_rate_hz: float | None = getattr(source, "frame_rate_hz", None)
        kind = getattr(source, "kind", "")
        self.kind: str = str(getattr(kind, "value", kind))
        self.roi: Roi | None = None
        self.mm_per_px: float | None = None
        self.rise: str | None = None
        self.rise_source: str = "loop"
        self.scale_source: str | None = None
        self.warnings: list[str] = list(getattr(source, "warnings", ()))  # e.g. an fps_hz overridden
        self._slots: _Slots | None = None
        self._broken = False
        self._n_slots = n_slots
        self._gen = gen_factory(self)

    def __iter__(self) -> "CineRun":
        return self

    def __next__(self) -> FrameResult:
        return next(self._gen)

    def close(self) -> None:
        """Stop: cancel queued frames, shut the pool down, close the source."""
        try:
            self._gen.close()
        finally:
            if self._executor is not None:
                self._executor.shutdown(wait=True, cancel_futures=True)
                self._executor = None
            if self._slots is not None:
                self._slots.close()  # after the workers stopped reading it
                self._slots = None
            if self._owns_source and self._source is not None:
                exit_ = getattr(self._source, "__exit__", None)
                if exit_ is not None:
                    exit_(None, None, None)
                self._source = None

    def __enter__(self) -> "CineRun":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def analyse_cine(
    source_or_path,
    *,
    roi: Roi | str | None = None,
    fps_hz: float | None = None,
    mm_per_px: float | None = None,
    workers: int = 2,
    parallel: Parallel | str = Parallel.PROCESSES,
    chunk_frames: int = 4,
    max_in_flight: int | None = None,
    params=None,
    measure_fn: Callable | None = None,
    rise: str | None = None,
    rise_source: str = "given",
    flow: FlowParams | None = FlowParams(),
) -> CineRun:
    """Analyse every frame of a cine loop, streaming results in frame order.

    Parameters
    ----------
    source_or_path : str, Path, FrameSource or ndarray
        A video, multi-frame DICOM, TIFF stack or frame folder (opened with
        :func:`pennaview.io.frames.open_frames`), an already open frame source (an iterable
        of frames with ``index``, ``time_s``, ``image``, ``error``; left open), or a loop in
        memory: an array ``(frames, rows, cols)`` or a list of 2-D arrays or Images
        (:func:`pennaview.io.frames.array_frames`; times from ``fps_hz``).
    roi : Roi, "X,Y,W,H" or four integers, optional
        Region analysed in every frame; default: the ultrasound field of the first frame.
    fps_hz : float, optional
        Frame rate used when the source has no timestamps (required for a loop in memory).
    mm_per_px : float, optional
        Scale; overrides the source's.
    workers : int
        Worker processes (or threads); 1 analyses in this process.
    parallel : Parallel
        ``processes`` (default) or ``threads``.
    chunk_frames : int
        Frames sent to a worker at a time.
    max_in_flight : int, optional
        Chunks queued at most (default ``2 * workers``); bounds memory.
    params : MeasureParams, optional
        Measurement options (default: the measurement's defaults).
    measure_fn : callable, optional
        Replacement for :func:`pennaview.measurement.measure`, called with its keywords but
        ``segments`` (must be picklable, i.e. a module-level function, for ``processes``). The
        default measures without the overlay-only fascicle segments (``segments=False``).
    rise : {'right', 'left'}, optional
        The fascicles' direction when the user knows it: every frame is measured with it
        (``rise_source`` ``"given"``). Default: one direction for the loop
        (:mod:`pennaview.cine.direction`): the reference frame's own, with which every frame is
        measured (``rise_source`` ``"loop"``); each frame's ``direction_evidence`` says how its
        texture leans, and :func:`pennaview.cine.run.write_cine_csv` measures the loop again the
        other way when most frames lean against it.
    rise_source : {'given', 'loop'}
        How a given ``rise`` was decided: by the user, or for this loop by an earlier pass.
    flow : FlowParams or None
        How the image motion between consecutive frames is measured (each frame's
        :attr:`FrameResult.motion`, used by the tracking); ``None`` measures none.

    Returns
    -------
    CineRun
        Iterator of :class:`FrameResult`, one per frame, in order.

    Raises
    ------
    TimingError
        The source has no timestamps (a loop in memory has none) and ``fps_hz`` was not given.
    ArgumentError
        ``fps_hz``, ``mm_per_px``, ``rise`` or ``parallel`` out of range, or
        ``source_or_path`` an array that is not ``(frames, rows, cols)``.
    TypeError
        ``roi`` or ``source_or_path`` of the wrong kind.
    ImageReadError, UnsupportedFormatError
        The input cannot be opened.

    Examples
    --------
    >>> with analyse_cine("loop.avi", fps_hz=30) as run:  # doctest: +SKIP
    ...     for fr in run:
    ...         print(fr.index, fr.time_s, fr.measurement and fr.measurement.fascicle_angle_rad)
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"`workers` must be a positive integer, got {workers!r}")
    if not isinstance(chunk_frames, int) or chunk_frames < 1:
        raise ValueError(f"`chunk_frames` must be a positive integer, got {chunk_frames!r}")
    if max_in_flight is None:
        max_in_flight = 2 * workers
    if not isinstance(max_in_flight, int) or max_in_flight < 1:
        raise ValueError(f"`max_in_flight` must be a positive integer, got {max_in_flight!r}")
    check_stack(source_or_path, "source_or_path")
    in_memory = in_memory_loop(source_or_path)
    fps_hz = frame_rate(fps_hz, needed_by="a loop in memory" if in_memory else None)
    mm_per_px = check_mm_per_px(mm_per_px)
    roi = as_roi(roi)
    if rise is not None and str(rise) not in ("right", "left"):
        raise ArgumentError(f"`rise` must be 'right' or 'left', got {rise!r}")
    if rise_source not in ("given", "loop"):
        raise ValueError(f"`rise_source` must be 'given' or 'loop', got {rise_source!r}")
    parallel = choice(Parallel, parallel, "parallel")
    if not in_memory and not isinstance(source_or_path, (str, os.PathLike)) and not hasattr(source_or_path, "__iter__"):
        raise TypeError(f"`source_or_path` must be a path, a (frames, rows, cols) array or a frame source, "
                        f"got {type(source_or_path).__name__}")
    if params is None:
        from pennaview.measurement.params import MeasureParams

        params = MeasureParams()

    # Start the pool before opening the source: forked workers then copy a process that holds
    # no decoder threads or open video handles.
    executor = _make_executor(parallel, workers) if workers > 1 else None
    if in_memory:
        from pennaview.io.frames import array_frames  # a loop in memory (a notebook's stack)

        source_or_path = array_frames(source_or_path, fps_hz=fps_hz, mm_per_px=mm_per_px)
    try:
        if isinstance(source_or_path, (str, os.PathLike)):
            from pennaview.io.frames import open_frames

            cm = open_frames(Path(source_or_path), fps_hz=fps_hz)
            source = cm.__enter__()
            owns = True
        else:
            source, owns = source_or_path, False
    except BaseException:
        if executor is not None:
            executor.shutdown(wait=False, cancel_futures=True)
        raise

    def factory(run: CineRun):
        return _results(run, source, roi=roi, mm_per_px=mm_per_px, params=params,
                        rise=None if rise is None else str(rise), rise_source=rise_source, measure_fn=measure_fn, executor=executor, parallel=parallel,
                        chunk_frames=chunk_frames, max_in_flight=max_in_flight, flow=flow)

    # Frames in flight at most: the queued chunks plus the one being filled.
    n_slots = (max_in_flight + 1) * chunk_frames if executor is not None else 0
    run = CineRun(factory, source, owns_source=owns, executor=executor, n_slots=n_slots)
    if in_memory:  # a list of frames announces nothing: its length, and the rate of its times
        run.n_frames, run.frame_rate_hz = len(source), fps_hz
    return run


# --------------------------------------------------------------------------------------------
# the stream


def _results(run: CineRun, source, *, roi, mm_per_px, params, rise, rise_source, measure_fn, executor,
             parallel, chunk_frames, max_in_flight, flow=None) -> Iterator[FrameResult]:
    frames = _guarded(iter(source), run)
    if rise is not None:  # known from the start, even when no frame can be the reference
        run.rise, run.rise_source = rise, rise_source
    ctx: _Context | None = None
    tries = 0
    pending: collections.deque[tuple[Future, list]] = collections.deque()
    chunk: list = []
    # The working image of the last frame measured here, or of the last frame of the last chunk
    # sent: the flow of a chunk's first frame needs the frame before it (in another chunk).
    prev: WorkingImage | None = None
    chunk_prev: WorkingImage | None = None
    try:
        for frame in frames:
            if frame.image is None or frame.error is not None:
                why = frame.error or "the frame could not be read"
                fail = FrameResult(frame.index, _time(frame.time_s), None, (f"frame {frame.index}: {why}",))
                if ctx is None or not pending and not chunk:
                    yield fail
                else:
                    chunk.append(fail)  # keep its place in the order
                continue

            if ctx is None:
                # Reference frame: fix the region and scale, measure fully, in this process.
                if run.roi is None:
                    run.roi = _region(run, frame, roi)
                if tries == 0:
                    _set_scale(run, mm_per_px, frame, source)
                result, prev = _measure_moving(
                    frame.index, frame.time_s, frame.image.pixels,
                    _Context(run.roi, run.mm_per_px, None, params, measure_fn, rise, rise_source,
                             run.scale_source, flow), prev)
                tries += 1
                if usable_reference(result.measurement) or tries >= _MAX_REFERENCE_TRIES:
                    prior = result.measurement if usable_reference(result.measurement) else None
                    loop_rise, loop_source = rise, rise_source
                    if loop_rise is None:
                        # one direction for the loop: the reference frame's, for every frame
                        loop_rise = prior.fascicles_rise.value if prior is not None else "right"
                        loop_source = "loop"
                        if result.measurement is not None:
                            result = dataclasses.replace(
                                result, measurement=dataclasses.replace(result.measurement, rise_source="loop"))
                    run.rise, run.rise_source = loop_rise, loop_source
                    ctx = _Context(run.roi, run.mm_per_px, prior, params, measure_fn, loop_rise, loop_source,
                                   run.scale_source, flow)
                yield result
                continue

            frame_ctx = ctx
            frame_mm = _scale(mm_per_px, frame, source) or run.mm_per_px  # a ruler's holds for all
            if frame_mm != ctx.mm_per_px:
                frame_ctx = dataclasses.replace(ctx, mm_per_px=frame_mm)
            if executor is None or run._broken:
                result, prev = _measure_moving(frame.index, frame.time_s, frame.image.pixels, frame_ctx, prev)
                yield result
                continue
            if not chunk:
                chunk_prev = prev
            chunk.append((frame.index, _time(frame.time_s), _pack(run, frame.image.pixels, ctx.roi, parallel),
                          frame_ctx))
            if len(chunk) >= chunk_frames:
                pending.append(_submit(executor, chunk, run, chunk_prev))
                chunk = []
                # the next chunk's first frame moves from this one (its region, once, here)
                prev = _working(frame.index, frame.image.pixels, ctx)
                # Yield whatever is finished at the head; block only when the queue is full.
                while pending and (len(pending) >= max_in_flight or pending[0][0].done()):
                    yield from _collect(pending.popleft(), run)
        if chunk:
            pending.append(_submit(executor, chunk, run, chunk_prev))
            chunk = []
        while pending:
            yield from _collect(pending.popleft(), run)
        truncated = getattr(source, "truncated", None)  # a video shorter than its header says
        if truncated and truncated not in run.warnings:
            run.warnings.append(truncated)
    finally:
        for fut, _ in pending:
            fut.cancel()



def _guarded(frames, run: CineRun):
    """The source's frames; a read error that ends the source becomes a run warning."""
    last = -1
    while True:
        try:
            frame = next(frames)
        except StopIteration:
            return
        except (PennaviewError, OSError, ValueError) as exc:
            run.warnings.append(f"the input could not be read after frame {last}: {exc}")
            return
        last = frame.index
        yield frame


def _submit(executor: Executor, chunk: list, run: CineRun,
            prev: WorkingImage | None = None) -> tuple[Future | _Done, list]:
    """Send the measurable frames of a chunk (with the working image of the frame before its
    first, for the flow); failed-read placeholders stay here, in place."""
    work = [item for item in chunk if not isinstance(item, FrameResult)]
    if not work:
        return _Done(), chunk
    if run._broken:
        # The pool is gone: measure here (regions rebuilt from their tokens), keeping the order.
        return _Done(_measure_chunk(work, prev)), chunk
    try:
        return executor.submit(_measure_chunk, work, prev), chunk
    except BrokenExecutor:
        run._broken = True
        run.warnings.append("a worker process stopped; the rest was measured in one process")
        return _Done(_measure_chunk(work, prev)), chunk


class _Done:
    """A finished future: chunks of unreadable frames only, or measured in this process."""

    def __init__(self, results: list | None = None) -> None:
        self._results = results or []

    def done(self) -> bool:
        return True

    def result(self):
        return self._results

    def cancel(self) -> bool:
        return False


def _collect(entry, run: CineRun) -> Iterator[FrameResult]:
    fut, chunk = entry
    try:
        measured = iter(fut.result())
    except BrokenExecutor as exc:
        # A worker died (killed, out of memory, a crash in native code). Its frames get a
        # warning; this and later frames are measured here, in this process, from now on.
        if not run._broken:
            run.warnings.append(f"a worker process stopped ({exc}); the rest was measured in one process")
        run._broken = True
        measured = iter([
            FrameResult(item[0], item[1], None, (f"frame {item[0]}: not measured, its worker process stopped",))
            for item in chunk if not isinstance(item, FrameResult)
        ])
    if run._slots is not None:
        for item in chunk:
            if not isinstance(item, FrameResult):
                run._slots.release(item[2])
    for item in chunk:
        yield item if isinstance(item, FrameResult) else next(measured)


def _time(t) -> float | None:
    return None if t is None else float(t)


def usable_reference(m: Measurement | None) -> bool:
    """Whether a frame's measurement can serve the later frames as their reference (prior).

    Parameters
    ----------
    m : Measurement or None

    Returns
    -------
    bool
        It has a fascicle angle and a quality above 0.
    """
    return m is not None and m.fascicle_angle_rad is not None and m.quality > 0


def _region(run: CineRun, frame, roi: Roi | None) -> Roi:
    from pennaview.detection.field import find_ultrasound_field, region_outside_field

    pixels = frame.image.pixels
    if roi is not None:
        region = roi.validate(pixels.shape)
        # as `pennaview angle` warns of a still: once, on the loop's first frame
        if outside := region_outside_field(pixels, region):
            run.warnings.append(outside)
        return region

    try:
        return find_ultrasound_field(pixels).validate(pixels.shape, automatic=True)
    except (PennaviewError, ValueError) as exc:
        run.warnings.append(f"the ultrasound field was not found on frame {frame.index} ({exc}); "
                            "the whole frame is analysed")
        return Roi.full(pixels.shape)


def _set_scale(run: CineRun, given: float | None, frame, source) -> None:
    """The run's scale and its source: given, else the file's, else the first frame's ruler."""
    from pennaview.measurement.scale import loop_scale

    found = loop_scale(frame.image.pixels, given, own_mm_per_px=_scale(None, frame, source),
                       dicom=run.kind == "dicom")
    run.mm_per_px, run.scale_source = found.mm_per_px, found.source
    run.warnings.extend(found.warnings)


def _scale(given: float | None, frame, source) -> float | None:
    if given is not None:
        return float(given)
    mm = getattr(frame.image, "mm_per_px", None)
    if mm is None:
        mm = getattr(source, "mm_per_px", None)
    return None if mm is None else float(mm)


# --------------------------------------------------------------------------------------------
# the work (runs in the workers)


def _shipped(roi: Roi) -> Roi:
    """The part of a frame a worker measures: the region, and the rows just above it that tell
    whether it begins under the probe (:func:`pennaview.detection.field.starts_at_probe`)."""
    top = max(0, roi.y - PROBE_STRIP_PX)
    return Roi(roi.x, top, roi.w, roi.y + roi.h - top)


def _pack(run: CineRun, pixels: np.ndarray, roi: Roi, parallel: Parallel):
    """What travels to a worker: only the part it measures (:func:`_shipped`), through shared
    memory when it fits a slot."""
    if parallel is Parallel.THREADS:
        return pixels
    crop = pixels[_shipped(roi).slices]
    if run._slots is None and crop.dtype == np.float32:
        run._slots = _Slots(crop.shape, run._n_slots)
    token = run._slots.put(crop, pixels.shape) if run._slots is not None else None
    return token if token is not None else ("copy", np.ascontiguousarray(crop), pixels.shape)


def _unpack(packed, roi: Roi) -> np.ndarray:
    if isinstance(packed, np.ndarray):
        return packed
    if packed[0] == "copy":
        _, crop, shape = packed
    else:
        _, name, slot, crop_shape, shape = packed
        crop = _attached(name, slot, crop_shape)
    # The measurement reads only the region and the rows above it; the rest stays zero.
    full = np.zeros(shape, dtype=np.float32)
    full[_shipped(roi).slices] = crop
    return full


class _Slots:
    """A ring of frame-region buffers in shared memory: a frame travels as a slot number.

    Copying a region into shared memory costs a fraction of pickling it through a pipe
    (measured: about 1 ms a frame less in the main process for a 480x560 region). A slot is
    reused once its chunk's results are back, so memory stays bounded by the number of slots.
    """

    def __init__(self, shape: tuple[int, int], n: int) -> None:
        from multiprocessing.shared_memory import SharedMemory

        self.shape = (int(shape[0]), int(shape[1]))
        self.nbytes = self.shape[0] * self.shape[1] * 4
        self.shm = SharedMemory(create=True, size=max(1, n * self.nbytes))
        self.free = collections.deque(range(n))

    def put(self, crop: np.ndarray, frame_shape: tuple[int, ...]):
        """Copy ``crop`` into a free slot; its token, or None (other shape, or no slot free)."""
        if crop.shape != self.shape or crop.dtype != np.float32 or not self.free:
            return None
        slot = self.free.popleft()
        view = np.ndarray(self.shape, np.float32, buffer=self.shm.buf, offset=slot * self.nbytes)
        view[...] = crop
        return ("shm", self.shm.name, slot, self.shape, tuple(frame_shape))

    def release(self, token) -> None:
        if isinstance(token, tuple) and token[0] == "shm" and token[1] == self.shm.name:
            self.free.append(token[2])

    def close(self) -> None:
        self.shm.close()
        with contextlib.suppress(FileNotFoundError):
            self.shm.unlink()


# Worker side: shared-memory blocks attached once per process, by name.
_ATTACHED: dict = {}


def _attached(name: str, slot: int, shape: tuple[int, int]) -> np.ndarray:
    shm = _ATTACHED.get(name)
    if shm is None:
        from multiprocessing.shared_memory import SharedMemory

        for old in list(_ATTACHED):  # a new run: drop the previous run's block
            _ATTACHED.pop(old).close()
        # Attaching registers the name again with the resource tracker the workers share with
        # the parent (a no-op: it keeps a set); the parent unlinks it when the run closes.
        shm = SharedMemory(name=name)
        _ATTACHED[name] = shm
    nbytes = shape[0] * shape[1] * 4
    return np.ndarray(shape, np.float32, buffer=shm.buf, offset=slot * nbytes)


def _measure_chunk(work: list, prev: WorkingImage | None = None) -> list[FrameResult]:
    out = []
    for index, time_s, packed, ctx in work:
        result, prev = _measure_moving(index, time_s, _unpack(packed, ctx.roi), ctx, prev)
        out.append(result)
    return out


def _working(index: int, pixels: np.ndarray, ctx: _Context) -> WorkingImage | None:
    """A frame's region as the flow sees it, or ``None`` (no flow, or it could not be made)."""
    if ctx.flow is None:
        return None
    try:
        return working_image(pixels, ctx.roi, index=index, params=ctx.flow)
    except Exception:  # noqa: BLE001 - the flow is a help; a frame is measured without it
        return None


def _measure_moving(index: int, time_s: float, pixels: np.ndarray, ctx: _Context,
                    prev: WorkingImage | None) -> tuple[FrameResult, WorkingImage | None]:
    """Measure a frame and the image motion to it from ``prev`` (the frame before, if it is).

    The band whose motion is fitted lies between this frame's own aponeuroses (else the loop's
    reference frame's): the frame pair is tens of milliseconds apart, so either bounds the
    same muscle. Returns the result and this frame's working image (the next frame's ``prev``).
    """
    result = _measure_one(index, time_s, pixels, ctx)
    cur = _working(index, pixels, ctx)
    if cur is None or prev is None or prev.index != index - 1:
        return result, cur
    m = result.measurement
    if m is None or m.superficial is None or m.deep is None:
        m = ctx.prior
    try:
        motion = frame_motion(prev, cur, ctx.roi, superficial=getattr(m, "superficial", None),
                              deep=getattr(m, "deep", None), params=ctx.flow)
    except Exception:  # noqa: BLE001 - the flow is a help; a frame is measured without it
        motion = None
    if motion is not None:
        result = dataclasses.replace(result, motion=motion)
    return result, cur


def _measure_one(index: int, time_s: float, pixels: np.ndarray, ctx: _Context) -> FrameResult:
    fn, extra = ctx.measure_fn, {}
    if fn is None:
        from pennaview.measurement import measure as fn

        # Nothing draws a cine frame's fascicle segments; without them the prior sent with
        # every chunk stays small too.
        extra = {"segments": False, "scale_source": ctx.scale_source}
    if ctx.rise is not None:
        extra["rise"] = ctx.rise
        if ctx.rise_source != "given":
            extra["rise_source"] = ctx.rise_source
    try:
        m = fn(pixels, roi=ctx.roi, mm_per_px=ctx.mm_per_px, prior=ctx.prior, params=ctx.params, **extra)
    except RoiError as exc:
        return FrameResult(index, _time(time_s), None, (f"frame {index}: {exc}",))
    except Exception as exc:  # noqa: BLE001 - one frame must not end the run
        kind = "" if isinstance(exc, PennaviewError) else f"{type(exc).__name__}: "
        return FrameResult(index, _time(time_s), None, (f"frame {index} could not be measured: {kind}{exc}",))
    return FrameResult(index, _time(time_s), m, ())


def _worker_init() -> None:
    # Ctrl-C goes to the whole process group; only the parent decides what happens next.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # No cv2.setNumThreads here: in a child forked from a parent whose OpenCV thread pool is
    # running it deadlocks (measured); OpenCV itself handles the fork.


def _noop() -> None:
    return None


def _make_executor(parallel: Parallel, workers: int) -> Executor:
    if parallel is Parallel.THREADS:
        return ThreadPoolExecutor(max_workers=workers, thread_name_prefix="pennaview-cine")
    method = "fork" if "fork" in multiprocessing.get_all_start_methods() else None
    ctx = multiprocessing.get_context(method)
    if method == "fork":
        from multiprocessing import resource_tracker

        # Workers forked now share this tracker, so the shared-memory slots they attach to are
        # tracked once, here, and not "leaked" by trackers of their own.
        resource_tracker.ensure_running()
    ex = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init)
    with _single_threaded_opencv():
        ex.submit(_noop).result()  # fork the workers now (all at once, with fork)
    return ex


@contextlib.contextmanager
def _single_threaded_opencv():
    """Workers forked inside this block inherit a one-thread OpenCV; this process gets its own back.

    Each worker is one core's worth of work; OpenCV's own thread pool in every worker would
    oversubscribe the cores (its threads spin while waiting). Calling ``cv2.setNumThreads``
    in a forked child can deadlock, so it is set here, in the parent, around the fork.
    """
    try:
        import cv2
    except ImportError:  # pragma: no cover
        yield
        return
    n = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        yield
    finally:
        cv2.setNumThreads(n)
