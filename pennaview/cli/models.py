"""``pennaview table2`` and ``pennaview simulate``: the paper's muscle models."""

from __future__ import annotations

import typer

from pennaview.cli import app


@app.command()
def table2(json_out: bool = typer.Option(False, "--json", help="Print a JSON list.")) -> None:
    """Recompute the paper's Table 2."""
    raise NotImplementedError
