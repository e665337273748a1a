"""What one ``pennaview view`` page looks at: the input, the chosen region and direction, the
measurements, and what the exports write.

:class:`ViewSession` opens the input once (a still, or a loop any ``cine`` input reads),
measures the first frame before the page is served (its overlay is there at once) and, for a
loop, starts the background analysis (:class:`~pennaview.view.loop.LoopAnalysis`). The page
changes the region and the direction through :meth:`ViewSession.measure`; with ``apply`` the
loop is measured again with them. Nothing here knows about HTTP.
"""

from __future__ import annotations

import collections
import csv
import io
import json
import math
import shlex
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from pennaview.errors import ImageReadError, RoiError, UnsupportedFormatError
from pennaview.io.frames import other_size
from pennaview.io.reader import load_image, sniff_file
from pennaview.io.tables import read_table
from pennaview.io.sniff import Format
from pennaview.measurement import measure
from pennaview.measurement.result import CONTRACT_KEYS, Measurement
from pennaview.measurement.scale import find_scale, loop_scale
from pennaview.types import Roi
from pennaview.view.geometry import measurement_view, overlay_geometry
from pennaview.view.loop import LoopAnalysis

__all__ = ["ViewOptions", "ViewSession", "read_compare", "read_compare_csv", "COMPARE_COLUMNS"]

#: Columns of a ``pennaview compare`` table the page plots (``frame`` first).
COMPARE_COLUMNS = ("frame", "pennation_measured_deg", "pennation_predicted_deg")
_FRAME_CACHE = 48  # encoded frames kept for replay
_STILL_CSV = tuple(c for k in CONTRACT_KEYS if k != "warnings"
                   for c in (("roi_x", "roi_y", "roi_w", "roi_h") if k == "roi" else (k,))) + ("mm_per_px", "warning")


@dataclass(frozen=True)
class ViewOptions:
    """The command line's options, as typed (the reproducing command line repeats them).

    Attributes
    ----------
    roi : Roi or None
        ``--roi``; ``None``: the ultrasound field found automatically.
    rise : {'right', 'left'} or None
        ``--rise``; ``None``: detected.
    mm_per_px : float or None
        ``--mm-per-px``; ``None``: the input's own scale, if any.
    fps_hz : float or None
        ``--fps`` (a loop without frame times).
    workers : int
        Processes measuring a loop's frames.
    compare : Path or None
        A ``pennaview compare`` table (.csv, .xlsx or .json) of the same loop, plotted against the measured frames.
    wording : callable or None
        Applied to every warning the session shows, the measurements', the frames' and the
        loop run's, which name the library's arguments (``fps_hz``): the command line passes
        ``pennaview.cli.option_words`` to name its options instead.
    """

    roi: Roi | None = None
    rise: str | None = None
    mm_per_px: float | None = None
    fps_hz: float | None = None
    workers: int = 2
    compare: Path | None = None
    wording: Callable[[str], str] | None = None


def _check_compare_fits(compare: dict, path, kind: str, n_frames: int | None, frame_rate_hz: float | None) -> None:
    """A ``--compare`` table must be this loop's: its frames inside the loop, at the loop's times."""
    if kind != "loop":
        raise UnsupportedFormatError(f"--compare {path}: a comparison belongs to a loop, not a still image")
    frames = compare["frame"]
    if n_frames is not None and frames and max(frames) >= n_frames:
        raise UnsupportedFormatError(f"--compare {path} has frames up to {max(frames)}, but the loop has "
                                     f"{n_frames}: it is another loop's comparison")
    if frame_rate_hz:
        for k, t in zip(frames, compare["time_s"]):
            if t is not None and abs(t - k / frame_rate_hz) > 1.0 / frame_rate_hz:
                raise UnsupportedFormatError(f"--compare {path}: frame {k} is at {t:g} s there, but at "
                                             f"{k / frame_rate_hz:g} s in the loop: it is another loop's comparison")


def _number(v) -> float | None:
    if isinstance(v, str):
        v = v.strip()
    if v is None or v == "":
        return None
    if isinstance(v, bool):
        raise ValueError(v)
    return float(v)


def read_compare(path: Path) -> dict:
    """The measured and predicted pennation of a ``pennaview compare`` table, by frame.

    Parameters
    ----------
    path : Path
        What ``compare --out`` wrote: ``.csv``, ``.xlsx`` (sheet ``rows``) or ``.json``.

    Returns
    -------
    dict
        ``frame``, ``pennation_measured_deg``, ``pennation_predicted_deg`` (lists; ``None``
        where the cell is empty), and ``time_s`` when the table has it.

    Raises
    ------
    UnsupportedFormatError
        The file is not a ``compare`` table.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "c.csv"
    >>> _ = p.write_text("frame,time_s,pennation_measured_deg,pennation_predicted_deg\\n0,0,20.1,20.1\\n1,0.04,20.5,\\n")
    >>> read_compare(p)["pennation_predicted_deg"]
    [20.1, None]
    """
    path = Path(path)
    try:
        columns, rows = read_table(path)
    except ValueError as exc:
        raise UnsupportedFormatError(f"--compare {exc}") from None
    missing = [c for c in COMPARE_COLUMNS if c not in columns]
    if missing:
        raise UnsupportedFormatError(f"--compare {path} is not a `pennaview compare` table (no {', '.join(missing)} column)")
    out: dict[str, list] = {c: [] for c in (*COMPARE_COLUMNS, "time_s")}
    for row in rows:
        if not isinstance(row, dict):
            row = dict(zip(columns, row))
        try:
            frame = _number(row.get("frame"))
            if frame is None or frame != int(frame):
                raise ValueError(frame)
            out["frame"].append(int(frame))
            for c in COMPARE_COLUMNS[1:] + ("time_s",):
                out[c].append(_number(row.get(c)))
        except (TypeError, ValueError):
            raise UnsupportedFormatError(f"--compare {path}: row {len(out['frame']) + 1} is not numbers") from None
    return out


#: The former name of :func:`read_compare` (it reads every format ``compare`` writes).
read_compare_csv = read_compare


def _still_kind(path: Path) -> bool:
    """A single image (``angle``'s input) rather than a loop (``cine``'s)."""
    if path.is_dir():
        return False
    fmt = sniff_file(path)
    table = {(Format.TEXT, ".csv"): "a CSV", (Format.TEXT, ".json"): "a JSON file",
             (Format.ZIP, ".xlsx"): "a workbook"}.get((fmt, path.suffix.lower()))
    if table is not None:
        raise UnsupportedFormatError(f"{path} is {table}: to look at a `pennaview compare` result, give the loop it "
                                     f"measured as INPUT and the result with --compare {path}")
    if fmt is Format.TEXT:
        raise UnsupportedFormatError(f"{path} holds text, not an image or a loop; give a still (PNG, JPEG, BMP, "
                                     "TIFF, DICOM, NIfTI) or a loop (video, multi-frame DICOM, TIFF stack, folder "
                                     "of frames)")
    if fmt in (Format.PNG, Format.JPEG, Format.BMP, Format.NIFTI):
        return True
    if fmt in (Format.TIFF, Format.DICOM):
        return load_image(path).meta.get("n_frames", 1) == 1
    return False


class ViewSession:
    """One input on the page: settings, measurements and exports (thread-safe).

    Opening it reads the input, finds the scale (as ``angle`` does for a still, ``cine`` for a
    loop), measures frame 0 and, for a loop, starts the background analysis. Coordinates are
    screen pixels of the whole frame, x right, y down; frames are numbered from 0.

    Parameters
    ----------
    path : Path
        A still (PNG, JPEG, BMP, TIFF, DICOM, NIfTI) or a loop (video, multi-frame DICOM,
        TIFF stack, folder of frames).
    options : ViewOptions
        The command line's options.

    Attributes
    ----------
    path : Path
    options : ViewOptions
    kind : {'still', 'loop'}
        A single image (``angle``'s input) or a loop (``cine``'s).
    source_kind : str
        ``'still'``, else the loop's :class:`~pennaview.io.frames.FrameSourceKind` value
        (``'video'``, ``'dicom'``, ``'tiff-stack'``, ``'folder'``).
    shape : tuple of int
        ``(rows, cols)`` of frame 0.
    n_frames : int or None
        1 for a still; ``None`` when a video does not say.
    frame_rate_hz : float or None
        A loop's nominal rate; ``None`` for a still.
    mm_per_px : float or None
        The scale every measurement uses; ``scale_source`` (str or None) says where it came from.
    roi : Roi or None
        The user's region (``--roi``, then :meth:`measure` with ``apply``); ``None``: found
        automatically.
    rise : {'right', 'left'} or None
        The user's direction; ``None``: detected.
    first : Measurement
        Frame 0 with the current settings.
    loop_roi : Roi
        The region a loop's frames are measured in when the user has chosen none (frame 0's).
    loop : LoopAnalysis or None
        The background analysis of a loop; ``None`` for a still.
    compare : dict or None
        :func:`read_compare` of ``options.compare``.
    reader : FrameReader or None
        A loop's frames; ``None`` for a still.

    Raises
    ------
    ImageReadError
        The input cannot be read.
    UnsupportedFormatError
        The input is a table or text rather than an image or a loop, or ``options.compare`` is
        not a ``compare`` table of this loop (or is given with a still).
    TimingError
        A loop without frame times and no ``options.fps_hz``.
    RoiError
        ``options.roi`` does not fit frame 0.
    ValueError
        ``options.mm_per_px`` is not a positive number.

    Examples
    --------
    >>> import tempfile, pathlib, cv2
    >>> from pennaview.phantom import make_phantom
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "still.png"
    >>> _ = cv2.imwrite(str(p), (make_phantom(seed=2).pixels * 255).astype("uint8"))
    >>> s = ViewSession(p, ViewOptions(mm_per_px=0.1))
    >>> s.kind, round(s.measure(roi="60,80,400,300")["fascicle_angle_deg"])
    ('still', 20)
    >>> s.command().split()[3:]  # before apply=True the region is still the automatic one
    ['--mm-per-px', '0.1']
    >>> _ = s.measure(roi="60,80,400,300", apply=True)
    >>> s.command().split()[3:]
    ['--roi', '60,80,400,300', '--mm-per-px', '0.1']
    >>> s.info()["width"], s.info()["height"], s.frame_image(0)[1]
    (560, 480, 'image/png')
    >>> s.export_csv().decode().splitlines()[0].split(",")[:2]
    ['fascicle_angle_deg', 'pennation_angle_deg']
    >>> s.close()
    """

    def __init__(self, path: str | Path, options: ViewOptions = ViewOptions()) -> None:
        self.path = Path(path)
        self.options = options
        self.roi: Roi | None = options.roi  # the user's region; None = found automatically
        self.rise: str | None = options.rise
        self._lock = threading.Lock()
        self._frames: collections.OrderedDict[int, bytes] = collections.OrderedDict()
        self._generation = 0
        self.loop: LoopAnalysis | None = None
        self.compare = read_compare(options.compare) if options.compare is not None else None
        if _still_kind(self.path):
            self.kind = "still"
            image = load_image(self.path)
            self._still = image.pixels
            self.shape = image.shape
            self.n_frames = 1
            self.frame_rate_hz = None
            # the scale as `angle` finds it: given, else the file's, else the screenshot's ruler
            found = find_scale(image, options.mm_per_px)
            self.mm_per_px, self.scale_source = found.mm_per_px, found.source
            self._scale_warnings = tuple(found.warnings)  # among the measurement's, as `angle` gives them
            self.source_kind = "still"
            self.reader = None
        else:
            from pennaview.io.frames import open_frames
            from pennaview.view.frames import FrameReader

            self.kind = "loop"
            self._still = None
            with open_frames(self.path, fps_hz=options.fps_hz) as src:
                self.reader = FrameReader(src)
                self.n_frames = src.n_frames
                self.frame_rate_hz = src.frame_rate_hz
                self.source_kind = src.kind.value
                own = src.mm_per_px
            first = self.reader.pixels(0)
            self.shape = first.shape
            found = loop_scale(first, options.mm_per_px, own_mm_per_px=own, dicom=self.source_kind == "dicom")
            self.mm_per_px, self.scale_source = found.mm_per_px, found.source
            self._scale_warnings = ()  # a loop's are its run's (`cine`'s), with the background analysis
        if self.roi is not None:
            self.roi.validate(self.shape)
        if self.compare is not None:
            _check_compare_fits(self.compare, options.compare, self.kind, self.n_frames, self.frame_rate_hz)
        # The first frame at once: its overlay is ready before the page asks.
        self.first = self._measure(0, self.roi, self.rise)
        # A loop's region is fixed on its first frame, as `cine` fixes it.
        self.loop_roi = self.first.roi
        if self.kind == "loop":
            self._restart_loop()

    # -- measuring ------------------------------------------------------------------------
    def pixels(self, frame: int) -> np.ndarray:
        """Grey pixels of ``frame`` (0 for a still).

        Parameters
        ----------
        frame : int
            0-based frame number.

        Returns
        -------
        ndarray, shape (rows, cols), float32
            Intensities in 0..1 (a still's array itself: do not modify it).

        Raises
        ------
        IndexError
            No such frame.
        ImageReadError
            A loop's frame cannot be decoded.
        """
        if self.kind == "still":
            if frame != 0:
                raise IndexError(f"a still has one frame, 0; got {frame}")
            return self._still
        px = self.reader.pixels(frame)
        if px.shape != self.shape:  # as `cine` skips it: one region serves every frame of a loop
            raise ImageReadError(other_size(f"frame {frame}", px.shape, self.shape))
        return px

    def _measure(self, frame: int, roi: Roi | None, rise: str | None) -> Measurement:
        if roi is None and self.kind == "loop" and frame != 0:
            roi = self.loop_roi
        m = measure(self.pixels(frame), roi=roi, mm_per_px=self.mm_per_px, rise=rise,
                    scale_source=self.scale_source)
        m = replace(m, warnings=m.warnings + self._scale_warnings) if self._scale_warnings else m
        return m.worded(self.options.wording)

    def measure(self, *, frame: int = 0, roi: Roi | str | list | None = None, rise: str | None = None,
                apply: bool = False) -> dict:
        """Measure ``frame`` with ``roi`` and ``rise`` (as the page shows it).

        Parameters
        ----------
        frame : int
            0-based frame number.
        roi : Roi, "x,y,w,h", [x, y, w, h] or None
            Screen pixels of the whole frame (list values are rounded to integers). ``None``:
            the current region (the user's, else the one found automatically; on a loop's later
            frames, frame 0's).
        rise : {'right', 'left'} or None
            ``None``: detected.
        apply : bool
            Make ``roi`` and ``rise`` the session's (``rise=None``: detected from now on): the
            exports and the reproducing command use them, and when they change a loop is
            measured again with them (a new background run).

        Returns
        -------
        dict
            :func:`~pennaview.view.geometry.measurement_view` of the result, with ``frame``.

        Raises
        ------
        RoiError
            ``roi`` is not four numbers, or does not fit the frame.
        ValueError
            ``rise`` is neither ``'right'``, ``'left'`` nor ``None``.
        IndexError
            No such frame.
        """
        region = _as_roi(roi)
        if region is not None:
            region.validate(self.shape)
        if rise not in (None, "right", "left"):
            raise ValueError(f"`rise` must be right, left or automatic, got {rise!r}")
        use = region if region is not None else self.roi
        m = self._measure(frame, use, rise)
        if apply:
            with self._lock:
                changed = (use, rise) != (self.roi, self.rise)
                self.roi, self.rise = use, rise
                if frame == 0 or self.kind == "still":
                    self.first = m
                if self.kind == "loop" and changed:
                    self.loop_roi = use if use is not None else self.loop_roi
                    self._restart_loop()
        out = measurement_view(m)
        out["frame"] = frame
        return out

    def shown_measurement(self, frame: int) -> Measurement:
        """The measurement the page shows of ``frame``, with its fascicle segments.

        A still: the current one. A loop's frame the background analysis has done: measured
        again exactly as it measured it (:meth:`~pennaview.view.loop.LoopAnalysis.measure_frame`,
        the `cine` measurement); a frame not done yet: measured alone, with the current region
        and direction.

        Parameters
        ----------
        frame : int
            0-based frame number.

        Returns
        -------
        Measurement

        Raises
        ------
        IndexError
            No such frame.
        ImageReadError
            A loop's frame cannot be decoded.
        """
        if self.kind == "still" and frame == 0:
            return self.first
        loop = self.loop
        m = loop.measure_frame(frame, self.pixels(frame)) if loop is not None else None
        return m if m is not None else self._measure(frame, self.roi, self.rise)

    def segments(self, frame: int) -> list[list[float]]:
        """The fascicle segments of :meth:`shown_measurement` (a loop's frames are measured without
        them, as `cine` measures them; the page asks for those of the frame it shows).

        Parameters
        ----------
        frame : int
            0-based frame number.

        Returns
        -------
        list of list of float
            ``[x1, y1, x2, y2]`` per segment, screen pixels of the whole frame rounded to 0.1 px.

        Raises
        ------
        IndexError
            No such frame.
        """
        return overlay_geometry(self.shown_measurement(frame))["segments"]

    def _restart_loop(self) -> None:
        old = self.loop
        if old is not None:
            old.stop()
            # a loop measured again the other way moved on a generation of its own
            self._generation = max(self._generation, old.generation)
        self._generation += 1
        o = self.options
        self.loop = LoopAnalysis(self.path, roi=self.roi, rise=self.rise, fps_hz=o.fps_hz, mm_per_px=o.mm_per_px,
                                 workers=o.workers, generation=self._generation, wording=o.wording).start()

    # -- what the page reads ----------------------------------------------------------------
    def info(self) -> dict:
        """The page's start: the input, its frames, the settings and the first measurement.

        Returns
        -------
        dict
            ``input`` (file name), ``kind``, ``source_kind``, ``width`` and ``height`` (px),
            ``n_frames``, ``frame_rate_hz``, ``mm_per_px``, ``roi`` (``[x, y, w, h]`` or
            ``None``: automatic), ``rise``, ``first`` (:meth:`measure`'s view of frame 0),
            ``generation`` (the latest background run's number; 0 for a still), ``compare``
            (:func:`read_compare` or ``None``) and ``command`` (:meth:`command`).
        """
        first = measurement_view(self.first)
        first["frame"] = 0
        rows, cols = self.shape
        return {
            "input": self.path.name,
            "kind": self.kind,
            "source_kind": self.source_kind,
            "width": cols,
            "height": rows,
            "n_frames": self.n_frames,
            "frame_rate_hz": self.frame_rate_hz,
            "mm_per_px": self.mm_per_px,
            "roi": None if self.roi is None else self.roi.as_list(),
            "rise": self.rise,
            "first": first,
            "generation": self._generation,
            "compare": self.compare,
            "command": self.command(),
        }

    def frame_image(self, frame: int) -> tuple[bytes, str]:
        """Frame ``frame`` encoded for the page: ``(bytes, media type)``; PNG for a still, JPEG for a loop.

        The grey values are scaled to 8 bits; the last 48 frames encoded are kept for replay.

        Parameters
        ----------
        frame : int
            0-based frame number.

        Returns
        -------
        tuple of (bytes, str)
            The encoded frame and ``'image/png'`` or ``'image/jpeg'`` (quality 92).

        Raises
        ------
        IndexError
            No such frame.
        ImageReadError
            A loop's frame cannot be decoded.
        """
        with self._lock:
            hit = self._frames.get(frame)
            if hit is not None:
                self._frames.move_to_end(frame)
                return hit, self._media
        grey = np.clip(self.pixels(frame) * 255.0 + 0.5, 0, 255).astype(np.uint8)
        if self.kind == "still":
            ok, buf = cv2.imencode(".png", grey)
        else:
            ok, buf = cv2.imencode(".jpg", grey, [cv2.IMWRITE_JPEG_QUALITY, 92])
        if not ok:  # pragma: no cover - encoding a uint8 array does not fail
            raise OSError(f"could not encode frame {frame}")
        data = buf.tobytes()
        with self._lock:
            self._frames[frame] = data
            while len(self._frames) > _FRAME_CACHE:
                self._frames.popitem(last=False)
        return data, self._media

    @property
    def _media(self) -> str:
        return "image/png" if self.kind == "still" else "image/jpeg"

    def series(self, since: int = 0) -> bytes:
        """The loop's finished frames from ``since``, with the run's state, as JSON bytes.

        Parameters
        ----------
        since : int
            The records the page has already (:meth:`LoopAnalysis.records_json
            <pennaview.view.loop.LoopAnalysis.records_json>`).

        Returns
        -------
        bytes
            A UTF-8 JSON object: ``generation``, ``done``, ``n_frames``, ``frames_done``,
            ``warnings``, ``error`` (the run's state), ``since``, and ``frames``: the
            :func:`~pennaview.view.loop.frame_record` records from ``since`` on. A still:
            ``{"generation":0,"done":true,"frames":[]}``.
        """
        loop = self.loop
        if loop is None:
            return b'{"generation":0,"done":true,"frames":[]}'
        head = {"generation": loop.generation, "done": loop.done, "n_frames": loop.n_frames or self.n_frames,
                "frames_done": len(loop), "warnings": loop.warnings, "error": loop.error, "since": since}
        body = json.dumps(head, allow_nan=False)[:-1]
        return body.encode() + b',"frames":' + loop.records_json(since) + b"}"

    def tracked(self) -> dict:
        """The tracked (smoothed) series of the loop's finished frames, degrees and px / mm.

        Returns
        -------
        dict
            ``fascicle_angle_deg``, ``pennation_angle_deg``, ``thickness_px``,
            ``fascicle_length_px``, ``thickness_mm``, ``fascicle_length_mm``: one value per
            frame tracked (4 decimals; ``None`` where not finite), ``generation`` and ``n``
            (the frames tracked). Only ``generation`` and ``n = 0`` for a still, or before a
            loop's first frame is done.
        """
        loop = self.loop
        tr = loop.tracked() if loop is not None else None
        if tr is None:
            return {"generation": getattr(loop, "generation", 0), "n": 0}
        keys = ("fascicle_angle_deg", "pennation_angle_deg", "thickness_px", "fascicle_length_px",
                "thickness_mm", "fascicle_length_mm")
        out = {k: [None if not math.isfinite(v) else round(float(v), 4) for v in getattr(tr, k)] for k in keys}
        out["generation"], out["n"] = loop.generation, len(tr.fascicle_angle_deg)
        return out

    # -- exports --------------------------------------------------------------------------
    def command(self) -> str:
        """The command line that reproduces what is shown (region and direction as chosen).

        Returns
        -------
        str
            ``pennaview angle INPUT ...`` for a still, ``pennaview cine INPUT ... --out
            results.csv`` for a loop, with ``--roi``, ``--rise``, ``--fps`` and ``--mm-per-px``
            when set; shell-quoted.
        """
        args = ["pennaview", "angle" if self.kind == "still" else "cine", str(self.path)]
        if self.roi is not None:
            args += ["--roi", self.roi.as_text()]
        if self.rise is not None:
            args += ["--rise", self.rise]
        if self.options.fps_hz is not None:
            args += ["--fps", repr(self.options.fps_hz)]
        if self.options.mm_per_px is not None:
            args += ["--mm-per-px", repr(self.options.mm_per_px)]
        if self.kind == "loop":
            args += ["--out", "results.csv"]
        return " ".join(shlex.quote(a) for a in args)

    def export_csv(self) -> bytes:
        """A still: one row of the ``angle`` fields; a loop: the ``pennaview cine`` CSV of the frames done.

        Returns
        -------
        bytes
            UTF-8 CSV. A still's columns: the ``angle --json`` fields with ``roi`` as ``roi_x,
            roi_y, roi_w, roi_h``, then ``mm_per_px`` and ``warning`` (the warnings joined by
            ``"; "``); a loop's: :meth:`LoopAnalysis.csv_bytes
            <pennaview.view.loop.LoopAnalysis.csv_bytes>`.
        """
        if self.kind == "loop":
            return self.loop.csv_bytes()
        d = self.first.to_dict()
        cells = {k: ("" if v is None else str(v)) for k, v in d.items() if k not in ("roi", "warnings")}
        cells.update(zip(("roi_x", "roi_y", "roi_w", "roi_h"), map(str, d["roi"])))
        cells["mm_per_px"] = "" if self.mm_per_px is None else repr(self.mm_per_px)
        cells["warning"] = "; ".join(d["warnings"])
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(_STILL_CSV)
        w.writerow([cells[c] for c in _STILL_CSV])
        return buf.getvalue().encode()

    def export_xlsx(self) -> bytes:
        """The CSV export as an Excel workbook (sheet ``rows``; sheet ``run``: the settings and the
        command), as ``cine --out x.xlsx`` writes it.

        Returns
        -------
        bytes
            The ``.xlsx`` file (:func:`~pennaview.io.tables.convert_csv` of :meth:`export_csv`).
        """
        import tempfile

        from pennaview.io.tables import convert_csv

        params = {"input": str(self.path), "kind": self.kind, "command": self.command(),
                  "roi": None if self.roi is None else self.roi.as_text(), "rise": self.rise,
                  "mm_per_px": self.mm_per_px}
        with tempfile.TemporaryDirectory(prefix="pennaview-view-") as d:
            rows = Path(d) / "rows.csv"
            rows.write_bytes(self.export_csv())
            return convert_csv(rows, Path(d) / "result.xlsx", params=params).read_bytes()

    def export_json(self) -> bytes:
        """What is shown as one JSON object: the settings, the command, and the measurement(s).

        Returns
        -------
        bytes
            UTF-8 JSON: ``input``, ``kind``, ``command``, ``roi`` (``[x, y, w, h]`` or
            ``None``), ``rise``, ``mm_per_px``; a still adds ``measurement`` (the ``angle
            --json`` object); a loop adds ``frame_rate_hz``, ``n_frames``, ``done``,
            ``warnings`` and ``frames`` (the records of the frames done, without their overlay
            geometry, each with ``tracked``: its :meth:`tracked` values once tracked), and
            ``compare`` when given.
        """
        out = {"input": str(self.path), "kind": self.kind, "command": self.command(),
               "roi": None if self.roi is None else self.roi.as_list(), "rise": self.rise,
               "mm_per_px": self.mm_per_px}
        if self.kind == "still":
            out["measurement"] = self.first.to_dict()
        else:
            loop = self.loop
            frames = json.loads(loop.records_json())
            tr = self.tracked()
            for i, f in enumerate(frames):
                if f["m"] is not None:
                    f["m"].pop("geometry", None)
                if i < tr["n"]:
                    f["tracked"] = {k: tr[k][i] for k in tr if k not in ("generation", "n")}
            out.update(frame_rate_hz=self.frame_rate_hz, n_frames=self.n_frames, done=loop.done,
                       warnings=loop.warnings, frames=frames)
            if self.compare is not None:
                out["compare"] = self.compare
        return json.dumps(out, allow_nan=False, indent=1).encode()

    def overlay_png(self, frame: int = 0) -> bytes:
        """The overlay picture of ``frame`` (:meth:`shown_measurement`) as ``angle --overlay`` draws it.

        Parameters
        ----------
        frame : int
            0-based frame number.

        Returns
        -------
        bytes
            A colour PNG: the frame (its width, its rows) with the values in a text strip below.

        Raises
        ------
        IndexError
            No such frame.
        """
        from pennaview.plot.overlay import render_overlay

        ok, buf = cv2.imencode(".png", render_overlay(self.pixels(frame), self.shown_measurement(frame)))
        if not ok:  # pragma: no cover
            raise OSError(f"could not encode the overlay of frame {frame}")
        return buf.tobytes()

    def close(self) -> None:
        """Stop the background analysis (its worker processes too) and release the input."""
        if self.loop is not None:
            self.loop.stop()
        if self.reader is not None:
            self.reader.close()


def _as_roi(roi) -> Roi | None:
    if roi is None or isinstance(roi, Roi):
        return roi
    if isinstance(roi, str):
        return Roi.parse(roi)
    try:
        x, y, w, h = (int(round(float(v))) for v in roi)
    except (TypeError, ValueError):
        raise RoiError(f"`roi` must be X,Y,W,H (four integers), got {roi!r}") from None
    return Roi(x, y, w, h)
