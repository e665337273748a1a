"""Overlay videos: every frame of a loop with its lines drawn and its values below, streamed.

A run collects each frame's lines while it measures (:class:`FrameLines`, a few numbers per
frame: the region, the aponeurosis lines and the fascicle, never the pixels); once the values
are known (tracked, or predicted by a model), :func:`write_overlay_video` reads the loop a
second time, one frame at a time, and writes each frame's overlay to a video (``.mp4``,
``.avi``) or a folder of PNG frames. Nothing holds the video in memory. The file appears
whole: it is written under a temporary name and moved onto ``out`` when complete.

Examples
--------
>>> import tempfile, pathlib
>>> from pennaview.io.frames import Frame
>>> from pennaview.cine.run import write_cine_csv
>>> from pennaview.phantom import phantom_frames
>>> from pennaview.types import Image
>>> loop = [Frame(k, k / 25, Image(p.pixels)) for k, p in
...         enumerate(phantom_frames([18.0, 18.5, 19.0], shape=(240, 280), thickness_px=120))]
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> lines = FrameLines()
>>> done = write_cine_csv(loop, d / "loop.csv", workers=1, progress=lines)
>>> out = write_overlay_video(loop, d / "frames", lines, values=tracked_values(done.tracked))
>>> sorted(p.name for p in out.iterdir())
['frame_000000.png', 'frame_000001.png', 'frame_000002.png']
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

from pennaview.io.atomic import atomic_write_bytes
from pennaview.measurement.result import Measurement
from pennaview.plot.overlay import (OverlayValues, Predicted, encode_overlay, render_message,
                                    render_overlay, strip_rows_for)

__all__ = ["VIDEO_CODECS", "video_target", "FrameLines", "OverlayVideo", "write_overlay_video",
           "tracked_values", "comparison_overlays"]

#: Video suffixes and the OpenCV codec each is written with; a name without a suffix is a folder.
VIDEO_CODECS = {".mp4": "mp4v", ".avi": "MJPG"}
_DEFAULT_FPS_HZ = 25.0


def video_target(path: str | os.PathLike) -> str:
    """Whether an overlay video's name asks for a video or a folder of PNG frames.

    Parameters
    ----------
    path : path-like
        ``.mp4`` or ``.avi`` (any case): a video; no suffix, or an existing folder: a folder.

    Returns
    -------
    {'video', 'folder'}

    Raises
    ------
    ValueError
        Any other suffix.

    Examples
    --------
    >>> video_target("run.MP4"), video_target("frames")
    ('video', 'folder')
    >>> video_target("run.gif")
    Traceback (most recent call last):
    ...
    ValueError: overlay video run.gif: unsupported format '.gif'; use a name ending in .mp4 or .avi, or a folder name (PNG frames)
    """
    p = Path(path)
    if p.is_dir() or not p.suffix:
        return "folder"
    if p.suffix.lower() in VIDEO_CODECS:
        return "video"
    raise ValueError(f"overlay video {p}: unsupported format {p.suffix!r}; use a name ending in "
                     ".mp4 or .avi, or a folder name (PNG frames)")


class FrameLines:
    """Collects each frame's lines during a cine run (a ``CineProgress``: ``start/step/done``).

    ``len()`` is the number of frames seen.

    Parameters
    ----------
    inner : CineProgress, optional
        Another progress reporter, told everything too, so this can sit between a run and its
        progress line.
    wording : callable, optional
        Applied to each frame's warnings before they are kept (the command line's
        ``pennaview.cli.option_words``).

    Attributes
    ----------
    by_index : dict
        Frame index -> its :class:`Measurement` without segments or evidence features (its
        warnings the frame's), or, for a frame without one, a tuple of its warnings.
    times_s : dict
        Frame index -> its time, seconds (None: unknown).
    """

    def __init__(self, inner=None, *, wording: Callable[[str], str] | None = None) -> None:
        self.inner = inner
        self.wording = wording
        self.by_index: dict[int, Measurement | None] = {}
        self.times_s: dict[int, float | None] = {}

    def start(self, n_frames: int | None) -> None:
        """The run started; passed on to ``inner``.

        Parameters
        ----------
        n_frames : int or None
            The frames announced (None: unknown).
        """
        if self.inner is not None:
            self.inner.start(n_frames)

    def step(self, result) -> None:
        """Keep a frame's lines and time; passed on to ``inner``.

        Parameters
        ----------
        result : FrameResult
        """
        result = result.worded(self.wording)
        m = result.measurement
        if m is not None:
            # only the geometry and the frame's warnings; the evidence features stay behind
            m = replace(m, quality_features={}, segments_px=np.empty((0, 4)),
                        warnings=tuple(result.all_warnings))
        self.by_index[int(result.index)] = m if m is not None else _Failed(tuple(result.all_warnings))
        self.times_s[int(result.index)] = result.time_s
        if self.inner is not None:
            self.inner.step(result)

    def done(self) -> None:
        """The frames ended; passed on to ``inner``."""
        if self.inner is not None:
            self.inner.done()

    def __len__(self) -> int:
        return len(self.by_index)


class _Failed(tuple):
    """A frame without a measurement: its warnings."""


def tracked_values(tracked) -> Callable[[int], OverlayValues | None]:
    """Per-position values from a :class:`pennaview.cine.series.TrackedSeries`.

    Parameters
    ----------
    tracked : TrackedSeries or None
        None: every frame shows its raw values.

    Returns
    -------
    callable
        ``at(position)`` -> :class:`OverlayValues` headed ``tracked:`` (NaN values as None),
        or None past the series' end or without ``tracked``.
    """
    if tracked is None:
        return lambda i: None

    def at(i: int) -> OverlayValues | None:
        if i >= len(tracked.fascicle_angle_deg):
            return None
        g = lambda a: None if not math.isfinite(a[i]) else float(a[i])  # noqa: E731
        return OverlayValues(g(tracked.fascicle_angle_deg), g(tracked.pennation_angle_deg), g(tracked.thickness_px),
                             g(tracked.fascicle_length_px), g(tracked.thickness_mm), g(tracked.fascicle_length_mm),
                             heading="tracked:")
    return at


def comparison_overlays(c):
    """``(values, predicted)`` per position from a model comparison, for the first part.

    Parameters
    ----------
    c : Comparison
        From :func:`pennaview.coupling.compare`.

    Returns
    -------
    values : callable
        ``values(position)`` -> :class:`OverlayValues` headed ``measured:``: the measured
        pennation, thickness and fascicle length compared (mm); None past the last frame.
    predicted : callable
        ``predicted(position)`` -> :class:`Predicted`: the model's pennation and fibre length;
        None past the last frame.
    """
    part = c.parts[0]

    def fin(a, i, k=1.0):
        return float(a[i]) * k if i < len(a) and math.isfinite(a[i]) else None

    def values(i: int) -> OverlayValues | None:
        if i >= c.frame.size:
            return None
        pen = fin(part.pennation_measured_rad, i, 180 / math.pi)
        return OverlayValues(None, pen, None, None, fin(part.thickness_measured_m, i, 1e3),
                             fin(part.fascicle_length_measured_m, i, 1e3), heading="measured:")

    def predicted(i: int) -> Predicted | None:
        if i >= c.frame.size:
            return None
        return Predicted(fin(part.pennation_predicted_rad, i, 180 / math.pi),
                         fin(part.fascicle_length_predicted_m, i, 1e3))
    return values, predicted


class OverlayVideo:
    """An open overlay video (or frame folder) being written; frames must all be one size.

    Written under a temporary name beside ``path`` and moved onto it by :meth:`close`; a run
    that fails leaves ``path`` as it was (:meth:`abandon`).

    Parameters
    ----------
    path : path-like
        ``.mp4`` or ``.avi``, or a folder name (:func:`video_target`).
    fps_hz : float
        The video's frame rate.

    Attributes
    ----------
    path : Path
    kind : {'video', 'folder'}
    fps_hz : float
    frames : int
        Frames written.

    Raises
    ------
    ValueError
        An unsupported name.
    """

    def __init__(self, path: str | os.PathLike, fps_hz: float) -> None:
        self.path = Path(path)
        self.kind = video_target(self.path)
        self.fps_hz = float(fps_hz)
        self.frames = 0
        self._size: tuple[int, int] | None = None
        self._writer = None
        if self.kind == "folder":
            self._work = self.path.with_name(f".{self.path.name}.work")
            shutil.rmtree(self._work, ignore_errors=True)
            self._work.mkdir(parents=True)
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)  # as every other output's folder
            self._work = self.path.with_name(f".{self.path.stem}.work{self.path.suffix}")

    def write(self, bgr: np.ndarray) -> None:
        """Append a frame; one of another size than the first is resized to it.

        Parameters
        ----------
        bgr : ndarray, shape (rows, cols, 3), uint8
            An overlay (:func:`~pennaview.plot.overlay.render_overlay`).

        Raises
        ------
        OSError
            OpenCV cannot write this video format here.
        """
        rows, cols = bgr.shape[:2]
        if self._size is None:
            self._size = (cols, rows)
            if self.kind == "video":
                fourcc = cv2.VideoWriter_fourcc(*VIDEO_CODECS[self.path.suffix.lower()])
                self._writer = cv2.VideoWriter(str(self._work), fourcc, self.fps_hz, self._size, True)
                if not self._writer.isOpened():
                    raise OSError(f"overlay video {self.path}: OpenCV cannot write this format here")
        elif (cols, rows) != self._size:
            bgr = cv2.resize(bgr, self._size, interpolation=cv2.INTER_AREA)  # frames of one loop differ
        if self.kind == "video":
            self._writer.write(np.ascontiguousarray(bgr))
        else:
            atomic_write_bytes(self._work / f"frame_{self.frames:06d}.png", encode_overlay(bgr, ".png"))
        self.frames += 1

    def close(self) -> Path:
        """Finish the file and move it onto ``path``.

        Returns
        -------
        Path
            ``path`` (a video without frames is not written).
        """
        if self._writer is not None:
            self._writer.release()
            self._writer = None
        if self.kind == "folder":
            if self.path.exists():
                shutil.rmtree(self.path)
            os.replace(self._work, self.path)
        elif self.frames:
            os.replace(self._work, self.path)
        return self.path

    def abandon(self) -> None:
        """Drop what was written (``path`` stays as it was)."""
        if self._writer is not None:
            self._writer.release()
            self._writer = None
        if self.kind == "folder":
            shutil.rmtree(self._work, ignore_errors=True)
        else:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self._work)


def write_overlay_video(
    source_or_path,
    out: str | os.PathLike,
    lines: FrameLines,
    *,
    values: Callable[[int], OverlayValues | None] | None = None,
    predicted: Callable[[int], Predicted | None] | None = None,
    fps_hz: float | None = None,
) -> Path:
    """Write every frame of a loop with its lines and values: a video or a folder of PNGs.

    Parameters
    ----------
    source_or_path : path or iterable of frames
        The loop that was measured (read again here, frame by frame: ``pennaview.io.open_frames``).
    out : path
        ``.mp4`` or ``.avi`` (a video), or a folder name (PNG frames ``frame_000000.png``, ...).
    lines : FrameLines
        The lines collected while the loop was measured.
    values : callable, optional
        ``values(position)`` -> :class:`OverlayValues` to show for the frame at that position
        (tracked values, see :func:`tracked_values`); default: each frame's own.
    predicted : callable, optional
        ``predicted(position)`` -> :class:`Predicted`: a model's fascicle drawn beside the measured one.
    fps_hz : float, optional
        Frame rate for a source that records no timing of its own (a folder of frames, as
        ``--fps``); a file's own timing wins, as it does for the measured rows. For frames
        passed as an iterable: the video's rate. Default: the source's, else 25.

    Returns
    -------
    Path
        ``out``.
    """
    from pennaview.io.frames import open_frames

    values = values or (lambda i: None)
    predicted_at = predicted or (lambda i: None)
    order = {k: i for i, k in enumerate(sorted(lines.by_index))}
    with contextlib.ExitStack() as stack:
        if isinstance(source_or_path, (str, os.PathLike)):
            src = stack.enter_context(open_frames(source_or_path, fps_hz=fps_hz or _DEFAULT_FPS_HZ))
            # the source's own timing wins over a given rate, as for the measured rows
            rate = getattr(src, "frame_rate_hz", None) or fps_hz or _DEFAULT_FPS_HZ
        else:
            src = source_or_path
            rate = fps_hz or getattr(src, "frame_rate_hz", None) or _DEFAULT_FPS_HZ
        video = OverlayVideo(out, rate)
        strip = shape = None
        try:
            for frame in src:
                m = lines.by_index.get(frame.index)
                t = lines.times_s.get(frame.index)
                head = f"frame {frame.index}" + ("" if t is None else f"  t = {t:.3f} s")
                if frame.image is None:
                    if shape is not None:  # keep the video's frame count: a black frame that says why
                        why = frame.error or "the frame could not be read"
                        video.write(render_message(np.zeros(shape, np.float32), [head, why], strip_rows=strip))
                    continue
                pixels = frame.image.pixels
                if strip is None:
                    shape = pixels.shape
                    strip = strip_rows_for(pixels.shape[1], 5, predicted is not None)
                pos = order.get(frame.index, frame.index)
                if m is None or isinstance(m, _Failed):
                    why = list(m) if m else ["not measured"]
                    video.write(render_message(pixels, [head, *why], strip_rows=strip))
                    continue
                v = values(pos)
                v = replace(v, heading=f"{head}  {v.heading}") if v is not None else OverlayValues(
                    *_own(m), heading=head)
                video.write(render_overlay(pixels, m, values=v, predicted=predicted_at(pos), strip_rows=strip))
        except BaseException:
            video.abandon()
            raise
        return video.close()


def _own(m: Measurement):
    d = m.to_dict()
    return (d["fascicle_angle_deg"], d["pennation_angle_deg"], d["thickness_px"], d["fascicle_length_px"],
            d["thickness_mm"], d["fascicle_length_mm"])
