"""``pennaview view``: a local web page to look at, correct and export a measurement."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from pennaview.cli import app, option_words
from pennaview.cli._common import RISE_HELP, parse_rise, parse_roi, positive

__all__ = ["view"]

_INSTALL = "pip install 'pennaview[view]'  (Starlette and uvicorn)"


@app.command()
def view(
    input: Path = typer.Argument(..., metavar="INPUT", help="A still (PNG, JPEG, BMP, TIFF, DICOM, NIfTI) or a loop (video, multi-frame DICOM, TIFF stack, folder of frames)."),
    roi: str | None = typer.Option(None, "--roi", help="Region X,Y,W,H in pixels to start with; default: the ultrasound field, found automatically. Drag it on the page."),
    mm_per_px: float | None = typer.Option(None, "--mm-per-px", help="Pixel size in mm; default: the input's own, if any."),
    rise: str | None = typer.Option(None, "--rise", metavar="right|left", help=RISE_HELP),
    fps: float | None = typer.Option(None, "--fps", help="Frame rate in Hz, when a loop records no frame times."),
    compare_csv: Path | None = typer.Option(None, "--compare", help="A `pennaview compare` result of this loop (the .csv, .xlsx or .json it wrote): measured against predicted pennation beside the frames."),
    port: int = typer.Option(0, "--port", min=0, max=65535, help="Port on 127.0.0.1 (0: any free port)."),
    workers: int = typer.Option(2, "--workers", min=1, help="Processes measuring a loop's frames in the background."),
    no_browser: bool = typer.Option(False, "--no-browser", help="Print the URL only; do not open a browser."),
) -> None:
    """Open a local page (127.0.0.1 only, a secret token in its URL) showing the measurement.

    Drag or resize the region, choose the direction, step through a loop and export what is
    shown (JSON, CSV, the overlay PNG, the command line that reproduces it). Ctrl-C stops it.

    \f
    Each parameter is the argument or option beside it; its ``help=`` says what it does
    (``pennaview view -h``).

    Parameters
    ----------
    input, roi, mm_per_px, rise, fps, compare_csv
        ``INPUT``, ``--roi``, ``--mm-per-px``, ``--rise``, ``--fps``, ``--compare``.
    port, workers, no_browser
        ``--port``, ``--workers``, ``--no-browser``.
    """
    try:
        import starlette  # noqa: F401
        import uvicorn  # noqa: F401
    except ImportError:
        raise typer.BadParameter(f"needs the web server packages: {_INSTALL}", param_hint="'view'") from None
    from pennaview.view.server import serve
    from pennaview.view.session import ViewOptions, ViewSession

    positive(mm_per_px, "--mm-per-px")
    positive(fps, "--fps")
    region = parse_roi(roi)
    given_rise = parse_rise(rise)
    if compare_csv is not None and not compare_csv.is_file():
        raise typer.BadParameter(f"{compare_csv} is not a file", param_hint="'--compare'")
    from pennaview.cli.cine import _sigterm_as_interrupt  # SIGTERM stops it as Ctrl-C does, cleaning up

    def ready(url: str) -> None:
        typer.echo(f"pennaview view: {url}")
        typer.echo("(this machine only; the token in the URL is the key; Ctrl-C stops)", err=True)
        sys.stdout.flush()

    session = None
    try:
        with _sigterm_as_interrupt():
            session = ViewSession(input, ViewOptions(roi=region, rise=given_rise, mm_per_px=mm_per_px,
                                                     fps_hz=fps, workers=workers, compare=compare_csv,
                                                     wording=option_words))
            if compare_csv is not None and session.kind != "loop":
                raise typer.BadParameter("goes with a loop, the one the comparison measured", param_hint="'--compare'")
            serve(session, port=port, open_browser=not no_browser, on_ready=ready)  # closes the session
    except KeyboardInterrupt:
        typer.echo("stopped", err=True)
    finally:
        if session is not None:
            session.close()  # a signal or an error before the server took it: its workers too
