"""Small helpers shared by the command modules: option parsing and output formatting."""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from pathlib import Path

import typer

from pennaview.types import Roi

__all__ = ["parse_roi", "parse_rise", "RISE_HELP", "positive", "figure_name", "table_name", "overlay_name", "video_name", "writable", "echo_json", "fmt",
           "sig", "clock", "scale_words"]


def parse_roi(text: str | None) -> Roi | None:
    """``"X,Y,W,H"`` -> :class:`Roi` (validated against the image later, by the library).

    Parameters
    ----------
    text : str or None
        ``--roi`` as typed.

    Returns
    -------
    Roi or None
        None when not given.

    Raises
    ------
    RoiError
        Not four integers.

    Examples
    --------
    >>> parse_roi("10,20,300,200"), parse_roi(None)
    (Roi(x=10, y=20, w=300, h=200), None)
    """
    return None if text is None else Roi.parse(text)


RISE_HELP = ("Which way the fascicles rise on screen, right or left, when you know it (the probe's "
             "orientation); default: detected from the image (for a loop, once for all its frames).")


def parse_rise(text: str | None) -> str | None:
    """``--rise``: ``right``, ``left`` or not given.

    Parameters
    ----------
    text : str or None
        As typed (any case, spaces around allowed).

    Returns
    -------
    {'right', 'left'} or None

    Raises
    ------
    typer.BadParameter
        Anything else.

    Examples
    --------
    >>> parse_rise(" Left"), parse_rise(None)
    ('left', None)
    """
    if text is None:
        return None
    value = text.strip().lower()
    if value not in ("right", "left"):
        raise typer.BadParameter(f"must be right or left, got {text!r}", param_hint="'--rise'")
    return value


def positive(value: float | None, name: str) -> float | None:
    """Reject a non-positive or non-finite option value, naming the option.

    Parameters
    ----------
    value : float or None
    name : str
        The option as typed (``--fps``).

    Returns
    -------
    float or None
        ``value``.

    Raises
    ------
    typer.BadParameter
        ``value`` not a positive finite number.

    Examples
    --------
    >>> positive(30.0, "--fps"), positive(None, "--fps")
    (30.0, None)
    """
    if value is not None and not (math.isfinite(value) and value > 0):
        raise typer.BadParameter(f"must be a positive number, got {value}", param_hint=f"'{name}'")
    return value


def writable(path, option: str, *, folder: bool = False, inputs=()):
    """Check, before any work, that an output named by the user can be written there.

    One rule for every output option: the folder the output goes into must exist (a mistyped
    path makes no new folders) and take a new file; a file's name must not be an existing
    folder, nor one of the command's inputs (it would be written over). With ``folder=True``
    (``batch --out-dir DIR``, an ``--overlay-video`` folder of frames) ``DIR`` itself is made
    if missing, but not its parents.

    Parameters
    ----------
    path : path-like or None
    option : str
        The option as typed, for the message.
    folder : bool
        ``path`` names a folder to write into, not a file.
    inputs : sequence of path-like or None
        The files the command reads (None entries ignored).

    Returns
    -------
    path-like or None
        ``path``.

    Raises
    ------
    OSError
        One line naming the option and ``path``: a folder where a file is wanted (or the other
        way round), a missing folder, a file in the way, an input, or a folder that takes no
        new file (read-only, ``/proc``, no permission).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> writable(d / "o.png", "--overlay") == d / "o.png"
    True
    >>> writable(d, "--out")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    OSError: `--out` ... is a folder; give a file name
    >>> (d / "in.png").touch()
    >>> writable(d / "in.png", "--overlay", inputs=[d / "in.png"])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    OSError: `--overlay` ... is the input ...in.png; give another name (it would be written over)
    """
    if path is None:
        return path
    p = Path(path)
    where = f"`{option}` {path}"
    for source in inputs:
        if source is not None and _same_file(p, Path(source)):
            raise OSError(f"{where} is the input {source}; give another name (it would be written over)")
    if p.is_dir() and not folder:
        raise OSError(f"{where} is a folder; give a file name")
    if p.exists() and not p.is_dir():
        if folder:
            raise OSError(f"{where} is a file; give a folder (it is made if missing)")
        into = p.parent
    else:
        into = p if p.is_dir() else p.parent
    if not into.is_dir():
        nearest = next((q for q in (into, *into.parents) if q.exists()), into)
        if nearest.exists() and not nearest.is_dir():
            raise OSError(f"{where}: {nearest} is a file, not a folder")
        raise OSError(f"{where}: the folder {into} does not exist (make it first)")
    try:
        fd, probe = tempfile.mkstemp(prefix=".pennaview-", suffix=".probe", dir=into)
    except OSError as exc:
        raise OSError(f"{where}: cannot write there ({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(probe)
    return path


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def figure_name(path, option: str = "--plot", *, inputs=()):
    """Check a ``--plot`` name's format before any work (a bad one fails now, not after a run).

    Parameters
    ----------
    path : path-like or None
    option : str
        The option as typed.
    inputs : sequence of path-like or None
        The command's input files, which it must not write over (:func:`writable`).

    Returns
    -------
    path-like or None
        ``path``.

    Raises
    ------
    typer.BadParameter
        An unsupported suffix (:func:`pennaview.plot.figure_format`).
    OSError
        Not writable there (:func:`writable`).
    """
    if path is not None:
        from pennaview.plot import figure_format  # matplotlib-free, imported only when asked

        try:
            figure_format(path)
        except ValueError as exc:
            raise typer.BadParameter(str(exc), param_hint=f"'{option}'") from None
        writable(path, option, inputs=inputs)
    return path


def table_name(path, option: str = "--out", *, inputs=()) -> str | None:
    """Check a results table's name before any work, as :func:`figure_name` checks a figure's.

    Parameters
    ----------
    path : str, Path or None
        The table's file name (``--out``).
    option : str
        How the user typed the option.
    inputs : sequence of path-like or None
        The command's input files, which it must not write over (:func:`writable`).

    Returns
    -------
    str or None
        Its format, ``"csv"``, ``"xlsx"`` or ``"json"`` (:func:`pennaview.io.tables.table_format`,
        whose ``UnsupportedFormatError`` an unknown ending raises); None without a ``path``.
        ``OSError`` when it cannot be written there (:func:`writable`).
    """
    if path is None:
        return None
    from pennaview.io.tables import table_format

    writable(path, option, inputs=inputs)
    return table_format(path, option=option)


def overlay_name(path, option: str = "--overlay", *, inputs=()):
    """Check an overlay picture's name (PNG or JPEG) before any work.

    Parameters
    ----------
    path : path-like or None
    option : str
        The option as typed.
    inputs : sequence of path-like or None
        The command's input files, which it must not write over (:func:`writable`).

    Returns
    -------
    path-like or None
        ``path``.

    Raises
    ------
    typer.BadParameter
        Another format (:func:`pennaview.plot.overlay.overlay_format`).
    OSError
        Not writable there (:func:`writable`).
    """
    return _checked_name(path, option, "pennaview.plot.overlay", "overlay_format", inputs)


def video_name(path, option: str = "--overlay-video", *, inputs=()):
    """Check an overlay video's name (``.mp4``, ``.avi`` or a folder) before any work.

    Parameters
    ----------
    path : path-like or None
    option : str
        The option as typed.
    inputs : sequence of path-like or None
        The command's input files or folder of frames, which it must not write over
        (:func:`writable`).

    Returns
    -------
    path-like or None
        ``path``.

    Raises
    ------
    typer.BadParameter
        Another format (:func:`pennaview.plot.video.video_target`).
    OSError
        Not writable there (:func:`writable`; a folder of frames is made, not its parents).
    """
    return _checked_name(path, option, "pennaview.plot.video", "video_target", inputs)


def _checked_name(path, option: str, module: str, check: str, inputs):
    if path is not None:
        from importlib import import_module  # OpenCV only when the option is used

        try:
            kind = getattr(import_module(module), check)(path)
        except ValueError as exc:
            raise typer.BadParameter(str(exc), param_hint=f"'{option}'") from None
        writable(path, option, folder=kind == "folder", inputs=inputs)  # a video's folder of PNG frames
        if kind == "folder":
            _only_frames(Path(path), option)
    return path


def _only_frames(folder: Path, option: str) -> None:
    # a folder of frames is replaced whole when the run ends: one holding anything but an
    # earlier run's frames (an input among them) would be lost
    if folder.is_dir():
        other = next((q for q in sorted(folder.iterdir()) if not re.fullmatch(r"frame_\d{6}\.png", q.name)), None)
        if other is not None:
            raise OSError(f"`{option}` {folder} holds other files than frames ({other.name}), and the frames "
                          "replace the folder whole; give a new or empty folder")


def echo_json(obj) -> None:
    """Print exactly one JSON object on stdout, on one line.

    Parameters
    ----------
    obj : dict
        JSON-ready; missing values as ``None`` (``null``).

    Raises
    ------
    ValueError
        A NaN or infinity in ``obj`` (never written as JSON).

    Examples
    --------
    >>> echo_json({"a": 1.5, "b": None})
    {"a": 1.5, "b": null}
    """
    typer.echo(json.dumps(obj, allow_nan=False))


def sig(value, digits: int = 4) -> str:
    """A number for people: ``digits`` significant digits (``n/a`` when missing).

    Parameters
    ----------
    value : float, int, sequence of them, None or other
        A sequence gives its values joined by ``" / "``; a non-number is shown as it is.
    digits : int

    Returns
    -------
    str

    Examples
    --------
    >>> sig(16.9234567), sig(0.0395231), sig(275.06), sig(None), sig(3), sig("x")
    ('16.92', '0.03952', '275.1', 'n/a', '3', 'x')
    >>> sig([15.0, 20.123])
    '15 / 20.12'
    """
    if value is None:
        return "n/a"
    if isinstance(value, (list, tuple)):
        return " / ".join(sig(v, digits) for v in value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return "n/a"
    return f"{value:.{digits}g}"


def fmt(value: float | None, unit: str, digits: int = 4) -> str:
    """``12.34 deg`` (``digits`` significant digits) or ``n/a``.

    Parameters
    ----------
    value : float or None
    unit : str
    digits : int

    Returns
    -------
    str

    Examples
    --------
    >>> fmt(12.3456, "deg"), fmt(None, "mm")
    ('12.35 deg', 'n/a')
    """
    return "n/a" if value is None else f"{sig(value, digits)} {unit}"


def scale_words(source: str | None) -> str:
    """Where a scale came from (``scale_source``), in words for the human output.

    Parameters
    ----------
    source : str or None
        ``given``, ``dicom``, ``file``, ``ruler`` or None; anything else is shown as it is.

    Returns
    -------
    str

    Examples
    --------
    >>> scale_words("ruler"), scale_words("given"), scale_words(None)
    ('read off the depth ruler', 'given with --mm-per-px', 'no scale')
    """
    return {"given": "given with --mm-per-px", "dicom": "from the DICOM header", "file": "from the file's header",
            "ruler": "read off the depth ruler", None: "no scale"}.get(source, str(source))


def clock(seconds: float) -> str:
    """A duration as ``m:ss`` or ``h:mm:ss`` (rounded to the second; negative as 0).

    A rate of 0 frames per second gives an infinite time left: ``--:--``, not a crash.

    Parameters
    ----------
    seconds : float

    Returns
    -------
    str

    Examples
    --------
    >>> clock(75.4), clock(3725.0), clock(-2.0), clock(float("inf"))
    ('1:15', '1:02:05', '0:00', '--:--')
    """
    if not math.isfinite(seconds):
        return "--:--"
    s = int(round(max(0.0, seconds)))
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"
