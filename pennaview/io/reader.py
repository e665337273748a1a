"""``load_image``: one still from any supported file, format sniffed from its bytes."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import numpy as np

from pennaview.errors import ImageReadError, UnsupportedFormatError
from pennaview.io import dicom as _dicom
from pennaview.io import tiff as _tiff
from pennaview.io.nifti import read_nifti_slice
from pennaview.io.raster import decode_raster
from pennaview.io.sniff import HEAD_BYTES, SUPPORTED_STILLS, Format, sniff_bytes
from pennaview.types import Image

__all__ = ["load_image", "sniff_file", "check_file"]


def check_file(path: str | os.PathLike) -> Path:
    """Check that ``path`` is an existing, non-empty, readable file.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    Path

    Raises
    ------
    ImageReadError
        Missing, a folder, empty or unreadable (the message says which).

    Examples
    --------
    >>> check_file("/no/such.png")
    Traceback (most recent call last):
    ...
    pennaview.errors.ImageReadError: no such file: /no/such.png
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise ImageReadError(f"no such file: {p}") from None
    except OSError as exc:
        raise ImageReadError(f"{p}: cannot access ({exc.strerror or exc})") from None
    # The stat result answers both questions; `is_dir()`/`is_file()` would stat twice more.
    if stat.S_ISDIR(st.st_mode):
        raise ImageReadError(f"{p} is a folder, not an image file")
    if not stat.S_ISREG(st.st_mode):
        raise ImageReadError(f"{p} is not a regular file")
    if st.st_size == 0:
        raise ImageReadError(f"{p} is empty (0 bytes), not an image")
    return p


def sniff_file(path: str | os.PathLike) -> Format:
    """The :class:`~pennaview.io.sniff.Format` of an existing file, from its first bytes.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    Format

    Examples
    --------
    >>> import tempfile, pathlib, cv2, numpy as np
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "x.png"
    >>> _ = cv2.imwrite(str(p), np.zeros((8, 8), np.uint8))
    >>> sniff_file(p).name
    'PNG'
    """
    p = check_file(path)
    return sniff_bytes(_read_head(p))


def _read_head(p: Path) -> bytes:
    try:
        with open(p, "rb") as f:
            return f.read(HEAD_BYTES)
    except OSError as exc:
        raise ImageReadError(f"{p}: cannot read ({exc.strerror or exc})") from None


def load_image(
    path: str | os.PathLike,
    *,
    frame: int | None = None,
    slice_index: int | None = None,
    slice_axis: int | None = None,
) -> Image:
    """Load one grey image from a still, a DICOM frame or a NIfTI slice.

    The format is recognised from the file's bytes, not its name: PNG, JPEG, BMP, TIFF
    (8/16-bit, grey, colour, alpha; multi-page), DICOM (with or without the preamble;
    MONOCHROME1/2, RGB, YBR_FULL(_422), palette; multi-frame), NIfTI-1/2 (plain or gzip).

    Parameters
    ----------
    path : path-like
        The image file.
    frame : int, optional
        Frame of a multi-frame DICOM, page of a multi-page TIFF or volume of a 4-D NIfTI
        (0-based; default 0).
    slice_index : int, optional
        NIfTI only: slice along ``slice_axis`` (default: the middle slice).
    slice_axis : {0, 1, 2}, optional
        NIfTI only: voxel axis the slice is taken across (default 2).

    Returns
    -------
    Image
        ``pixels`` float32 (rows, cols) in 0..1; ``mm_per_px`` and ``mm_per_px_xy`` from
        DICOM ``PixelSpacing`` / the ultrasound region's ``PhysicalDeltaX/Y`` or the NIfTI
        voxel size, else None; ``meta`` with ``format`` and ``n_frames``.

    Raises
    ------
    ImageReadError
        Missing, folder, empty, truncated, corrupt, or absurdly large (decompression bomb).
    UnsupportedFormatError
        A readable file of another kind (text, video, GIF, ...).
    ValueError
        ``frame`` / ``slice_index`` / ``slice_axis`` out of range.
    TypeError
        ``path`` not a path.

    Examples
    --------
    >>> import cv2, numpy as np, tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.png"
    >>> _ = cv2.imwrite(str(p), np.full((4, 6), 255, np.uint8))
    >>> img = load_image(p)
    >>> img.shape, float(img.pixels.max()), img.mm_per_px
    ((4, 6), 1.0, None)
    """
    if not isinstance(path, (str, os.PathLike)):
        hint = "; an array in memory is measured as it is (pennaview.measure(array))" if isinstance(
            path, np.ndarray) else ""
        raise TypeError(f"`path` must be an image file's path (str or Path), got {type(path).__name__}{hint}")
    p = check_file(path)
    _check_index("frame", frame)
    _check_index("slice_index", slice_index)
    if slice_axis is not None and slice_axis not in (0, 1, 2):
        raise ValueError(f"`slice_axis` must be 0, 1 or 2, got {slice_axis!r}")
    head = _read_head(p)
    fmt = sniff_bytes(head)
    source = str(p)
    for name, value in (("slice_index", slice_index), ("slice_axis", slice_axis)):
        if fmt is not Format.NIFTI and value is not None:
            raise ValueError(f"`{name}` applies to NIfTI volumes only; {p} holds {fmt.value} data")
    if slice_axis is None:
        slice_axis = 2
    if fmt in (Format.PNG, Format.JPEG, Format.BMP):
        _single_frame(frame, p, fmt)
        try:
            data = p.read_bytes()
        except OSError as exc:
            raise ImageReadError(f"{p}: cannot read ({exc.strerror or exc})") from None
        pixels = decode_raster(data, fmt, source=source)
        return Image(pixels=pixels, source=source, meta={"format": fmt.value, "n_frames": 1})
    if fmt is Format.TIFF:
        return _load_tiff(p, frame)
    if fmt is Format.DICOM:
        return _load_dicom(p, frame)
    if fmt is Format.NIFTI:
        pixels, scale, meta = read_nifti_slice(
            p,
            gzipped=head[:2] == b"\x1f\x8b",
            slice_index=slice_index,
            slice_axis=slice_axis,
            frame=frame,
            source=source,
        )
        meta["format"] = fmt.value
        volume = len(meta["shape"]) > 2
        suffix = f"[slice {meta['slice_index']} of axis {slice_axis}]" if volume else ""
        return _with_scale(pixels, scale, source + suffix, meta)
    if fmt is Format.VIDEO:
        raise UnsupportedFormatError(
            f"{p} is a video, not a still image; read its frames with "
            "`pennaview cine` (in Python: pennaview.analyse_cine). Stills: " + SUPPORTED_STILLS
        )
    if fmt is Format.UNKNOWN:
        raise UnsupportedFormatError(
            f"{p}: unrecognised data (no known image signature; corrupt, or not an image?); "
            f"supported formats: {SUPPORTED_STILLS}"
        )
    raise UnsupportedFormatError(
        f"{p} holds {fmt.value} data, not an image format pennaview reads; "
        f"supported formats: {SUPPORTED_STILLS}"
    )


def _check_index(name: str, value: int | None) -> None:
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"`{name}` must be a whole number, got {value!r}")
    if value < 0:
        raise ValueError(f"`{name}` must be 0 or more, got {value}")


def _single_frame(frame: int | None, p: Path, fmt: Format) -> None:
    if frame not in (None, 0):
        raise ValueError(
            f"`frame` {frame} is out of range: {p} is a single-frame {fmt.value} image "
            "(valid frame: 0)"
        )


def _frame_in(frame: int | None, n: int, p: Path, what: str) -> int:
    k = 0 if frame is None else int(frame)
    if not 0 <= k < n:
        if n == 1:
            raise ValueError(
                f"`frame` {k} is out of range: {p} is a single-frame {what} (valid frame: 0)"
            )
        raise ValueError(
            f"`frame` {k} is out of range: {p} has {n} frames (valid: 0..{n - 1})"
        )
    return k


def _load_tiff(p: Path, frame: int | None) -> Image:
    source = str(p)
    tif = _tiff.open_tiff(p, source=source)
    with tif:
        n = _tiff.page_count(tif, source=source)
        k = _frame_in(frame, n, p, "TIFF")
        pixels = _tiff.read_page(tif, k, source=source)
        scale = _tiff.tiff_scale(tif)
    name = source if n == 1 else f"{source}[{k}]"
    return _with_scale(pixels, scale, name, {"format": "TIFF", "n_frames": n, "frame": k})


def _load_dicom(p: Path, frame: int | None) -> Image:
    source = str(p)
    header = _dicom.read_header(p, source=source)
    n = _dicom.frame_count(header)
    k = _frame_in(frame, n, p, "DICOM")
    pixels = _dicom.read_frame(p, header, k, source=source)
    meta = {
        "format": "DICOM",
        "n_frames": n,
        "frame": k,
        "modality": str(header.get("Modality", "")),
        "photometric": str(header.get("PhotometricInterpretation", "")),
    }
    region = _dicom.dicom_region(header)
    if region is not None:
        meta["us_region"] = region
    name = source if n == 1 else f"{source}[{k}]"
    return _with_scale(pixels, _dicom.dicom_scale(header), name, meta)


def _with_scale(
    pixels: np.ndarray, scale: tuple[float, float] | None, source: str, meta: dict
) -> Image:
    if scale is None:
        return Image(pixels=pixels, source=source, meta=meta)
    sx, sy = float(scale[0]), float(scale[1])
    return Image(
        pixels=pixels,
        mm_per_px=(sx + sy) / 2.0,
        mm_per_px_xy=(sx, sy),
        source=source,
        meta=meta,
    )
