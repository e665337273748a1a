"""The per-frame CSV of ``pennaview cine``: its columns, and a writer that never loses a frame.

Columns, in order (one row per frame):

- ``frame``, ``time_s``
- the ``pennaview angle --json`` fields (``docs/design.md``), with ``roi`` written as four integer
  columns ``roi_x, roi_y, roi_w, roi_h`` and ``warnings`` moved to the last column. In a
  finished file the angle, thickness and length fields hold the **tracked** values
  (:mod:`pennaview.cine.series`); ``quality``, ``fascicles_rise`` and the region are the frame's own.
- the single-frame (**raw**) values beside them: ``fascicle_angle_raw_deg``,
  ``pennation_angle_raw_deg``, ``superficial_aponeurosis_angle_raw_deg``,
  ``deep_aponeurosis_angle_raw_deg``, ``thickness_raw_px``, ``fascicle_length_raw_px``,
  ``thickness_raw_mm``, ``fascicle_length_raw_mm``
- ``fascicle_angle_sd_deg``: the smoother's standard deviation of the tracked fascicle angle
- ``tracked``: ``1`` when the row's angle fields hold tracked values, ``0`` when they hold the
  raw ones (a frame without a measurement, or a run that was interrupted)
- ``warning``: the frame's warnings joined with ``"; "``, empty when none.

Empty cells are values that could not be measured.

How no frame is lost (:class:`CineCsvWriter`): each finished frame is appended to ``OUT.part``
and flushed at once (fsynced about once a second). At the end the tracked values are merged in,
the complete table is written to a temporary file and moved onto ``OUT`` in one step. If the run
stops early (an exception, Ctrl-C, SIGTERM turned into an exception by the CLI), the part file
is closed and renamed to ``OUT``: every finished frame is there, with its raw values
(``tracked`` = 0). After a hard kill, the finished frames are in ``OUT.part``.
"""

from __future__ import annotations

import contextlib
import csv
import math
import os
import time
from pathlib import Path

from pennaview.cine.series import TrackedSeries
from pennaview.cine.stream import FrameResult
from pennaview.io.atomic import atomic_write
from pennaview.measurement.result import CONTRACT_KEYS

__all__ = ["COLUMNS", "TRACKED_COLUMNS", "RAW_COLUMNS", "CineCsvWriter", "frame_row", "part_path"]

# Contract fields whose values are tracked in a finished file, and their raw twins.
TRACKED_COLUMNS = CONTRACT_KEYS[: CONTRACT_KEYS.index("fascicles_rise")]
RAW_COLUMNS = tuple(
    c.replace("_deg", "_raw_deg") if c.endswith("_deg") else c.replace("_px", "_raw_px").replace("_mm", "_raw_mm")
    for c in TRACKED_COLUMNS
)
_CONTRACT_COLUMNS = tuple(
    c for k in CONTRACT_KEYS if k != "warnings" for c in (("roi_x", "roi_y", "roi_w", "roi_h") if k == "roi" else (k,))
)
COLUMNS = ("frame", "time_s") + _CONTRACT_COLUMNS + RAW_COLUMNS + ("fascicle_angle_sd_deg", "tracked", "warning")

# Decimals written, as in Measurement.to_dict.
_DECIMALS = {"_deg": 4, "_px": 3, "_mm": 4}
_FSYNC_EVERY_S = 1.0


def part_path(path: str | os.PathLike) -> Path:
    """Where rows are streamed while a run is going: ``OUT.part`` beside ``OUT``.

    Parameters
    ----------
    path : path-like
        ``OUT``, the finished table.

    Returns
    -------
    Path

    Examples
    --------
    >>> part_path("runs/r.csv").as_posix()
    'runs/r.csv.part'
    """
    p = Path(path)
    return p.with_name(p.name + ".part")


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    return str(v)


def _rounded(column: str, v: float) -> str:
    if not math.isfinite(v):
        return ""
    for suffix, nd in _DECIMALS.items():
        if column.endswith(suffix):
            return repr(round(float(v), nd))
    return repr(float(v))


def frame_row(result: FrameResult, *, time_decimals: int = 6) -> list[str]:
    """The CSV row of one frame, raw values in the angle fields (``tracked`` = 0).

    Parameters
    ----------
    result : FrameResult
    time_decimals : int
        Decimals of ``time_s``.

    Returns
    -------
    list of str
        One cell per :data:`COLUMNS` entry; empty where nothing was measured.

    Examples
    --------
    >>> row = frame_row(FrameResult(3, 0.1, None, ("frame 3: unreadable",)))
    >>> dict(zip(COLUMNS, row))["warning"], dict(zip(COLUMNS, row))["fascicle_angle_deg"]
    ('frame 3: unreadable', '')
    """
    cells = {c: "" for c in COLUMNS}
    cells["frame"] = str(int(result.index))
    if result.time_s is not None and math.isfinite(result.time_s):
        cells["time_s"] = repr(round(float(result.time_s), time_decimals))
    m = result.measurement
    if m is not None:
        d = m.to_dict()
        for k, v in d.items():
            if k == "roi":
                cells["roi_x"], cells["roi_y"], cells["roi_w"], cells["roi_h"] = (str(int(x)) for x in v)
            elif k in cells and k != "warnings":
                cells[k] = _fmt(v)
        for c, raw in zip(TRACKED_COLUMNS, RAW_COLUMNS):
            cells[raw] = cells[c]
    cells["tracked"] = "0"
    cells["warning"] = "; ".join(" ".join(str(w).split()) for w in result.all_warnings)
    return [cells[c] for c in COLUMNS]


class CineCsvWriter:
    """Stream frame rows to ``OUT.part``; finish atomically onto ``OUT``, or keep what was done.

    Use as a context manager: leaving the block without :meth:`finish` (an exception, an
    interrupt) calls :meth:`abandon`, which keeps every written row at ``OUT``.

    Parameters
    ----------
    path : path-like
        ``OUT``; its folder is created, and ``OUT.part`` is opened with the header at once.

    Attributes
    ----------
    path : Path
        ``OUT``.
    part : Path
        ``OUT.part``, the rows written so far.
    rows : int
        Rows written.

    Raises
    ------
    IsADirectoryError
        ``path`` is an existing folder.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "r.csv"
    >>> with CineCsvWriter(out) as w:
    ...     w.write(FrameResult(0, 0.0, None, ("frame 0: unreadable",)))
    ...     _ = w.finish(None)
    >>> out.read_text().splitlines()[0].startswith("frame,time_s,fascicle_angle_deg")
    True
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        if self.path.is_dir():
            raise IsADirectoryError(f"`out` {self.path} is a folder; give a file name such as results.csv")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.part = part_path(self.path)
        try:
            self._f = open(self.part, "w", newline="", encoding="utf-8")
        except OSError as exc:  # the error names the file asked for, not the part file beside it
            raise OSError(exc.errno, exc.strerror, str(self.path)) from None
        self._csv = csv.writer(self._f, lineterminator="\n")
        self._csv.writerow(COLUMNS)
        self._f.flush()
        self._synced = time.monotonic()
        self.rows = 0
        self._closed = False

    def write(self, result: FrameResult) -> None:
        """Append one frame's row and flush it to the operating system.

        Parameters
        ----------
        result : FrameResult
        """
        self.write_row(frame_row(result))

    def write_row(self, row: list[str]) -> None:
        """Append a row made earlier by :func:`frame_row` (a run kept in memory), and flush it.

        Parameters
        ----------
        row : list of str
            In :data:`COLUMNS` order.
        """
        self._csv.writerow(row)
        self._f.flush()
        self.rows += 1
        now = time.monotonic()
        if now - self._synced >= _FSYNC_EVERY_S:
            os.fsync(self._f.fileno())
            self._synced = now

    def finish(self, tracked: TrackedSeries | None, *, run_warnings: tuple[str, ...] | list[str] = (),
               rise_undecided: bool = False) -> Path:
        """Merge the tracked values into the rows and replace ``OUT`` atomically.

        Parameters
        ----------
        tracked : TrackedSeries or None
            One value per written row (``None``: keep raw values, ``tracked`` = 0).
        run_warnings : sequence of str
            Run-level warnings, appended to the last row's ``warning``.
        rise_undecided : bool
            No direction was decided for the loop (no frame was measured): ``fascicles_rise``
            and ``rise_source`` are left empty in every row.

        Returns
        -------
        Path
            ``OUT``; ``OUT.part`` is gone.

        Raises
        ------
        ValueError
            ``tracked`` holds another number of values than rows were written.
        """
        self._close_part()
        tr = tracked.as_dict() if tracked is not None else None
        if tr is not None:
            lengths = {len(v) for v in tr.values()}
            if lengths != {self.rows}:
                raise ValueError(f"`tracked` has {sorted(lengths)} values for {self.rows} rows")
        col = {c: i for i, c in enumerate(COLUMNS)}
        with open(self.part, newline="", encoding="utf-8") as src, \
                atomic_write(self.path, newline="", encoding="utf-8") as dst:
            reader = csv.reader(src)
            out = csv.writer(dst, lineterminator="\n")
            out.writerow(next(reader))
            prev = None
            for i, row in enumerate(reader):
                if rise_undecided:
                    row[col["fascicles_rise"]] = row[col["rise_source"]] = ""
                if tr is not None:
                    _merge(row, i, tr, col, tracked.warnings)
                if prev is not None:
                    out.writerow(prev)
                prev = row
            if prev is not None:
                if run_warnings:
                    w = prev[col["warning"]]
                    prev[col["warning"]] = "; ".join([w] * bool(w) + [" ".join(s.split()) for s in run_warnings])
                out.writerow(prev)
        os.unlink(self.part)
        return self.path

    def abandon(self, *, keep_empty: bool = True) -> Path | None:
        """Stop early: the rows written so far become ``OUT`` (raw values, ``tracked`` = 0).

        Parameters
        ----------
        keep_empty : bool
            With False and no row written, nothing is left behind (a run that failed before
            its first frame leaves no file).

        Returns
        -------
        Path or None
            ``OUT``, or None when no file was left.
        """
        if self._closed and not self.part.exists():
            return self.path if self.path.exists() else None
        self._close_part()
        if self.rows == 0 and not keep_empty:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.part)
            return None
        os.replace(self.part, self.path)
        return self.path

    def discard(self) -> None:
        """Drop the rows written so far (``OUT.part``); ``OUT`` is left as it was.

        For a second pass over a loop whose first pass is already kept at ``OUT``.
        """
        self._close_part()
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.part)

    def _close_part(self) -> None:
        if not self._closed:
            self._f.flush()
            os.fsync(self._f.fileno())
            self._f.close()
            self._closed = True

    def __enter__(self) -> "CineCsvWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self.part.exists():
            self.abandon()


def _merge(row: list[str], i: int, tr: dict, col: dict, notes: tuple[str, ...]) -> None:
    fa = tr["fascicle_angle_deg"][i]
    if not math.isfinite(fa):
        return
    for c in TRACKED_COLUMNS:
        v = tr[c][i]
        if math.isfinite(v):
            row[col[c]] = _rounded(c, float(v))
    row[col["fascicle_angle_sd_deg"]] = _rounded("fascicle_angle_sd_deg", float(tr["fascicle_angle_sd_deg"][i]))
    row[col["tracked"]] = "1"
    note = notes[i] if i < len(notes) else ""
    if note:
        w = row[col["warning"]]
        row[col["warning"]] = f"{w}; {note}" if w else note
