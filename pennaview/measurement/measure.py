"""Measure one B-mode image: aponeuroses, fascicle angle and direction, thickness, fascicle length.

:func:`measure` validates its arguments once and runs the stages of
:mod:`pennaview.measurement.stages` in order: the working region, band candidates, a first
orientation, the aponeurosis pair, the muscle band's window, the direction, the fascicle
orientation, the derived values and the confidence. A ``prior`` (the previous cine frame) sets
the direction for the aponeurosis search unless the muscle band clearly disagrees (then the
search is run again for the band's direction), seeds the evidence's angle and keeps the
aponeurosis search near its lines; a given ``rise`` fixes the direction everywhere, and a
doubtful result is checked against the direction the image alone would give.
"""

from __future__ import annotations

import math
import os
from dataclasses import replace

import numpy as np

from pennaview.arguments import as_roi
from pennaview.detection.fascicle import fascicle_segments, oriented_ridge
from pennaview.detection.field import find_ultrasound_field, starts_at_probe
from pennaview.errors import ArgumentError
from pennaview.io.convert import grey_pixels
from pennaview.measurement import stages as st
from pennaview.measurement.params import MeasureParams
from pennaview.measurement.result import Measurement, Rise
from pennaview.measurement.scale import SCALE_SOURCES, find_scale, implausible_scale
from pennaview.types import Image, Roi, check_mm_per_px

__all__ = ["measure"]

_DEFAULT = MeasureParams()


def _default_roi(pixels: np.ndarray) -> Roi:
    # no field to find in a sliver (the finder refuses such arrays): the whole image, which
    # ``Roi.validate`` reports as too small, naming the image (no region was given)
    found = Roi.full(pixels.shape) if min(pixels.shape) < 2 else find_ultrasound_field(pixels)
    return found.validate(pixels.shape, automatic=True)


def _as_rise(rise) -> Rise | None:
    if rise is None or isinstance(rise, Rise):
        return rise
    try:
        return Rise(str(rise).strip().lower())
    except ValueError:
        raise ArgumentError(f"`rise` must be 'right' or 'left' (which way the fascicles rise on screen), got {rise!r}") from None


def _check_kinds(prior, params, segments, rise_source, scale_source) -> None:
    if prior is not None and not isinstance(prior, Measurement):
        raise ArgumentError(f"`prior` must be a Measurement (the previous frame's result) or None, got {type(prior).__name__}")
    if not isinstance(params, MeasureParams):
        hint = "; build one with pennaview.MeasureParams(**...)" if isinstance(params, dict) else ""
        raise ArgumentError(f"`params` must be a MeasureParams, got {type(params).__name__}{hint}")
    if not isinstance(segments, (bool, np.bool_)):
        raise ArgumentError(f"`segments` must be True or False, got {segments!r}")
    if rise_source not in ("given", "loop"):
        raise ArgumentError(f"`rise_source` must be 'given' or 'loop', got {rise_source!r}")
    if scale_source is not None and scale_source not in SCALE_SOURCES:
        raise ArgumentError(f"`scale_source` must be one of {', '.join(map(repr, SCALE_SOURCES))} or None, "
                            f"got {scale_source!r}")


def measure(
    pixels: np.ndarray | Image | str | os.PathLike,
    *,
    roi: Roi | str | None = None,
    mm_per_px: float | None = None,
    prior: Measurement | None = None,
    rise: Rise | str | None = None,
    rise_source: str = "given",
    params: MeasureParams = _DEFAULT,
    segments: bool = True,
    scale_source: str | None = None,
) -> Measurement:
    """Measure fascicle angle, aponeuroses, thickness and fascicle length in one image.

    Parameters
    ----------
    pixels : ndarray, shape (rows, cols), Image, or path
        Grey levels, converted as the readers and the cine path do
        (:func:`pennaview.io.convert.grey_pixels`: float 0..1 as is, integers by their type's
        range, floats above 1 by their maximum), an
        :class:`~pennaview.types.Image` (``pennaview.load_image``), or an image file, read
        with ``pennaview.load_image`` (its first frame); an ``Image``'s scale is used when
        ``mm_per_px`` is not given: the file's own, else the screenshot's depth ruler
        (:func:`pennaview.measurement.scale.find_scale`; ``scale_source`` says which; a ruler
        that is there but cannot be read is among the warnings).
    roi : Roi, str or sequence of 4 int, optional
        Region to analyse, a :class:`~pennaview.types.Roi`, ``"x,y,w,h"`` or ``(x, y, w, h)``; default: the
        ultrasound field found automatically (``detection.field.find_ultrasound_field``: the
        whole image when no field stands out).
    mm_per_px : float, optional
        Pixel size; when given (or known from an ``Image``), the ``*_mm`` values are filled.
    prior : Measurement, optional
        The previous frame's result in a cine loop: narrows the aponeurosis search and fixes
        the direction unless the evidence clearly disagrees (a prior whose direction was given,
        or decided for the loop, passes it on as it was).
    rise : {'right', 'left'} or Rise, optional
        Which way the fascicles rise on screen, when the user knows it: fixes the direction
        for every stage (``rise_source`` is then ``"given"``); default: detected.
    rise_source : {'given', 'loop'}
        How a given ``rise`` was decided: by the user (``"given"``) or once for a whole cine
        loop (``"loop"``, :mod:`pennaview.cine.direction`); it is the result's ``rise_source``
        and words the warning when the image leans the other way.
    params : MeasureParams
        Tunables; the defaults serve every data set.
    segments : bool
        Detect the fascicle segments drawn on overlays (``segments_px``). They cost an extra
        ridge filter and a line Hough per call and nothing else reads them: pass False when
        no overlay is drawn (cine loops, batches); ``segments_px`` is then empty, shape (0, 4),
        and every other field is the same.
    scale_source : {'given', 'dicom', 'file', 'ruler'}, optional
        Where ``mm_per_px`` came from (``pennaview.measurement.scale.find_scale`` says);
        default: ``"given"`` for a number passed here, the file's kind for an ``Image``'s own
        (``"given"`` for an Image built by hand).

    Returns
    -------
    Measurement
        Never raises for weak evidence: unmeasurable values are None, with warnings.

    Raises
    ------
    ImageReadError
        ``pixels`` names a file that is missing or not an image pennaview reads.
    RoiError
        ``roi`` is empty, outside the image or smaller than 8x8 pixels.
    ArgumentError
        ``pixels`` is not a 2-D array of finite real numbers (nor an Image or a path),
        ``mm_per_px`` is not a positive number, ``rise`` is neither 'right' nor 'left', or
        ``prior``, ``params``, ``segments``, ``rise_source`` or ``scale_source`` is not of
        its kind (a ``ValueError`` too).

    Examples
    --------
    >>> from pennaview.phantom import make_phantom
    >>> ph = make_phantom(fascicle_angle_deg=20.0, seed=1)
    >>> m = measure(ph.pixels)
    >>> abs(math.degrees(m.fascicle_angle_rad) - 20.0) < 0.5, m.fascicles_rise.value, m.rise_source
    (True, 'right', 'detected')
    >>> measure(ph.pixels, rise="left").rise_source
    'given'
    """
    mm_per_px = check_mm_per_px(mm_per_px)
    _check_kinds(prior, params, segments, rise_source, scale_source)
    scale_warnings: tuple[str, ...] = ()
    if mm_per_px is not None and scale_source is None:  # given here, not found by a caller
        scale_source = "given"
        scale_warnings = tuple(w for w in (implausible_scale(mm_per_px),) if w)
    if isinstance(pixels, (str, os.PathLike)):
        from pennaview.io import load_image

        pixels = load_image(pixels)
    if isinstance(pixels, Image):
        if mm_per_px is None:
            # as `pennaview angle` finds it: the file's own scale, else the screenshot's ruler
            found = find_scale(pixels)
            mm_per_px, scale_source, scale_warnings = found.mm_per_px, found.source, found.warnings
        arr = pixels.pixels  # checked and converted when the Image was made
    else:
        arr = grey_pixels(pixels, takes="a 2-D array, an Image or a path (str or os.PathLike)")
    roi = as_roi(roi)
    given = _as_rise(rise)
    region = roi.validate(arr.shape) if roi is not None else _default_roi(arr)
    crop = arr[region.slices]
    m = _measure_region(crop, region, mm_per_px, prior, given, rise_source, params, segments,
                        starts_at_probe(arr, region))
    if scale_warnings:  # a ruler that cannot be read, an implausible pixel size: say so
        m = replace(m, warnings=m.warnings + scale_warnings)
    return m if mm_per_px is None else replace(m, scale_source=scale_source)


def _measure_region(
    crop: np.ndarray, region: Roi, mm_per_px: float | None, prior: Measurement | None, rise: Rise | None,
    rise_source: str, p: MeasureParams, segments: bool, at_probe: bool,
) -> Measurement:
    given = None
    if rise is not None:
        given = st.Direction(1 if rise is Rise.RIGHT else -1, rise_source)
    elif prior is not None and prior.rise_source in ("given", "loop"):
        # a previous frame's direction that was given, or decided for the whole loop, is kept
        given = st.Direction(1 if prior.fascicles_rise is Rise.RIGHT else -1, prior.rise_source)
    prior_sign = None if prior is None else (1 if prior.fascicles_rise is Rise.RIGHT else -1)

    w = st.working_region(crop, region, p, at_probe=at_probe)
    if not w.textured(p):
        return Measurement(roi=region, fascicles_rise=given.rise if given else Rise.RIGHT, fascicle_angle_rad=None,
                           superficial=None, deep=None, thickness_px=None, fascicle_length_px=None, quality=0.0,
                           mm_per_px=mm_per_px, rise_source=given.source if given else "detected",
                           warnings=("nothing measured: the region is blank (no texture)",))
    bands = st.find_bands(w, p, prior)
    pair_sign = given.sign if given is not None else prior_sign
    theta0 = _prior_angle(prior, w, p)
    if theta0 is None:
        theta0 = st.first_orientation(w, bands, p, sign=pair_sign)
    pair = st.aponeurosis_pair(w, bands, theta0, p, sign=pair_sign)
    if not pair.found and prior is not None:
        # the previous frame's lines led to no pair (the muscle moved too far for them, as between
        # frames far apart): the frame is measured as a still
        bands = st.find_bands(w, p)
        theta0 = st.first_orientation(w, bands, p, sign=pair_sign)
        pair = st.aponeurosis_pair(w, bands, theta0, p, sign=pair_sign)
    mask, window = st.muscle_window(w, bands, pair, p)
    tracked = prior is not None
    direction = st.fascicle_direction(w, window, pair, p, given=given, prior_sign=prior_sign, tracked=tracked)
    if pair_sign is not None and direction.sign != pair_sign:
        # the band clearly leans against the previous frame's direction: the pair was chosen for
        # the other one, so choose it again for this one
        pair = st.aponeurosis_pair(w, bands, theta0, p, sign=direction.sign)
        mask, window = st.muscle_window(w, bands, pair, p)
        direction = st.Direction(direction.sign, direction.source)
    if prior is None and (beside := st.pair_beside_lamination(w, bands, theta0, pair, direction, p, given=given)):
        # the band's lines ran along its own bounding line: the muscle is the layer beside it
        pair = beside
        mask, window = st.muscle_window(w, bands, pair, p)
        direction = st.fascicle_direction(w, window, pair, p, given=given)
    orientation = st.fascicle_orientation(w, window, direction, p, tracked=tracked)
    derived = st.derived_values(w, pair, direction, orientation, p)
    conf = st.confidence(orientation, pair, bands, mask, direction, p)
    if given is not None and conf.quality < p.warn_quality and not direction.contradicted:
        # a doubtful result with a given direction: would the image alone say the other one?
        if _detected_against(w, bands, theta0, given.sign, p):
            direction = replace(direction, contradicted=True)
            conf = st.confidence(orientation, pair, bands, mask, direction, p)

    warnings = [] if pair.found else [f"aponeuroses not found: {pair.reason}"]
    warnings += [*derived.warnings, *conf.warnings]
    segs = np.empty((0, 4))
    if segments and orientation.measured:
        segs = _segments(w, mask, orientation.estimate.angle_rad)
    return Measurement(
        roi=region,
        fascicles_rise=direction.rise,
        fascicle_angle_rad=derived.fascicle_angle_rad,
        superficial=derived.superficial,
        deep=derived.deep,
        thickness_px=derived.thickness_px,
        fascicle_length_px=derived.fascicle_length_px,
        quality=conf.quality,
        mm_per_px=mm_per_px,
        warnings=tuple(warnings),
        segments_px=segs,
        fascicle_line_px=derived.fascicle_line_px,
        rise_source=direction.source,
        quality_features=conf.features,
        direction_evidence=st.direction_evidence(orientation, direction),
    )


def _detected_against(w: st.Working, bands: st.Bands, theta0: float, sign: int, p: MeasureParams) -> bool:
    """Whether the direction found without any given one is decisively the other than ``sign``."""
    pair = st.aponeurosis_pair(w, bands, theta0, p)
    _, window = st.muscle_window(w, bands, pair, p)
    found = st.fascicle_direction(w, window, pair, p)
    return (found.estimate is not None and found.sign != sign
            and found.estimate.direction_margin >= p.direction_override_margin)


def _prior_angle(prior: Measurement | None, w: st.Working, p: MeasureParams) -> float | None:
    """The previous cine frame's fascicle angle (working pixels) as the evidence's angle, when it
    has a usable one (finite, within the fascicles' range)."""
    a = None if prior is None else prior.fascicle_angle_rad
    if a is None or not math.isfinite(a):
        return None
    lo, hi = math.radians(p.fas_min_angle_deg), math.radians(p.fas_max_angle_deg)
    return float(np.clip(abs(w.angle_to_work(float(np.clip(abs(a), lo, hi)))), lo, hi))


def _segments(w: st.Working, mask: np.ndarray, angle_rad: float) -> np.ndarray:
    """The fascicle segments drawn on overlays, ``(n, 4)`` full-image ``x1, y1, x2, y2``."""
    resp = oriented_ridge(*w.hessian, angle_rad)
    sw = fascicle_segments(resp, mask, angle_rad=angle_rad)
    if not sw.size:
        return np.empty((0, 4))
    return np.column_stack([w.to_full_x(sw[:, 0]), w.to_full_y(sw[:, 1]), w.to_full_x(sw[:, 2]), w.to_full_y(sw[:, 3])])


