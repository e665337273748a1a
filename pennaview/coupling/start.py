"""Start a model from an image file: load, measure the region(s), map to initial conditions.

``pennaview simulate MODEL --from-image IMAGE --roi ... [--frame N] --mm-per-px F`` calls
:func:`from_image` (a bipennate model: two ``--roi``, one per part, :func:`from_image_bipennate`).

Examples
--------
>>> import tempfile, pathlib, cv2, numpy as np
>>> from pennaview.phantom import make_phantom
>>> ph = make_phantom(fascicle_angle_deg=20.0, thickness_px=200.0, seed=1)
>>> p = pathlib.Path(tempfile.mkdtemp()) / "ph.png"
>>> _ = cv2.imwrite(str(p), (ph.pixels * 255).astype(np.uint8))
>>> st = from_image(p, mm_per_px=0.1)
>>> import math
>>> st.model.kind.value, st.initial[0].mm_per_px, math.isclose(st.model.l0_m, st.initial[0].l0_m)
('ww-uni', 0.1, True)
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from pennaview.arguments import as_regions
from pennaview.coupling.engine import build_from_initial, n_parts_of, parse_kind
from pennaview.coupling.initial import InitialConditions, initial_conditions, resolve_scale
from pennaview.errors import ModelParameterError
from pennaview.measurement.result import Measurement
from pennaview.models import ModelKind
from pennaview.types import Image, Roi

__all__ = ["ImageStart", "from_image", "from_image_bipennate"]


@dataclass(frozen=True)
class ImageStart:
    """A model built from an image, with what it was built from.

    Attributes
    ----------
    model : model
        The model (Table 1 mechanics, the image's geometry).
    initial : tuple of InitialConditions
        One per part.
    measurements : tuple of Measurement
        The measurement of each region (without fascicle segments: ``segments_px`` is empty).
    source : str
        The image path (and ``[frame]``), ``"array"`` for an array.
    scale_warnings : tuple of str
        What is doubtful about the scale (an implausible pixel size).

    Examples
    --------
    >>> from pennaview.phantom import make_phantom
    >>> st = from_image(make_phantom(shape=(240, 280), thickness_px=120, fascicle_angle_deg=18.0, seed=3).pixels,
    ...                 mm_per_px=0.1)
    >>> len(st.initial), len(st.measurements), len(st.measurements[0].segments_px)
    (1, 1, 0)
    >>> d = st.to_dict()
    >>> d["source"], d["scale_source"], round(d["initial"]["tt_m"], 3)
    ('array', 'given', 0.012)
    """

    model: object
    initial: tuple[InitialConditions, ...]
    measurements: tuple[Measurement, ...] = field(repr=False)
    source: str = ""
    scale_warnings: tuple[str, ...] = ()

    @property
    def warnings(self) -> tuple[str, ...]:
        """The scale's warnings, then each region's measurement warnings (``region i/n:`` before
        each when there are two): a model started from a likely wrong measurement says so."""
        n = len(self.measurements)
        return self.scale_warnings + tuple((f"region {i}/{n}: {w}" if n > 1 else w)
                                           for i, m in enumerate(self.measurements, 1) for w in m.warnings)

    def to_dict(self) -> dict:
        """Initial conditions for ``simulate --json``.

        Returns
        -------
        dict
            ``source``; ``initial``: :meth:`InitialConditions.to_dict`, one object or a list
            of two (bipennate); ``scale_source`` of the first measurement; ``warnings``
            (:attr:`warnings`).
        """
        d = [ic.to_dict() for ic in self.initial]
        scale_source = self.measurements[0].scale_source if self.measurements else None
        return {"source": self.source, "initial": d[0] if len(d) == 1 else d, "scale_source": scale_source,
                "warnings": list(self.warnings)}


def from_image(
    path: str | os.PathLike | Image | np.ndarray,
    *,
    roi: Roi | str | Sequence[Roi | str] | None = None,
    frame: int | None = None,
    mm_per_px: float | None = None,
    model: ModelKind | str = ModelKind.WW_UNI,
    model_params: dict | None = None,
) -> ImageStart:
    """Measure ``path`` (one region, or two for a bipennate model) and build ``model`` from it.

    Parameters
    ----------
    path : path-like, Image or ndarray
        An image file (PNG, JPEG, BMP, TIFF, DICOM, ...), an :class:`~pennaview.types.Image`
        (``pennaview.load_image``; its scale is used) or a 2-D array of grey levels.
    roi : Roi or str, or a sequence of two, optional
        Region ``x,y,w,h`` (default: the ultrasound field); a bipennate model takes two.
    frame : int, optional
        Frame of a multi-frame file.
    mm_per_px : float, optional
        Pixel size; default the file's own (DICOM tags) or the screenshot's depth ruler.
        Required one way or the other.
    model : ModelKind or str
        One of :data:`~pennaview.coupling.engine.STARTABLE`.
    model_params : dict, optional
        Overrides of Table 1's mechanical parameters.

    Raises
    ------
    ScaleRequiredError
        No scale given or found (raised before measuring; says how to give one).
    ArgumentError
        ``mm_per_px`` is not a positive number.
    MeasurementError
        The pennation or thickness could not be measured.
    RoiError, ImageReadError
        Bad region or unreadable file.

    Returns
    -------
    ImageStart
        The model, its initial conditions per part and the measurements they came from.

    Examples
    --------
    >>> from pennaview.phantom import make_phantom
    >>> st = from_image(make_phantom(fascicle_angle_deg=18.0, thickness_px=200.0, seed=3).pixels,
    ...                 mm_per_px=0.1)
    >>> st.source, round(st.initial[0].tt_m, 3), type(st.model).__name__
    ('array', 0.02, 'UnipennateWW')
    """
    from pennaview.io import load_image
    from pennaview.io.convert import to_grey
    from pennaview.measurement import measure
    from pennaview.measurement.scale import find_scale

    kind = parse_kind(model)
    rois = as_regions(roi)
    n = n_parts_of(kind)
    if n == 2 and len(rois) != 2:
        raise ModelParameterError(f"the {kind.value} model takes two regions, one per part "
                                  "(give two `roi` values: the left part's, then the right part's)")
    if n == 1 and len(rois) != 1:
        raise ModelParameterError(f"the {kind.value} model takes one region, got {len(rois)}")
    if isinstance(path, Image):
        img, src = path, path.source or "image"
    elif isinstance(path, np.ndarray):
        img, src = Image(to_grey(path, source="image")), "array"
    else:
        img = load_image(path, frame=frame)
        src = str(path) if frame is None else f"{path}[{frame}]"
    found = find_scale(img, mm_per_px)  # given, else the file's, else the screenshot's ruler
    scale = resolve_scale(found.mm_per_px, why=found.ruler.reason if found.ruler is not None else None)
    # A model needs the angles and lengths only, not the overlay's fascicle segments.
    ms = tuple(measure(img.pixels, roi=r, mm_per_px=scale, segments=False, scale_source=found.source)
               for r in rois)
    initial = tuple(initial_conditions(m, mm_per_px=scale) for m in ms)
    mdl = build_from_initial(kind, initial, **(model_params or {}))
    return ImageStart(mdl, initial, ms, src, tuple(found.warnings))


def from_image_bipennate(
    path: str | os.PathLike,
    *,
    rois: Sequence[Roi | str],
    frame: int | None = None,
    mm_per_px: float | None = None,
    model: ModelKind | str = ModelKind.WW_BI,
    model_params: dict | None = None,
) -> ImageStart:
    """:func:`from_image` for a bipennate model.

    Parameters
    ----------
    path : path, Image or ndarray
        As for :func:`from_image`.
    rois : pair of Roi or "x,y,w,h"
        The left part's region, then the right part's.
    frame, mm_per_px, model_params
        As for :func:`from_image`.
    model : ModelKind or str
        ``ww-bi`` (default) or ``bz-bi``.

    Returns
    -------
    ImageStart

    Examples
    --------
    >>> from pennaview.phantom import make_phantom
    >>> px = make_phantom(shape=(480, 560), fascicle_angle_deg=18.0, thickness_px=200.0, seed=3).pixels
    >>> st = from_image_bipennate(px, rois=["0,0,280,480", "280,0,280,480"], mm_per_px=0.1)
    >>> len(st.initial), type(st.model).__name__
    (2, 'BipennateWW')
    """
    return from_image(path, roi=list(rois), frame=frame, mm_per_px=mm_per_px, model=model,
                      model_params=model_params)
