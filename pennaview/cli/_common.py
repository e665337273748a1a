"""Small helpers shared by the command modules: option parsing and output formatting."""

from __future__ import annotations

import json
import math

import typer

from pennaview.types import Roi

__all__ = ["parse_roi", "positive", "echo_json", "fmt"]


def parse_roi(text: str | None) -> Roi | None:
    """``"X,Y,W,H"`` -> :class:`Roi` (validated against the image later, by the library)."""
    return None if text is None else Roi.parse(text)


def positive(value: float | None, name: str) -> float | None:
    """Reject a non-positive or non-finite option value, naming the option."""
    if value is not None and not (math.isfinite(value) and value > 0):
        raise typer.BadParameter(f"must be a positive number, got {value}", param_hint=f"'{name}'")
    return value


def echo_json(obj) -> None:
    """Print exactly one JSON object (NaN never appears: ``None`` becomes ``null``)."""
    typer.echo(json.dumps(obj, allow_nan=False))


def fmt(value: float | None, unit: str, digits: int = 2) -> str:
    """``12.34 deg`` or ``n/a``."""
    return "n/a" if value is None else f"{value:.{digits}f} {unit}"
