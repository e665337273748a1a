"""Recognise a file's format from its first bytes (magic numbers), never from its name.

A file called ``scan.png`` that holds a DICOM data set is read as DICOM; a text file called
``scan.png`` is refused with a message that says what it really is.
"""

from __future__ import annotations

import enum
import struct
import zlib

__all__ = ["Format", "sniff_bytes", "SUPPORTED_STILLS", "HEAD_BYTES"]

#: How many leading bytes :func:`sniff_bytes` wants (DICOM's preamble ends at 132).
HEAD_BYTES = 4096


class Format(enum.Enum):
    """What a file holds, as far as its leading bytes tell.

    Attributes
    ----------
    PNG, JPEG, BMP, TIFF, DICOM, NIFTI
        Stills :func:`pennaview.io.load_image` reads.
    VIDEO
        MP4/MOV, AVI, Matroska/WebM or MPEG: read as cine loops, not as stills.
    GIF, WEBP, JPEG2000, HEIF, PDF, ZIP, GZIP, TEXT
        Recognised but not read; named in the error message.
    UNKNOWN
        Binary data of no known kind.

    Each member's ``value`` is its name as messages write it.

    Examples
    --------
    >>> sniff_bytes(b"%PDF-1.7" + bytes(24)), sniff_bytes(b"hello world")
    (<Format.PDF: 'PDF'>, <Format.TEXT: 'text'>)
    >>> Format("DICOM") is Format.DICOM, Format.UNKNOWN.value
    (True, 'unrecognised binary')
    """

    PNG = "PNG"
    JPEG = "JPEG"
    BMP = "BMP"
    TIFF = "TIFF"
    DICOM = "DICOM"
    NIFTI = "NIfTI"
    # Recognised but not read as stills (named in messages):
    VIDEO = "video"
    GIF = "GIF"
    WEBP = "WebP"
    JPEG2000 = "JPEG 2000"
    HEIF = "HEIF/AVIF image"
    PDF = "PDF"
    ZIP = "ZIP archive"
    GZIP = "gzip archive"
    TEXT = "text"
    UNKNOWN = "unrecognised binary"  # messages add "data"


#: The formats :func:`pennaview.io.load_image` reads, for messages.
SUPPORTED_STILLS = "PNG, JPEG, BMP, TIFF, DICOM, NIfTI (.nii, .nii.gz)"

# ISO base media files whose major brand is a still image, not a video.
_HEIF_BRANDS = (b"heic", b"heix", b"hevc", b"heim", b"heis", b"mif1", b"msf1", b"avif", b"avis")

_STILL_MAGIC = (
    (b"\x89PNG\r\n\x1a\n", Format.PNG),
    (b"\xff\xd8\xff", Format.JPEG),
    (b"II*\x00", Format.TIFF),
    (b"MM\x00*", Format.TIFF),
    (b"II+\x00", Format.TIFF),  # BigTIFF
    (b"MM\x00+", Format.TIFF),
    (b"GIF87a", Format.GIF),
    (b"GIF89a", Format.GIF),
    (b"%PDF", Format.PDF),
    (b"PK\x03\x04", Format.ZIP),
    (b"\x00\x00\x00\x0cjP  ", Format.JPEG2000),
    (b"\xffO\xffQ", Format.JPEG2000),
    (b"\x1aE\xdf\xa3", Format.VIDEO),  # Matroska / WebM
)


def sniff_bytes(head: bytes) -> Format:
    """Identify the format of a file from its first bytes.

    Parameters
    ----------
    head : bytes
        The first bytes of the file (:data:`HEAD_BYTES` is plenty).

    Returns
    -------
    Format

    Examples
    --------
    >>> sniff_bytes(b"\\x89PNG\\r\\n\\x1a\\n" + bytes(8)).name
    'PNG'
    >>> sniff_bytes(b"hello, world\\n").name
    'TEXT'
    """
    for magic, fmt in _STILL_MAGIC:
        if head.startswith(magic):
            return fmt
    if head[:2] == b"BM" and len(head) >= 26 and _plausible_bmp(head):
        return Format.BMP
    if len(head) >= 12 and head[:4] == b"RIFF":
        kind = head[8:12]
        if kind == b"WEBP":
            return Format.WEBP
        if kind in (b"AVI ", b"AVIX"):
            return Format.VIDEO
    if len(head) >= 12 and head[4:8] == b"ftyp" and head[8:12] in _HEIF_BRANDS:
        return Format.HEIF
    if len(head) >= 12 and head[4:8] in (b"ftyp", b"moov", b"mdat", b"wide", b"free"):
        return Format.VIDEO
    if head[:4] in (b"\x00\x00\x01\xba", b"\x00\x00\x01\xb3"):  # MPEG program/video stream
        return Format.VIDEO
    if len(head) >= 132 and head[128:132] == b"DICM":
        return Format.DICOM
    if _looks_like_bare_dicom(head):
        return Format.DICOM
    if _looks_like_nifti(head):
        return Format.NIFTI
    if head[:2] == b"\x1f\x8b":
        return Format.NIFTI if _looks_like_nifti(_gunzip_head(head)) else Format.GZIP
    if _looks_like_text(head):
        return Format.TEXT
    return Format.UNKNOWN


def _plausible_bmp(head: bytes) -> bool:
    dib = struct.unpack_from("<I", head, 14)[0]
    return dib in (12, 16, 40, 52, 56, 64, 108, 124)


def _looks_like_bare_dicom(head: bytes) -> bool:
    """A DICOM data set written without the 128-byte preamble and ``DICM`` marker.

    Such files start with a group 0x0002 (file meta) or 0x0008 (identifying) element,
    little endian, in explicit VR (two upper-case letters) or implicit VR (a 4-byte length).
    """
    if len(head) < 8:
        return False
    group, _element = struct.unpack_from("<HH", head, 0)
    if group not in (0x0002, 0x0008):
        return False
    vr = head[4:6]
    if vr.isalpha() and vr.isupper():
        return True
    length = struct.unpack_from("<I", head, 4)[0]
    return length < 1024 and len(head) >= 8 + length


def _looks_like_nifti(head: bytes) -> bool:
    if len(head) >= 348:
        for endian in "<>":
            if struct.unpack_from(endian + "i", head, 0)[0] == 348 and head[344:347] in (
                b"n+1",
                b"ni1",
            ):
                return True
    if len(head) >= 540:
        for endian in "<>":
            if struct.unpack_from(endian + "i", head, 0)[0] == 540 and head[4:7] in (
                b"n+2",
                b"ni2",
            ):
                return True
    return False


def _gunzip_head(head: bytes, n: int = 544) -> bytes:
    """Decompress only the first ``n`` bytes of a gzip stream (never the whole archive)."""
    try:
        d = zlib.decompressobj(16 + zlib.MAX_WBITS)
        return d.decompress(head, n)
    except zlib.error:  # the only error a decompressor object raises; it never reads a file
        return b""


def _looks_like_text(head: bytes) -> bool:
    if not head:
        return False
    sample = head[:1024]
    if b"\x00" in sample:
        return False
    try:
        sample.decode("utf-8")
    except UnicodeDecodeError as exc:
        # A multi-byte character cut at the end of the sample is still text.
        if exc.start < len(sample) - 4:
            return False
    printable = sum(32 <= b < 127 or b in (9, 10, 13) or b >= 128 for b in sample)
    return printable >= 0.95 * len(sample)
