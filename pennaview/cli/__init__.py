"""The ``pennaview`` command line: parse, call the library, format. No numerics here.

Every command module registers itself on :data:`app`. Errors the user can fix (bad files,
bad options, regions outside the image) end as one line ``error: ...`` on stderr and exit
status 2; see :class:`_Group`.
"""

from __future__ import annotations

import re
import sys

import typer
from typer.core import TyperGroup

try:  # typer >= 0.2x vendors its own click
    from typer._click import exceptions as _cx
except ImportError:  # pragma: no cover
    from click import exceptions as _cx

from pennaview.errors import PennaviewError

__all__ = ["app", "main", "option_words", "OPTION_WORDS"]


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


#: The library names its arguments as in Python (`fps_hz`); on the command line the user typed
#: the option, so a message says that instead.
OPTION_WORDS = {
    "fps_hz": "--fps", "mm_per_px": "--mm-per-px", "roi": "--roi", "rise": "--rise",
    "frame": "--frame", "slice_index": "--slice", "slice_axis": "--slice-axis",
    "t_end_s": "--t-end", "n_samples": "--n-samples", "initial_frames": "--init-frames",
    "from_frame": "--from-frame", "tt_m": "--tt", "l0_m": "--l0", "alpha_deg": "--alpha0",
    "alpha0_deg": "--alpha0", "p_n": "--p", "f_ext_n": "--fext", "x_m": "--x-csv",
    "workers": "--workers", "bz_law": "--bz-law", "regions": "--regions",
    "alpha0": "--alpha0", "model": "--model", "plot": "--plot", "out": "--out",
    "parallel": "--parallel", "frame_folders": "--frame-folders", "scheduler": "--scheduler",
    "alpha_opt_rad": "--alpha0", "alpha_p0_rad": "--alpha0",
}


def option_words(message: str, names: dict[str, str] | None = None) -> str:
    """A library message in the command line's words: `fps_hz` -> `--fps`.

    Parameters
    ----------
    message : str
        Names in backquotes are replaced by their option (:data:`OPTION_WORDS`); other
        names stay.
    names : dict of str to str, optional
        Replacements, backquotes included, that take precedence over :data:`OPTION_WORDS` (a
        command that takes a name from elsewhere: ``batch`` reads ``rise`` from ``--regions``).

    Returns
    -------
    str

    Examples
    --------
    >>> option_words("`fps_hz` must be a positive number, got -1; `roi` too")
    '`--fps` must be a positive number, got -1; `--roi` too'
    >>> option_words("check `rise`", {"rise": "`rise` in `--regions`"})
    'check `rise` in `--regions`'
    """
    extra = names or {}

    def word(m: re.Match) -> str:
        name = m.group(1)
        return extra[name] if name in extra else f"`{OPTION_WORDS.get(name, name)}`"

    return re.sub(r"`([a-z][a-z0-9_]*)`", word, message)


def _fail(message: str) -> None:
    line = " ".join(option_words(str(message)).split()) or "invalid input"
    typer.echo(f"error: {line}", err=True)
    sys.exit(2)


app = typer.Typer(
    cls=_Group,
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
    help="Measure pennate muscle architecture in ultrasound images and run the paper's muscle models.\n\n"
    "Exit status: 0 when the command ran (values that could not be measured are empty or null, with "
    "a warning), 2 when it could not start (bad input or option: one line 'error: ...' on stderr), "
    "1 from `batch` when some inputs failed while the others were done (each failure is an error "
    "row of its summary).",
)


def _version(value: bool) -> None:
    if value:
        from pennaview import __version__

        typer.echo(f"pennaview {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                 help="Print the version and exit."),
) -> None:
    """Measure pennate muscle architecture in ultrasound images and run the paper's muscle models."""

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
