"""``pennaview angle``: measure one image."""

from __future__ import annotations

from pathlib import Path

import typer

from pennaview.cli import app


@app.command()
def angle(
    image: Path = typer.Argument(..., help="Image file: PNG, JPEG, BMP, TIFF, DICOM or NIfTI."),
    roi: str | None = typer.Option(None, help="Region X,Y,W,H in pixels; default: found automatically."),
    json_out: bool = typer.Option(False, "--json", help="Print exactly one JSON object."),
) -> None:
    """Measure fascicle angle, pennation, thickness and fascicle length."""
    raise NotImplementedError
