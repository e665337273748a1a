"""Turn the batch's INPUTS (files, folders, glob patterns) into a list of input paths.

Order is kept as given; what a folder or a pattern expands to is sorted, so the same command
always yields the same list (and so the same result names). The same file reached twice is
kept once.
"""

from __future__ import annotations

import glob
import os
from collections.abc import Iterable
from pathlib import Path

from pennaview.io.frames import natural_key

__all__ = ["expand_inputs", "INPUT_SUFFIXES", "VIDEO_SUFFIXES"]

#: Suffixes of video containers: always cine inputs.
VIDEO_SUFFIXES = frozenset({".avi", ".mp4", ".m4v", ".mov", ".mkv", ".webm", ".mpg", ".mpeg", ".wmv"})
#: Suffixes collected when a folder is searched (files named explicitly are taken whatever
#: their name: the format is recognised from the bytes).
INPUT_SUFFIXES = frozenset(
    {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".dcm", ".dicom", ".nii", ".nii.gz"}
) | VIDEO_SUFFIXES

_GLOB_CHARS = set("*?[")


def expand_inputs(
    inputs: Iterable[str | os.PathLike],
    *,
    frame_folders: bool = False,
    exclude: Iterable[str | os.PathLike] = (),
    keep_missing: bool = False,
) -> list[Path]:
    """Expand INPUTS into the list of inputs to analyse.

    Parameters
    ----------
    inputs : iterable of str or path-like
        Files (taken as they are), folders and glob patterns (``*``, ``?``, ``[...]``, and
        ``**`` for any depth). An existing path is never read as a pattern, so a file called
        ``[1].png`` is itself.
    frame_folders : bool
        False (default): a folder is searched, at any depth, for files with a known suffix
        (:data:`INPUT_SUFFIXES`; hidden files and folders are left out), each one input.
        True: each folder is one cine input, a folder of frames.
    exclude : iterable of path-like
        Folders whose contents are never inputs (the output folder).
    keep_missing : bool
        True: an input that does not exist, a pattern that matches nothing and a folder that
        holds no input are kept as they were given, to become that input's error row (the
        batch goes on with the others). False: they raise.

    Returns
    -------
    list of Path
        Distinct inputs (by resolved path), in order.

    Raises
    ------
    ValueError
        No input at all; with ``keep_missing=False``, also an input that does not exist or a
        pattern or folder that yields nothing.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> for n in ("b.png", "a.avi", "notes.txt"):
    ...     _ = (d / n).write_bytes(b"x")
    >>> [p.name for p in expand_inputs([d])]
    ['a.avi', 'b.png']
    """
    excluded = [Path(e).resolve() for e in exclude]
    out: list[Path] = []
    seen: set[Path] = set()

    def add(p: Path) -> None:
        rp = p.resolve()
        if rp in seen or any(_inside(rp, e) for e in excluded):
            return
        seen.add(rp)
        out.append(p)

    for item in inputs:
        text = os.fspath(item)
        p = Path(text)
        if p.exists() or p.is_symlink():
            found = _expand_existing(p, frame_folders)
            if not found and p.is_dir() and keep_missing:
                found = [p]  # read as a folder of frames, it fails with its own message
            if not found and p.is_dir():
                raise ValueError(
                    f"`INPUTS`: folder {text!r} holds no image, DICOM, TIFF or video file "
                    "(give `frame_folders` to read a folder of frames as one cine input)"
                )
            for q in found:
                add(q)
            continue
        if not _GLOB_CHARS & set(text):
            if keep_missing:
                add(p)
                continue
            raise ValueError(f"`INPUTS`: no such file or folder: {text!r}")
        matches = sorted(glob.glob(text, recursive=True), key=natural_key)  # frame_2 before frame_10
        if not matches:
            if keep_missing:
                add(p)
                continue
            raise ValueError(f"`INPUTS`: no file matches the pattern {text!r}")
        for m in matches:
            for q in _expand_existing(Path(m), frame_folders):
                add(q)
    if not out:
        raise ValueError("`INPUTS`: nothing to analyse")
    return out


def _expand_existing(p: Path, frame_folders: bool) -> list[Path]:
    if not p.is_dir():
        return [p]
    if frame_folders:
        return [p]
    found = []
    for root, dirs, files in os.walk(p):
        dirs[:] = sorted((d for d in dirs if not d.startswith(".")), key=natural_key)
        for f in sorted(files, key=natural_key):
            if not f.startswith(".") and _known_suffix(f):
                found.append(Path(root) / f)
    return found


def _known_suffix(name: str) -> bool:
    lower = name.lower()
    return Path(lower).suffix in INPUT_SUFFIXES or lower.endswith(".nii.gz")


def _inside(path: Path, folder: Path) -> bool:
    return path == folder or folder in path.parents
