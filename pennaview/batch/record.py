"""What makes a batch result "complete and up to date": its provenance record.

A still's result ``DIR/<name>.json`` carries the record under the key ``provenance``; a cine
input's result ``DIR/<name>.csv`` has it beside, in ``DIR/<name>.provenance.json``, written
after the CSV and holding the CSV's own sha256 (so a CSV replaced by a later, interrupted run
never passes for the old one). Both files are written atomically. A result is up to date when
its record names the same input bytes (sha256), the same parameters and the same pennaview
version as the run at hand.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

__all__ = [
    "RECORD_KEY",
    "sha256_file",
    "sha256_input",
    "still_result_path",
    "cine_result_path",
    "cine_record_path",
    "overlay_path",
    "read_up_to_date_record",
]

#: Key of the provenance record inside a still's JSON result.
RECORD_KEY = "provenance"
_CHUNK = 1 << 20


def sha256_file(path: str | os.PathLike) -> str:
    """Hex sha256 of a file's bytes, read in 1 MiB chunks (memory stays flat for any size).

    Parameters
    ----------
    path : path-like

    Returns
    -------
    str
        64 hex digits.

    Raises
    ------
    OSError
        The file cannot be read.
    """
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(_CHUNK), b""):
            h.update(chunk)
    return h.hexdigest()


def sha256_input(path: str | os.PathLike) -> str:
    """Hex sha256 identifying an input's content: a file's bytes, or a folder of frames.

    For a folder, the regular, non-hidden files directly inside it count, in name order,
    each as its name, its size and its bytes, so renaming, adding or editing a frame changes
    the hash.

    Parameters
    ----------
    path : path-like
        A file, or a folder of frames.

    Returns
    -------
    str
        64 hex digits; a file's equals :func:`sha256_file`.

    Raises
    ------
    OSError
        A file cannot be read.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.bin"
    >>> _ = p.write_bytes(b"abc")
    >>> sha256_input(p)[:12]
    'ba7816bf8f01'
    """
    p = Path(path)
    if not p.is_dir():
        return sha256_file(p)
    h = hashlib.sha256(b"pennaview-frame-folder\0")
    for entry in sorted(p.iterdir(), key=lambda e: e.name):
        if entry.name.startswith(".") or not entry.is_file():
            continue
        h.update(os.fsencode(entry.name) + b"\0" + str(entry.stat().st_size).encode() + b"\0")
        h.update(bytes.fromhex(sha256_file(entry)))
    return h.hexdigest()


def still_result_path(out_dir: str | os.PathLike, name: str) -> Path:
    """A still's result, ``DIR/<name>.json``.

    Parameters
    ----------
    out_dir : path-like
        The batch's output folder, ``DIR``.
    name : str
        The input's result name.

    Returns
    -------
    Path

    Examples
    --------
    >>> still_result_path("out", "a").as_posix(), cine_result_path("out", "a").as_posix()
    ('out/a.json', 'out/a.csv')
    >>> cine_record_path("out", "a").as_posix(), overlay_path("out", "a").as_posix()
    ('out/a.provenance.json', 'out/a.overlay.png')
    """
    return Path(out_dir) / f"{name}.json"


def cine_result_path(out_dir: str | os.PathLike, name: str) -> Path:
    """A cine input's result, ``DIR/<name>.csv``.

    Parameters
    ----------
    out_dir : path-like
    name : str

    Returns
    -------
    Path
    """
    return Path(out_dir) / f"{name}.csv"


def overlay_path(out_dir: str | os.PathLike, name: str) -> Path:
    """A still's overlay picture (``batch --overlays``): ``DIR/<name>.overlay.png``.

    Parameters
    ----------
    out_dir : path-like
    name : str

    Returns
    -------
    Path
    """
    return Path(out_dir) / f"{name}.overlay.png"


def cine_record_path(out_dir: str | os.PathLike, name: str) -> Path:
    """A cine result's record, ``DIR/<name>.provenance.json``.

    Result names never hold a dot, so this is no other input's result.

    Parameters
    ----------
    out_dir : path-like
    name : str

    Returns
    -------
    Path
    """
    return Path(out_dir) / f"{name}.provenance.json"


def read_up_to_date_record(
    out_dir: str | os.PathLike, name: str, *, input_sha256: str, params: dict, version: str
) -> dict | None:
    """The record of an existing, complete, up-to-date result for this input, else None.

    Parameters
    ----------
    out_dir : path-like
        The batch's output folder.
    name : str
        The input's result name (:func:`pennaview.batch.naming.assign_names`).
    input_sha256 : str
        :func:`sha256_input` of the input now.
    params : dict
        The run's parameters, as JSON-ready values (:meth:`pennaview.batch.jobs.Params.to_dict`).
    version : str
        ``pennaview.__version__``.

    Returns
    -------
    dict or None
        The record (with ``kind``, ``result`` and ``summary``), or None when there is no
        result, it is incomplete or unreadable, or anything recorded differs.
    """
    wanted = {"input_sha256": input_sha256, "params": _jsonable(params), "pennaview_version": version}

    def matches(rec: object) -> bool:
        return isinstance(rec, dict) and all(rec.get(k) == v for k, v in wanted.items())

    still = still_result_path(out_dir, name)
    obj = _read_json(still)
    if isinstance(obj, dict) and matches(obj.get(RECORD_KEY)):
        return obj[RECORD_KEY]
    rec = _read_json(cine_record_path(out_dir, name))
    csv_path = cine_result_path(out_dir, name)
    if matches(rec) and csv_path.is_file():
        try:
            if sha256_file(csv_path) == rec.get("result_sha256"):
                return rec
        except OSError:
            return None
    return None


def _read_json(path: Path) -> object:
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def _jsonable(obj: object) -> object:
    """``obj`` as it reads back from JSON (tuples become lists), for comparisons."""
    return json.loads(json.dumps(obj))
