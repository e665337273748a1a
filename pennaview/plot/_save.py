"""Writing a figure: the format follows the file's suffix, and the file appears whole or not at all.

Examples
--------
>>> import tempfile, pathlib
>>> from matplotlib.figure import Figure
>>> fig = Figure(); _ = fig.subplots().plot([0, 1], [1, 0])
>>> p = save_figure(fig, pathlib.Path(tempfile.mkdtemp()) / "line.pdf")
>>> p.read_bytes()[:4]
b'%PDF'
"""

from __future__ import annotations

import io
import os
from pathlib import Path

from pennaview.io.atomic import atomic_write_bytes

__all__ = ["figure_format", "encode_figure", "save_figure"]

_FORMATS = ("png", "pdf", "svg", "jpg", "jpeg")


def figure_format(path: str | os.PathLike) -> str:
    """The matplotlib format for a figure path, or ValueError naming the suffixes accepted.

    A path without a suffix is a PNG.

    Parameters
    ----------
    path : path-like
        Its suffix (any case) chooses the format.

    Returns
    -------
    {'png', 'pdf', 'svg', 'jpg', 'jpeg'}

    Raises
    ------
    ValueError
        Any other suffix.

    Examples
    --------
    >>> figure_format("run.SVG"), figure_format("run")
    ('svg', 'png')
    """
    p = Path(path)
    fmt = p.suffix.lower().lstrip(".") or "png"
    if fmt not in _FORMATS:
        raise ValueError(f"{p}: unsupported figure format {fmt!r}; use " + ", ".join(f".{f}" for f in sorted(_FORMATS)))
    return fmt


def encode_figure(fig, fmt: str = "png", *, dpi: int = 110) -> bytes:
    """Render the matplotlib ``Figure`` ``fig`` in format ``fmt``; return the file's bytes.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    fmt : str
        A format of :func:`figure_format` (``jpg`` is written as JPEG).
    dpi : int
        Resolution of raster formats, dots per inch.

    Returns
    -------
    bytes

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> encode_figure(Figure(), "svg")[:5]
    b'<?xml'
    """
    buf = io.BytesIO()
    # "jpg" is only a suffix to matplotlib's savefig: its format name is "jpeg"
    fig.savefig(buf, format="jpeg" if fmt == "jpg" else fmt, dpi=dpi)
    return buf.getvalue()


def save_figure(fig, path: str | os.PathLike, *, dpi: int = 110) -> Path:
    """Write the matplotlib ``Figure`` ``fig`` to ``path`` atomically, in the format of its suffix.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or os.PathLike
        ``.png`` (also no suffix), ``.pdf``, ``.svg``, ``.jpg`` or ``.jpeg``; anything else is a
        ValueError (see :func:`figure_format`) and no file is written.
    dpi : int
        Resolution of raster formats, dots per inch.

    Returns
    -------
    Path
        ``path``.
    """
    p = Path(path)
    fmt = figure_format(p)
    # Encoded in memory first: a rendering error leaves no file, not even a temporary one.
    atomic_write_bytes(p, encode_figure(fig, fmt, dpi=dpi))
    return p
