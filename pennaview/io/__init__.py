"""Image and cine input: stills (PNG, JPEG, BMP, TIFF), DICOM, NIfTI, videos, frame folders.

Formats are recognised from the bytes, not the file name. Every failure is a
:class:`~pennaview.errors.ImageReadError` or :class:`~pennaview.errors.UnsupportedFormatError`
(or ``ValueError`` for an out-of-range option) with a message naming the file.

The names below are loaded on first use (PEP 562): many modules only need
:mod:`pennaview.io.atomic`, and importing every reader would pull OpenCV, SciPy, pydicom,
tifffile and nibabel into ``pennaview --help`` and every command's start-up.

Examples
--------
>>> from pennaview.io import load_image
>>> load_image.__module__
'pennaview.io.reader'
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__all__ = [
    "load_image",
    "open_frames",
    "array_frames",
    "Frame",
    "FrameSource",
    "FrameSourceKind",
    "TimingSource",
    "Format",
    "sniff_bytes",
    "sniff_file",
    "check_file",
    "natural_key",
    "FRAME_SUFFIXES",
    "SUPPORTED_STILLS",
]

# Public name -> the submodule that defines it.
_HOME = {
    "load_image": "reader",
    "sniff_file": "reader",
    "check_file": "reader",
    "open_frames": "frames",
    "array_frames": "frames",
    "Frame": "frames",
    "FrameSource": "frames",
    "FrameSourceKind": "frames",
    "TimingSource": "frames",
    "natural_key": "frames",
    "FRAME_SUFFIXES": "frames",
    "Format": "sniff",
    "sniff_bytes": "sniff",
    "SUPPORTED_STILLS": "sniff",
}

if TYPE_CHECKING:  # for type checkers and IDEs; at run time `__getattr__` does this lazily
    from pennaview.io.frames import (
        FRAME_SUFFIXES,
        Frame,
        FrameSource,
        FrameSourceKind,
        TimingSource,
        array_frames,
        natural_key,
        open_frames,
    )
    from pennaview.io.reader import check_file, load_image, sniff_file
    from pennaview.io.sniff import SUPPORTED_STILLS, Format, sniff_bytes


def __getattr__(name: str):
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
