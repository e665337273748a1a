"""Result names for a batch: safe inside the output folder and collision-free.

Every input gets one *name*, a single path component made only of letters, digits (any
script, NFC-normalised), ``-`` and ``_``. No separator, no dot, nothing reserved, so
``DIR / f"{name}.json"`` always lies directly inside ``DIR`` whatever the input was called
(``../x.png``, ``a b.png``, ``müscle 1.avi``, control characters, ...). Names equal after
sanitising, compared case-insensitively so that they stay distinct on case-insensitive file
systems too, get a short hash of the input's resolved path appended.
"""

from __future__ import annotations

import hashlib
import os
import re
import unicodedata
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

__all__ = ["safe_stem", "assign_names", "path_hash", "RESERVED_NAMES"]

# `summary` would collide with DIR/summary.csv; the rest are device names on Windows.
RESERVED_NAMES = frozenset(
    ["summary", "con", "prn", "aux", "nul"]
    + [f"com{i}" for i in range(10)]
    + [f"lpt{i}" for i in range(10)]
)

# Multi-part suffixes dropped whole, so ``scan.nii.gz`` is called ``scan``.
_DOUBLE_SUFFIXES = (".nii.gz", ".tar.gz")
# Leaves room for a hash, a suffix and the temporary-file decoration of atomic_write within
# the common 255-byte limit on one path component.
_MAX_NAME_BYTES = 120
_HASH_CHARS = 8


def safe_stem(path: str | os.PathLike) -> str:
    """The sanitised name of one input, before collisions are resolved.

    Parameters
    ----------
    path : path-like
        A file (its suffix is dropped) or a folder (named as it is).

    Returns
    -------
    str
        Non-empty; only letters, digits, ``-`` and ``_``; never starts with ``-`` or ``_``.

    Examples
    --------
    >>> safe_stem("../x.png")
    'x'
    >>> safe_stem("/data/Patient 01/loop.v2.avi")
    'loop_v2'
    >>> safe_stem("müscle 1.png")
    'müscle_1'
    >>> safe_stem("...")
    'input'
    """
    name = Path(os.fspath(path)).name
    lower = name.lower()
    for double in _DOUBLE_SUFFIXES:
        if lower.endswith(double) and len(name) > len(double):
            name = name[: -len(double)]
            break
    else:
        stem, dot, suffix = name.rpartition(".")
        if dot and stem.strip(".") and suffix and len(suffix) <= 5 and suffix.isalnum():
            name = stem
    name = unicodedata.normalize("NFC", name)
    chars = [c if (c.isalnum() or c in "-_") else "_" for c in name]
    text = re.sub(r"_+", "_", "".join(chars)).strip("_-")
    text = _truncate_utf8(text, _MAX_NAME_BYTES).strip("_-")
    return text or "input"


def path_hash(path: str | os.PathLike, chars: int = _HASH_CHARS) -> str:
    """First ``chars`` hex digits of the sha256 of the input's resolved path.

    Parameters
    ----------
    path : path-like
        Resolved (absolute, symbolic links followed) before hashing.
    chars : int
        Hex digits kept.

    Returns
    -------
    str

    Examples
    --------
    >>> len(path_hash("a/loop.avi")), path_hash("a/loop.avi") == path_hash("a/../a/loop.avi")
    (8, True)
    """
    resolved = os.fsencode(Path(path).resolve())
    return hashlib.sha256(resolved).hexdigest()[:chars]


def assign_names(paths: Sequence[str | os.PathLike]) -> list[str]:
    """One distinct, safe result name per input, in input order.

    Inputs whose sanitised names differ keep them as they are; equal ones (ignoring case),
    and reserved ones such as ``summary``, get ``-<hash>`` from :func:`path_hash`, lengthened
    in the astronomically unlikely case that this still collides.

    Parameters
    ----------
    paths : sequence of path-like
        The inputs; they should be distinct (the same resolved path twice gets one name
        twice, since it is one input).

    Returns
    -------
    list of str

    Examples
    --------
    >>> a, b = assign_names(["a/loop.avi", "b/loop.avi"])
    >>> a != b and a.startswith("loop-") and b.startswith("loop-")
    True
    >>> assign_names(["x.png", "y.png"])
    ['x', 'y']
    """
    stems = [safe_stem(p) for p in paths]
    groups: dict[str, set[Path]] = defaultdict(set)
    for p, s in zip(paths, stems):
        groups[s.casefold()].add(Path(p).resolve())
    names = []
    for p, s in zip(paths, stems):
        clash = len(groups[s.casefold()]) > 1 or s.casefold() in RESERVED_NAMES
        names.append(f"{s}-{path_hash(p)}" if clash else s)
    # A hashed name could, in principle, equal another input's natural name: lengthen the hash.
    chars = _HASH_CHARS
    while True:
        seen: dict[str, Path] = {}
        dup = False
        for p, n in zip(paths, names):
            key, rp = n.casefold(), Path(p).resolve()
            if key in seen and seen[key] != rp:
                dup = True
                break
            seen[key] = rp
        if not dup or chars >= 64:
            return names
        chars *= 2
        names = [
            f"{s}-{path_hash(p, chars)}" if n != s else n for p, s, n in zip(paths, stems, names)
        ]


def _truncate_utf8(text: str, max_bytes: int) -> str:
    data = text.encode("utf-8")
    if len(data) <= max_bytes:
        return text
    return data[:max_bytes].decode("utf-8", errors="ignore")
