"""Which mm/px scale an image is measured with, and where it came from (``scale_source``).

In order: the scale the user gave (``given``); the file's own (``dicom``: DICOM
``PixelSpacing`` or the ultrasound region's ``PhysicalDeltaX/Y``; ``file``: an ImageJ TIFF's or a
NIfTI header's pixel size); the depth ruler read off a screenshot (``ruler``, see
:func:`pennaview.detection.ruler.read_ruler`); else none (``None``): lengths in px only. A ruler
that is there but cannot be read is warned, saying how to give a scale; an image with no ruler at
all (a crop) is not (its lengths in px are what was asked for).

Examples
--------
>>> import numpy as np
>>> from pennaview.types import Image
>>> img = Image(np.full((300, 400), 0.2, dtype=np.float32))
>>> find_scale(img, 0.1).source, find_scale(Image(img.pixels, mm_per_px=0.2, meta={"format": "DICOM"})).source
('given', 'dicom')
>>> s = find_scale(img)
>>> s.mm_per_px, s.source, s.warnings, s.ruler.reason[:22]
(None, None, (), 'no depth ruler found (')
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pennaview.detection.ruler import RulerScale, read_ruler
from pennaview.types import Image, check_mm_per_px

__all__ = ["Scale", "find_scale", "loop_scale", "file_scale_source", "SCALE_SOURCES", "HOW_TO_SCALE",
           "PLAUSIBLE_MM_PER_PX", "implausible_scale"]

SCALE_SOURCES = ("given", "dicom", "file", "ruler")

HOW_TO_SCALE = (
    "give `mm_per_px`, the mm between two ticks of the scanner's depth ruler divided by "
    "their distance in px (10 mm over 126.1 px: 0.0793)"
)


@dataclass(frozen=True)
class Scale:
    """A pixel size and its origin.

    Attributes
    ----------
    mm_per_px : float or None
    source : {'given', 'dicom', 'file', 'ruler'} or None
    warnings : tuple of str
        Why there is no scale, when there is none.
    ruler : RulerScale or None
        The ruler reading, when one was attempted.
    """

    mm_per_px: float | None
    source: str | None
    warnings: tuple[str, ...] = ()
    ruler: RulerScale | None = None


def file_scale_source(image: Image) -> str:
    """Where an Image's own ``mm_per_px`` came from: its file (``"dicom"``, ``"file"``) or the user.

    Parameters
    ----------
    image : Image
        With ``mm_per_px``; a reader names the file's format in ``meta["format"]``.

    Returns
    -------
    {'dicom', 'file', 'given'}
        ``"given"`` for an Image built by hand (no ``meta["format"]``).

    Examples
    --------
    >>> px = np.zeros((8, 8), np.float32)
    >>> file_scale_source(Image(px, 0.1, meta={"format": "DICOM"})), file_scale_source(Image(px, 0.1))
    ('dicom', 'given')
    >>> file_scale_source(Image(px, 0.1, meta={"format": "TIFF"}))
    'file'
    """
    fmt = str(image.meta.get("format", "")).upper()
    return "dicom" if fmt == "DICOM" else "file" if fmt else "given"


def find_scale(image: Image | np.ndarray, mm_per_px: float | None = None, *, ruler: bool = True) -> Scale:
    """The scale to measure ``image`` with: given, else the file's, else the screenshot's ruler.

    Parameters
    ----------
    image : Image or ndarray
        The whole image (a ruler lies outside the ultrasound field).
    mm_per_px : float, optional
        A scale the user gave; wins over everything else.
    ruler : bool
        Try reading the depth ruler when neither a given nor a file scale exists.

    Returns
    -------
    Scale
        ``mm_per_px`` None when there is none, never a guess; with a warning when a ruler is
        there but cannot be read (a cropped image without one is not warned: its lengths are in
        px, as the user asked), and when the pixel size lies outside
        :data:`PLAUSIBLE_MM_PER_PX` (:func:`implausible_scale`).

    Raises
    ------
    ArgumentError
        ``mm_per_px`` is not a positive number.
    """
    mm_per_px = check_mm_per_px(mm_per_px)
    if mm_per_px is not None:
        return _plausible(Scale(mm_per_px, "given"))
    if isinstance(image, Image):
        if image.mm_per_px is not None:
            return _plausible(Scale(float(image.mm_per_px), file_scale_source(image)))
        pixels = image.pixels
    else:
        pixels = np.asarray(image)
    if not ruler:
        return Scale(None, None)
    r = read_ruler(pixels)
    if r.mm_per_px is None and r.n_ticks == 0:
        # no ruler at all (a cropped image): lengths in px, as asked; nothing is wrong
        return Scale(None, None, (), r)
    if r.mm_per_px is None:
        return Scale(None, None, (f"no mm scale ({r.reason}), lengths in px only; {HOW_TO_SCALE}",), r)
    return Scale(r.mm_per_px, "ruler", (), r)


def loop_scale(first_frame: np.ndarray, mm_per_px: float | None = None, *, own_mm_per_px: float | None = None,
               dicom: bool = False) -> Scale:
    """The scale of a cine loop, in :func:`find_scale`'s order.

    Given, else the source's own, else the depth ruler read off the loop's first frame (once:
    the screen layout does not change within a loop).

    Parameters
    ----------
    first_frame : ndarray, shape (rows, cols)
        The loop's first frame, whole (a ruler lies outside the field).
    mm_per_px : float, optional
        A scale the user gave.
    own_mm_per_px : float, optional
        The source's own scale (DICOM tags, an ImageJ stack, a frame file).
    dicom : bool
        ``own_mm_per_px`` came from DICOM tags (``source`` ``"dicom"``, else ``"file"``).

    Returns
    -------
    Scale

    Raises
    ------
    ArgumentError
        ``mm_per_px`` is not a positive number.

    Examples
    --------
    >>> frame = np.full((300, 400), 0.2, dtype=np.float32)
    >>> loop_scale(frame, 0.1).source, loop_scale(frame, own_mm_per_px=0.2, dicom=True).source
    ('given', 'dicom')
    >>> loop_scale(frame).mm_per_px is None
    True
    """
    if mm_per_px is None and own_mm_per_px is not None:
        return _plausible(Scale(float(own_mm_per_px), "dicom" if dicom else "file"))
    return find_scale(first_frame, mm_per_px)


#: Pixel sizes (mm) that ultrasound and MR images of muscle have: from high-frequency
#: ultrasound (about 0.005 mm) to a coarse MR slice (about 2 mm), with room either way. A scale
#: outside is a unit or an inverse typed by mistake (px per mm, cm, m).
PLAUSIBLE_MM_PER_PX = (0.002, 5.0)


def implausible_scale(mm_per_px: float | None, source: str | None = "given") -> str | None:
    """A warning when ``mm_per_px`` lies outside :data:`PLAUSIBLE_MM_PER_PX`, else None.

    Parameters
    ----------
    mm_per_px : float or None
    source : str or None
        Where it came from (:attr:`Scale.source`): ``"given"`` asks to check `mm_per_px`, a
        file's to give one.

    Returns
    -------
    str or None

    Examples
    --------
    >>> implausible_scale(0.08) is None, implausible_scale(1000.0)[:42]
    (True, 'a pixel size of 1000 mm is outside what ul')
    """
    lo, hi = PLAUSIBLE_MM_PER_PX
    if mm_per_px is None or lo <= mm_per_px <= hi:
        return None
    fix = "check `mm_per_px`" if source == "given" else "give `mm_per_px` if the file's pixel size is wrong"
    return (f"a pixel size of {mm_per_px:g} mm is outside what ultrasound and MR images have "
            f"({lo:g}-{hi:g} mm), so the lengths in mm are likely wrong: {fix}")


def _plausible(scale: Scale) -> Scale:
    """``scale`` with :func:`implausible_scale`'s warning, if any."""
    why = implausible_scale(scale.mm_per_px, scale.source)
    return scale if why is None else Scale(scale.mm_per_px, scale.source, (*scale.warnings, why), scale.ruler)