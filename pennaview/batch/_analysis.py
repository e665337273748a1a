"""The analysis behind one batch job, on the layers below: io, measurement and cine.

Kept apart from :mod:`pennaview.batch.jobs` so the job logic (hashing, records, statuses)
does not depend on how a still or a loop is analysed. The layers below are imported when a job
runs (the local engine preloads them into its fork server, see :data:`PRELOAD`).
"""

from __future__ import annotations

import contextlib
import csv
import os
from pathlib import Path
from typing import TYPE_CHECKING

from pennaview.batch.kinds import InputKind
from pennaview.batch.stats import FrameSummary, summarise_frames
from pennaview.types import Image, Roi

if TYPE_CHECKING:  # jobs imports this module
    from pennaview.batch.jobs import Params

__all__ = ["classify", "analyse_still", "analyse_cine_to_csv", "PRELOAD"]

#: Modules a job imports; a worker forked from a process that holds them starts warm.
PRELOAD = (
    "pennaview.batch.jobs",
    "pennaview.io.reader",
    "pennaview.io.frames",
    "pennaview.measurement",
    "pennaview.detection.field",
    "pennaview.cine.stream",
    "pennaview.cine.series",
    "pennaview.cine.table",
    "pennaview.cine.run",
)


def classify(path: Path) -> tuple[InputKind, Image | None]:
    """Still or cine, from the bytes (not the name); a still comes back loaded.

    A folder is a folder of frames; a video is a loop; a DICOM or TIFF is a loop when it holds
    more than one frame; everything else is read as a still (and fails there if it is none).

    Parameters
    ----------
    path : Path
        An existing file or folder.

    Returns
    -------
    kind : InputKind
    image : Image or None
        The still, loaded; None for a loop.

    Raises
    ------
    ImageReadError, UnsupportedFormatError
        A file that is neither a loop nor a readable still.
    """
    from pennaview.io.reader import load_image, sniff_file
    from pennaview.io.sniff import Format

    if path.is_dir():
        return InputKind.CINE, None
    fmt = sniff_file(path)
    if fmt is Format.VIDEO:
        return InputKind.CINE, None
    image = load_image(path)
    if fmt in (Format.DICOM, Format.TIFF) and int(image.meta.get("n_frames", 1)) > 1:
        return InputKind.CINE, None
    return InputKind.STILL, image


def analyse_still(path: Path, params: Params, *, image: Image | None = None, overlay: Path | None = None,
                  overlay_writer=None, wording=None) -> tuple[dict, FrameSummary]:
    """Measure one still: the ``pennaview angle --json`` object and its one-frame summary.

    Parameters
    ----------
    path : Path
    params : Params
        Region, scale and direction (a given scale wins over the file's and the ruler's).
    image : Image, optional
        The still already loaded (:func:`classify`); else it is loaded from ``path``.
    overlay : Path, optional
        Where the overlay picture goes.
    overlay_writer : callable, optional
        ``overlay_writer(overlay, pixels, measurement)``; with ``overlay``, draws the overlay
        picture too (the only case that needs the fascicle segments).
    wording : callable, optional
        Applied to each warning, the overlay's too (:meth:`Measurement.worded
        <pennaview.measurement.result.Measurement.worded>`).

    Returns
    -------
    obj : dict
        :meth:`Measurement.to_dict`, the scale's warnings added to ``warnings``.
    summary : FrameSummary
        Of that one frame.

    Raises
    ------
    ImageReadError, UnsupportedFormatError, RoiError
        Unreadable input or a bad region.
    """
    from pennaview.detection.field import region_outside_field
    from pennaview.io.reader import load_image
    from pennaview.measurement import measure
    from pennaview.measurement.scale import find_scale

    img = image if image is not None else load_image(path)
    scale = find_scale(img, params.mm_per_px)  # given, else the file's, else the screenshot's ruler
    draw = overlay is not None and overlay_writer is not None
    m = measure(img.pixels, roi=params.roi, mm_per_px=scale.mm_per_px, rise=params.rise, segments=draw,
                scale_source=scale.source)
    m = m.worded(wording)
    if draw:
        overlay_writer(overlay, img.pixels, m)
    obj = m.to_dict()
    notes = list(scale.warnings)
    if isinstance(params.roi, Roi) and (outside := region_outside_field(img.pixels, params.roi)):
        notes.append(outside)
    notes = [params.in_own_words(w) for w in notes]  # a --regions row's cells, not the batch's options
    obj["warnings"] += [w if wording is None else wording(w) for w in notes]
    return obj, summarise_frames([obj])


def analyse_cine_to_csv(path: Path, params: Params, target: Path, *, workers: int = 1,
                        wording=None) -> FrameSummary:
    """Analyse a loop into the ``pennaview cine`` CSV at ``target``, atomically; summarise it.

    The CSV is built under a hidden temporary name beside ``target`` and moved onto it only
    when complete, so ``target`` is never a partial table (a failed run leaves it as it was).

    Parameters
    ----------
    path : Path
        The loop.
    params : Params
    target : Path
        ``DIR/<name>.csv``.
    workers : int
        Processes the cine analysis may use.
    wording : callable, optional
        Applied to every warning of the table (:func:`~pennaview.cine.run.write_cine_csv`).

    Returns
    -------
    FrameSummary
        Of the frames in the CSV.

    Raises
    ------
    ValueError
        No frame could be read.
    TimingError, ImageReadError, UnsupportedFormatError, RoiError
        From the cine analysis.
    """
    from pennaview.cine.run import write_cine_csv
    from pennaview.cine.table import part_path

    work = target.with_name(f".{target.name}.work.csv")
    try:
        done = write_cine_csv(path, work, roi=params.roi, fps_hz=params.fps_hz, mm_per_px=params.mm_per_px,
                              rise=params.rise, workers=workers, wording=wording)
        if done.rows == 0:
            raise ValueError(f"{path}: no frame could be read")
        with open(work, newline="", encoding="utf-8") as f:
            summary = summarise_frames(csv.DictReader(f), warning_key="warning", run_warnings=done.warnings)
        os.replace(work, target)
        return summary
    finally:
        for leftover in (work, part_path(work)):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(leftover)
