"""The ``pennaview`` command line: parse, call the library, format. No numerics here.

Every command module registers itself on :data:`app`. Errors the user can fix (bad files,
bad options, regions outside the image) end as one line ``error: ...`` on stderr and exit
status 2; see :class:`_Group`.
"""

from __future__ import annotations

import sys

import typer
from typer.core import TyperGroup

try:  # typer >= 0.2x vendors its own click
    from typer._click import exceptions as _cx
except ImportError:  # pragma: no cover
    from click import exceptions as _cx

from pennaview.errors import PennaviewError

__all__ = ["app", "main"]


class _Group(TyperGroup):
    """Click group that reports usage and input errors as a single ``error:`` line."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        try:
            rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except _cx.NoArgsIsHelpError as exc:
            typer.echo(exc.ctx.get_help() if exc.ctx else str(exc), err=True)
            sys.exit(2)
        except _cx.UsageError as exc:
            _fail(exc.format_message())
        except typer.Abort:
            typer.echo("error: interrupted", err=True)
            sys.exit(130)
        except (PennaviewError, OSError, ValueError) as exc:
            _fail(str(exc))
        if standalone_mode:
            sys.exit(rv if isinstance(rv, int) else 0)
        return rv


def _fail(message: str) -> None:
    line = " ".join(str(message).split()) or "invalid input"
    typer.echo(f"error: {line}", err=True)
    sys.exit(2)


app = typer.Typer(
    cls=_Group,
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    help="Measure pennate muscle architecture in ultrasound images and run the paper's muscle models.",
)

# Command modules register on `app` when imported.
from pennaview.cli import angle as _angle  # noqa: E402,F401
from pennaview.cli import models as _models  # noqa: E402,F401
from pennaview.cli import batch as _batch  # noqa: E402,F401
from pennaview.cli import cine as _cine  # noqa: E402,F401
from pennaview.cli import compare as _compare  # noqa: E402,F401
from pennaview.cli import view as _view  # noqa: E402,F401


def main() -> None:
    """Console-script entry point."""
    app()
