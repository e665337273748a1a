"""PNG, JPEG and BMP stills through OpenCV, with the declared size checked before decoding."""

from __future__ import annotations

import contextlib
import os
import struct
import sys
import tempfile
import threading
import zlib

import cv2
import numpy as np

from pennaview.errors import ImageReadError
from pennaview.io.convert import MAX_PIXELS, to_grey
from pennaview.io.sniff import Format

__all__ = ["declared_size", "check_size", "decode_raster"]


def declared_size(data: bytes, fmt: Format) -> tuple[int, int] | None:
    """``(width, height)`` as the file's header declares it, or None when it cannot be read.

    Parameters
    ----------
    data : bytes
        The file's bytes (at least its header).
    fmt : Format
        PNG, JPEG or BMP; any other format gives None.

    Returns
    -------
    tuple of int or None
        ``(width, height)`` in pixels.

    Examples
    --------
    >>> import cv2, numpy as np
    >>> ok, buf = cv2.imencode(".png", np.zeros((3, 5), np.uint8))
    >>> declared_size(buf.tobytes(), Format.PNG)
    (5, 3)
    """
    try:
        if fmt is Format.PNG:
            if data[12:16] != b"IHDR":
                return None
            w, h = struct.unpack_from(">II", data, 16)
            return int(w), int(h)
        if fmt is Format.BMP:
            dib = struct.unpack_from("<I", data, 14)[0]
            if dib == 12:
                w, h = struct.unpack_from("<HH", data, 18)
            else:
                w, h = struct.unpack_from("<ii", data, 18)
            return abs(int(w)), abs(int(h))
        if fmt is Format.JPEG:
            return _jpeg_size(data)
    except struct.error:
        return None
    return None


def _jpeg_size(data: bytes) -> tuple[int, int] | None:
    i, n = 2, len(data)
    while i + 4 <= n:
        if data[i] != 0xFF:
            return None
        marker = data[i + 1]
        if marker == 0xFF:  # fill byte
            i += 1
            continue
        if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:
            i += 2
            continue
        (length,) = struct.unpack_from(">H", data, i + 2)
        # SOF0..SOF15 carry the frame size; C4 (DHT), C8 (JPG) and CC (DAC) do not.
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            if i + 9 > n:
                return None
            h, w = struct.unpack_from(">HH", data, i + 5)
            return int(w), int(h)
        i += 2 + length
    return None


def check_size(width: int, height: int, *, source: str) -> None:
    """Refuse an image whose declared size is zero or beyond :data:`MAX_PIXELS` per frame.

    Parameters
    ----------
    width, height : int
        Declared size, pixels.
    source : str
        Name used in error messages.

    Raises
    ------
    ImageReadError
        An empty image, or one above the limit (a corrupt file or a decompression bomb).

    Examples
    --------
    >>> check_size(640, 480, source="a.png")
    >>> check_size(0, 480, source="a.png")
    Traceback (most recent call last):
    ...
    pennaview.errors.ImageReadError: a.png: the header declares an empty 0x480 image
    """
    if width <= 0 or height <= 0:
        raise ImageReadError(f"{source}: the header declares an empty {width}x{height} image")
    if width * height > MAX_PIXELS:
        raise ImageReadError(
            f"{source}: the header declares a {width}x{height} image "
            f"({width * height / 1e6:.0f} megapixels), above the limit of "
            f"{MAX_PIXELS / 1e6:.0f} megapixels per frame; refusing to decode it "
            "(a corrupt file or a decompression bomb?)"
        )


def decode_raster(data: bytes, fmt: Format, *, source: str) -> np.ndarray:
    """Decode PNG, JPEG or BMP bytes to grey float32 in 0..1.

    The declared size is checked before decoding, and what the C decoders print about damage
    becomes the error's reason instead of stray lines on stderr.

    Parameters
    ----------
    data : bytes
        The whole file.
    fmt : Format
        ``Format.PNG``, ``Format.JPEG`` or ``Format.BMP``.
    source : str
        Name used in error messages.

    Returns
    -------
    ndarray, shape (rows, cols), float32

    Raises
    ------
    ImageReadError
        Unreadable header, too large, truncated or corrupt.

    Examples
    --------
    >>> ok, buf = cv2.imencode(".bmp", np.full((3, 5), 255, np.uint8))
    >>> a = decode_raster(buf.tobytes(), Format.BMP, source="x.bmp")
    >>> a.shape, float(a.max())
    ((3, 5), 1.0)
    """
    size = declared_size(data, fmt)
    if size is None:
        raise ImageReadError(
            f"{source}: could not decode the {fmt.value} data: its header is unreadable "
            "(truncated or corrupt?)"
        )
    check_size(*size, source=source)
    if _looks_truncated(data, fmt):
        raise ImageReadError(
            f"{source}: could not decode the {fmt.value} data: the file ends early "
            "(truncated or corrupt?)"
        )
    if fmt is Format.PNG:
        damaged = _png_damaged_chunk(data)
        if damaged:
            raise ImageReadError(
                f"{source}: could not decode the PNG data: {damaged} (truncated or corrupt?)"
            )
    with _decoder_messages() as messages:
        try:
            arr = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
        except cv2.error as exc:
            arr, error = None, _first_line(exc)
        else:
            error = None
    detail = error or (messages[0] if messages else None)
    if arr is None or arr.size == 0:
        why = f" ({detail})" if detail else ""
        raise ImageReadError(
            f"{source}: could not decode the {fmt.value} data{why} (truncated or corrupt?)"
        )
    if messages and fmt is Format.JPEG and any("corrupt" in m.lower() for m in messages):
        raise ImageReadError(
            f"{source}: could not decode the JPEG data ({messages[0]}) (truncated or corrupt?)"
        )
    return to_grey(arr, channel_order="bgr", source=source)


def _png_damaged_chunk(data: bytes) -> str | None:
    """Check every chunk's CRC up to IEND; describe the first damaged one, or None.

    libpng reports damage by printing to the process's stderr; checking the CRCs first
    turns nearly all of it into one clear error instead.
    """
    i, n = 8, len(data)
    while i + 12 <= n:
        length = struct.unpack_from(">I", data, i)[0]
        kind = data[i + 4 : i + 8]
        end = i + 8 + length
        if end + 4 > n:
            return f"chunk {kind!r} runs past the end of the file"
        (crc,) = struct.unpack_from(">I", data, end)
        if zlib.crc32(data[i + 4 : end]) & 0xFFFFFFFF != crc:
            return f"chunk {kind.decode('latin-1')!r} is damaged (CRC mismatch)"
        if kind == b"IEND":
            return None
        i = end + 4
    return "no IEND chunk"


_STDERR_LOCK = threading.Lock()
# How libjpeg and libpng start the lines they print.
_DECODER_PREFIXES = (
    "Corrupt JPEG data",
    "Premature end of JPEG",
    "Invalid JPEG",
    "Unsupported JPEG",
    "JPEG datastream",
    "libpng ",
)


@contextlib.contextmanager
def _decoder_messages():
    """Collect what the C decoders (libjpeg, libpng) print on file descriptor 2.

    Those lines would break the one-line error contract of the CLI; they are caught here and
    returned, and anything else written to stderr meanwhile is passed through. The lock keeps
    concurrent decodes in threads from interleaving the redirection.
    """
    messages: list[str] = []
    with _STDERR_LOCK:
        try:
            saved = os.dup(2)
        except OSError:  # no stderr to redirect (some embedded interpreters)
            yield messages
            return
        with tempfile.TemporaryFile() as tmp:
            try:
                sys.stderr.flush()
            except (AttributeError, ValueError, OSError):
                pass
            os.dup2(tmp.fileno(), 2)
            try:
                yield messages
            finally:
                os.dup2(saved, 2)
                os.close(saved)
                tmp.seek(0)
                text = tmp.read().decode("utf-8", "replace")
        other = []
        for line in text.splitlines():
            if line.startswith(_DECODER_PREFIXES):
                messages.append(line.strip())
            elif line.strip():
                other.append(line)
        if other:
            os.write(2, ("\n".join(other) + "\n").encode())


def _looks_truncated(data: bytes, fmt: Format) -> bool:
    # Decoders fill a cut-off image with grey and only print a warning; catch it here.
    if fmt is Format.PNG:
        return b"IEND" not in data[-64:]
    if fmt is Format.JPEG:
        return b"\xff\xd9" not in data[-1024:]
    if fmt is Format.BMP:
        try:
            offset = struct.unpack_from("<I", data, 10)[0]
            dib = struct.unpack_from("<I", data, 14)[0]
            if dib == 12:
                w, h, _planes, bpp = struct.unpack_from("<HHHH", data, 18)
                compression = 0
            else:
                w, h, _planes, bpp, compression = struct.unpack_from("<iiHHI", data, 18)
        except struct.error:
            return True
        if compression in (0, 3, 6):  # uncompressed (bitfields too): size is exact
            row = ((abs(w) * bpp + 31) // 32) * 4
            return len(data) < offset + row * abs(h)
        return len(data) <= offset
    return False


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[-1].strip() if text else type(exc).__name__
