"""``pennaview cine``: one CSV row per frame of a loop, tracked over time, never losing work.

The columns are described in :mod:`pennaview.cine.table` (``roi`` as ``roi_x, roi_y, roi_w,
roi_h``; tracked values in the ``angle`` fields, single-frame values in the ``*_raw_*`` columns).
"""

from __future__ import annotations

import contextlib
import shutil
import signal
import sys
import tempfile
import threading
from pathlib import Path

import typer

from pennaview.cli import app, option_words
from pennaview.cli._common import RISE_HELP, figure_name, parse_rise, parse_roi, positive, table_name, video_name
from pennaview.cli._progress import ProgressLine

__all__ = ["cine"]


@app.command()
def cine(
    input: Path = typer.Argument(..., metavar="INPUT", help="Video (MP4, AVI), multi-frame DICOM, TIFF stack or folder of frames."),
    roi: str | None = typer.Option(None, "--roi", help="Region X,Y,W,H in pixels for every frame; default: the field found on the first frame."),
    fps: float | None = typer.Option(None, "--fps", help="Frame rate in Hz, used when the input records no frame times (the input's own timing wins; a disagreeing --fps is warned)."),
    mm_per_px: float | None = typer.Option(None, "--mm-per-px", help="Pixel size in mm; default: the input's own, if any."),
    rise: str | None = typer.Option(None, "--rise", metavar="right|left", help=RISE_HELP),
    out: Path | None = typer.Option(None, "--out", help="Results table: .csv (rows streamed as frames finish), .xlsx (an Excel workbook: sheets rows and run) or .json; default: CSV on stdout at the end."),
    plot: Path | None = typer.Option(None, "--plot", help="Figure (PNG, PDF, SVG): angles, thickness and fascicle length against time."),
    workers: int = typer.Option(2, "--workers", min=1, help="Processes (or threads) measuring frames."),
    parallel: str = typer.Option("processes", "--parallel", help="How frames are spread over cores: processes or threads."),
    track: bool = typer.Option(True, "--track/--no-track", help="Smooth the series over time (raw values are kept beside)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress or summary on stderr (warnings still are)."),
    overlay_video: Path | None = typer.Option(None, "--overlay-video", help="Also write every frame with its lines and tracked values drawn: a video (.mp4, .avi) or a folder of PNG frames (a name without a suffix)."),
) -> None:
    """Measure every frame of a cine loop: one row per frame.

    Columns: frame, time_s, the `angle` fields (roi as roi_x, roi_y, roi_w, roi_h; angles,
    thickness and fascicle length tracked over time), the single-frame values (*_raw_*),
    fascicle_angle_sd_deg, tracked (1 when the row holds tracked values), warning. Rows are
    streamed to a CSV as frames finish; an interrupted run keeps every finished frame (in
    the --out file, whatever its format). Progress goes to stderr (--quiet: none).

    Every frame is measured with one fascicle direction: --rise, else the first frame's,
    checked against all frames' own evidence (measured again the other way when most frames
    lean against it); rise_source says loop or given (both empty when no frame was measured,
    so no direction was decided). A single-frame jump faster than a muscle
    moves is refused (the tracked value stays, the raw one is in *_raw_*, with a warning).

    \f
    Each parameter is the argument or option beside it; its ``help=`` says what it does
    (``pennaview cine -h``).

    Parameters
    ----------
    input, roi, fps, mm_per_px, rise, out, plot
        ``INPUT``, ``--roi``, ``--fps``, ``--mm-per-px``, ``--rise``, ``--out``, ``--plot``.
    workers, parallel, track, quiet
        ``--workers``, ``--parallel``, ``--track/--no-track``, ``--quiet``.
    overlay_video
        ``--overlay-video``.
    """
    from pennaview.cine.direction import UNDECIDED
    from pennaview.cine.run import write_cine_csv
    from pennaview.cine.stream import Parallel

    positive(fps, "--fps")
    positive(mm_per_px, "--mm-per-px")
    region = parse_roi(roi)
    given_rise = parse_rise(rise)
    if parallel not in {p.value for p in Parallel}:
        raise typer.BadParameter(f"must be processes or threads, got {parallel!r}", param_hint="'--parallel'")
    figure_name(plot, inputs=[input])
    video_name(overlay_video, inputs=[input])
    fmt = table_name(out, inputs=[input]) or "csv"
    params = {"input": str(input), "roi": roi, "fps": fps, "mm_per_px": mm_per_px, "rise": given_rise,
              "track": track}

    def stopped(kept: Path | None, rows: int, exc: BaseException) -> None:
        if kept is not None and out is None:
            # No file to keep them in: the finished rows go to stdout, as a run would.
            _copy_to_stdout(kept)
        elif kept is not None:
            why = "interrupted" if isinstance(exc, (KeyboardInterrupt, SystemExit)) else "stopped"
            where = _finish_table(kept, out, fmt, params, rows=rows, complete=False)
            typer.echo(f"{why}: the {rows} finished frames are in {where}", err=True)

    # Rows always stream to a CSV: `out` itself for .csv, else a hidden one beside `out`,
    # turned into the workbook / JSON once the run ends (or stops).
    tmpdir = tempfile.mkdtemp(prefix="pennaview-cine-") if out is None else None
    if tmpdir is not None:
        target = Path(tmpdir) / "results.csv"
    else:
        target = out if fmt == "csv" else out.with_name(f".{out.name}.rows.csv")
    progress = ProgressLine("frames", enabled=not quiet)
    if overlay_video is not None:
        from pennaview.plot.video import FrameLines

        progress = FrameLines(inner=progress)  # keeps each frame's lines for the video
    try:
        with _sigterm_as_interrupt():
            done = write_cine_csv(
                input, target, roi=region, fps_hz=fps, mm_per_px=mm_per_px, workers=workers,
                parallel=parallel, track=track, rise=given_rise, progress=progress,
                on_stop=stopped, wording=option_words,
            )
        direction = option_words(done.direction.describe()) if done.direction is not None else UNDECIDED
        if not quiet:
            typer.echo(direction, err=True)
        for w in done.warnings:  # warnings always reach stderr; --quiet silences progress only
            typer.echo(f"warning: {w}", err=True)
        if out is not None:
            _finish_table(done.path, out, fmt, params, rows=done.rows, complete=True,
                          warnings=done.warnings)
            if not quiet:  # said now: a figure or video that fails later must not hide it
                typer.echo(f"{done.rows} frames ({done.frames_without_fascicle_angle} without a fascicle angle) "
                           f"written to {out}", err=True)
        else:
            _copy_to_stdout(done.path)  # the rows first: a figure or video that fails must not lose them
        if plot is not None:
            from pennaview.plot.cine import plot_cine

            title = f"{input.name}\n{direction}"
            plot_cine(done.series, done.tracked, plot, title=title)
        if overlay_video is not None:
            from pennaview.plot.video import tracked_values, write_overlay_video

            try:
                write_overlay_video(input, overlay_video, progress, values=tracked_values(done.tracked), fps_hz=fps)
            except KeyboardInterrupt:
                kept = f"the table is complete in {out}" if out is not None else "the rows were printed"
                typer.echo(f"interrupted while drawing the overlay video (not written); {kept}", err=True)
                raise
            if not quiet:
                typer.echo(f"overlay video written to {overlay_video}", err=True)
        if plot is not None and not quiet:
            typer.echo(f"figure written to {plot}", err=True)
    finally:
        if tmpdir is not None:
            shutil.rmtree(tmpdir, ignore_errors=True)


def _finish_table(rows_csv: Path, out: Path, fmt: str, params: dict, *, rows: int, complete: bool,
                  warnings=()) -> Path:
    """Write the streamed CSV as ``out`` in its format, with the run sheet; return where the rows are.

    A CSV is already in place. Otherwise the workbook or JSON replaces ``out`` atomically and
    the streamed CSV is removed; should that fail, the CSV is kept and named.
    """
    if fmt == "csv":
        return rows_csv
    import csv as _csv

    import pennaview
    from pennaview.batch.stats import summarise_frames
    from pennaview.io.tables import convert_csv

    with open(rows_csv, newline="", encoding="utf-8") as f:
        stats = summarise_frames(_csv.DictReader(f), warning_key="warning")
    summary = {"frames": rows, "complete": complete, "unmeasured_frames": stats.unmeasured_frames,
               **stats.stats, "warnings": list(warnings), "pennaview_version": pennaview.__version__}
    try:
        convert_csv(rows_csv, out, params=params, summary=summary)
    except Exception:
        if complete:
            raise
        return rows_csv  # stopping anyway: the streamed rows stay where they are
    rows_csv.unlink(missing_ok=True)
    return out


def _copy_to_stdout(path: Path) -> None:
    with open(path, encoding="utf-8") as f:
        shutil.copyfileobj(f, sys.stdout)
    sys.stdout.flush()


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """SIGTERM ends the run like Ctrl-C, so the finished frames are kept."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)
