"""Image and cine input: stills (PNG, JPEG, BMP, TIFF), DICOM, NIfTI, videos, frame folders.

Formats are recognised from the bytes, not the file name. Every failure is a
:class:`~pennaview.errors.ImageReadError` or :class:`~pennaview.errors.UnsupportedFormatError`
(or ``ValueError`` for an out-of-range option) with a message naming the file.
"""

from pennaview.io.frames import (
    FRAME_SUFFIXES,
    Frame,
    FrameSource,
    FrameSourceKind,
    TimingSource,
    natural_key,
    open_frames,
)
from pennaview.io.reader import check_file, load_image, sniff_file
from pennaview.io.sniff import SUPPORTED_STILLS, Format, sniff_bytes

__all__ = [
    "load_image",
    "open_frames",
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
