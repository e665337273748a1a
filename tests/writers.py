"""Test inputs written by the tests themselves: AVI videos, DICOM files, TIFF stacks; and the
check every CLI test makes of a bad-input run."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pydicom
import tifffile
from pydicom.dataset import Dataset, FileMetaDataset
from pydicom.uid import ExplicitVRLittleEndian, generate_uid

__all__ = [
    "US_IMAGE",
    "US_MULTIFRAME",
    "error_line",
    "sigterm_once_rows",
    "to_u8",
    "write_avi",
    "write_dicom",
    "write_tiff_stack",
]

US_MULTIFRAME = "1.2.840.10008.5.1.4.1.1.3.1"
US_IMAGE = "1.2.840.10008.5.1.4.1.1.6.1"


def to_u8(pixels: np.ndarray) -> np.ndarray:
    """Grey levels in 0..1 -> uint8, rounded to nearest (as a phantom is saved to disk)."""
    return np.clip(pixels * 255 + 0.5, 0, 255).astype(np.uint8)


def write_avi(path, frames, fps: float = 25.0, fourcc: str = "MJPG", *, grey: bool = False) -> Path:
    """Write uint8 frames (each ``(rows, cols)``) as a video; missing parent folders are made.

    By default the frames are stored as colour (grey copied to B, G and R); ``grey=True``
    writes a one-channel stream, frames as they are.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    h, w = frames[0].shape
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, (w, h), not grey)
    assert writer.isOpened()
    for f in frames:
        writer.write(f if grey else cv2.cvtColor(f, cv2.COLOR_GRAY2BGR))
    writer.release()
    return path


def write_tiff_stack(path, frames, *, interval_s: float, mm_per_px: float) -> Path:
    """Write uint8 frames ``(rows, cols)`` as an ImageJ stack that records its frame interval
    (``finterval``) and its pixel size in mm."""
    px_per_mm = 1.0 / mm_per_px
    tifffile.imwrite(path, np.stack(frames), imagej=True, resolution=(px_per_mm, px_per_mm),
                     metadata={"unit": "mm", "finterval": interval_s, "axes": "TYX"})
    return Path(path)


def write_dicom(
    path,
    pixels,
    *,
    photometric: str = "MONOCHROME2",
    preamble: bool = True,
    sop_class_uid: str | None = None,
    identify: bool = False,
    **tags,
) -> Path:
    """Write a minimal, valid uncompressed DICOM: one frame or a stack (frames first).

    Parameters
    ----------
    pixels : array, shape (rows, cols) or (frames, rows, cols); a last axis of 3 for colour
        Bits allocated and the pixel representation (signed or not) follow the dtype.
    photometric : str
        ``MONOCHROME1``, ``MONOCHROME2`` or a colour interpretation (``RGB``, ``YBR_FULL``).
    preamble : bool
        False writes a bare data set: no preamble, no ``DICM``, no file meta, implicit VR.
    sop_class_uid : str, optional
        The file meta's SOP class; default US multi-frame for a stack, US image otherwise.
    identify : bool
        Also record the SOP class and instance and ``Modality = "US"`` in the data set itself.
    **tags
        DICOM keywords set on the data set last, so they may override the defaults.
    """
    pixels = np.asarray(pixels)
    colour = photometric not in ("MONOCHROME1", "MONOCHROME2")
    frames_axis = pixels.ndim == (4 if colour else 3)
    ds = Dataset()
    ds.file_meta = FileMetaDataset()
    ds.file_meta.TransferSyntaxUID = ExplicitVRLittleEndian
    if sop_class_uid is None:
        sop_class_uid = US_MULTIFRAME if frames_axis else US_IMAGE
    ds.file_meta.MediaStorageSOPClassUID = sop_class_uid
    ds.file_meta.MediaStorageSOPInstanceUID = generate_uid()
    if identify:
        ds.SOPClassUID = ds.file_meta.MediaStorageSOPClassUID
        ds.SOPInstanceUID = ds.file_meta.MediaStorageSOPInstanceUID
    if frames_axis or identify:
        ds.Modality = "US"
    if frames_axis:
        ds.NumberOfFrames = int(pixels.shape[0])
    shape = pixels.shape[1:] if frames_axis else pixels.shape
    ds.Rows, ds.Columns = int(shape[0]), int(shape[1])
    ds.SamplesPerPixel = 3 if colour else 1
    if colour:
        ds.PlanarConfiguration = 0
    ds.PhotometricInterpretation = photometric
    bits = pixels.dtype.itemsize * 8
    ds.BitsAllocated, ds.BitsStored, ds.HighBit = bits, bits, bits - 1
    ds.PixelRepresentation = 1 if np.issubdtype(pixels.dtype, np.signedinteger) else 0
    for key, value in tags.items():
        setattr(ds, key, value)
    ds.PixelData = np.ascontiguousarray(pixels).tobytes()
    if preamble:
        ds.save_as(path, enforce_file_format=True)
    else:
        ds.file_meta = FileMetaDataset()
        pydicom.dcmwrite(path, ds, enforce_file_format=False, implicit_vr=True, little_endian=True)
    return Path(path)


def error_line(result) -> str:
    """The one ``error: ...`` line of a run that failed on bad input (exit status 2)."""
    assert result.exit_code == 2, (result.exit_code, result.stdout, result.stderr, result.exception)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.stderr + result.stdout
    return lines[0]


def sigterm_once_rows(cmd, part: Path, rows: int = 20, timeout_s: float = 120.0):
    """Run ``cmd``, send it SIGTERM once ``part`` holds more than ``rows`` lines; return
    ``(returncode, stderr bytes)``. Fails if the run ends before it could be interrupted."""
    import signal
    import subprocess
    import time

    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        if part.exists() and part.read_text().count("\n") > rows:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err
