"""Result tables by file name: ``.csv``, ``.xlsx`` (a real Excel workbook) or ``.json``.

One writer serves every command that writes a table (``cine``, ``simulate``, ``compare``):
:func:`table_format` checks the name before any work is done, :func:`write_table` writes the
rows with the run's parameters and summary, atomically (:mod:`pennaview.io.atomic`), and
:func:`convert_csv` turns a CSV streamed while a run went on (the cine table) into the format
asked for.

The three formats hold the same content:

- ``.csv``: the rows only (header line, then one line per row; an empty cell is a value that
  could not be measured). The parameters and summary are what the command prints.
- ``.xlsx``: sheet ``rows`` (the same table, numbers stored as numbers, empty cells empty) and
  sheet ``run`` (two columns ``key, value``: the parameters under ``params.``, then the
  summary under ``summary.``; nested values as dotted keys, lists as JSON text).
- ``.json``: one object ``{"params": {...}, "summary": {...}, "columns": [...], "rows":
  [{column: value, ...}, ...]}``; numbers as numbers, a missing value as ``null``.

Examples
--------
>>> import tempfile, pathlib, json
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> _ = write_table(d / "t.json", ["frame", "angle_deg", "warning"], [[0, "12.5", ""], [1, None, "dark"]],
...                 params={"fps": 30}, summary={"frames": 2})
>>> obj = json.loads((d / "t.json").read_text())
>>> obj["rows"][0], obj["rows"][1]["angle_deg"], obj["params"]
({'frame': 0, 'angle_deg': 12.5, 'warning': None}, None, {'fps': 30})
>>> table_format(d / "t.txt", option="--out")
Traceback (most recent call last):
...
pennaview.errors.UnsupportedFormatError: `--out` t.txt: the format is chosen by the name's ending; use .csv, .xlsx or .json
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from pennaview.errors import ArgumentError, UnsupportedFormatError
from pennaview.io.atomic import atomic_write, atomic_write_bytes

__all__ = ["TABLE_FORMATS", "TEXT_COLUMNS", "table_format", "write_table", "read_table", "convert_csv",
           "typed_cell", "read_csv_lines", "read_series_csv"]

#: File-name endings -> format.
TABLE_FORMATS = {".csv": "csv", ".xlsx": "xlsx", ".json": "json"}
#: Columns kept as text in ``.xlsx`` and ``.json`` even when a cell looks like a number.
TEXT_COLUMNS = frozenset({"warning", "warnings", "error", "input", "status", "result", "path",
                          "fascicles_rise", "rise_source", "scale_source", "model"})


def table_format(path: str | os.PathLike, *, option: str = "path") -> str:
    """The format of a table named ``path``: ``"csv"``, ``"xlsx"`` or ``"json"``.

    Parameters
    ----------
    path : path-like
        The output's name; its ending (any case) chooses the format.
    option : str
        The argument (or, on the command line, the option) as the user typed it, for the
        error message.

    Returns
    -------
    str

    Raises
    ------
    UnsupportedFormatError
        Any other ending (raised before the run starts, so no work is lost).
    IsADirectoryError
        ``path`` is an existing folder.

    Examples
    --------
    >>> table_format("run.XLSX")
    'xlsx'
    """
    p = Path(path)
    if p.is_dir():
        raise IsADirectoryError(f"`{option}` {p} is a folder; give a file name such as results.csv")
    fmt = TABLE_FORMATS.get(p.suffix.lower())
    if fmt is None:
        raise UnsupportedFormatError(
            f"`{option}` {p.name}: the format is chosen by the name's ending; use .csv, .xlsx or .json")
    return fmt


def typed_cell(value, column: str = ""):
    """A cell as JSON/Excel wants it: numbers as numbers, empty or non-finite as ``None``.

    Text that reads as a number becomes one (CSV rows are often formatted already), except in
    :data:`TEXT_COLUMNS`.

    Parameters
    ----------
    value : object
        A number (NumPy scalars too), text, ``None`` or a bool.
    column : str
        The cell's column; in :data:`TEXT_COLUMNS` text stays text.

    Returns
    -------
    int, float, bool, str or None

    Examples
    --------
    >>> typed_cell("3"), typed_cell("2.50"), typed_cell(""), typed_cell(float("nan")), typed_cell("7", "warning")
    (3, 2.5, None, None, '7')
    """
    if value is None:
        return None
    if isinstance(value, bool):
        return value
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if hasattr(value, "item") and not isinstance(value, str):  # NumPy scalars
        return typed_cell(value.item(), column)
    text = str(value)
    if text == "":  # an empty cell: nothing measured, or no text (a null, also in text columns)
        return None
    if column in TEXT_COLUMNS:
        return text
    try:
        return int(text)
    except ValueError:
        pass
    try:
        v = float(text)
    except ValueError:
        return text
    return v if math.isfinite(v) else None


def _csv_cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float) or (hasattr(value, "item") and not isinstance(value, str)):
        v = value.item() if hasattr(value, "item") else value
        if isinstance(v, float):
            return "" if not math.isfinite(v) else repr(v)
        return str(v)
    return str(value)


def write_table(
    path: str | os.PathLike,
    columns: Sequence[str],
    rows: Iterable[Sequence],
    *,
    params: Mapping | None = None,
    summary: Mapping | None = None,
    option: str = "path",
) -> Path:
    """Write a table in the format its name asks for, atomically.

    Parameters
    ----------
    path : path-like
        ``.csv``, ``.xlsx`` or ``.json`` (:func:`table_format`).
    columns : sequence of str
        The header.
    rows : iterable of sequences
        One sequence per row, in ``columns`` order: numbers, text (numbers already formatted
        as text are stored as numbers in ``.xlsx`` and ``.json``), or ``None`` / NaN for a
        value that could not be measured.
    params, summary : mapping, optional
        The run's parameters and summary, JSON-ready (``.xlsx`` sheet ``run``, ``.json`` keys;
        not in a ``.csv``).
    option : str
        The argument (or option) named in an error.

    Returns
    -------
    Path
        ``path``; missing folders on the way to it are made.

    Raises
    ------
    UnsupportedFormatError, IsADirectoryError
        As :func:`table_format`.
    TypeError
        ``columns`` a single string, or ``rows`` not an iterable.
    ValueError
        A row with another number of values than ``columns`` (nothing is written).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "t.csv"
    >>> _ = write_table(p, ["a", "b"], [[1, 0.5], [2, None]])
    >>> p.read_text().splitlines()
    ['a,b', '1,0.5', '2,']
    """
    fmt = table_format(path, option=option)
    path = Path(path)
    if isinstance(columns, (str, bytes)):
        raise TypeError(f"`columns` must be a sequence of column names, got the string {columns!r}; "
                        f"give [{columns!r}] for one column")
    columns = list(columns)
    rows = _same_length(rows, len(columns))
    if fmt == "csv":
        with atomic_write(path, newline="", encoding="utf-8") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow(columns)
            for row in rows:
                w.writerow([_csv_cell(v) for v in row])
        return path
    typed = ([typed_cell(v, c) for v, c in zip(row, columns)] for row in rows)
    if fmt == "json":
        obj = {"params": _jsonable(params or {}), "summary": _jsonable(summary or {}), "columns": columns,
               "rows": [dict(zip(columns, r)) for r in typed]}
        with atomic_write(path, encoding="utf-8") as f:
            json.dump(obj, f, indent=1, allow_nan=False)
            f.write("\n")
        return path
    atomic_write_bytes(path, _workbook_bytes(columns, typed, params or {}, summary or {}))
    return path


def _same_length(rows, n: int):
    """``rows`` one by one, each checked (as it comes) to hold ``n`` values."""
    if isinstance(rows, (str, bytes)) or not hasattr(rows, "__iter__"):
        raise TypeError(f"`rows` must be an iterable of rows ({n} values each), got {type(rows).__name__}")

    def checked():
        for i, row in enumerate(rows):
            if isinstance(row, (str, bytes)) or not hasattr(row, "__len__"):
                raise TypeError(f"`rows`: row {i} must be a sequence of {n} values, got {type(row).__name__}")
            if len(row) != n:
                raise ValueError(f"`rows`: row {i} has {len(row)} values for {n} columns")
            yield row
    return checked()


def convert_csv(
    csv_path: str | os.PathLike,
    path: str | os.PathLike,
    *,
    params: Mapping | None = None,
    summary: Mapping | None = None,
    option: str = "path",
) -> Path:
    """Rewrite a finished CSV table as ``path`` (any format of :func:`table_format`).

    Rows are read one at a time, so the CSV may be long; the CSV itself is left in place.

    Parameters
    ----------
    csv_path : path-like
        The CSV, its first line the header.
    path : path-like
        The table to write, ``.csv``, ``.xlsx`` or ``.json``.
    params, summary, option
        As in :func:`write_table`.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    UnsupportedFormatError, IsADirectoryError
        As :func:`table_format`.

    Examples
    --------
    >>> import tempfile, pathlib, json
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "r.csv").write_text("frame,time_s\\n0,0.0\\n1,0.04\\n")
    >>> _ = convert_csv(d / "r.csv", d / "r.json")
    >>> json.loads((d / "r.json").read_text())["rows"][1]
    {'frame': 1, 'time_s': 0.04}
    """
    with open(csv_path, newline="", encoding="utf-8") as f:
        reader = csv.reader(f)
        columns = next(reader, [])
        return write_table(path, columns, reader, params=params, summary=summary, option=option)


def read_table(path: str | os.PathLike) -> tuple[list[str], list]:
    """The columns and rows of a table :func:`write_table` wrote, by its suffix.

    Parameters
    ----------
    path : path-like
        ``.json`` (its ``rows``, and ``columns`` when present), ``.xlsx`` (sheet ``rows``) or
        anything else, read as CSV.

    Returns
    -------
    columns : list of str
    rows : list
        Dicts for CSV (and JSON rows written as objects), lists of cells for the workbook.

    Raises
    ------
    ValueError
        The file cannot be read as the table its suffix names (OS errors included, as their
        message).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "t.csv"
    >>> _ = write_table(p, ["frame", "a_deg"], [[0, 1.5]])
    >>> read_table(p)
    (['frame', 'a_deg'], [{'frame': '0', 'a_deg': '1.5'}])
    """
    path = Path(path)
    suffix = path.suffix.lower()
    try:
        if suffix == ".json":
            obj = json.loads(path.read_text(encoding="utf-8"))
            rows = obj.get("rows") if isinstance(obj, dict) else None
            if not isinstance(rows, list):
                raise ValueError("no `rows` list")
            return list(obj.get("columns") or (rows[0] if rows and isinstance(rows[0], dict) else [])), rows
        if suffix == ".xlsx":
            from openpyxl import load_workbook

            book = load_workbook(path, read_only=True, data_only=True)
            try:
                cells = book["rows"].iter_rows(values_only=True)
                head = [str(c) for c in next(cells, ()) if c is not None]
                return head, [list(r) for r in cells]
            finally:
                book.close()
        reader = csv.DictReader(io.StringIO(path.read_text(encoding="utf-8")))
        return list(reader.fieldnames or ()), list(reader)
    except Exception as exc:  # noqa: BLE001 - any unreadable file is the same error
        what = {".json": "a JSON table", ".xlsx": "a workbook"}.get(suffix, "a CSV")
        raise ValueError(f"{path}: cannot read it as {what} ({exc})") from None


def read_csv_lines(path: str | os.PathLike, *, where: str, expect: str) -> list[tuple[int, list[str]]]:
    """The non-blank lines of a CSV text file, with their line numbers (1-based).

    Parameters
    ----------
    path : path-like
    where : str
        How the messages name the file (the option and the path, as the user typed them).
    expect : str
        What the file should hold, for the message when it is not CSV text.

    Returns
    -------
    list of (int, list of str)
        Each non-blank line's number and cells, header included.

    Raises
    ------
    OSError
        The file cannot be read: ``"<where>: cannot read it (...)"``.
    UnsupportedFormatError
        It is not CSV text (a binary file, say): ``"<where> is not a CSV text file (expected ...)"``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "r.csv"
    >>> _ = p.write_text('path,roi\\n\\na.png,"0,0,8,8"\\n')
    >>> read_csv_lines(p, where="`--regions` r.csv", expect="a header line path,roi")
    [(1, ['path', 'roi']), (3, ['a.png', '0,0,8,8'])]
    """
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            reader, out, end = csv.reader(f), [], 0
            for row in reader:
                # a quoted cell may span lines: a record starts on the line after the last one's end
                start, end = end + 1, reader.line_num
                if "".join(row).strip():
                    out.append((start, row))
            return out
    except OSError as exc:
        raise OSError(f"{where}: cannot read it ({exc.strerror or exc})") from None
    except (UnicodeDecodeError, csv.Error):
        raise UnsupportedFormatError(f"{where} is not a CSV text file (expected {expect})") from None


def read_series_csv(path: str | os.PathLike, values: Sequence[str], *, option: str,
                    until_s: float | None = None):
    """An input series: the columns ``time_s`` and ``<value>`` of a CSV file, checked.

    Parameters
    ----------
    path : path-like
        A CSV text file: a header line naming ``time_s`` and the value's column (any order,
        other columns ignored, as in a trajectory ``simulate --out`` wrote; a two-column file
        may call it ``value``), then one line per sample.
    values : sequence of str
        The accepted names of the value column (``("f_n", "f_ext_n")``); the first is the
        documented one.
    option : str
        The option as the user typed it (``--fext-csv``), for the messages.
    until_s : float, optional
        The run's end: the series must then cover ``[0, until_s]``, since no value outside
        it is measured.

    Returns
    -------
    t_s, v : ndarray, shape (n,)
        Strictly increasing, finite times (s) and finite values, ``n >= 2``.

    Raises
    ------
    OSError
        The file cannot be read.
    UnsupportedFormatError
        Not a text file.
    ArgumentError
        A header without ``time_s`` or the value's column, a line of another length or without
        numbers in those columns, a non-finite
        value, times that do not increase, fewer than two samples, or a span that misses
        part of ``[0, until_s]``; each message names the option, the file and the line.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "x.csv"
    >>> _ = p.write_text("time_s,x_m\\n0,0.038\\n1,0.040\\n")
    >>> [a.tolist() for a in read_series_csv(p, ["x_m"], option="--x-csv", until_s=1.0)]
    [[0.0, 1.0], [0.038, 0.04]]
    >>> _ = p.write_text("a,b,c\\n1,2,3\\n")
    >>> read_series_csv(p, ["f_n", "f_ext_n"], option="--fext-csv")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    pennaview.errors.ArgumentError: `--fext-csv` .../x.csv: expected the columns time_s,f_n (or time_s,f_ext_n), got a,b,c
    """
    import numpy as np

    where = f"`{option}` {os.fspath(path)}"
    want = f"time_s,{values[0]}" + "".join(f" (or time_s,{v})" for v in values[1:])
    lines = read_csv_lines(path, where=where, expect=f"the header line {want}, then one line of values per time")
    if not lines:
        raise ArgumentError(f"{where} is empty (expected the header line {want}, then one line per time)")
    head = [c.strip() for c in lines[0][1]]
    # a two-column file may name its value column generically (``time_s,value``); a wider one,
    # such as a trajectory ``simulate --out`` wrote, gives its columns by name
    names = [*values, "value"] if len(head) == 2 else list(values)
    found = [c for c in names if c in head]
    if "time_s" not in head or not found:
        got = ",".join(head)
        if all(_is_number(c) for c in head):
            got = f"no header line (the first line is {got})"
        raise ArgumentError(f"{where}: expected the columns {want}, got {got}")
    it, iv = head.index("time_s"), head.index(found[0])
    rows = []
    for n, row in lines[1:]:
        if len(row) != len(head):
            raise ArgumentError(f"{where} line {n}: expected {len(head)} values ({','.join(head)}), got "
                                f"{len(row)}: {','.join(row)}")
        try:
            t, v = float(row[it]), float(row[iv])
        except ValueError:
            bad = next(c for c in (row[it], row[iv]) if not _is_number(c))
            raise ArgumentError(f"{where} line {n}: {bad.strip()!r} is not a number") from None
        if not (math.isfinite(t) and math.isfinite(v)):
            raise ArgumentError(f"{where} line {n}: {row[it]},{row[iv]} holds a NaN or infinite value")
        if rows and t <= rows[-1][0]:
            raise ArgumentError(f"{where} line {n}: time {t:g} s does not come after the previous "
                                f"line's {rows[-1][0]:g} s (times must increase)")
        rows.append((t, v))
    if len(rows) < 2:
        raise ArgumentError(f"{where}: needs at least two lines of values after the header {want}, "
                            f"got {len(rows)}")
    t_s, v = np.array(rows, dtype=float).T
    if until_s is not None:
        tol = 1e-9 * max(1.0, abs(until_s))
        if t_s[0] > tol or t_s[-1] < until_s - tol:
            raise ArgumentError(f"{where} covers t = {t_s[0]:g}-{t_s[-1]:g} s, but the run is "
                                f"t = 0-{until_s:g} s (--t-end): give values from t = 0 to the end, "
                                "or a shorter --t-end (nothing outside the series is made up)")
    return t_s, v


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _jsonable(v):
    if isinstance(v, Mapping):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, os.PathLike):
        return os.fspath(v)
    if isinstance(v, (str, bool)) or v is None:
        return v
    return typed_cell(v)


def _flat(prefix: str, v, out: list) -> None:
    if isinstance(v, Mapping):
        for k, x in v.items():
            _flat(f"{prefix}.{k}", x, out)
    elif isinstance(v, (list, tuple)):
        out.append((prefix, json.dumps(_jsonable(v))))
    else:
        out.append((prefix, _jsonable(v)))


def _workbook_bytes(columns: list, rows: Iterable[list], params: Mapping, summary: Mapping) -> bytes:
    from openpyxl import Workbook  # only when a workbook is asked for

    wb = Workbook(write_only=True)  # streams rows: memory stays small for long loops
    sheet = wb.create_sheet("rows")
    sheet.append(columns)
    try:
        for r in rows:
            sheet.append(r)
    except BaseException:
        sheet.close()  # a row refused: end the sheet's stream now, not when it is collected
        raise
    run = wb.create_sheet("run")
    run.append(["key", "value"])
    items: list = []
    _flat("params", dict(params), items)
    _flat("summary", dict(summary), items)
    for k, v in items:
        run.append([k, v])
    buf = io.BytesIO()
    wb.save(buf)
    return buf.getvalue()
