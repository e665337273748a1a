"""Stream the frames of a cine loop one at a time: video, multi-frame DICOM, TIFF stack or a
folder of frames.

Memory stays at about one frame whatever the length of the loop. Frame times come from the
source's own timestamps when it has them, else from ``fps_hz``; without either,
:func:`open_frames` raises :class:`~pennaview.errors.TimingError`. The source's own timing wins
because it is what the scanner recorded (a DICOM's per-frame times need not be regular); an
``fps_hz`` that disagrees with it by more than 1 % is named in :attr:`FrameSource.warnings`.
"""

from __future__ import annotations

import enum
import math
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from pennaview.arguments import check_stack, frame_rate, in_memory_loop, no_frame_times
from pennaview.errors import ImageReadError, TimingError, UnsupportedFormatError
from pennaview.io import dicom as _dicom
from pennaview.io import tiff as _tiff
from pennaview.io.convert import to_grey
from pennaview.io.raster import check_size
from pennaview.io.reader import check_file, load_image, sniff_file
from pennaview.io.sniff import Format
from pennaview.types import Image, check_mm_per_px


def quiet_ffmpeg() -> None:
    """Keep FFmpeg's own log lines off stderr (call before opening a ``cv2.VideoCapture``).

    ``[mjpeg @ 0x...] dqt: invalid len 67`` on a truncated video would reach stderr beside the
    reader's own warning. OpenCV reads ``OPENCV_FFMPEG_LOGLEVEL`` once, when its FFmpeg backend
    opens the process's first video; a value the user set (to debug a codec) is kept. -8 is
    FFmpeg's ``AV_LOG_QUIET``. Set at the first capture, not on import, so that importing the
    library leaves the environment alone.
    """
    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")


__all__ = [
    "quiet_ffmpeg",
    "other_size",
    "array_frames",
    "FrameSourceKind",
    "TimingSource",
    "Frame",
    "FrameSource",
    "open_frames",
    "natural_key",
    "FRAME_SUFFIXES",
]

#: File name endings a folder of frames is searched for (case-insensitive).
FRAME_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".dcm", ".dicom")


class FrameSourceKind(enum.Enum):
    """What kind of cine input a :class:`FrameSource` reads.

    Attributes
    ----------
    VIDEO
        A video file (MP4, AVI, ...) read through OpenCV.
    DICOM
        A multi-frame DICOM file.
    TIFF_STACK
        A multi-page TIFF.
    FOLDER
        A folder of still frames (:data:`FRAME_SUFFIXES`), in :func:`natural_key` order.

    Examples
    --------
    >>> FrameSourceKind("tiff-stack") is FrameSourceKind.TIFF_STACK, [k.value for k in FrameSourceKind]
    (True, ['video', 'dicom', 'tiff-stack', 'folder'])
    """

    VIDEO = "video"
    DICOM = "dicom"
    TIFF_STACK = "tiff-stack"
    FOLDER = "folder"


class TimingSource(enum.Enum):
    """Where the frame times come from.

    Attributes
    ----------
    SOURCE
        The file's own timestamps or frame rate.
    FPS
        The caller's ``fps_hz`` (the source records no timing).

    Examples
    --------
    A folder of frames has no timestamps, so a given ``fps_hz`` sets the times:

    >>> import tempfile, pathlib, cv2
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> for k in range(2):
    ...     _ = cv2.imwrite(str(d / f"f{k}.png"), np.zeros((8, 8), np.uint8))
    >>> with open_frames(d, fps_hz=20) as src:
    ...     print(src.timing is TimingSource.FPS, src.frame_rate_hz)
    True 20.0
    """

    SOURCE = "source"  # the file's own timestamps or frame rate
    FPS = "fps"  # the caller's ``fps_hz``


@dataclass(frozen=True)
class Frame:
    """One frame of a cine loop.

    Attributes
    ----------
    index : int
        0-based position in the loop.
    time_s : float or None
        Time since the first frame.
    image : Image or None
        The frame, grey float32 (rows, cols) in 0..1; None when it could not be read.
    error : str or None
        Why the frame could not be read, or (with ``image`` None, as the last frame of a
        video) a warning that the stream ended early.

    Examples
    --------
    >>> f = Frame(0, 0.0, Image(np.zeros((8, 8), np.float32)))
    >>> f.image.shape, f.error
    ((8, 8), None)
    >>> Frame(1, 0.04, None, "frame 1: unreadable").image is None
    True
    """

    index: int
    time_s: float | None
    image: Image | None
    error: str | None = None


def natural_key(name: str) -> tuple:
    """Sort key putting ``frame_2`` before ``frame_10``.

    Parameters
    ----------
    name : str
        A file name.

    Returns
    -------
    tuple
        Digits compared as numbers, the rest case-insensitively.

    Examples
    --------
    >>> sorted(["f10.png", "f2.png", "f1.png"], key=natural_key)
    ['f1.png', 'f2.png', 'f10.png']
    """
    return tuple(
        (0, int(part), "") if part.isdigit() else (1, 0, part.lower())
        for part in re.split(r"(\d+)", name)
        if part
    )


class FrameSource:
    """An open cine input; iterate it for :class:`Frame` objects, one at a time.

    Use as a context manager; each iteration starts again from the first frame. A frame that
    cannot be read, or (a folder's file, a TIFF's page) whose size differs from the first
    readable frame's, comes with ``image`` None and the reason in ``error``.

    Attributes
    ----------
    path : Path
    kind : FrameSourceKind
    n_frames : int or None
        None when the container does not say (some videos).
    frame_rate_hz : float or None
        Nominal rate (the source's own, else ``fps_hz``).
    mm_per_px : float or None
        Scale when the source records it (DICOM spacing tags; a folder's first frame).
    mm_per_px_xy : tuple of float or None
        ``(x, y)`` pixel size when the source gives both.
    timing : TimingSource
    warnings : tuple of str
        What the caller should be told about the source (a given ``fps_hz`` it overrides).
    truncated : str or None
        Set once a video has ended before the frames its header announces: the warning.

    Examples
    --------
    A folder of PNG frames (:func:`open_frames` opens every kind):

    >>> import tempfile, pathlib, cv2
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> for k in range(3):
    ...     _ = cv2.imwrite(str(d / f"f{k}.png"), np.full((8, 8), 40 * k, np.uint8))
    >>> with open_frames(d, fps_hz=20) as src:
    ...     print(src.kind.value, src.n_frames, [f.name for f in src.files])
    ...     print([(f.index, f.time_s, f.image.shape) for f in src])
    folder 3 ['f0.png', 'f1.png', 'f2.png']
    [(0, 0.0, (8, 8)), (1, 0.05, (8, 8)), (2, 0.1, (8, 8))]
    """

    def __init__(
        self,
        path: Path,
        kind: FrameSourceKind,
        *,
        n_frames: int | None,
        frame_rate_hz: float | None,
        mm_per_px: float | None,
        mm_per_px_xy: tuple[float, float] | None,
        timing: TimingSource,
        times_s: list[float] | None = None,
        files: list[Path] | None = None,
        header=None,
        first: Image | None = None,
        warnings: tuple[str, ...] = (),
    ) -> None:
        self.path = path
        self.warnings = tuple(warnings)
        # set when a video ends before the frames its header announces (the run warns of it)
        self.truncated: str | None = None
        self.kind = kind
        self.n_frames = n_frames
        self.frame_rate_hz = frame_rate_hz
        self.mm_per_px = mm_per_px
        self.mm_per_px_xy = mm_per_px_xy
        self.timing = timing
        self._times_s = times_s
        self._files = files
        self._header = header
        self._first = first
        self._closed = False

    def __repr__(self) -> str:
        return (
            f"FrameSource({str(self.path)!r}, kind={self.kind.name}, n_frames={self.n_frames}, "
            f"frame_rate_hz={self.frame_rate_hz}, mm_per_px={self.mm_per_px})"
        )

    @property
    def files(self) -> list[Path] | None:
        """A folder's frame files in order (``None`` for other kinds)."""
        return None if self._files is None else list(self._files)

    def __enter__(self) -> "FrameSource":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Release the source; iterating afterwards raises ValueError."""
        self._closed = True
        self._first = None

    def __iter__(self) -> Iterator[Frame]:
        if self._closed:
            raise ValueError(f"the frame source {self.path} is closed")
        if self.kind is FrameSourceKind.VIDEO:
            return self._iter_video()
        if self.kind is FrameSourceKind.DICOM:
            return self._iter_dicom()
        if self.kind is FrameSourceKind.TIFF_STACK:
            return _one_size(self._iter_tiff())
        return _one_size(self._iter_folder())

    # -- time ---------------------------------------------------------------------------
    def _time(self, i: int) -> float | None:
        if self._times_s is not None and i < len(self._times_s):
            return self._times_s[i]
        if self.frame_rate_hz:
            return round(i / self.frame_rate_hz, 9)
        return None

    def _image(self, pixels: np.ndarray, i: int) -> Image:
        return Image(
            pixels=pixels,
            mm_per_px=self.mm_per_px,
            mm_per_px_xy=self.mm_per_px_xy,
            source=f"{self.path}[{i}]",
            meta={"format": "DICOM" if self.kind is FrameSourceKind.DICOM else self.kind.value},
        )

    # -- per kind -------------------------------------------------------------------------
    def _iter_video(self) -> Iterator[Frame]:
        cap = _open_capture(self.path)
        try:
            i = 0
            first_ms: float | None = None
            last_ms = -math.inf
            # Read to the end whatever the header announced: frame counts are estimates in
            # some containers, in both directions.
            while True:
                ok, bgr = cap.read()
                if not ok or bgr is None:
                    break
                pos_ms = float(cap.get(cv2.CAP_PROP_POS_MSEC))
                # Containers record presentation times (uneven when the scanner dropped
                # frames); use them while they advance, else the nominal rate. Times are
                # taken relative to the first frame: backends differ in whether they report
                # the frame just read or the next one, and streams may start at pts > 0.
                if first_ms is None and math.isfinite(pos_ms):
                    first_ms = pos_ms
                if first_ms is not None and math.isfinite(pos_ms) and (
                    pos_ms > last_ms and (i == 0) == (pos_ms == first_ms)
                ):
                    t = round((pos_ms - first_ms) / 1000.0, 9)
                    last_ms = pos_ms
                else:
                    t = self._time(i)
                try:
                    pixels = to_grey(bgr, channel_order="bgr", source=f"{self.path}[{i}]")
                    yield Frame(i, t, self._image(pixels, i))
                except ImageReadError as exc:
                    yield Frame(i, t, None, str(exc))
                i += 1
            if self.n_frames is not None and i < self.n_frames:
                self.truncated = (f"{self.path}: the video ended after {i} of the {self.n_frames} frames "
                                  "its header announces (truncated file?)")
                yield Frame(i, self._time(i), None, self.truncated)
        finally:
            cap.release()

    def _iter_dicom(self) -> Iterator[Frame]:
        source = str(self.path)
        i = 0
        try:
            for pixels in _dicom.iter_frames(self.path, self._header, source=source):
                yield Frame(i, self._time(i), self._image(pixels, i))
                i += 1
        except ImageReadError as exc:
            yield Frame(i, self._time(i), None, str(exc))

    def _iter_tiff(self) -> Iterator[Frame]:
        source = str(self.path)
        tif = _tiff.open_tiff(self.path, source=source)
        with tif:
            for i in range(self.n_frames or 0):
                try:
                    pixels = _tiff.read_page(tif, i, source=f"{source}[{i}]")
                except ImageReadError as exc:
                    yield Frame(i, self._time(i), None, str(exc))
                    continue
                yield Frame(i, self._time(i), self._image(pixels, i))

    def _iter_folder(self) -> Iterator[Frame]:
        for i, f in enumerate(self._files or []):
            t = self._time(i)
            if i == 0 and self._first is not None:
                yield Frame(i, t, self._first)
                continue
            try:
                img = load_image(f)
            except (ImageReadError, UnsupportedFormatError, ValueError) as exc:
                yield Frame(i, t, None, str(exc))
                continue
            yield Frame(i, t, img)


def _one_size(frames: Iterator[Frame]) -> Iterator[Frame]:
    """The frames, any whose size differs from the first readable frame's made an unreadable one.

    The frames of a loop share one size (one region is measured in all of them); a folder's
    files, or a TIFF's pages, need not. Such a frame is skipped, with why, as an unreadable one
    is: it is known only when it is read.

    Examples
    --------
    >>> fr = [Frame(k, k / 10, Image(np.zeros(shape, np.float32), source=f"f{k}.png"))
    ...       for k, shape in enumerate([(8, 8), (8, 9), (8, 8)])]
    >>> [(f.index, f.image is not None) for f in _one_size(f for f in fr)]
    [(0, True), (1, False), (2, True)]
    >>> print(next(f.error for f in _one_size(f for f in fr) if f.error))
    f1.png is 9x8 px, unlike the frames before it (8x8 px): the frames of a loop share one size; skipped
    """
    shape = None
    try:
        for f in frames:
            if f.image is not None:
                if shape is None:
                    shape = f.image.shape
                elif f.image.shape != shape:
                    f = Frame(f.index, f.time_s, None, other_size(f.image.source, f.image.shape, shape))
            yield f
    finally:
        frames.close()


def other_size(what: str, shape: tuple[int, int], first: tuple[int, int]) -> str:
    """Why a loop's frame of another size than its first readable one is skipped.

    Parameters
    ----------
    what : str
        The frame, as the message names it.
    shape, first : (rows, cols)
        The frame's size and the loop's.

    Returns
    -------
    str

    Examples
    --------
    >>> other_size("f1.png", (8, 9), (8, 8))
    'f1.png is 9x8 px, unlike the frames before it (8x8 px): the frames of a loop share one size; skipped'
    """
    (rows, cols), (rows0, cols0) = shape, first
    return (f"{what} is {cols}x{rows} px, unlike the frames before it ({cols0}x{rows0} px): the frames of a "
            f"loop share one size; skipped")


def open_frames(path: str | os.PathLike, *, fps_hz: float | None = None) -> FrameSource:
    """Open a cine input for streaming.

    Parameters
    ----------
    path : path-like
        A video (MP4, AVI, ... through OpenCV), a multi-frame DICOM, a multi-page TIFF or a
        folder of frames (PNG, JPEG, BMP, TIFF, DICOM; natural order, other files ignored).
    fps_hz : float, optional
        Frame rate to use when the source records no timing (frame folders always need it).

    Returns
    -------
    FrameSource

    Raises
    ------
    ImageReadError, UnsupportedFormatError
        Unreadable input or not a cine source (a single image, a one-frame DICOM among them).
    TimingError
        Neither the source nor ``fps_hz`` gives the frame times.
    ArgumentError
        ``fps_hz`` not a positive number.
    TypeError
        ``path`` not a path (an array: see :func:`array_frames`).

    Examples
    --------
    >>> import cv2, numpy as np, tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> for k in (1, 2, 10):
    ...     _ = cv2.imwrite(str(d / f"frame_{k}.png"), np.zeros((8, 8), np.uint8))
    >>> with open_frames(d, fps_hz=50) as src:
    ...     [(f.index, f.time_s, pathlib.Path(f.image.source).name) for f in src]
    [(0, 0.0, 'frame_1.png'), (1, 0.02, 'frame_2.png'), (2, 0.04, 'frame_10.png')]
    """
    fps_hz = frame_rate(fps_hz)
    if in_memory_loop(path):
        raise TypeError("`path` must be a file or folder path; for a loop in memory use "
                        "pennaview.array_frames(stack, fps_hz=...), or pass the array to analyse_cine")
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"`path` must be a file or folder path (str or Path), got {type(path).__name__}")
    p = Path(path)
    if p.is_dir():
        return _open_folder(p, fps_hz)
    fmt = sniff_file(p)
    if fmt is Format.VIDEO:
        return _open_video(p, fps_hz)
    if fmt is Format.DICOM:
        return _open_dicom(p, fps_hz)
    if fmt is Format.TIFF:
        return _open_tiff(p, fps_hz)
    if fmt in (Format.PNG, Format.JPEG, Format.BMP, Format.NIFTI):
        raise _single_image(p, fmt)
    raise UnsupportedFormatError(
        f"{p} holds {fmt.value} data, not a cine loop; give a video (MP4, AVI), a multi-frame "
        "DICOM, a multi-page TIFF or a folder of frames"
    )


def _single_image(p: Path, fmt: Format) -> UnsupportedFormatError:
    return UnsupportedFormatError(
        f"{p} is a single {fmt.value} image, not a cine loop; measure it with "
        "`pennaview angle`, or give a video, a multi-frame DICOM, a TIFF stack or a folder "
        "of frames"
    )


def _need_fps(p: Path, what: str) -> TimingError:
    return no_frame_times(f"{p}: {what}")


def _fps_ignored(what: str, own_hz: float | None, fps_hz: float | None) -> tuple[str, ...]:
    """The warning for a given ``fps_hz`` that the source's own timing overrides.

    Examples
    --------
    >>> _fps_ignored("the video", 30.0, 100.0)
    ('`fps_hz` 100 Hz ignored: the video records its own timing (30 Hz), which is used',)
    >>> _fps_ignored("the video", 30.0, 30.1), _fps_ignored("the video", None, 30.0)
    ((), ())
    """
    if fps_hz is None or not own_hz or abs(fps_hz - own_hz) <= 0.01 * own_hz:
        return ()
    return (f"`fps_hz` {fps_hz:.4g} Hz ignored: {what} records its own timing ({own_hz:.4g} Hz), which is used",)


def _open_capture(p: Path) -> "cv2.VideoCapture":
    quiet_ffmpeg()
    try:
        cap = cv2.VideoCapture(str(p))
        opened = cap.isOpened()
    except cv2.error as exc:
        raise ImageReadError(
            f"{p}: could not decode the video ({exc}) (truncated or corrupt?)"
        ) from None
    if not opened:
        cap.release()
        raise ImageReadError(
            f"{p}: could not decode the video (OpenCV cannot open it; truncated, corrupt, "
            "or a codec this OpenCV build lacks?)"
        )
    return cap


def _open_video(p: Path, fps_hz: float | None) -> FrameSource:
    cap = _open_capture(p)
    try:
        count = cap.get(cv2.CAP_PROP_FRAME_COUNT)
        rate = cap.get(cv2.CAP_PROP_FPS)
        w = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        h = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
    finally:
        cap.release()
    if w > 0 and h > 0:
        check_size(w, h, source=str(p))
    n = int(count) if math.isfinite(count) and count >= 1 else None
    own = rate if math.isfinite(rate) and 0 < rate < 10_000 else None
    if own is None and fps_hz is None:
        raise _need_fps(p, "this video")
    return FrameSource(
        p,
        FrameSourceKind.VIDEO,
        n_frames=n,
        frame_rate_hz=own or fps_hz,
        mm_per_px=None,
        mm_per_px_xy=None,
        timing=TimingSource.SOURCE if own else TimingSource.FPS,
        warnings=_fps_ignored("the video", own, fps_hz),
    )


def _open_dicom(p: Path, fps_hz: float | None) -> FrameSource:
    header = _dicom.read_header(p, source=str(p))
    n = _dicom.frame_count(header)
    if n == 1:  # a still, as a PNG is (`pennaview angle` measures it)
        raise _single_image(p, Format.DICOM)
    times = _dicom.dicom_frame_times_s(header, n)
    rate = _dicom.dicom_frame_rate_hz(header)
    timing = TimingSource.SOURCE
    warns: tuple[str, ...] = ()
    if times is not None:
        span = times[-1] - times[0]
        warns = _fps_ignored("the DICOM", rate or ((n - 1) / span if span > 0 else None), fps_hz)
    else:
        if fps_hz is None:
            raise _need_fps(p, "this DICOM (no FrameTime, FrameTimeVector or CineRate)")
        timing = TimingSource.FPS
        times = [round(i / fps_hz, 9) for i in range(n)]
        rate = fps_hz
    scale = _dicom.dicom_scale(header)
    return FrameSource(
        p,
        FrameSourceKind.DICOM,
        n_frames=n,
        frame_rate_hz=rate,
        mm_per_px=None if scale is None else (scale[0] + scale[1]) / 2.0,
        mm_per_px_xy=scale,
        timing=timing,
        times_s=times,
        header=header,
        warnings=warns,
    )


def _open_tiff(p: Path, fps_hz: float | None) -> FrameSource:
    source = str(p)
    tif = _tiff.open_tiff(p, source=source)
    with tif:
        n = _tiff.page_count(tif, source=source)
        if n == 1:  # a still, as a PNG or a one-frame DICOM is
            raise _single_image(p, Format.TIFF)
        interval = _tiff.tiff_frame_interval_s(tif)
        scale = _tiff.tiff_scale(tif)
        try:
            first = tif.pages.first
            check_size(int(first.imagewidth), int(first.imagelength), source=source)
        except ImageReadError:
            raise
        except Exception as exc:
            raise ImageReadError(
                f"{p}: could not decode the TIFF data ({exc}) (truncated or corrupt?)"
            ) from None
    if interval is not None:
        rate, timing = 1.0 / interval, TimingSource.SOURCE
    elif fps_hz is not None:
        rate, timing = fps_hz, TimingSource.FPS
    else:
        raise _need_fps(p, "this TIFF stack")
    return FrameSource(
        p,
        FrameSourceKind.TIFF_STACK,
        n_frames=n,
        frame_rate_hz=rate,
        mm_per_px=None if scale is None else (scale[0] + scale[1]) / 2.0,
        mm_per_px_xy=scale,
        timing=timing,
        warnings=_fps_ignored("the TIFF stack", rate, fps_hz) if timing is TimingSource.SOURCE else (),
    )


def _open_folder(p: Path, fps_hz: float | None) -> FrameSource:
    try:
        entries = list(os.scandir(p))
    except OSError as exc:
        raise ImageReadError(f"{p}: cannot list the folder ({exc.strerror or exc})") from None
    files = sorted(
        (
            Path(e.path)
            for e in entries
            if not e.name.startswith(".")
            and e.name.lower().endswith(FRAME_SUFFIXES)
            and e.is_file()
        ),
        key=lambda f: natural_key(f.name),
    )
    if not files:
        raise ImageReadError(
            f"{p} holds no frame images (looked for {', '.join(FRAME_SUFFIXES)})"
        )
    if fps_hz is None:
        raise _need_fps(p, "a folder of frames")
    first = None
    try:
        check_file(files[0])
        first = load_image(files[0])
    except (ImageReadError, UnsupportedFormatError, ValueError):
        first = None  # reported as that frame's error when iterating
    return FrameSource(
        p,
        FrameSourceKind.FOLDER,
        n_frames=len(files),
        frame_rate_hz=fps_hz,
        mm_per_px=None if first is None else first.mm_per_px,
        mm_per_px_xy=None if first is None else first.mm_per_px_xy,
        timing=TimingSource.FPS,
        files=files,
        first=first,
    )


def array_frames(stack, *, fps_hz: float | None = None, mm_per_px: float | None = None) -> list[Frame]:
    """A cine loop held in memory, ``(frames, rows, cols)``, as frames to analyse.

    Parameters
    ----------
    stack : array-like, shape (frames, rows, cols), or a sequence of 2-D arrays or Images
        Grey levels (any integer type or float 0..1: :func:`pennaview.io.convert.to_grey`).
    fps_hz : float, optional
        Frame rate; without it the frames have no times (fine for measuring, not for models).
    mm_per_px : float, optional
        Pixel size given to every frame (an Image keeps its own when this is None).

    Returns
    -------
    list of Frame

    Raises
    ------
    ArgumentError
        ``fps_hz`` or ``mm_per_px`` not a positive number, or ``stack`` an array that is not 3-D.

    Examples
    --------
    >>> fr = array_frames(np.zeros((3, 8, 8), np.uint8), fps_hz=10)
    >>> [(f.index, f.time_s, f.image.shape) for f in fr]
    [(0, 0.0, (8, 8)), (1, 0.1, (8, 8)), (2, 0.2, (8, 8))]
    """
    fps_hz = frame_rate(fps_hz)
    mm_per_px = check_mm_per_px(mm_per_px)
    check_stack(stack, "stack")
    out = []
    for k, item in enumerate(stack):
        if isinstance(item, Image):
            img = item if mm_per_px is None else Image(item.pixels, mm_per_px, None, item.source, item.meta)
        else:
            img = Image(to_grey(np.asarray(item), source=f"frame {k}"), mm_per_px, None, f"frame {k}")
        out.append(Frame(k, None if fps_hz is None else round(k / float(fps_hz), 9), img))
    return out
