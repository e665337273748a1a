"""NIfTI-1/2 volumes (``.nii``, ``.nii.gz``) through nibabel: one 2-D slice at a time.

The file is opened from its bytes' format (gzip or not), whatever its name, and only the
requested slice is read through nibabel's array proxy.
"""

from __future__ import annotations

import gzip
import os

import nibabel as nib
import numpy as np
from nibabel.fileholders import FileHolder

from pennaview.errors import ImageReadError
from pennaview.io.convert import short_reason as _why
from pennaview.io.convert import to_grey
from pennaview.io.raster import check_size

__all__ = ["read_nifti_slice"]


def read_nifti_slice(
    path: str | os.PathLike,
    *,
    gzipped: bool,
    slice_index: int | None,
    slice_axis: int,
    frame: int | None,
    source: str,
) -> tuple[np.ndarray, tuple[float, float] | None, dict]:
    """Read one slice of a NIfTI volume.

    The slice is shown with the first remaining voxel axis to the right and the second
    upwards (``rows`` = second axis reversed), the usual radiological display of a
    RAS-ordered volume.

    Parameters
    ----------
    path : path-like
    gzipped : bool
        The file is gzip-compressed (as its bytes say, whatever its name).
    slice_index : int or None
        Slice along ``slice_axis`` of a 3-D or 4-D volume; None: the middle one.
    slice_axis : {0, 1, 2}
        Voxel axis the slice is taken across.
    frame : int or None
        Volume of a 4-D file (0-based; None: 0).
    source : str
        Name used in error messages.

    Returns
    -------
    pixels : ndarray, shape (rows, cols), float32 in 0..1
        The slice, its own minimum to maximum stretched to 0..1 (NaN and infinities as 0).
    mm_per_px_xy : (x, y) or None
        From the header's voxel sizes, when its spatial unit is known (unknown is taken
        as mm).
    meta : dict
        ``shape``, ``slice_index``, ``slice_axis``, ``n_slices``.

    Raises
    ------
    ImageReadError
        Unopenable, truncated, corrupt, empty or too large (:func:`check_size`).
    ValueError
        ``slice_axis``, ``slice_index`` or ``frame`` out of range for this volume.
    """
    opener = gzip.open if gzipped else open
    try:
        fh = opener(path, "rb")
    except OSError as exc:
        raise ImageReadError(f"{source}: could not open ({exc.strerror or exc})") from None
    with fh:
        try:
            holder = FileHolder(fileobj=fh)
            file_map = {"header": holder, "image": holder}
            head = fh.read(4)
            fh.seek(0)
            size = int(np.frombuffer(head, "<i4")[0]) if len(head) == 4 else 0
            if size not in (348, 540):
                size = int(np.frombuffer(head, ">i4")[0]) if len(head) == 4 else 0
            cls = nib.Nifti2Image if size == 540 else nib.Nifti1Image
            img = cls.from_file_map(file_map, mmap=False)
            shape = tuple(int(s) for s in img.shape)
            zooms = tuple(float(z) for z in img.header.get_zooms())
            xyz_unit, _ = img.header.get_xyzt_units()
        except ImageReadError:
            raise
        except Exception as exc:
            raise ImageReadError(
                f"{source}: could not decode the NIfTI data ({_why(exc)}) (truncated or corrupt?)"
            ) from None
        ndim = len(shape)
        if ndim < 2 or any(s <= 0 for s in shape):
            raise ImageReadError(f"{source}: the NIfTI header declares an empty volume {shape}")
        index: list[int | slice] = [slice(None)] * ndim
        axes = list(range(min(ndim, 3)))
        n_slices = 1
        if ndim >= 3:
            if slice_axis not in (0, 1, 2):
                raise ValueError(f"`slice_axis` must be 0, 1 or 2, got {slice_axis}")
            n_slices = shape[slice_axis]
            k = n_slices // 2 if slice_index is None else int(slice_index)
            if not 0 <= k < n_slices:
                raise ValueError(
                    f"`slice_index` {k} is out of range: axis {slice_axis} of this "
                    f"{'x'.join(map(str, shape))} volume has slices 0..{n_slices - 1}"
                )
            index[slice_axis] = k
            axes.remove(slice_axis)
        elif slice_index not in (None, 0):
            raise ValueError(
                f"`slice_index` {slice_index} is out of range: this is a single 2-D slice"
            )
        if ndim >= 4:
            n_t = shape[3]
            t = 0 if frame is None else int(frame)
            if not 0 <= t < n_t:
                raise ValueError(
                    f"`frame` {t} is out of range: this 4-D volume has frames 0..{n_t - 1}"
                )
            index[3] = t
            for extra in range(4, ndim):
                index[extra] = 0
        elif frame not in (None, 0):
            raise ValueError(f"`frame` {frame} is out of range: this NIfTI volume has no frames")
        ni, nj = shape[axes[0]], shape[axes[1]]
        check_size(ni, nj, source=source)
        try:
            plane = np.asarray(img.dataobj[tuple(index)])
        except Exception as exc:
            raise ImageReadError(
                f"{source}: could not decode the NIfTI data ({_why(exc)}) (truncated or corrupt?)"
            ) from None
    plane = np.squeeze(plane)
    if plane.ndim != 2:
        raise ImageReadError(f"{source}: expected a 2-D slice, got shape {plane.shape}")
    pixels_raw = plane.T[::-1]
    pixels_raw = np.nan_to_num(pixels_raw.astype(np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    lo, hi = float(pixels_raw.min()), float(pixels_raw.max())
    span = hi - lo
    scaled = (pixels_raw - lo) / span if span > 0 else np.zeros_like(pixels_raw)
    pixels = to_grey(scaled.astype(np.float32), source=source)
    factor = {"mm": 1.0, "meter": 1000.0, "micron": 1e-3}.get(xyz_unit, None)
    if xyz_unit in (None, "unknown"):
        factor = 1.0  # NIfTI's default spatial unit is mm in practice (scanner converters)
    scale = None
    if factor is not None and len(zooms) > max(axes[:2]):
        zx, zy = zooms[axes[0]], zooms[axes[1]]
        if zx > 0 and zy > 0:
            scale = (zx * factor, zy * factor)
    meta = {"shape": shape, "slice_axis": slice_axis, "n_slices": n_slices,
            "slice_index": index[slice_axis] if ndim >= 3 else 0}
    return pixels, scale, meta
