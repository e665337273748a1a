"""``pennaview cine``: one CSV row per frame of a loop, tracked over time, never losing work.

The columns are described in :mod:`pennaview.cine.table` (``roi`` as ``roi_x, roi_y, roi_w,
roi_h``; tracked values in the ``angle`` fields, single-frame values in the ``*_raw_*`` columns).
"""

from __future__ import annotations

import contextlib
import math
import shutil
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path

import typer

from pennaview.cli import app
from pennaview.cli._common import RISE_HELP, clock, figure_name, parse_rise, parse_roi, positive, video_name

__all__ = ["cine"]


@app.command()
def cine(
    input: Path = typer.Argument(..., metavar="INPUT", help="Video (MP4, AVI), multi-frame DICOM, TIFF stack or folder of frames."),
    roi: str | None = typer.Option(None, help="Region X,Y,W,H in pixels for every frame; default: the field found on the first frame."),
    fps: float | None = typer.Option(None, help="Frame rate in Hz, when the input records no frame times."),
    mm_per_px: float | None = typer.Option(None, "--mm-per-px", help="Pixel size in mm; default: the input's own, if any."),
    rise: str | None = typer.Option(None, "--rise", metavar="right|left", help=RISE_HELP),
    out: Path | None = typer.Option(None, help="Results CSV; default: printed on stdout at the end."),
    plot: Path | None = typer.Option(None, help="Figure (PNG, PDF, SVG): angles, thickness and fascicle length against time."),
    workers: int = typer.Option(2, min=1, help="Processes (or threads) measuring frames."),
    parallel: str = typer.Option("processes", help="How frames are spread over cores: processes or threads."),
    track: bool = typer.Option(True, "--track/--no-track", help="Smooth the series over time (raw values are kept beside)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress or summary on stderr."),
    overlay_video: Path | None = typer.Option(None, "--overlay-video", help="Also write every frame with its lines and tracked values drawn: a video (.mp4, .avi) or a folder of PNG frames (a name without a suffix)."),
) -> None:
    """Measure every frame of a cine loop: one CSV row per frame.

    Columns: frame, time_s, the `angle` fields (roi as roi_x, roi_y, roi_w, roi_h; angles,
    thickness and fascicle length tracked over time), the single-frame values (*_raw_*),
    fascicle_angle_sd_deg, tracked (1 when the row holds tracked values), warning. Rows are
    flushed as frames finish; an interrupted run keeps every finished frame in the CSV.
    """
    from pennaview.cine.run import write_cine_csv
    from pennaview.cine.stream import Parallel

    positive(fps, "--fps")
    positive(mm_per_px, "--mm-per-px")
    region = parse_roi(roi)
    given_rise = parse_rise(rise)
    if parallel not in {p.value for p in Parallel}:
        raise typer.BadParameter(f"must be processes or threads, got {parallel!r}", param_hint="'--parallel'")
    figure_name(plot)
    video_name(overlay_video)
    if out is not None and out.is_dir():
        raise typer.BadParameter(f"{out} is a folder; give a file name such as results.csv", param_hint="'--out'")

    def stopped(kept: Path | None, rows: int, exc: BaseException) -> None:
        if kept is not None and out is None:
            # No file to keep them in: the finished rows go to stdout, as a run would.
            _copy_to_stdout(kept)
        elif kept is not None:
            why = "interrupted" if isinstance(exc, (KeyboardInterrupt, SystemExit)) else "stopped"
            typer.echo(f"{why}: the {rows} finished frames are in {kept}", err=True)

    tmpdir = tempfile.mkdtemp(prefix="pennaview-cine-") if out is None else None
    target = out if tmpdir is None else Path(tmpdir) / "results.csv"
    progress = _Progress(enabled=not quiet and sys.stderr.isatty())
    if overlay_video is not None:
        from pennaview.plot.video import FrameLines

        progress = FrameLines(inner=progress)  # keeps each frame's lines for the video
    try:
        with _sigterm_as_interrupt():
            done = write_cine_csv(
                input, target, roi=region, fps_hz=fps, mm_per_px=mm_per_px, workers=workers,
                parallel=parallel, track=track, rise=given_rise, progress=progress,
                on_stop=stopped,
            )
        if not quiet:
            for w in done.warnings:
                typer.echo(f"warning: {w}", err=True)
        if plot is not None:
            from pennaview.plot.cine import plot_cine

            plot_cine(done.series, done.tracked, plot, title=str(input.name))
        if overlay_video is not None:
            from pennaview.plot.video import tracked_values, write_overlay_video

            write_overlay_video(input, overlay_video, progress, values=tracked_values(done.tracked), fps_hz=fps)
            if not quiet:
                typer.echo(f"overlay video -> {overlay_video}", err=True)
        if out is None:
            _copy_to_stdout(done.path)
        elif not quiet:
            typer.echo(f"{done.rows} frames ({done.frames_without_fascicle_angle} without a fascicle angle) -> {out}",
                       err=True)
    finally:
        if tmpdir is not None:
            shutil.rmtree(tmpdir, ignore_errors=True)


def _copy_to_stdout(path: Path) -> None:
    with open(path, encoding="utf-8") as f:
        shutil.copyfileobj(f, sys.stdout)
    sys.stdout.flush()


class _Progress:
    """``frames done, frames/s, time left`` on one refreshed stderr line (terminals only)."""

    def __init__(self, *, enabled: bool, every_s: float = 0.25) -> None:
        self.enabled = enabled
        self.every_s = every_s
        self.n = 0
        self.total: int | None = None
        self._t0 = self._last = 0.0
        self._shown = False

    def start(self, total: int | None) -> None:
        self.total = total
        self._t0 = self._last = time.monotonic()

    def step(self, result=None) -> None:
        self.n += 1
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self._last >= self.every_s:
            self._last = now
            self._show(now)

    def _show(self, now: float) -> None:
        el = max(now - self._t0, 1e-9)
        rate = self.n / el
        if self.total:
            left = max(self.total - self.n, 0) / rate if rate > 0 else math.inf
            text = f"{self.n}/{self.total} frames  {rate:.0f} frames/s  {clock(left)} left"
        else:
            text = f"{self.n} frames  {rate:.0f} frames/s"
        sys.stderr.write("\r" + text.ljust(60))
        sys.stderr.flush()
        self._shown = True

    def done(self) -> None:
        if self.enabled and self._shown:
            self._show(time.monotonic())
            sys.stderr.write("\n")
            sys.stderr.flush()
            self._shown = False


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
