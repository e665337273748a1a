"""``pennaview batch``: many stills and loops at once, on local processes or a Dask cluster."""

from __future__ import annotations

from pathlib import Path

import typer

from pennaview.cli import app, option_words
from pennaview.cli._common import clock, parse_roi, positive, writable
from pennaview.cli._progress import ProgressLine

__all__ = ["batch"]


def _words(message: str) -> str:
    """A library message in ``batch``'s words: its options, and a direction it takes from the
    ``rise`` column of ``--regions`` (it has no ``--rise``)."""
    return option_words(message, {"rise": "`rise` in `--regions`"})


@app.command()
def batch(
    inputs: list[str] | None = typer.Argument(
        None,
        help="Files, folders (searched at any depth) or glob patterns ('data/**/*.avi', quoted) "
        "of stills and cine inputs; default: the paths of --regions.",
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
    regions: Path | None = typer.Option(
        None, "--regions", help="CSV of per-input regions: columns path,roi (x,y,w,h, quoted; empty: found "
        "automatically), optional mm_per_px and rise (or fascicles_rise); paths relative to the CSV. "
        "A labels table such as us-labelled/labels.csv works as it is.",
    ),
    overlays: bool = typer.Option(
        False, "--overlays", help="Also draw each still's overlay picture, DIR/<name>.overlay.png."
    ),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress, and no closing line unless some inputs failed."),
) -> None:
    """Analyse many inputs: DIR/<name>.json per still, DIR/<name>.csv per loop, DIR/summary.csv.

    A rerun skips inputs whose result is complete and up to date (same input bytes,
    parameters and pennaview version); an interrupted batch so continues where it stopped.
    A missing or unreadable input is one error row of the summary; the others go on.
    Exit status: 0 when every input was done, 1 when some failed (see their error rows),
    2 when the batch could not start (bad option, unreadable --regions).

    \f
    Each parameter is the argument or option beside it; its ``help=`` says what it does
    (``pennaview batch -h``).

    Parameters
    ----------
    inputs, out_dir, workers, scheduler, roi, fps
        ``INPUTS``, ``--out-dir``, ``--workers``, ``--scheduler``, ``--roi``, ``--fps``.
    mm_per_px, force, frame_folders, regions, overlays
        ``--mm-per-px``, ``--force``, ``--frame-folders``, ``--regions``, ``--overlays``.
    quiet
        ``--quiet``.
    """
    from pennaview.batch import Params, Status, read_regions, run_batch

    positive(fps, "--fps")
    positive(mm_per_px, "--mm-per-px")
    writable(out_dir, "--out-dir", folder=True)
    if regions is not None and Path(regions).resolve().parent == Path(out_dir).resolve():
        # every input's table, and summary.csv, go directly into DIR: a name may fall on it
        raise OSError(f"`--regions` {regions} lies in `--out-dir` {out_dir}, where batch writes a table per "
                      "input and summary.csv; keep it elsewhere")
    params = Params(roi=parse_roi(roi), fps_hz=fps, mm_per_px=mm_per_px)
    rows = read_regions(regions) if regions is not None else []
    if not inputs and not rows:
        raise typer.BadParameter("give the inputs to analyse, or --regions FILE.csv", param_hint="'INPUTS'")
    writer = None
    if overlays:
        from pennaview.plot.overlay import write_overlay as writer
    line = ProgressLine("inputs", enabled=not quiet)
    line.start(None)  # the clock starts now; the number of inputs is known at the first result

    def on_progress(p) -> None:
        line.total = p.total
        line.update(p.done, f"{p.ok} ok, {p.skipped} skipped, {p.errors} errors, {p.frames_per_s:.3g} frames/s")

    try:
        report = run_batch(
            inputs or [],
            out_dir,
            params=params,
            workers=workers,
            scheduler=scheduler or None,
            force=force,
            frame_folders=frame_folders,
            on_progress=on_progress,
            regions=rows,
            overlay_writer=writer,
            wording=_words,  # the summary's errors and the results' warnings: `fps_hz` -> `--fps`
        )
    except KeyboardInterrupt:
        line.done()
        typer.echo(f"interrupted: the finished results are kept in {out_dir}; run the same command again "
                   "to go on where it stopped", err=True)
        raise typer.Exit(130) from None
    finally:
        line.done()
    n = len(report.results)
    ok, skipped, errors = (report.count(s) for s in (Status.OK, Status.SKIPPED, Status.ERROR))
    if errors:
        for r in report.results:
            if r.status is Status.ERROR:
                text = r.error if r.input in r.error else f"{r.input}: {r.error}"
                typer.echo(f"error: {text}", err=True)  # in the command line's words (`wording`)
    if not quiet or errors:
        fps_done = report.frames / report.elapsed_s if report.elapsed_s > 0 else 0.0
        typer.echo(
            f"{n} inputs: {ok} ok, {skipped} skipped, {errors} errors in {clock(report.elapsed_s)} "
            f"({fps_done:.3g} frames/s, {report.engine.value}); summary written to {report.summary_path}",
            err=True,
        )
    if errors:
        raise typer.Exit(1)
