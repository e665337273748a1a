"""TIFF stills and stacks through tifffile, one page at a time."""

from __future__ import annotations

import logging
import os

import numpy as np
import tifffile

from pennaview.errors import ImageReadError
from pennaview.io.convert import short_reason as _why
from pennaview.io.convert import to_grey
from pennaview.io.raster import check_size

# tifffile logs what it tolerates in damaged files; the reader reports one clear error
# instead, so keep those records off the user's terminal (unless the application configures
# logging itself).
logging.getLogger("tifffile").addHandler(logging.NullHandler())

__all__ = ["open_tiff", "page_count", "read_page", "tiff_frame_interval_s", "tiff_scale"]


def open_tiff(path: str | os.PathLike, *, source: str) -> tifffile.TiffFile:
    """Open a TIFF file (headers only) or raise :class:`ImageReadError`.

    Pages are not cached: reading a long stack keeps one page in memory. Close the file
    when done (or use it in a ``with`` block).

    Parameters
    ----------
    path : path-like
    source : str
        Name used in error messages.

    Returns
    -------
    tifffile.TiffFile

    Raises
    ------
    ImageReadError
        Not decodable as TIFF.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "stack.tif"
    >>> tifffile.imwrite(p, np.zeros((3, 4, 5), np.uint8), imagej=True, resolution=(10, 10),
    ...                  metadata={"unit": "mm", "finterval": 0.04})
    >>> with open_tiff(p, source="stack.tif") as tif:
    ...     (page_count(tif, source="stack.tif"), read_page(tif, 2, source="stack.tif").shape,
    ...      tiff_scale(tif), tiff_frame_interval_s(tif))
    (3, (4, 5), (0.1, 0.1), 0.04)
    """
    try:
        tif = tifffile.TiffFile(path)
    except Exception as exc:  # tifffile raises many kinds; none may escape as a traceback
        raise ImageReadError(
            f"{source}: could not decode the TIFF data ({_why(exc)}) (truncated or corrupt?)"
        ) from None
    # Keep only the page being read in memory: a long stack must not pile up.
    tif.pages.cache = False
    return tif


def page_count(tif: tifffile.TiffFile, *, source: str) -> int:
    """Number of pages (frames) of an open TIFF file.

    Parameters
    ----------
    tif : tifffile.TiffFile
        From :func:`open_tiff`.
    source : str
        Name used in error messages.

    Returns
    -------
    int
        At least 1.

    Raises
    ------
    ImageReadError
        The page index cannot be read, or there are no pages.
    """
    try:
        n = len(tif.pages)
    except Exception as exc:
        raise ImageReadError(
            f"{source}: could not read the TIFF page index ({_why(exc)}) (truncated or corrupt?)"
        ) from None
    if n == 0:
        raise ImageReadError(
            f"{source}: could not decode the TIFF data: it holds no image pages "
            "(truncated or corrupt?)"
        )
    return n


def read_page(tif: tifffile.TiffFile, index: int, *, source: str) -> np.ndarray:
    """Decode page ``index`` to grey float32 in 0..1.

    Palette pages go through their colour map, MINISWHITE is inverted, and a volumetric page
    gives its first plane.

    Parameters
    ----------
    tif : tifffile.TiffFile
        From :func:`open_tiff`.
    index : int
        Page, 0-based.
    source : str
        Name used in error messages.

    Returns
    -------
    ndarray, shape (rows, cols), float32

    Raises
    ------
    ImageReadError
        The page cannot be read or decoded (an ``index`` out of range too), or is too large
        (:func:`~pennaview.io.raster.check_size`). A compression tifffile leaves to the optional
        imagecodecs package (LZW, JPEG and others) is decoded through OpenCV instead.
    """
    try:
        page = tif.pages[index]
        if isinstance(page, tifffile.TiffFrame):
            page = page.aspage()
        shape = page.shape
    except Exception as exc:
        raise ImageReadError(
            f"{source}: could not read TIFF page {index} ({_why(exc)}) (truncated or corrupt?)"
        ) from None
    rows, cols = int(page.imagelength), int(page.imagewidth)
    check_size(cols, rows, source=source)
    order = "rgb"
    try:
        arr = page.asarray()
    except Exception as exc:
        if "imagecodecs" not in str(exc):
            raise ImageReadError(
                f"{source}: could not decode TIFF page {index} ({_why(exc)}) (truncated or corrupt?)"
            ) from None
        arr = _opencv_page(tif, index)
        if arr is None:
            raise ImageReadError(
                f"{source}: could not decode TIFF page {index}: its compression ({page.compression.name}) needs "
                "the optional imagecodecs package, and OpenCV could not decode it either (truncated or corrupt?)"
            ) from None
        order = "bgr"  # OpenCV's order, its palette expanded and its planes interleaved
    photometric = page.photometric
    if order == "rgb" and photometric == tifffile.PHOTOMETRIC.PALETTE and page.colormap is not None:
        # (3, 2**bits) 16-bit entries: scale by the format's range, not by the colours used
        cmap = np.asarray(page.colormap, dtype=np.float32) / np.float32(65535.0)
        arr = np.moveaxis(cmap[:, np.clip(arr, 0, cmap.shape[1] - 1)], 0, -1)
    elif order == "rgb" and arr.ndim == 3 and page.planarconfig == tifffile.PLANARCONFIG.SEPARATE and (
        arr.shape[0] == page.samplesperpixel
    ):
        arr = np.moveaxis(arr, 0, -1)
    if arr.ndim == 3 and arr.shape[-1] > 4 and shape[0] == arr.shape[0]:
        # A volumetric page (imagedepth > 1): keep the first plane.
        arr = arr[0]
    if arr.dtype.kind == "f":  # samples with no value (NaN, inf) are black, as in NIfTI
        arr = np.nan_to_num(arr, nan=0.0, posinf=0.0, neginf=0.0)
    grey = to_grey(arr, channel_order=order, source=source)
    if photometric == tifffile.PHOTOMETRIC.MINISWHITE:
        grey = 1.0 - grey
    return grey


def _opencv_page(tif: tifffile.TiffFile, index: int) -> np.ndarray | None:
    """Page ``index`` through OpenCV, for a compression tifffile decodes only with the optional
    imagecodecs package (LZW, OpenCV's own default, among them); None if OpenCV cannot either."""
    import cv2  # the project's image library; not needed for the TIFFs tifffile decodes itself

    path = getattr(tif.filehandle, "path", None)
    if not path:
        return None
    from cv2.utils import logging as cv_log

    level = cv_log.getLogLevel()
    cv_log.setLogLevel(cv_log.LOG_LEVEL_SILENT)  # a page it cannot decode is told as one error line
    try:
        ok, mats = cv2.imreadmulti(str(path), start=index, count=1, flags=cv2.IMREAD_UNCHANGED)
    except cv2.error:
        ok, mats = False, ()
    finally:
        cv_log.setLogLevel(level)
    return mats[0] if ok and mats else None


def tiff_frame_interval_s(tif: tifffile.TiffFile) -> float | None:
    """The frame interval an ImageJ stack records (``finterval`` or ``fps``), if any.

    Parameters
    ----------
    tif : tifffile.TiffFile

    Returns
    -------
    float or None
        Seconds between frames; None without ImageJ metadata or a positive value.
    """
    try:
        meta = tif.imagej_metadata or {}
    except Exception:
        return None
    finterval = meta.get("finterval")
    if finterval and float(finterval) > 0:
        return float(finterval)
    fps = meta.get("fps")
    if fps and float(fps) > 0:
        return 1.0 / float(fps)
    return None


_UNIT_MM = {"mm": 1.0, "millimeter": 1.0, "cm": 10.0, "centimeter": 10.0, "micron": 1e-3,
            "um": 1e-3, "\\u00B5m": 1e-3, "µm": 1e-3}


def tiff_scale(tif: tifffile.TiffFile) -> tuple[float, float] | None:
    """``(x, y)`` mm per pixel when an ImageJ stack states a physical unit, else None.

    Plain TIFF resolution tags are not trusted: screenshots carry 72 or 96 dpi, which says
    nothing about the anatomy.

    Parameters
    ----------
    tif : tifffile.TiffFile

    Returns
    -------
    tuple of float or None
        ``(x, y)`` pixel size in mm from the first page's resolution tags; None unless the
        ImageJ ``unit`` is mm, cm or micron.
    """
    try:
        meta = tif.imagej_metadata or {}
        unit = str(meta.get("unit", "")).strip()
        factor = _UNIT_MM.get(unit)
        if factor is None:
            return None
        xres = tif.pages.first.tags.get("XResolution")
        yres = tif.pages.first.tags.get("YResolution")
        if xres is None or yres is None:
            return None
        xnum, xden = xres.value
        ynum, yden = yres.value
        if not (xnum and ynum):
            return None
        return factor * xden / xnum, factor * yden / ynum
    except Exception:
        return None


