"""``pennaview batch``: many stills and loops at once, on local processes or a Dask cluster."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from pennaview.cli import app
from pennaview.cli._common import clock, parse_roi, positive

__all__ = ["batch", "format_progress"]


@app.command()
def batch(
    inputs: list[str] = typer.Argument(
        ...,
        help="Files, folders (searched at any depth) or glob patterns ('data/**/*.avi', quoted) "
        "of stills and cine inputs.",
        metavar="INPUTS",
        show_default=False,
    ),
    out_dir: Path = typer.Option(
        ..., "--out-dir", "-o", help="Folder for one result per input and summary.csv.", show_default=False
    ),
    workers: int | None = typer.Option(
        None,
        "--workers",
        "-w",
        min=1,
        help="Local processes; default: one per core. With fewer inputs than workers, a loop's "
        "frames are spread over the spare ones.",
    ),
    scheduler: str | None = typer.Option(
        None,
        "--scheduler",
        envvar="PENNAVIEW_SCHEDULER",
        help="Run on the Dask cluster at this scheduler address (tcp://host:8786); needs "
        "pennaview[dask] and a file system the workers share.",
    ),
    roi: str | None = typer.Option(
        None, "--roi", help="Region X,Y,W,H in pixels for every input; default: found automatically."
    ),
    fps: float | None = typer.Option(None, "--fps", help="Frame rate for loops that record none (frame folders)."),
    mm_per_px: float | None = typer.Option(
        None, "--mm-per-px", help="Pixel size in mm for every input; overrides the files' own scale."
    ),
    force: bool = typer.Option(False, "--force", help="Redo every input, even those with an up-to-date result."),
    frame_folders: bool = typer.Option(
        False, "--frame-folders", help="Read each folder given as one cine input (a folder of frames)."
    ),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress and no closing line."),
) -> None:
    """Analyse many inputs: DIR/<name>.json per still, DIR/<name>.csv per loop, DIR/summary.csv.

    A rerun skips inputs whose result is complete and up to date (same input bytes,
    parameters and pennaview version); an interrupted batch so continues where it stopped.
    Exit status 2 when an input failed (the others are done; see the summary).
    """
    from pennaview.batch import Params, Status, run_batch

    positive(fps, "--fps")
    positive(mm_per_px, "--mm-per-px")
    params = Params(roi=parse_roi(roi), fps_hz=fps, mm_per_px=mm_per_px)
    show = not quiet and sys.stderr.isatty()
    drawn = False

    def on_progress(p) -> None:
        nonlocal drawn
        if show:
            typer.echo("\r" + format_progress(p) + "\x1b[K", err=True, nl=False)
            drawn = True

    try:
        report = run_batch(
            inputs,
            out_dir,
            params=params,
            workers=workers,
            scheduler=scheduler or None,
            force=force,
            frame_folders=frame_folders,
            on_progress=on_progress,
        )
    finally:
        if drawn:
            typer.echo(err=True)
    n = len(report.results)
    ok, skipped, errors = (report.count(s) for s in (Status.OK, Status.SKIPPED, Status.ERROR))
    if errors:
        raise ValueError(
            f"{errors} of {n} inputs failed ({ok} ok, {skipped} skipped); "
            f"see {report.summary_path}"
        )
    if not quiet:
        fps_done = report.frames / report.elapsed_s if report.elapsed_s > 0 else 0.0
        typer.echo(
            f"{n} inputs: {ok} ok, {skipped} skipped, 0 errors in {clock(report.elapsed_s)} "
            f"({fps_done:.1f} frames/s, {report.engine.value}); summary: {report.summary_path}",
            err=True,
        )


def format_progress(p) -> str:
    """One progress line: inputs done, statuses, frames per second, time left.

    Examples
    --------
    >>> from types import SimpleNamespace as NS
    >>> format_progress(NS(done=3, total=10, ok=2, skipped=1, errors=0, frames_per_s=12.5, eta_s=75.0))
    '3/10 inputs (2 ok, 1 skipped, 0 errors)  12.5 frames/s  1:15 left'
    """
    left = "time left unknown" if p.eta_s is None else f"{clock(p.eta_s)} left"
    return (
        f"{p.done}/{p.total} inputs ({p.ok} ok, {p.skipped} skipped, {p.errors} errors)  "
        f"{p.frames_per_s:.1f} frames/s  {left}"
    )
