"""Per-input regions for a batch: ``pennaview batch --regions FILE.csv``.

The file is a CSV with a header line and the columns

- ``path``: the input, relative to the CSV's own folder (or absolute);
- ``roi``: ``x,y,w,h`` in pixels (quoted, since it holds commas); empty: found automatically;
- optionally ``mm_per_px``: the scale (empty: the file's own, or the batch's ``--mm-per-px``);
- optionally ``rise`` (or ``fascicles_rise``): ``right`` or ``left`` (empty: detected).

Other columns are ignored, so a table of labels such as ``us-labelled/labels.csv`` (columns
``set,path,roi,fascicles_rise,...``) works as it is.

Examples
--------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> _ = (d / "r.csv").write_text('path,roi,rise\\na.png,"0,0,64,48",left\\nb.png,,\\n')
>>> [(r.path.name, r.roi, r.rise) for r in read_regions(d / "r.csv")]
[('a.png', Roi(x=0, y=0, w=64, h=48), 'left'), ('b.png', None, None)]
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path

from pennaview.batch.jobs import Params
from pennaview.io.tables import read_csv_lines
from pennaview.types import Roi

__all__ = ["Region", "read_regions", "params_for"]


@dataclass(frozen=True)
class Region:
    """One row of a ``--regions`` file.

    Attributes
    ----------
    path : Path
        The input, resolved against the CSV's folder.
    roi : Roi or None
    mm_per_px : float or None
    rise : {'right', 'left'} or None

    Examples
    --------
    >>> Region(Path("a.png"), Roi.parse("0,0,64,48")).roi.as_text()
    '0,0,64,48'
    """

    path: Path
    roi: Roi | None = None
    mm_per_px: float | None = None
    rise: str | None = None


def read_regions(csv_path: str | os.PathLike) -> list[Region]:
    """Read a ``--regions`` file (format above), checking every row before any work.

    Parameters
    ----------
    csv_path : path-like

    Returns
    -------
    list of Region
        In the file's order.

    Raises
    ------
    ValueError
        The file cannot be read, lacks the ``path`` or ``roi`` column, or a row holds a bad
        region, scale or direction (the message names the line).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "r.csv").write_text('path,roi,mm_per_px\\nsub/a.png,"0,0,64,48",0.08\\n')
    >>> (r,) = read_regions(d / "r.csv")
    >>> r.path.relative_to(d).as_posix(), r.mm_per_px
    ('sub/a.png', 0.08)
    """
    p = Path(csv_path)
    lines = read_csv_lines(p, where=f"`regions` {p}", expect="a header line path,roi then one line per input")
    names = [c.strip() for c in lines[0][1]] if lines else []
    header = [name for name in names if name]
    rows = []
    for line, cells in lines[1:]:
        row = dict(zip(names, cells))
        if len(cells) > len(names):
            row[None] = cells[len(names):]  # as csv.DictReader keeps the cells beyond the header
        rows.append((line, row))
    if not rows:
        raise ValueError(f"`regions`: {p} holds no rows (a header line path,roi then one line per input)")
    missing = [c for c in ("path", "roi") if c not in header]
    if missing:
        raise ValueError(f"`regions`: {p} lacks the column{'s' * (len(missing) > 1)} {', '.join(missing)} "
                         f"(it has {', '.join(header)})")
    out = []
    for line, row in rows:
        where = f"`regions` {p.name} line {line}"
        text = (row.get("path") or "").strip()
        if not text:
            raise ValueError(f"{where}: empty path")
        path = Path(text) if os.path.isabs(text) else p.parent / text
        roi = None
        if (row.get("roi") or "").strip():
            try:
                roi = Roi.parse(row["roi"])
            except ValueError:
                # an unquoted region spreads its numbers over the next columns
                hint = ' (quote the region: "x,y,w,h")' if "," not in row["roi"] and row.get(None) else ""
                # the cell, not the batch's `roi`
                raise ValueError(f"{where}: the roi cell must be X,Y,W,H (four integers), "
                                 f"got {row['roi']!r}{hint}") from None
        scale = None
        if (row.get("mm_per_px") or "").strip():
            try:
                scale = float(row["mm_per_px"])
            except ValueError:
                scale = math.nan
            if not (math.isfinite(scale) and scale > 0):
                raise ValueError(f"{where}: mm_per_px must be a positive number, got {row['mm_per_px']!r}")
        rise_text = (row.get("rise") or row.get("fascicles_rise") or "").strip().lower() or None
        if rise_text not in (None, "right", "left"):
            raise ValueError(f"{where}: rise must be right or left, got {rise_text!r}")
        out.append(Region(path, roi, scale, rise_text))
    return out


def params_for(paths: Iterable[Path], regions: Iterable[Region], base: Params) -> list[Params]:
    """The parameters of each input: ``base``, with its ``--regions`` row where it has one.

    Parameters
    ----------
    paths : iterable of Path
        The inputs.
    regions : iterable of Region
        The rows; an input is matched to a row by its resolved path.
    base : Params
        The batch's own options; a row's empty cells keep its values (``--roi``,
        ``--mm-per-px``); a row's region is marked ``roi_in_regions``, its scale
        ``mm_per_px_in_regions``.

    Returns
    -------
    list of Params
        One per input, in order.

    Examples
    --------
    >>> rows = [Region(Path("/d/a.png"), Roi(0, 0, 10, 10), None, "left")]
    >>> [p.roi for p in params_for([Path("/d/a.png"), Path("/d/b.png")], rows, Params())]
    [Roi(x=0, y=0, w=10, h=10), None]
    """
    by_path: Mapping[Path, Region] = {os.path.realpath(r.path): r for r in regions}
    out = []
    for p in paths:
        r = by_path.get(os.path.realpath(p))
        if r is None:
            out.append(base)
            continue
        out.append(replace(base, roi=r.roi if r.roi is not None else base.roi, roi_in_regions=r.roi is not None,
                           mm_per_px=r.mm_per_px if r.mm_per_px is not None else base.mm_per_px,
                           mm_per_px_in_regions=r.mm_per_px is not None,
                           rise=r.rise if r.rise is not None else base.rise))
    return out
