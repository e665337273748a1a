"""Test inputs written by the tests themselves: AVI videos and DICOM files."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from pydicom.dataset import Dataset, FileMetaDataset
from pydicom.uid import ExplicitVRLittleEndian, generate_uid

__all__ = ["write_avi", "write_dicom"]

US_MULTIFRAME = "1.2.840.10008.5.1.4.1.1.3.1"
US_IMAGE = "1.2.840.10008.5.1.4.1.1.6.1"


def write_avi(path, frames, fps: float = 25.0, fourcc: str = "MJPG") -> Path:
    """Write grey uint8 frames (each ``(rows, cols)``) as a colour video."""
    h, w = frames[0].shape
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, (w, h))
    assert writer.isOpened()
    for f in frames:
        writer.write(cv2.cvtColor(f, cv2.COLOR_GRAY2BGR))
    writer.release()
    return Path(path)


def write_dicom(path, pixels, **tags) -> Path:
    """Write 8-bit MONOCHROME2 pixels: one frame ``(rows, cols)`` or a stack ``(frames, rows, cols)``.

    Extra ``tags`` (DICOM keywords) are set on the dataset last, so they may override defaults.
    """
    stack = np.asarray(pixels, dtype=np.uint8)
    ds = Dataset()
    ds.file_meta = FileMetaDataset()
    ds.file_meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds.file_meta.MediaStorageSOPClassUID = US_MULTIFRAME if stack.ndim == 3 else US_IMAGE
    ds.file_meta.MediaStorageSOPInstanceUID = generate_uid()
    if stack.ndim == 3:
        ds.Modality = "US"
        ds.NumberOfFrames = stack.shape[0]
    ds.Rows, ds.Columns = stack.shape[-2:]
    ds.SamplesPerPixel = 1
    ds.PhotometricInterpretation = "MONOCHROME2"
    ds.BitsAllocated = ds.BitsStored = 8
    ds.HighBit = 7
    ds.PixelRepresentation = 0
    for key, value in tags.items():
        setattr(ds, key, value)
    ds.PixelData = stack.tobytes()
    ds.save_as(path, enforce_file_format=True)
    return Path(path)
