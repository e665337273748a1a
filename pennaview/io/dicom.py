"""DICOM through pydicom: header first (size, scale, timing), then one frame at a time.

Photometric interpretations: MONOCHROME1 (inverted so that bright is echo), MONOCHROME2,
RGB, YBR_FULL / YBR_FULL_422 (converted to RGB by pydicom), PALETTE COLOR (through the LUT).
"""

from __future__ import annotations

import contextlib
import os
import warnings
from collections.abc import Iterator

import numpy as np
import pydicom
import pydicom.pixels
from pydicom.dataset import Dataset

from pennaview.errors import ImageReadError
from pennaview.io.convert import short_reason as _why
from pennaview.io.convert import to_grey
from pennaview.io.raster import check_size

__all__ = [
    "read_header",
    "frame_count",
    "read_frame",
    "iter_frames",
    "dicom_scale",
    "dicom_region",
    "dicom_frame_times_s",
    "dicom_frame_rate_hz",
]

# US region physical units code: 3 = centimetres (PS3.3 C.8.5.5.1.15).
_UNITS_CM = 3


@contextlib.contextmanager
def _quiet():
    # pydicom warns about every malformed element it tolerates; the reader either succeeds
    # or raises one clear error, so those warnings would only be noise on the user's screen.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def read_header(path: str | os.PathLike, *, source: str) -> Dataset:
    """Read everything but the pixel data; check the declared size against the limit.

    Parameters
    ----------
    path : path-like
        A DICOM file, with or without the preamble.
    source : str
        Name used in error messages.

    Returns
    -------
    pydicom.dataset.Dataset
        The header, without ``PixelData``.

    Raises
    ------
    ImageReadError
        Undecodable, no image in it (no ``Rows``/``Columns``), or too large
        (:func:`~pennaview.io.raster.check_size`).
    """
    try:
        with _quiet():
            ds = pydicom.dcmread(path, force=True, stop_before_pixels=True)
    except Exception as exc:  # pydicom raises many kinds; none may escape as a traceback
        raise ImageReadError(
            f"{source}: could not decode the DICOM data ({_why(exc)}) (truncated or corrupt?)"
        ) from None
    try:
        rows, cols = int(ds.Rows), int(ds.Columns)
    except Exception:
        raise ImageReadError(
            f"{source}: the DICOM file holds no image (no Rows/Columns; "
            "a report or a structured document?)"
        ) from None
    check_size(cols, rows, source=source)
    return ds


def frame_count(ds: Dataset) -> int:
    """Number of frames the header declares (``NumberOfFrames``; 1 when missing or unreadable).

    Parameters
    ----------
    ds : pydicom.dataset.Dataset

    Returns
    -------
    int
        At least 1.

    Examples
    --------
    >>> from pydicom.dataset import Dataset
    >>> ds = Dataset(); frame_count(ds)
    1
    >>> ds.NumberOfFrames = 12; frame_count(ds)
    12
    """
    try:
        return max(1, int(ds.get("NumberOfFrames", 1) or 1))
    except (TypeError, ValueError):
        return 1


def read_frame(path: str | os.PathLike, header: Dataset, index: int, *, source: str) -> np.ndarray:
    """Decode frame ``index`` to grey float32 in 0..1, shape (rows, cols).

    Reads only that frame from the file when pydicom can (files with a file meta header);
    otherwise parses the whole data set and decodes just that frame.

    Parameters
    ----------
    path : path-like
    header : pydicom.dataset.Dataset
        From :func:`read_header` (its ``PhotometricInterpretation`` and palette are used).
    index : int
        Frame, 0-based.
    source : str
        Name used in error messages.

    Returns
    -------
    ndarray, shape (rows, cols), float32
        Bright is echo (MONOCHROME1 is inverted).

    Raises
    ------
    ImageReadError
        No pixel data, a compression this installation cannot decode, truncated or corrupt
        (an ``index`` out of range fails the same way).
    """
    try:
        with _quiet():
            arr = pydicom.pixels.pixel_array(os.fspath(path), index=index, as_rgb=True)
    except Exception:
        ds = _read_full(path, source=source)
        try:
            with _quiet():
                arr = pydicom.pixels.pixel_array(ds, index=index, as_rgb=True)
        except Exception as exc:
            raise _decode_error(exc, ds, source) from None
    return _to_grey(arr, header, source=source)


def iter_frames(path: str | os.PathLike, header: Dataset, *, source: str) -> Iterator[np.ndarray]:
    """Yield every frame, decoded one at a time, as grey float32 in 0..1.

    With a file meta header, pydicom reads each frame from the file as it is needed
    (``pydicom.pixels.iter_pixels`` on the path), so memory stays at one frame. A file
    without one is parsed whole first (pixel data in memory once), then decoded per frame.

    Parameters
    ----------
    path : path-like
    header : pydicom.dataset.Dataset
        From :func:`read_header`; at most :func:`frame_count` frames are yielded.
    source : str
        Name used in error messages.

    Yields
    ------
    ndarray, shape (rows, cols), float32

    Raises
    ------
    ImageReadError
        No pixel data, an undecodable compression, or a frame that cannot be decoded.
    """
    n = frame_count(header)
    try:
        with _quiet():
            it = pydicom.pixels.iter_pixels(os.fspath(path), as_rgb=True)
            first = next(it)
    except Exception:
        ds = _read_full(path, source=source)
        try:
            with _quiet():
                it = pydicom.pixels.iter_pixels(ds, as_rgb=True)
                first = next(it)
        except Exception as exc:
            raise _decode_error(exc, ds, source) from None
    yield _to_grey(first, header, source=source)
    done = 1
    while done < n:
        try:
            with _quiet():
                arr = next(it)
        except StopIteration:
            return
        except Exception as exc:
            raise ImageReadError(
                f"{source}: could not decode DICOM frame {done} ({_why(exc)}) "
                "(truncated or corrupt?)"
            ) from None
        yield _to_grey(arr, header, source=source)
        done += 1


def _decode_error(exc: BaseException, ds: Dataset, source: str) -> ImageReadError:
    why = _why(exc)
    try:
        syntax = ds.file_meta.TransferSyntaxUID
    except AttributeError:
        syntax = None
    if syntax is not None and syntax.is_compressed and any(
        word in why.lower() for word in ("plugin", "decoder", "handler", "missing")
    ):
        return ImageReadError(
            f"{source}: the DICOM pixel data are compressed as {syntax.name}, which this "
            f"installation cannot decode ({why})"
        )
    return ImageReadError(
        f"{source}: could not decode the DICOM pixel data ({why}) (truncated or corrupt?)"
    )


def _read_full(path: str | os.PathLike, *, source: str) -> Dataset:
    try:
        with _quiet():
            ds = pydicom.dcmread(path, force=True)
        if "PixelData" not in ds and "FloatPixelData" not in ds:
            raise ImageReadError(f"{source}: the DICOM file holds no pixel data")
        if not hasattr(ds, "file_meta") or "TransferSyntaxUID" not in ds.file_meta:
            # Bare data sets (no preamble, no meta) are implicit VR little endian by default.
            ds.file_meta = getattr(ds, "file_meta", pydicom.dataset.FileMetaDataset())
            ds.file_meta.TransferSyntaxUID = (
                pydicom.uid.ImplicitVRLittleEndian
                if ds.is_implicit_VR in (True, None)
                else pydicom.uid.ExplicitVRLittleEndian
            )
        return ds
    except ImageReadError:
        raise
    except Exception as exc:
        raise ImageReadError(
            f"{source}: could not decode the DICOM data ({_why(exc)}) (truncated or corrupt?)"
        ) from None


def _to_grey(arr: np.ndarray, header: Dataset, *, source: str) -> np.ndarray:
    photometric = str(header.get("PhotometricInterpretation", "MONOCHROME2")).strip().upper()
    if photometric == "PALETTE COLOR" and arr.ndim == 2:
        try:
            arr = pydicom.pixels.apply_color_lut(arr, header)
        except Exception as exc:
            raise ImageReadError(
                f"{source}: could not apply the DICOM palette ({_why(exc)})"
            ) from None
    grey = to_grey(arr, channel_order="rgb", source=source)
    if photometric == "MONOCHROME1":
        grey = 1.0 - grey
    return np.ascontiguousarray(grey, dtype=np.float32)


def dicom_scale(ds: Dataset) -> tuple[float, float] | None:
    """``(x, y)`` mm per pixel from the header; None when unknown.

    From ``PixelSpacing`` (or the shared functional group's), else from the first ultrasound
    region's ``PhysicalDeltaX/Y`` when given in centimetres.

    Parameters
    ----------
    ds : pydicom.dataset.Dataset

    Returns
    -------
    tuple of float or None
        ``(x, y)`` pixel size in mm, both positive (``PixelSpacing`` is stored ``(row, col)``:
        ``(y, x)``).

    Examples
    --------
    >>> from pydicom.dataset import Dataset
    >>> ds = Dataset(); ds.PixelSpacing = [0.2, 0.1]
    >>> dicom_scale(ds)
    (0.1, 0.2)
    """
    spacing = _pixel_spacing(ds)
    if spacing is not None:
        return spacing
    try:
        region = ds.SequenceOfUltrasoundRegions[0]
        if (
            int(region.PhysicalUnitsXDirection) == _UNITS_CM
            and int(region.PhysicalUnitsYDirection) == _UNITS_CM
        ):
            dx = abs(float(region.PhysicalDeltaX)) * 10.0
            dy = abs(float(region.PhysicalDeltaY)) * 10.0
            if dx > 0 and dy > 0 and np.isfinite(dx) and np.isfinite(dy):
                return dx, dy
    except (AttributeError, IndexError, KeyError, TypeError, ValueError):
        pass
    return None


def _pixel_spacing(ds: Dataset) -> tuple[float, float] | None:
    candidates = [ds]
    try:
        candidates.append(ds.SharedFunctionalGroupsSequence[0].PixelMeasuresSequence[0])
    except (AttributeError, IndexError, KeyError, TypeError):
        pass
    for item in candidates:
        try:
            row_mm, col_mm = (float(v) for v in item.PixelSpacing)
        except (AttributeError, KeyError, TypeError, ValueError):
            continue
        if row_mm > 0 and col_mm > 0 and np.isfinite(row_mm) and np.isfinite(col_mm):
            return col_mm, row_mm  # PixelSpacing is (row, column) = (y, x)
    return None


def dicom_region(ds: Dataset) -> tuple[int, int, int, int] | None:
    """The first ultrasound region's pixel rectangle ``(x, y, w, h)``, if recorded.

    Parameters
    ----------
    ds : pydicom.dataset.Dataset

    Returns
    -------
    tuple of int or None
        From ``RegionLocationMinX0/Y0`` and ``MaxX1/Y1`` (inclusive); None when missing or
        empty.

    Examples
    --------
    >>> from pydicom.dataset import Dataset
    >>> r = Dataset(); r.RegionLocationMinX0, r.RegionLocationMinY0 = 10, 20
    >>> r.RegionLocationMaxX1, r.RegionLocationMaxY1 = 109, 219
    >>> ds = Dataset(); ds.SequenceOfUltrasoundRegions = [r]
    >>> dicom_region(ds)
    (10, 20, 100, 200)
    """
    try:
        region = ds.SequenceOfUltrasoundRegions[0]
        x0, y0 = int(region.RegionLocationMinX0), int(region.RegionLocationMinY0)
        x1, y1 = int(region.RegionLocationMaxX1), int(region.RegionLocationMaxY1)
    except (AttributeError, IndexError, KeyError, TypeError, ValueError):
        return None
    if x1 <= x0 or y1 <= y0:
        return None
    return x0, y0, x1 - x0 + 1, y1 - y0 + 1


def dicom_frame_times_s(ds: Dataset, n_frames: int) -> list[float] | None:
    """Per-frame times in seconds from the header; None when the file records no timing.

    From ``FrameTimeVector`` (increments, ms; first is 0) when it has one value per frame,
    else evenly spaced at :func:`dicom_frame_rate_hz`.

    Parameters
    ----------
    ds : pydicom.dataset.Dataset
    n_frames : int
        Number of frames of the file.

    Returns
    -------
    list of float or None
        ``n_frames`` times, seconds, the first 0.

    Examples
    --------
    >>> from pydicom.dataset import Dataset
    >>> ds = Dataset(); ds.FrameTimeVector = [0, 20, 30]
    >>> dicom_frame_times_s(ds, 3)
    [0.0, 0.02, 0.05]
    """
    try:
        vector = [float(v) for v in ds.FrameTimeVector]
    except (AttributeError, KeyError, TypeError, ValueError):
        vector = []
    if len(vector) == n_frames and all(np.isfinite(vector)) and all(v >= 0 for v in vector[1:]):
        return [float(t) for t in np.round(np.cumsum(vector) / 1000.0, 9)]
    rate = dicom_frame_rate_hz(ds)
    if rate is None:
        return None
    return [round(i / rate, 9) for i in range(n_frames)]


def dicom_frame_rate_hz(ds: Dataset) -> float | None:
    """Nominal frame rate from the header, frames per second; None when unknown.

    Tried in order: ``FrameTime`` (ms), ``CineRate``, ``RecommendedDisplayFrameRate``, the
    mean increment of ``FrameTimeVector``.

    Parameters
    ----------
    ds : pydicom.dataset.Dataset

    Returns
    -------
    float or None
        Hz.

    Examples
    --------
    >>> from pydicom.dataset import Dataset
    >>> ds = Dataset(); ds.FrameTime = 40
    >>> dicom_frame_rate_hz(ds), dicom_frame_rate_hz(Dataset())
    (25.0, None)
    """
    try:
        ft_ms = float(ds.FrameTime)
        if ft_ms > 0 and np.isfinite(ft_ms):
            return 1000.0 / ft_ms
    except (AttributeError, KeyError, TypeError, ValueError):
        pass
    for keyword in ("CineRate", "RecommendedDisplayFrameRate"):
        try:
            rate = float(ds.get(keyword))
        except (TypeError, ValueError):
            continue
        if rate > 0 and np.isfinite(rate):
            return rate
    try:
        vector = [float(v) for v in ds.FrameTimeVector][1:]
        if vector and all(v > 0 for v in vector):
            return 1000.0 / float(np.mean(vector))
    except (AttributeError, KeyError, TypeError, ValueError):
        pass
    return None
