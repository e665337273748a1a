"""The batch's unit of work: one input in, one result file out, whatever runs it.

:func:`run_job` is plain library code on picklable values (paths as strings, parameters as a
frozen dataclass), so the local process pool and a Dask cluster run the very same function.
It never raises for a bad input: the error becomes the :class:`JobResult`.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path

import pennaview
from pennaview.batch import _analysis
from pennaview.batch.kinds import InputKind, Status
from pennaview.batch.record import (
    RECORD_KEY,
    cine_record_path,
    overlay_path,
    cine_result_path,
    read_up_to_date_record,
    sha256_file,
    sha256_input,
    still_result_path,
)
from pennaview.batch.stats import STAT_COLUMNS, FrameSummary
from pennaview.errors import PennaviewError
from pennaview.io.atomic import atomic_write
from pennaview.types import Roi

__all__ = ["Params", "Job", "JobResult", "run_job", "one_line"]


@dataclass(frozen=True)
class Params:
    """Analysis parameters shared by every input of a batch (recorded with each result).

    Attributes
    ----------
    roi : Roi or None
        Region analysed in every input; None finds the ultrasound field automatically.
    fps_hz : float or None
        Frame rate for cine inputs that record none (frame folders).
    mm_per_px : float or None
        Scale overriding whatever the files record.
    rise : {'right', 'left'} or None
        The fascicles' direction when known (``--regions`` column ``rise``); None detects it.
    roi_in_regions : bool
        ``roi`` is a ``--regions`` row's (its ``roi`` cell), which a message about the region
        then names. Not recorded: it changes no result.
    mm_per_px_in_regions : bool
        ``mm_per_px`` is a ``--regions`` row's, which a warning about the scale then names. Not
        recorded either.

    Examples
    --------
    >>> Params(roi=Roi(0, 0, 64, 48), mm_per_px=0.1).to_dict()
    {'roi': [0, 0, 64, 48], 'fps_hz': None, 'mm_per_px': 0.1}
    >>> Params(rise="left").to_dict()["rise"]
    'left'
    """

    roi: Roi | None = None
    fps_hz: float | None = None
    mm_per_px: float | None = None
    rise: str | None = None
    roi_in_regions: bool = False
    mm_per_px_in_regions: bool = False

    def __post_init__(self) -> None:
        for name in ("fps_hz", "mm_per_px"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"`{name}` must be a positive number, got {v!r}")
        if self.roi is not None and not isinstance(self.roi, Roi):
            raise ValueError(f"`roi` must be a Roi, got {self.roi!r}")
        if self.rise not in (None, "right", "left"):
            raise ValueError(f"`rise` must be right or left, got {self.rise!r}")

    def in_own_words(self, message: str) -> str:
        """``message`` naming a ``--regions`` row's own cells where its region or scale came
        from there, not the ``roi`` and ``mm_per_px`` every input shares (the batch's options).

        Parameters
        ----------
        message : str
            In the library's words.

        Returns
        -------
        str

        Examples
        --------
        >>> p = Params(roi=Roi(90, 0, 20, 20), roi_in_regions=True)
        >>> p.in_own_words("a.png: `roi` 90,0,20,20 lies outside the 100x80 image")
        'a.png: the roi cell of `regions` (90,0,20,20) lies outside the 100x80 image'
        >>> Params(mm_per_px=1000.0, mm_per_px_in_regions=True).in_own_words("check `mm_per_px`")
        'check the mm_per_px cell of `regions`'
        """
        if self.roi_in_regions and self.roi is not None:
            text = self.roi.as_text()
            message = message.replace(f"`roi` {text}", f"the roi cell of `regions` ({text})")
            message = message.replace("`roi`", "the roi cell of `regions`")
        if self.mm_per_px_in_regions:
            message = message.replace("`mm_per_px`", "the mm_per_px cell of `regions`")
        return message

    def to_dict(self) -> dict:
        """JSON-ready values, as recorded in the provenance.

        Returns
        -------
        dict
            ``roi`` (``[x, y, w, h]`` or None), ``fps_hz``, ``mm_per_px``, and ``rise`` only
            when given (so the records of earlier versions stay up to date).
        """
        d = {
            "roi": None if self.roi is None else self.roi.as_list(),
            "fps_hz": None if self.fps_hz is None else float(self.fps_hz),
            "mm_per_px": None if self.mm_per_px is None else float(self.mm_per_px),
        }
        if self.rise is not None:
            d["rise"] = self.rise
        return d


@dataclass(frozen=True)
class Job:
    """One input of a batch, ready to run anywhere that sees the same file system.

    Attributes
    ----------
    input : str
        The input's path as given, for the summary and messages (files, or a folder of
        frames).
    name : str
        Its result name (:func:`pennaview.batch.naming.assign_names`).
    out_dir : str
        The batch's output folder, absolute (a worker's working folder may differ).
    path : str
        The input's absolute path, read by the worker; default: ``input`` made absolute
        here.
    params : Params
    force : bool
        Recompute even when an up-to-date result exists.
    cine_workers : int
        Processes a cine analysis may use for itself; 1 when the batch already keeps every
        core busy. It does not change results, so it is not recorded.
    overlay_writer : callable or None
        ``overlay_writer(path, pixels, measurement)`` draws a still's overlay to
        ``DIR/<name>.overlay.png`` (the CLI passes :func:`pennaview.plot.overlay.write_overlay`;
        a module-level function, so it travels to worker processes). None: no overlay.
    wording : callable or None
        Applied to every message the job writes: the result's warnings and the error (the CLI
        passes ``pennaview.cli.option_words``, to name its options; a module-level function
        too). None: the library's words (`fps_hz`). It is not recorded: an up-to-date result kept
        from an earlier run keeps the words it was written in.

    Examples
    --------
    >>> import os
    >>> j = Job("scans/a.png", "a", "out")
    >>> os.path.isabs(j.out_dir) and os.path.isabs(j.path)
    True
    """

    input: str
    name: str
    out_dir: str
    params: Params = Params()
    force: bool = False
    cine_workers: int = 1
    path: str = ""
    overlay_writer: object = None
    wording: object = None

    def __post_init__(self) -> None:
        # Absolute now, in the process that knows the working folder the names refer to.
        object.__setattr__(self, "out_dir", os.path.abspath(self.out_dir))
        object.__setattr__(self, "path", os.path.abspath(self.path or self.input))


@dataclass(frozen=True)
class JobResult:
    """What became of one input: one row of ``summary.csv``.

    Attributes
    ----------
    input, name : str
        The input as given and its result name.
    status : Status
    kind : InputKind or None
        Still or cine (None when the input could not be read).
    result : str
        The result file's name inside the output folder ("" on error).
    summary : FrameSummary or None
    seconds : float
        The time its analysis took (for a skipped input, the time recorded when it was made).
    error : str
        One line, for an error row.
    cpu_seconds : float
        The processor time the job's own process spent on it in this run (not counting a cine
        analysis's helper processes).

    Examples
    --------
    >>> r = JobResult("a.png", "a", Status.ERROR, error="no such file or folder: a.png")
    >>> r.to_row()["status"], r.frames, r.computed
    ('error', 0, False)
    """

    input: str
    name: str
    status: Status
    kind: InputKind | None = None
    result: str = ""
    summary: FrameSummary | None = None
    seconds: float = 0.0
    error: str = ""
    cpu_seconds: float = field(default=0.0, compare=False)

    @classmethod
    def failed(cls, job: "Job", message: str) -> "JobResult":
        """The error row of a job that could not run to its end.

        Parameters
        ----------
        job : Job
        message : str
            Why; put on one line, in ``job.wording``'s words.

        Returns
        -------
        JobResult
            Status ``error``.
        """
        error = _worded(job, " ".join(message.split()))
        return cls(input=job.input, name=job.name, status=Status.ERROR, error=error)

    @property
    def frames(self) -> int:
        """Frames in the result (0 without a summary)."""
        return 0 if self.summary is None else self.summary.frames

    @property
    def computed(self) -> bool:
        """True when this run analysed the input (ok), rather than keeping or failing it."""
        return self.status is Status.OK

    def to_row(self) -> dict:
        """The ``summary.csv`` row: contract columns, statistics, then ``warnings``.

        Returns
        -------
        dict of str to str or int
            Column -> cell; empty cells where the input has no summary.
        """
        s = self.summary
        row = {
            "input": self.input,
            "status": self.status.value,
            "result": self.result,
            "frames": "" if s is None else s.frames,
            "unmeasured_frames": "" if s is None else s.unmeasured_frames,
            "seconds": f"{self.seconds:.3f}",
            "error": self.error,
            "fascicles_rise": "" if s is None else s.fascicles_rise,
        }
        for col in STAT_COLUMNS:
            v = None if s is None else s.stats.get(col)
            row[col] = "" if v is None else repr(float(v))
        row["warnings"] = "" if s is None else s.warnings
        return row


def run_job(job: Job) -> JobResult:
    """Analyse one input and write its result atomically, or keep an up-to-date one.

    A still gets ``DIR/<name>.json``: the ``pennaview angle --json`` object plus a
    ``provenance`` record. A cine input gets ``DIR/<name>.csv`` (the ``pennaview cine`` CSV)
    and its record ``DIR/<name>.provenance.json``. The record holds the input's sha256, the
    parameters, the pennaview version, the time taken and the frame summary; a later run
    with the same three skips the input (status ``skipped``) unless ``job.force``.

    Parameters
    ----------
    job : Job

    Returns
    -------
    JobResult
        Status ``error`` with a one-line message for anything that went wrong with this
        input; this function does not raise for a bad input.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "notes.png").write_text("not an image")
    >>> r = run_job(Job(str(d / "notes.png"), "notes", str(d / "out")))
    >>> r.status.value, bool(r.error)
    ('error', True)
    """
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        result = _run(job, t0)
    except Exception as exc:  # one bad input must never stop the batch
        result = JobResult(
            input=job.input,
            name=job.name,
            status=Status.ERROR,
            seconds=time.perf_counter() - t0,
            error=_worded(job, job.params.in_own_words(one_line(exc))),
        )
    return replace(result, cpu_seconds=time.process_time() - c0)


def one_line(exc: BaseException) -> str:
    """An exception as one line; unexpected kinds keep their type name for the bug report.

    Parameters
    ----------
    exc : BaseException

    Returns
    -------
    str
        The message with its whitespace collapsed; prefixed with the type's name unless the
        exception is a :class:`~pennaview.errors.PennaviewError` or an :class:`OSError`.

    Examples
    --------
    >>> one_line(FileNotFoundError("no such file:\\n a.png")), one_line(KeyError("x"))
    ('no such file: a.png', "KeyError: 'x'")
    """
    text = " ".join(str(exc).split())
    if isinstance(exc, (PennaviewError, OSError)) and text:
        return text
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _worded(job: Job, message: str) -> str:
    return message if job.wording is None else job.wording(message)


def _run(job: Job, t0: float) -> JobResult:
    path = Path(job.path)
    if not (path.exists() or path.is_symlink()):
        if set("*?[") & set(job.input):
            raise FileNotFoundError(f"no file matches the pattern {job.input!r}")
        raise FileNotFoundError(f"no such file or folder: {job.input}")
    out_dir = Path(job.out_dir)
    params = job.params.to_dict()
    version = pennaview.__version__
    digest = sha256_input(path)
    overlay = overlay_path(out_dir, job.name) if job.overlay_writer is not None else None
    if not job.force:
        rec = read_up_to_date_record(
            out_dir, job.name, input_sha256=digest, params=params, version=version
        )
        # a still whose overlay was asked for but is missing is done again
        if rec is not None and (overlay is None or rec["kind"] != InputKind.STILL.value or overlay.exists()):
            return JobResult(
                input=job.input,
                name=job.name,
                status=Status.SKIPPED,
                kind=InputKind(rec["kind"]),
                result=rec["result"],
                summary=FrameSummary.from_dict(rec["summary"]),
                seconds=float(rec.get("seconds", 0.0)),
            )
    record = {
        "input": job.input,
        "input_path": job.path,
        "input_sha256": digest,
        "params": params,
        "pennaview_version": version,
    }
    kind, still = _analysis.classify(path)
    out_dir.mkdir(parents=True, exist_ok=True)
    if kind is InputKind.STILL:
        obj, summary = _analysis.analyse_still(path, job.params, image=still, overlay=overlay,
                                               overlay_writer=job.overlay_writer, wording=job.wording)
        seconds = time.perf_counter() - t0
        target = still_result_path(out_dir, job.name)
        record.update(_tail(kind, target, seconds, summary))
        obj[RECORD_KEY] = record
        with atomic_write(target, encoding="utf-8") as f:
            json.dump(obj, f, indent=2, allow_nan=False)
            f.write("\n")
    else:
        target = cine_result_path(out_dir, job.name)
        summary = _analysis.analyse_cine_to_csv(path, job.params, target, workers=job.cine_workers,
                                                wording=job.wording)
        seconds = time.perf_counter() - t0
        record.update(_tail(kind, target, seconds, summary))
        record["result_sha256"] = sha256_file(target)
        # Written after the CSV: a record always describes a complete CSV.
        with atomic_write(cine_record_path(out_dir, job.name), encoding="utf-8") as f:
            json.dump(record, f, indent=2, allow_nan=False)
            f.write("\n")
    return JobResult(
        input=job.input,
        name=job.name,
        status=Status.OK,
        kind=kind,
        result=target.name,
        summary=summary,
        seconds=seconds,
    )


def _tail(kind: InputKind, target: Path, seconds: float, summary: FrameSummary) -> dict:
    return {
        "kind": kind.value,
        "result": target.name,
        "seconds": round(seconds, 3),
        "finished_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "host": os.uname().nodename if hasattr(os, "uname") else "",
        "summary": summary.to_dict(),
    }
