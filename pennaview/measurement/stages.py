"""The stages of :func:`pennaview.measurement.measure`, each a function with a small frozen result.

All work at a reduced working resolution (OpenCV primitives and FFTs, milliseconds a frame), in
one coordinate convention: working pixels ``(x_w, y_w)`` of the region resized so its longer side
is ``work_size_px``, x to the right, y down; :class:`Working` converts to and from full-image
pixels. Directions are signs: ``+1`` when the fascicles rise to the right on screen.

1. :func:`working_region`: the region, area-averaged to the working size, and its
   contrast-normalised copy (the input of every spectrum);
2. :func:`find_bands`: aponeurosis candidates, long near-horizontal bright bands (a small line
   Hough over strip profiles of a horizontal-ridge filter), and for the deep aponeurosis the
   long dark-above/bright-below steps (the muscle-side edge of a deep aponeurosis, which is
   often a wide diffuse bright zone with more bands beneath);
3. :func:`first_orientation`: the fascicles' magnitude of angle before the muscle is known,
   from the layers between strong bands (the uppermost convincing layer wins);
4. :func:`aponeurosis_pair`: of the bands that stand out from the texture, the superficial band
   and deep edge enclosing the most sign-consistent fascicle evidence, both directions weighed,
   widened to a far more prominent band just beyond either line, refined to sub-pixel lines at
   the bands' muscle-side edges;
5. :func:`muscle_window`: the apodised window of the muscle band between them (the whole region
   when there is no pair);
6. :func:`fascicle_direction`: the sign, given by the user, kept from the previous cine frame,
   or read off the band's antisymmetric spectrum; :func:`pair_beside_lamination`: the pair
   beside a layer whose lines run along its own bounding line (which is then no muscle);
7. :func:`fascicle_orientation`: the angle from the band's antisymmetric spectrum with that sign;
8. :func:`derived_values`: the aponeurosis lines, thickness and fascicle length in full-image
   pixels, as ``docs/design.md`` defines them;
9. :func:`confidence`: the quality score and the warnings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np

from pennaview.detection.aponeurosis import Band, band_candidates, inner_edge, refine_band, strip_profiles
from pennaview.detection.fascicle import hessian, line_integral, oriented_ridge
from pennaview.detection.muscle import BandPair, choose_pair
from pennaview.detection.ridge import horizontal_ridges, local_contrast, to_working
from pennaview.detection.spectral import SpectralOrientation, apodised_window, spectral_orientation
from pennaview.measurement.geometry import line_fit, representative_fascicle, thickness_px
from pennaview.measurement.params import MeasureParams
from pennaview.measurement.result import LineFit, Measurement, Rise
from pennaview.types import Roi

__all__ = [
    "Working", "Bands", "Pair", "Direction", "Orientation", "Derived", "Confidence", "QUALITY_FEATURES",
    "working_region", "find_bands", "first_orientation", "aponeurosis_pair", "muscle_window",
    "fascicle_direction", "pair_beside_lamination", "fascicle_orientation", "derived_values",
    "insertion_warnings", "extrapolation_warnings", "confidence",
    "direction_evidence",
]


# -- 1. the region at the working resolution


@dataclass(frozen=True)
class Working:
    """The region resized to the working resolution, with the conversions to full-image pixels.

    Pixel ``i`` covers ``i - 0.5 .. i + 0.5`` in both frames, so a working pixel's centre maps to
    the centre of the full-image pixels it averages.

    Attributes
    ----------
    image : ndarray, shape (rows, cols), float32
        The region area-averaged to the working size (:func:`working_region`), finite.
    contrast : ndarray, shape (rows, cols), float32
        ``image`` after local contrast normalisation (the input of every spectrum).
    scale_x, scale_y : float
        Working pixels per full-image pixel (they differ by rounding only; 1 when the region
        is no larger than the working size).
    region : Roi
        The region in full-image pixels.
    hessian : tuple of 3 ndarray, shape (rows, cols)
        ``(dxx, dyy, dxy)`` of ``contrast`` at the fascicles' scale (the evidence and the
        overlay's segments share it).
    at_probe : bool
        The region begins at the top of the ultrasound field
        (:func:`pennaview.detection.field.starts_at_probe`): its first rows lie under the probe,
        where the bright band is the skin.
    """

    image: np.ndarray
    contrast: np.ndarray
    scale_x: float
    scale_y: float
    region: Roi
    hessian: tuple[np.ndarray, np.ndarray, np.ndarray]
    at_probe: bool = False

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of the working images."""
        return self.image.shape

    @property
    def centre_x_px(self) -> float:
        """The region's horizontal centre in full-image pixels, where thickness is measured."""
        return self.region.x + 0.5 * (self.region.w - 1)

    @property
    def centre_x(self) -> float:
        """The same in working pixels."""
        return self.to_work_x(self.centre_x_px)

    def to_full_x(self, xw):
        """Working-pixel ``x`` in full-image pixels.

        Parameters
        ----------
        xw : float or ndarray

        Returns
        -------
        float or ndarray
            Shaped like ``xw``.
        """
        return (np.asarray(xw, dtype=float) + 0.5) / self.scale_x - 0.5 + self.region.x

    def to_full_y(self, yw):
        """Working-pixel ``y`` in full-image pixels.

        Parameters
        ----------
        yw : float or ndarray

        Returns
        -------
        float or ndarray
            Shaped like ``yw``.
        """
        return (np.asarray(yw, dtype=float) + 0.5) / self.scale_y - 0.5 + self.region.y

    def to_work_x(self, x_px: float) -> float:
        """Full-image ``x`` in working pixels (the inverse of :meth:`to_full_x`).

        Parameters
        ----------
        x_px : float

        Returns
        -------
        float
        """
        return (x_px - self.region.x + 0.5) * self.scale_x - 0.5

    def to_work_y(self, y_px: float) -> float:
        """Full-image ``y`` in working pixels (the inverse of :meth:`to_full_y`).

        Parameters
        ----------
        y_px : float

        Returns
        -------
        float
        """
        return (y_px - self.region.y + 0.5) * self.scale_y - 0.5

    def textured(self, p: MeasureParams) -> bool:
        """Whether the region holds any texture.

        The contrast-normalised image has unit scale where there is texture, and only rounding
        noise where the region is blank.

        Parameters
        ----------
        p : MeasureParams
            Its ``min_texture`` is the least standard deviation of ``contrast``.

        Returns
        -------
        bool
        """
        return float(self.contrast.std()) >= p.min_texture

    def angle_to_full(self, angle_rad: float) -> float:
        """A working-pixel line angle as the same line's angle in full-image pixels.

        Parameters
        ----------
        angle_rad : float
            Against the horizontal, screen frame, radians, in ``(-pi/2, pi/2)``.

        Returns
        -------
        float
            Radians, of the same sign.
        """
        return math.atan(math.tan(angle_rad) * self.scale_x / self.scale_y)

    def angle_to_work(self, angle_rad: float) -> float:
        """A full-image line angle as the same line's angle in working pixels.

        Parameters
        ----------
        angle_rad : float
            Against the horizontal, screen frame, radians, in ``(-pi/2, pi/2)``.

        Returns
        -------
        float
            Radians, of the same sign.
        """
        return math.atan(math.tan(angle_rad) * self.scale_y / self.scale_x)


def working_region(crop: np.ndarray, region: Roi, p: MeasureParams, *, at_probe: bool = False) -> Working:
    """Resize ``crop`` to the working size, normalise its contrast and take its Hessian.

    Parameters
    ----------
    crop : ndarray, shape (h, w), float32
        The region's pixels; after resizing, NaN and -inf count as 0 (black), +inf as 1.
    region : Roi
        Where ``crop`` lies in the full image (``w`` and ``h`` its shape), for the conversions.
    p : MeasureParams
        ``work_size_px``, ``contrast_sigma_work_px`` and ``fas_sigma_work_px`` are used.
    at_probe : bool
        The region begins at the top of the ultrasound field (``Working.at_probe``).

    Returns
    -------
    Working

    Raises
    ------
    ValueError
        ``crop`` is not 2-D.
    cv2.error
        ``crop`` is empty.

    Examples
    --------
    >>> w = working_region(np.ones((100, 400), np.float32), Roi(10, 0, 400, 100), MeasureParams())
    >>> w.shape, round(w.centre_x_px, 1), round(float(w.to_full_x(w.centre_x)), 6)
    ((64, 256), 209.5, 209.5)
    """
    work, sx, sy = to_working(crop, size_px=p.work_size_px)
    if not np.isfinite(work).all():  # cheaper after resizing
        work = np.nan_to_num(work, nan=0.0, posinf=1.0, neginf=0.0)
    contrast = local_contrast(work, sigma_px=p.contrast_sigma_work_px)
    return Working(work, contrast, sx, sy, region, hessian(contrast, sigma_px=p.fas_sigma_work_px), at_probe)


# -- 2. band candidates


@dataclass(frozen=True)
class Bands:
    """Aponeurosis candidates and the strip profiles they came from, working pixels.

    Attributes
    ----------
    bright : tuple of Band
        Bright bands (either aponeurosis), top to bottom.
    steps : tuple of Band
        Dark-above/bright-below steps (the deep aponeurosis's upper edge), top to bottom.
    ridge : ndarray, shape (rows, strips)
        Strip profiles of the horizontal-ridge filter.
    intensity : ndarray, shape (rows, strips)
        Strip profiles of the smoothed image (the ridge filter's blur).
    step : ndarray, shape (rows, strips)
        The downward derivative of ``intensity``, negative values set to 0.
    edge : ndarray, shape (rows, strips)
        Strip profiles of the image blurred along the bands only (the edge search's).
    x_strips : ndarray, shape (strips,)
        The strips' centres.
    band_free : ndarray of bool, shape (rows, cols)
        False within ``pre_band_halfwidth_work_px`` of the strong bright bands.
    """

    bright: tuple[Band, ...]
    steps: tuple[Band, ...]
    ridge: np.ndarray
    intensity: np.ndarray
    step: np.ndarray
    edge: np.ndarray
    x_strips: np.ndarray
    band_free: np.ndarray

    def strong(self, p: MeasureParams) -> list[Band]:
        """The bright bands whose strength is at least ``pre_band_frac`` of the strongest.

        Parameters
        ----------
        p : MeasureParams

        Returns
        -------
        list of Band
            Top to bottom.
        """
        return _strong(self.bright, p)


def _strong(bright, p: MeasureParams) -> list[Band]:
    smax = max((b.strength for b in bright), default=0.0)
    return [b for b in bright if b.strength >= p.pre_band_frac * smax]


def _candidates(profiles: np.ndarray, xs: np.ndarray, w: Working, p: MeasureParams, n: int) -> list[Band]:
    return band_candidates(
        profiles, xs, w.centre_x,
        max_angle_rad=math.radians(p.apo_max_angle_deg),
        angle_step_rad=math.radians(p.apo_angle_step_deg),
        n_candidates=n,
        min_separation_px=max(2.0, p.apo_min_separation_frac * w.shape[0]),
    )


def find_bands(w: Working, p: MeasureParams, prior: Measurement | None = None) -> Bands:
    """Long near-horizontal bright bands and dark-to-bright steps across the region.

    With a ``prior`` (the previous cine frame) only candidates near its aponeurosis lines are
    kept (when at least two are).

    Parameters
    ----------
    w : Working
    p : MeasureParams
    prior : Measurement, optional
        The previous cine frame's result: candidates within ``prior_reach_frac`` of the height
        of its aponeurosis lines (at the region's centre) are kept.

    Returns
    -------
    Bands

    Examples
    --------
    >>> img = np.zeros((120, 256), np.float32); img[20:23] = 1.0; img[90:93] = 1.0
    >>> w = working_region(img, Roi(0, 0, 256, 120), MeasureParams())
    >>> [round(b.y_centre) for b in find_bands(w, MeasureParams()).bright][:2]
    [21, 91]
    """
    # along-band blur once; the edge search uses it as is, the ridge filter blurs it further across
    edge_img = cv2.GaussianBlur(w.image, (0, 0), sigmaX=p.apo_sigma_x_work_px, sigmaY=p.apo_edge_sigma_y_work_px)
    extra = math.sqrt(max(p.apo_sigma_y_work_px**2 - p.apo_edge_sigma_y_work_px**2, 0.01))
    hr, smooth = horizontal_ridges(edge_img, sigma_x_px=0.0, sigma_y_px=extra, return_smoothed=True,
                                   scale_sigma_y_px=p.apo_sigma_y_work_px)
    prof, xs = strip_profiles(hr, n_strips=p.apo_strips)
    iprof = strip_profiles(smooth, n_strips=p.apo_strips)[0]
    eprof = strip_profiles(edge_img, n_strips=p.apo_strips)[0]
    # the deep aponeurosis as observers draw it: the upper edge of its (often wide, diffuse)
    # bright zone, a long dark-above/bright-below step; its centre line would sit inside the
    # zone, and a second bright band beneath (the next muscle's septa) would compete with it
    sprof = np.maximum(np.gradient(iprof, axis=0), 0.0)
    bright = _candidates(prof, xs, w, p, p.apo_candidates)
    steps = _candidates(sprof, xs, w, p, p.deep_step_candidates)
    if prior is not None:
        bright = _near_prior(bright, prior, w, p) or bright
        steps = _near_prior(steps, prior, w, p) or steps
    band_free = _away_from(_strong(bright, p), w.shape, p)
    return Bands(tuple(bright), tuple(steps), prof, iprof, sprof, eprof, xs, band_free)


def _away_from(bands: list[Band], shape: tuple[int, int], p: MeasureParams) -> np.ndarray:
    """False within ``pre_band_halfwidth_work_px`` of any of ``bands``, shape ``shape``."""
    rows, cols = shape
    yy = np.arange(rows, dtype=np.float32)[:, None]
    xx = np.arange(cols, dtype=np.float32)[None, :]
    away = np.ones((rows, cols), bool)
    for b in bands:
        away &= np.abs(yy - np.asarray(b.y_at(xx), dtype=np.float32)) > p.pre_band_halfwidth_work_px
    return away


def _near_prior(cands: list[Band], prior: Measurement, w: Working, p: MeasureParams) -> list[Band]:
    """Candidates within ``prior_reach_frac`` of the height of the prior's aponeurosis lines."""
    if prior.superficial is None or prior.deep is None:
        return []
    rows = w.shape[0]
    keep = []
    for ln in (prior.superficial, prior.deep):
        yw = w.to_work_y(float(ln.y_at(w.centre_x_px)))
        keep.extend(b for b in cands if abs(b.y_centre - yw) <= p.prior_reach_frac * rows)
    uniq = {id(b): b for b in keep}
    out = sorted(uniq.values(), key=lambda b: b.y_centre)
    return out if len(out) >= 2 else []


def _spec_kw(p: MeasureParams, tracked: bool = False) -> dict:
    # a tracked cine frame keeps the best contrast: in loops steepened frame by frame the two
    # lobes' powers cross as the image changes, and a tie (won by power, or by nearness to the
    # previous frame's angle) swapped lobes mid-loop (us-masks 660x556: 1.70-2.07 deg against 1.19)
    return dict(min_angle_rad=math.radians(p.fas_min_angle_deg), max_angle_rad=math.radians(p.fas_max_angle_deg),
                r_lo=p.fas_r_lo, r_hi=p.fas_r_hi, bin_deg=p.fas_bin_deg, smooth_deg=p.fas_smooth_deg,
                refine_half_deg=p.fas_refine_half_deg, lobe_frac=p.fas_lobe_frac,
                tie_ratio=1.0 if tracked else p.fas_tie_ratio)


def _inner_mask(w: Working, away: np.ndarray, p: MeasureParams) -> np.ndarray:
    """The region less ``pre_margin_frac`` of its height at top and bottom, where ``away``."""
    rows = w.shape[0]
    yy = np.arange(rows, dtype=np.float32)[:, None]
    return (yy >= p.pre_margin_frac * rows) & (yy <= (1 - p.pre_margin_frac) * rows) & away


# -- 3. a first orientation


def first_orientation(w: Working, bands: Bands, p: MeasureParams, sign: int | None = None) -> float:
    """Magnitude of the fascicle angle (working pixels, radians) before the muscle is known.

    The layers between consecutive strong bands are examined one by one, each by its own area
    (not its bounding rows, which a layer between tilted lines only part fills): one thinner than
    ``layer_min_frac`` of the region, or mostly cut away by the region's margins and the bands'
    neighbourhoods, is passed over. Those whose spectrum shows a clear one-sided peak qualify (a
    muscle, not fat septa or a band's leftovers), scored by that contrast and the square root of
    their area; the uppermost layer scoring at least ``layer_rel_score`` of the best gives the
    estimate (the superficial muscle is the one imaged:
    gastrocnemius over soleus, vastus lateralis over intermedius; thin fat layers are not).
    Without such a layer the whole region does, and without any oblique texture
    ``fallback_angle_deg``. Its sign is not used: a deeper muscle or a fat layer can give it.

    Parameters
    ----------
    w : Working
    bands : Bands
        Its strong bands bound the layers.
    p : MeasureParams
    sign : {+1, -1}, optional
        Only lines of this direction are looked for (a given or the previous frame's one).

    Returns
    -------
    float
        Radians, working pixels, positive: within ``fas_min_angle_deg .. fas_max_angle_deg``,
        or ``fallback_angle_deg``.
    """
    rows, cols = w.shape
    img = w.contrast
    spec_kw = _spec_kw(p)
    inner = _inner_mask(w, bands.band_free, p)
    xx = np.arange(cols, dtype=np.float32)[None, :]
    yy = np.arange(rows, dtype=np.float32)[:, None]
    hw = p.pre_band_halfwidth_work_px
    edges = [None, *bands.strong(p), None]
    lo_deg = p.fas_min_angle_deg + 1.0
    found = []
    for upper, lower in zip(edges[:-1], edges[1:]):
        top = 0 if upper is None else int(max(0, math.floor(min(upper.y_at(0.0), upper.y_at(cols - 1.0)) + hw)))
        bot = rows if lower is None else int(min(rows, math.ceil(max(lower.y_at(0.0), lower.y_at(cols - 1.0)) - hw)))
        if bot <= top:
            continue
        sub_y = yy[top:bot]
        layer = np.ones((bot - top, cols), bool)
        if upper is not None:
            layer &= sub_y >= np.asarray(upper.y_at(xx), dtype=np.float32) + hw
        if lower is not None:
            layer &= sub_y <= np.asarray(lower.y_at(xx), dtype=np.float32) - hw
        mask = layer & inner[top:bot]
        # the layer's own area decides, not its bounding rows' (which a tilted layer only part fills)
        n_layer = int(layer.sum())
        if n_layer < p.layer_min_frac * rows * cols or mask.sum() < 0.5 * n_layer:
            continue
        est = spectral_orientation(img[top:bot], apodised_window(mask, sigma_px=p.window_sigma_work_px),
                                   sign=sign, square=False, **spec_kw)
        if (math.isfinite(est.angle_rad) and est.direction_margin >= p.layer_min_margin
                and est.sharpness >= p.layer_min_sharpness and abs(math.degrees(est.angle_rad)) >= lo_deg):
            found.append((est.direction_margin * math.sqrt(float(mask.sum()) / (rows * cols)), est))
    if found:
        top_score = max(f[0] for f in found)
        est = next(est for score, est in found if score >= p.layer_rel_score * top_score)
    else:
        est = spectral_orientation(img, apodised_window(inner, sigma_px=p.window_sigma_work_px), sign=sign, **spec_kw)
    return abs(est.angle_rad) if math.isfinite(est.angle_rad) else math.radians(p.fallback_angle_deg)


# -- 4. the aponeurosis pair


@dataclass(frozen=True)
class Pair:
    """The chosen aponeuroses in working pixels, or none and why.

    Attributes
    ----------
    superficial, deep : Band or None
        The refined lines at the bands' muscle-side edges; both None when no pair was found.
    sign : {+1, -1} or None
        The direction the pair's evidence favoured (+1: rising to the right); None without a
        pair.
    reason : str
        Why no pair was found; empty when one was.

    Examples
    --------
    >>> Pair(None, None, reason="no band stands out").found
    False
    """

    superficial: Band | None
    deep: Band | None
    sign: int | None = None
    reason: str = ""

    @property
    def found(self) -> bool:
        """Whether both aponeuroses were found."""
        return self.superficial is not None and self.deep is not None


def _fascicle_evidence(w: Working, bands: Bands, theta0: float, p: MeasureParams) -> np.ndarray:
    """Signed oblique evidence: ridges at ``+theta0`` integrated along that direction, less the same
    at ``-theta0`` (positive where lines rising to the right dominate), shape of the region."""
    rows, cols = w.shape
    dxx, dyy, dxy = w.hessian
    e_pos = oriented_ridge(dxx, dyy, dxy, theta0)
    e_neg = oriented_ridge(dxx, dyy, dxy, -theta0)
    # the evidence only has to tell layers apart: half resolution is enough
    half = (max(1, cols // 2), max(1, rows // 2))
    length = max(3, p.evidence_length_work_px // 2)
    ev = (line_integral(cv2.resize(e_pos, half, interpolation=cv2.INTER_AREA), theta0, length_px=length)
          - line_integral(cv2.resize(e_neg, half, interpolation=cv2.INTER_AREA), -theta0, length_px=length))
    ev = cv2.resize(ev, (cols, rows), interpolation=cv2.INTER_LINEAR)
    # the bands' own edges respond to oblique filters (a tilted bright band looks like a line at a
    # small angle): their neighbourhoods carry no fascicle evidence
    ev[~bands.band_free] = 0.0
    return ev


def aponeurosis_pair(w: Working, bands: Bands, theta0: float, p: MeasureParams, sign: int | None = None,
                     exclude_layer: tuple[float, float] | None = None) -> Pair:
    """The superficial and deep aponeurosis: the muscle whose fascicles fill the region.

    Only bands whose line score is at least ``apo_min_prominence`` times the median line's
    through the region qualify. Of those, the pair enclosing the most sign-consistent fascicle
    evidence at ``+-theta0`` wins (rows without it cost a share;
    :func:`detection.muscle.choose_pair`); with ``sign`` only that direction is weighed. A far
    more prominent band just beyond a chosen line replaces it (:func:`_outer_aponeuroses`), and each
    line moves outwards past bands with the muscle's own fascicles beyond them
    (:func:`_continued`). A band on the region's top edge (the skin, when the region starts at
    the probe) is a superficial candidate only when no pair is found without it.
    The two lines are then refined (sub-pixel per-strip peaks, a robust line fit) and
    moved to the bands' muscle-side edges, where observers draw them.

    Parameters
    ----------
    w : Working
    bands : Bands
        The candidates: bright bands for the superficial line, steps for the deep one.
    theta0 : float
        Magnitude of the fascicle angle the evidence is taken at, radians, working pixels
        (:func:`first_orientation`, or the previous frame's).
    p : MeasureParams
    sign : {+1, -1}, optional
        Weigh the evidence of this direction only; None weighs both.
    exclude_layer : (float, float), optional
        Rows ``(top, bottom)`` at the region's centre of a layer known not to be the muscle
        (:func:`pair_beside_lamination`): candidate pairs whose layer shares more than
        ``pair_margin_work_px`` rows with it are not considered.

    Returns
    -------
    Pair
        Without lines, and with the ``reason``, when no band stands out from the texture, no
        pair encloses fascicles, or the refined lines come closer than half of
        ``min_thickness_frac`` of the rows.
    """
    rows = w.shape[0]
    # an aponeurosis stands out from the muscle's own texture; a region inside the muscle has none
    bright = [b for b in bands.bright if b.prominence >= p.apo_min_prominence]
    steps = [b for b in bands.steps if b.prominence >= p.apo_min_prominence]
    if not bright or not steps:
        return Pair(None, None, reason="no band in the region stands out from the muscle's texture "
                                       "(a region inside the muscle)")
    evidence = _fascicle_evidence(w, bands, theta0, p)
    strongest = max(b.strength for b in bright)

    def best(upper: list[Band]) -> BandPair | None:
        found = choose_pair(
            upper, evidence, deep_bands=steps,
            min_thickness_px=p.min_thickness_frac * rows,
            margin_px=p.pair_margin_work_px,
            tau=p.pair_tau, band_weight=p.pair_band_weight, upper_rel_score=p.pair_upper_rel_score,
            sign=sign, exclude_layer=exclude_layer, strongest=strongest,
        )
        if found is None:
            return None
        # past septa with the muscle's fascicles beyond, then to a far more prominent band
        # just beyond (the aponeurosis beyond a last layer too thin to judge)
        found = _continued(_continued(found, upper, w, p, deep=False), steps, w, p, deep=True)
        return _outer_aponeuroses(found, upper, steps, evidence, p)

    # a band centred within the ridge filter's reach of the region's top is cut by the border:
    # nothing shows it has tissue above it, and a region drawn from the top of the field puts the
    # skin under the probe there; it bounds the muscle only when no pair is found without it.
    # Under the probe the skin's echo reaches further down: a band centred at most
    # ``skin_reach_work_px`` below the top is the skin
    if w.at_probe:
        inside = [b for b in bright if b.y_centre > p.skin_reach_work_px]
    else:
        inside = [b for b in bright if b.y_centre >= p.apo_sigma_y_work_px]
    chosen = best(inside) if inside and len(inside) < len(bright) else None
    if chosen is None:
        chosen = best(bright)
    if chosen is None:
        return Pair(None, None, reason="no pair of long bright bands with fascicles between them")
    sup = refine_band(chosen.superficial, bands.ridge, bands.x_strips, search_px=p.apo_search_work_px,
                      intensity=bands.intensity, centroid_half_px=p.apo_centroid_half_work_px)
    deep = refine_band(chosen.deep, bands.step, bands.x_strips, search_px=p.deep_step_search_work_px)
    # the superficial line goes to its band's muscle-side edge (the deep one is already an edge),
    # looked for within a share of the thickness
    xc = w.centre_x
    reach = p.apo_edge_reach_frac * max(float(deep.y_at(xc) - sup.y_at(xc)), 1.0)
    sup = inner_edge(sup, bands.edge, bands.x_strips, toward=+1, reach_px=reach, level=p.apo_edge_level,
                     fit_slope=True)
    if float(deep.y_at(xc) - sup.y_at(xc)) < 0.5 * p.min_thickness_frac * rows:
        return Pair(None, None, reason="no muscle layer between the bands: their edges meet")
    return Pair(sup, deep, chosen.sign)


def _outer_aponeuroses(chosen: BandPair, bright: list[Band], steps: list[Band], evidence: np.ndarray,
                       p: MeasureParams) -> BandPair:
    """Widen the pair to a far more prominent band beyond either line, unless another muscle
    lies between.

    An aponeurosis bounding a muscle stands out far more than a septum inside it; where a band
    ``apo_outer_rel_prominence`` times as prominent as a chosen line lies beyond it, and the layer
    between holds no fascicles of the other sign (its mean evidence is above
    ``-apo_outer_opposite_frac`` of a typical muscle row's), the chosen line was intramuscular
    (a muscle whose fascicles are faint near one aponeurosis) and the prominent band is the
    aponeurosis.
    """
    rows = evidence.shape[0]
    row_ev = evidence.mean(axis=1) * chosen.sign
    typical = max(float(np.quantile(np.abs(row_ev), 0.9)), 1e-12)

    def same_muscle(y0: float, y1: float) -> bool:
        a, b = int(max(0.0, y0)), int(min(float(rows), y1))
        return b - a < 2 or float(row_ev[a:b].mean()) > -p.apo_outer_opposite_frac * typical

    k = p.apo_outer_rel_prominence
    sup, deep = chosen.superficial, chosen.deep
    up = [b for b in bright if b.y_centre < sup.y_centre and b.prominence >= k * sup.prominence
          and same_muscle(b.y_centre, sup.y_centre)]
    down = [b for b in steps if b.y_centre > deep.y_centre and b.prominence >= k * deep.prominence
            and same_muscle(deep.y_centre, b.y_centre)]
    if not up and not down:
        return chosen
    return replace(chosen, superficial=max(up, key=lambda b: b.prominence) if up else sup,
                   deep=max(down, key=lambda b: b.prominence) if down else deep)


def _layer_orientation(w: Working, upper: Band, lower: Band, p: MeasureParams,
                       sign: int | None = None) -> SpectralOrientation | None:
    """The spectral orientation of the layer between two lines (less ``pre_band_halfwidth_work_px``
    at each); None for a layer under ``layer_min_frac`` of the region (too thin to tell), an
    estimate with a NaN angle for one without a one-sided peak."""
    mask = _between(w.shape, upper, lower, p.pre_band_halfwidth_work_px)
    if mask.mean() < p.layer_min_frac:
        return None
    return spectral_orientation(w.contrast, apodised_window(mask, sigma_px=p.window_sigma_work_px), sign=sign,
                                square=False, **_spec_kw(p))


def _continued(chosen: BandPair, candidates: list[Band], w: Working, p: MeasureParams, *, deep: bool) -> BandPair:
    """Move the deep line down (``deep``) or the superficial line up past septa: while the layer
    between the line and the next candidate beyond it holds the muscle's own fascicles, that
    candidate is the line.

    Fascicles insert on the aponeuroses, so none continue beyond them; beyond a septum inside
    the muscle (or a vessel, or a fascicle's bright edge) the same fascicle field goes on. The
    layer continues the muscle when its one-sided spectral peak has the pair's sign, a direction
    margin of at least ``septum_continue_margin`` and ``layer_min_sharpness``, and an angle within
    ``septum_continue_angle_deg`` of the muscle's (between the chosen lines, of the pair's sign);
    a second muscle beyond differs in sign or angle, and tissue without fascicles (fat above,
    whose faint texture has no such clear peak) has none. Going up, a peak running along either
    line bounding the layer (:func:`_along`) stops the line too: above a muscle lie skin and fat,
    whose only clear one-sided texture is a tilted band's own edge (inside a muscle the fascicles
    of a shallow muscle can run nearly along its septa, so going down it does not). Each layer
    is judged from the line as it has moved so far, so that a second muscle beyond the
    aponeurosis stops it; one too thin for a spectrum (``layer_min_frac`` of the region) is judged
    together with the layer beyond it, and the line stops short of it when none is.
    """
    line = chosen.deep if deep else chosen.superficial
    beyond = sorted((b for b in candidates if (b.y_centre > line.y_centre if deep else b.y_centre < line.y_centre)),
                    key=lambda b: b.y_centre, reverse=not deep)
    muscle = None  # the muscle's own orientation, taken once a layer needs it (a spectrum each)
    moved = line
    for cand in beyond:
        layer = _layer_orientation(w, moved, cand, p) if deep else _layer_orientation(w, cand, moved, p)
        if layer is None:  # too thin to tell: judged with the layer beyond it
            continue
        if (not math.isfinite(layer.angle_rad) or (1 if layer.angle_rad > 0 else -1) != chosen.sign
                or layer.direction_margin < p.septum_continue_margin or layer.sharpness < p.layer_min_sharpness
                or (not deep and _along(layer.angle_rad, (moved, cand), p))):
            break
        if muscle is None:
            muscle = _layer_orientation(w, chosen.superficial, chosen.deep, p, sign=chosen.sign)
        if (muscle is None or not math.isfinite(muscle.angle_rad)
                or abs(layer.angle_rad - muscle.angle_rad) > math.radians(p.septum_continue_angle_deg)):
            break
        moved = cand
    if moved is line:
        return chosen
    return replace(chosen, deep=moved) if deep else replace(chosen, superficial=moved)


# -- 5. the muscle band's window


def muscle_window(w: Working, bands: Bands, pair: Pair, p: MeasureParams) -> tuple[np.ndarray, np.ndarray]:
    """The muscle band between the aponeuroses as a boolean mask and its apodised window.

    The band is the rows between the lines less ``fas_margin_frac`` of the thickness at each
    (taken whole when less than ``min_band_area_work_px`` would be left); without a pair, the
    region less ``pre_margin_frac`` at top and bottom and the strong bands that stand out from
    the texture.

    Parameters
    ----------
    w : Working
    bands : Bands
    pair : Pair
    p : MeasureParams

    Returns
    -------
    mask : ndarray of bool, shape (rows, cols)
    window : ndarray, shape (rows, cols), float32
        ``mask`` apodised over ``window_sigma_work_px``
        (:func:`pennaview.detection.spectral.apodised_window`).
    """
    if not pair.found:
        # inside a muscle the "bands" are its own texture: cut out only those that stand out
        # (cutting strips out of the window would stripe its spectrum)
        prominent = [b for b in bands.strong(p) if b.prominence >= p.apo_min_prominence]
        mask = _inner_mask(w, _away_from(prominent, w.shape, p), p)
    else:
        m = p.fas_margin_frac * max(float(pair.deep.y_at(w.centre_x) - pair.superficial.y_at(w.centre_x)), 1.0)
        mask = _between(w.shape, pair.superficial, pair.deep, m)
        if mask.sum() < p.min_band_area_work_px:
            mask = _between(w.shape, pair.superficial, pair.deep, 0.0)
    return mask, apodised_window(mask, sigma_px=p.window_sigma_work_px)


def _between(shape: tuple[int, int], upper: Band, lower: Band, margin_px: float) -> np.ndarray:
    """The pixels between two lines, ``margin_px`` in from each, shape ``shape``, bool."""
    yy = np.arange(shape[0], dtype=np.float32)[:, None]
    xx = np.arange(shape[1], dtype=np.float32)[None, :]
    return ((yy >= np.asarray(upper.y_at(xx), dtype=np.float32) + margin_px)
            & (yy <= np.asarray(lower.y_at(xx), dtype=np.float32) - margin_px))


def _bbox(sel: np.ndarray) -> tuple[slice, slice]:
    r = np.flatnonzero(sel.any(axis=1))
    c = np.flatnonzero(sel.any(axis=0))
    if r.size == 0 or c.size == 0:
        return slice(None), slice(None)
    return slice(int(r[0]), int(r[-1]) + 1), slice(int(c[0]), int(c[-1]) + 1)


# -- 6. the direction


@dataclass(frozen=True)
class Direction:
    """Which way the fascicles rise and how that was decided.

    Attributes
    ----------
    sign : {+1, -1}
        +1: the fascicles rise to the right on screen; -1: to the left.
    source : {"given", "loop", "detected"}
        ``"given"``: by the user, or a previous frame that was given it; ``"loop"``: decided
        once for a whole cine loop; ``"detected"``: from this image.
    estimate : SpectralOrientation or None
        The band's free spectral estimate (working pixels) when it agrees with ``sign``: lines
        running along an aponeurosis left out when ``set_aside``.
    contradicted : bool
        True when a given direction is clearly contradicted by the band's spectrum.
    set_aside : bool
        True when the spectrum's strongest peak ran along an aponeurosis and leaned the other
        way, and was set aside (:func:`fascicle_direction`).

    Examples
    --------
    >>> Direction(-1, "given").rise
    <Rise.LEFT: 'left'>
    """

    sign: int
    source: str
    estimate: SpectralOrientation | None = None
    contradicted: bool = False
    set_aside: bool = False

    @property
    def rise(self) -> Rise:
        """The direction as a :class:`~pennaview.measurement.result.Rise`."""
        return Rise.RIGHT if self.sign > 0 else Rise.LEFT


# a window below this weight is outside the band (the apodised edge's tail)
_WINDOW_EDGE = 1e-3


def fascicle_direction(
    w: Working, window: np.ndarray, pair: Pair, p: MeasureParams, *, given: Direction | None = None,
    prior_sign: int | None = None, tracked: bool = False,
) -> Direction:
    """The fascicles' direction: ``given`` as it is, else from the muscle band's spectrum.

    The antisymmetric spectrum of the band says which way its fascicles lean. A hint (the
    previous cine frame's sign, else the pair's evidence) overrides it only when the spectrum is
    not decisive (contrast below ``direction_override_margin``), or when its peak runs along an
    aponeurosis (``along_aponeurosis_frac``: fascicles cross from one to the other) and the
    hint's direction has a decisive peak of its own that does not. A given direction is kept, and
    marked ``contradicted`` when the spectrum decisively leans the other way.

    Parameters
    ----------
    w : Working
    window : ndarray, shape (rows, cols)
        The muscle band's apodised window (:func:`muscle_window`).
    pair : Pair
        Its ``sign`` is the hint when there is no ``prior_sign``.
    p : MeasureParams
    given : Direction, optional
        A direction fixed beforehand (``source`` ``"given"``: by the user; ``"loop"``: for a cine loop).
    prior_sign : {+1, -1}, optional
        The previous cine frame's direction.
    tracked : bool
        A cine frame measured with the previous frame's lines: spectral peaks are not tied
        (``MeasureParams.fas_tie_ratio``), the best contrast wins.

    Returns
    -------
    Direction
        With ``given``'s sign and source, else ``source`` ``"detected"``; +1 when neither the
        spectrum nor a hint tells.
    """
    hint = given.sign if given is not None else prior_sign if prior_sign is not None else pair.sign
    est, set_aside = _band_spectrum(w, window, pair, p, tracked, hint)
    found = 1 if est.angle_rad > 0 else -1
    if given is not None:
        if not math.isfinite(est.angle_rad):
            return Direction(given.sign, given.source)
        if found == given.sign:
            return Direction(given.sign, given.source, est)
        return Direction(given.sign, given.source, None, est.direction_margin >= p.direction_override_margin)
    if not math.isfinite(est.angle_rad):
        return Direction(hint if hint is not None else 1, "detected")
    if hint is not None and found != hint and est.direction_margin < p.direction_override_margin:
        return Direction(hint, "detected")
    return Direction(found, "detected", est, set_aside=set_aside)


def pair_beside_lamination(w: Working, bands: Bands, theta0: float, pair: Pair, direction: Direction,
                            p: MeasureParams, *, given: Direction | None = None) -> Pair | None:
    """The muscle beside the chosen layer when the layer's lines run along its own bounding line.

    Fascicles cross a muscle from one aponeurosis to the other, so a layer whose lines run along
    one of its bounding lines (:func:`_along`) is not a muscle's fascicle field: it is the wedge
    of fat or fascia between a flat skin line and a tilted band, or a band's lamination. The
    muscle is then another pair, chosen among those above or below this layer (sharing at most
    ``pair_margin_work_px`` rows with it) and then, as any pair, moved past septa with the
    muscle's own fascicles beyond (which may take it back over part of the layer: the septum
    rule found fascicles there), no thinner than the layer (the muscle fills the region), and
    whose own lines cross it decisively (a direction margin of at least
    ``direction_override_margin``, not along its bounding lines).

    Parameters
    ----------
    w : Working
    bands : Bands
    theta0 : float
        The evidence's angle, as for :func:`aponeurosis_pair`.
    pair : Pair
        The chosen pair.
    direction : Direction
        Its direction (:func:`fascicle_direction`); only its ``estimate`` is judged.
    p : MeasureParams
    given : Direction, optional
        A direction fixed beforehand: the other pair is chosen and judged for it alone.

    Returns
    -------
    Pair or None
        The other pair; None when the chosen pair's direction has no estimate of its own (a
        given direction the spectrum disagrees with, an indecisive spectrum), its lines cross
        the layer, or no other pair qualifies.
    """
    est = direction.estimate
    if est is None or not _along_aponeuroses(est.angle_rad, pair, p):
        return None
    xc = w.centre_x
    top, bottom = float(pair.superficial.y_at(xc)), float(pair.deep.y_at(xc))
    other = aponeurosis_pair(w, bands, theta0, p, sign=given.sign if given else None, exclude_layer=(top, bottom))
    if not other.found or float(other.deep.y_at(xc) - other.superficial.y_at(xc)) < bottom - top:
        return None
    _, window = muscle_window(w, bands, other, p)
    e = fascicle_direction(w, window, other, p, given=given).estimate
    if e is None or e.direction_margin < p.direction_override_margin or _along_aponeuroses(e.angle_rad, other, p):
        return None
    return other


def _band_spectrum(w: Working, window: np.ndarray, pair: Pair, p: MeasureParams, tracked: bool,
                   hint: int | None) -> tuple[SpectralOrientation, bool]:
    """The muscle band's free spectral estimate, and whether a peak along an aponeurosis was set
    aside for it.

    Fascicles cross the muscle from one aponeurosis to the other: lines running along one of them
    (:func:`_along`) are its own lamination or septa lying on it. When the strongest peak runs so,
    leans against ``hint`` (the given direction, the previous frame's or the pair's evidence),
    and the spectrum without such lines has a decisive peak (``direction_override_margin``) of the
    hint's direction, that estimate is the band's.
    """
    sl = _bbox(window > _WINDOW_EDGE)
    kw = dict(**_spec_kw(p, tracked), compensate_psf=p.fas_compensate_psf)
    est = spectral_orientation(w.contrast[sl], window[sl], sign=None, **kw)
    if (hint is None or not math.isfinite(est.angle_rad) or (1 if est.angle_rad > 0 else -1) == hint
            or not _along_aponeuroses(est.angle_rad, pair, p)):
        return est, False
    crossing = spectral_orientation(w.contrast[sl], window[sl], sign=None, **kw,
                                    along_slopes=_screen_tangents((pair.superficial, pair.deep)),
                                    along_frac=p.along_aponeurosis_frac)
    if (math.isfinite(crossing.angle_rad) and (1 if crossing.angle_rad > 0 else -1) == hint
            and crossing.direction_margin >= p.direction_override_margin):
        return crossing, True
    return est, False


def _along(angle_rad: float, lines: tuple[Band, ...], p: MeasureParams) -> bool:
    """Whether lines at ``angle_rad`` (working pixels) run nearly along any of ``lines``: their
    slope differs from the line's by less than ``along_aponeurosis_frac`` of their own (slopes, so
    that a vertical stretch, which scales every slope alike, keeps the answer)."""
    t = math.tan(angle_rad)
    return any(abs(t - s) < p.along_aponeurosis_frac * abs(t) for s in _screen_tangents(lines))


def _screen_tangents(lines: tuple[Band, ...]) -> tuple[float, ...]:
    # a Band's slope is dy/dx with y down: its screen angle's tangent is -slope
    return tuple(-b.slope for b in lines)


def _along_aponeuroses(angle_rad: float, pair: Pair, p: MeasureParams) -> bool:
    """Whether lines at ``angle_rad`` run nearly along either aponeurosis of ``pair`` (:func:`_along`)."""
    return pair.found and _along(angle_rad, (pair.superficial, pair.deep), p)


# -- 7. the fascicle orientation


@dataclass(frozen=True)
class Orientation:
    """The muscle band's spectral estimate with the chosen sign.

    Attributes
    ----------
    estimate : SpectralOrientation
        Angles in working pixels, screen frame; ``angle_rad`` NaN when nothing was measured.
    """

    estimate: SpectralOrientation

    @property
    def measured(self) -> bool:
        """Whether the estimate has an angle (``angle_rad`` is finite)."""
        return math.isfinite(self.estimate.angle_rad)


def fascicle_orientation(w: Working, window: np.ndarray, direction: Direction, p: MeasureParams, *,
                         tracked: bool = False) -> Orientation:
    """The fascicle angle over the muscle band: the antisymmetric spectrum with the direction fixed.

    The direction stage's own estimate is reused when it has that sign.

    Parameters
    ----------
    w : Working
    window : ndarray, shape (rows, cols)
        The muscle band's apodised window (:func:`muscle_window`).
    direction : Direction
    p : MeasureParams
    tracked : bool
        A cine frame measured with the previous frame's lines: spectral peaks are not tied.

    Returns
    -------
    Orientation
        Its angle has the sign of ``direction``, or is NaN when no such peak was found.
    """
    est = direction.estimate
    if est is None or not math.isfinite(est.angle_rad) or (est.angle_rad > 0) != (direction.sign > 0):
        sl = _bbox(window > _WINDOW_EDGE)
        est = spectral_orientation(w.contrast[sl], window[sl], sign=direction.sign, **_spec_kw(p, tracked),
                                   compensate_psf=p.fas_compensate_psf)
    return Orientation(est)


# -- 8. derived values


@dataclass(frozen=True)
class Derived:
    """The results in full-image pixels (``None`` where not measurable, with ``warnings``).

    Attributes
    ----------
    fascicle_angle_rad : float or None
        The fascicle angle against the image horizontal in the analysis frame, positive.
    superficial, deep : LineFit or None
        The aponeurosis lines (angles in the analysis frame).
    thickness_px : float or None
        Vertical distance between the lines at the region's horizontal centre.
    fascicle_length_px : float or None
        Length of the representative fascicle: the line at the fascicle angle through the
        point midway between the aponeuroses at the region's centre, cut by both.
    fascicle_line_px : tuple of 4 float or None
        That fascicle's end points, ``(x_sup, y_sup, x_deep, y_deep)``.
    warnings : tuple of str
        What was not measured, and why.
    """

    fascicle_angle_rad: float | None
    superficial: LineFit | None
    deep: LineFit | None
    thickness_px: float | None
    fascicle_length_px: float | None
    fascicle_line_px: tuple[float, float, float, float] | None
    warnings: tuple[str, ...] = ()


def _band_to_line(band: Band, w: Working, rise: Rise) -> LineFit:
    xc = w.centre_x_px
    xcw = w.centre_x
    sx, sy = w.scale_x, w.scale_y
    yw = float(band.y_at(xcw))
    # curve in full pixels about the full-image centre: y = sum c_k (x - xc)^k
    curve: tuple[float, ...] = ()
    if len(band.curve) == 3:
        a, b, c = band.curve
        # work: y_w = a u^2 + b u + c with u = x_w - band.x_centre; x_w = (x - xc) sx + xcw
        d = xcw - band.x_centre
        a2 = a * sx * sx
        b2 = (2 * a * d + b) * sx
        c2 = a * d * d + b * d + c
        curve = (a2 / sy, b2 / sy, float(w.to_full_y(c2)))
    return line_fit(x_centre_px=xc, y_centre_px=float(w.to_full_y(yw)), slope=band.slope * sx / sy, rise=rise,
                    curve=curve, score=band.strength)


def insertion_warnings(fascicle_angle_rad: float, superficial: LineFit, deep: LineFit,
                       p: MeasureParams) -> list[str]:
    """Warnings for a fascicle length that rests on a near-parallel crossing with an aponeurosis.

    The representative fascicle's length is about ``d / sin(theta)`` for an insertion angle
    ``theta`` against an aponeurosis, so an angle error ``e`` moves it by ``e / tan(theta)``:
    below ``MeasureParams.length_min_insertion_deg`` a 1 deg error (the observers' own spread)
    moves it by more than a third. An insertion angle below zero means the fascicle is flatter
    than the aponeurosis it should end on, which it cannot insert into from inside the muscle.

    Parameters
    ----------
    fascicle_angle_rad : float
        Analysis frame, positive.
    superficial, deep : LineFit
        Angles in the analysis frame.
    p : MeasureParams

    Returns
    -------
    list of str
        One warning per aponeurosis met at too small an angle (empty when both are clear).

    Examples
    --------
    >>> from pennaview.measurement.result import Rise
    >>> sup = line_fit(x_centre_px=0, y_centre_px=0, slope=-math.tan(math.radians(6.2)), rise=Rise.RIGHT)
    >>> deep = line_fit(x_centre_px=0, y_centre_px=200, slope=0.0, rise=Rise.RIGHT)
    >>> insertion_warnings(math.radians(7.2), sup, deep, MeasureParams())[0][:60]
    'fascicle length ill-conditioned: the fascicle meets the supe'
    >>> insertion_warnings(math.radians(20.0), sup, deep, MeasureParams())
    []
    """
    out = []
    for name, line in (("superficial", superficial), ("deep", deep)):
        theta = math.degrees(fascicle_angle_rad - line.angle_rad)
        if theta >= p.length_min_insertion_deg:
            continue
        if theta <= 0:
            how = (f"the fascicle is flatter than the {name} aponeurosis ({theta:.1f} deg) and cannot insert "
                   f"into it")
        else:
            how = (f"the fascicle meets the {name} aponeurosis at only {theta:.1f} deg, so a 1 deg error moves "
                   f"the length by {100 * math.radians(1.0) / math.tan(math.radians(theta)):.0f} %")
        out.append(f"fascicle length ill-conditioned: {how} (check the aponeurosis lines on the overlay)")
    return out


def extrapolation_warnings(length_px: float, fascicle_angle_rad: float, region_width_px: float,
                           p: MeasureParams) -> list[str]:
    """A warning for a fascicle length extrapolated far beyond the region.

    The representative fascicle runs from one aponeurosis line to the other as a straight
    line; when its horizontal span exceeds ``MeasureParams.length_max_span`` region widths, most
    of it lies outside the image, where neither the fascicle's curvature nor the aponeuroses'
    course was seen.

    Parameters
    ----------
    length_px : float
        The fascicle length, full-image pixels.
    fascicle_angle_rad : float
        Analysis frame, positive.
    region_width_px : float
        The region's width, full-image pixels.
    p : MeasureParams

    Returns
    -------
    list of str
        Empty when the span is within the limit.

    Examples
    --------
    >>> extrapolation_warnings(4552.0, math.radians(17.4), 956.0, MeasureParams())[0][:58]
    'fascicle length extrapolated: the fascicle spans 4.5 times'
    >>> extrapolation_warnings(1200.0, math.radians(17.4), 956.0, MeasureParams())
    []
    """
    span = length_px * math.cos(fascicle_angle_rad) / max(region_width_px, 1.0)
    if span <= p.length_max_span:
        return []
    return [f"fascicle length extrapolated: the fascicle spans {span:.1f} times the region's width between "
            f"the aponeuroses, so most of its length lies outside the region (check the aponeurosis lines "
            f"on the overlay)"]


def derived_values(w: Working, pair: Pair, direction: Direction, orientation: Orientation,
                   p: MeasureParams) -> Derived:
    """Fascicle angle, aponeurosis lines, thickness and fascicle length as ``docs/design.md`` defines them.

    Parameters
    ----------
    w : Working
        Converts the working-pixel results to full-image pixels.
    pair : Pair
    direction : Direction
        Its ``rise`` sets the analysis frame.
    orientation : Orientation
    p : MeasureParams
        ``length_min_insertion_deg``: :func:`insertion_warnings`; ``length_max_span``:
        :func:`extrapolation_warnings`.

    Returns
    -------
    Derived
        Without a pair only the fascicle angle; without an angle no fascicle length.
    """
    warnings: list[str] = []
    angle = abs(w.angle_to_full(orientation.estimate.angle_rad)) if orientation.measured else None
    if angle is None:
        warnings.append("fascicle angle not measured: no oblique line-like texture in the region")
    if not pair.found:
        warnings.append("thickness, pennation angle and fascicle length need both aponeuroses: not measured")
        return Derived(angle, None, None, None, None, None, tuple(warnings))
    rise = direction.rise
    sup, deep = _band_to_line(pair.superficial, w, rise), _band_to_line(pair.deep, w, rise)
    thick = thickness_px(sup, deep, w.centre_x_px)
    length = fline = None
    if angle is not None:
        rep = representative_fascicle(sup, deep, fascicle_angle_rad=angle, rise=rise, x_px=w.centre_x_px)
        if rep is None:
            warnings.append("fascicle length not measured: the fascicle is parallel to an aponeurosis")
        else:
            length, fline = rep
            warnings += insertion_warnings(angle, sup, deep, p)
            warnings += extrapolation_warnings(length, angle, w.region.w, p)
    return Derived(angle, sup, deep, thick, length, fline, tuple(warnings))


# -- 9. confidence

#: The evidence features the quality is computed from, in ``MeasureParams.quality_weights`` order.
QUALITY_FEATURES = ("log_contrast", "opposite_ratio", "runner_up_ratio", "log_deep_prominence",
                    "inner_band_ratio", "log_band_area")

_REASONS = {
    "log_contrast": "weak one-sided fascicle texture (spectral contrast {contrast:.2f})",
    "opposite_ratio": "the other fascicle direction is {opposite}",
    "runner_up_ratio": "another fascicle orientation is {runner}",
    "log_deep_prominence": "the deep aponeurosis barely stands out from the muscle's texture",
    "inner_band_ratio": "a band inside the muscle is nearly as bright as the superficial aponeurosis "
                        "(the aponeurosis pair may be wrong)",
    "log_band_area": "little muscle texture to measure (a small or thin band)",
}
# a band within this share of the height of a chosen line is that line's own band
_OWN_BAND_FRAC = 0.05


def _strength_words(ratio: float) -> str:
    """How strong a rival peak is against the chosen one, in words."""
    return "stronger than the chosen one" if ratio > 1.0 else f"{100 * ratio:.0f} % as strong as the chosen one"


@dataclass(frozen=True)
class Confidence:
    """How much to trust a result (:func:`confidence`).

    Attributes
    ----------
    quality : float
        The estimated probability, 0..1, that the result is not a gross error; 0 when no angle
        was measured.
    features : dict of str to float
        The evidence features it was computed from, keyed by :data:`QUALITY_FEATURES`; empty
        when no angle was measured.
    warnings : tuple of str
        A contradicted or uncertain direction, and a doubtful result with its likely reasons.
    """

    quality: float
    features: dict
    warnings: tuple[str, ...] = ()


def _below(q: float) -> str:
    """``q`` to two decimals, rounded down: a quality under the warning's threshold never reads
    as the threshold itself (0.8497 as 0.84, not 0.85).

    Examples
    --------
    >>> _below(0.8497), _below(0.85), _below(0.29)
    ('0.84', '0.85', '0.29')
    """
    return f"{math.floor(q * 100 + 1e-9) / 100:.2f}"


def _inner_band_ratio(bands: Bands, pair: Pair, rows: int) -> float:
    """The strongest bright band well inside the pair over the superficial aponeurosis's band."""
    if not pair.found:
        return 0.0
    near = _OWN_BAND_FRAC * rows
    sy, dy = pair.superficial.y_centre, pair.deep.y_centre
    own = [b.strength for b in bands.bright if abs(b.y_centre - sy) <= near]
    ref = max(own) if own else min(b.strength for b in bands.bright)
    inside = [b.strength for b in bands.bright if sy + near < b.y_centre < dy - near]
    return max(inside) / max(ref, 1e-12) if inside else 0.0


def confidence(orientation: Orientation, pair: Pair, bands: Bands, mask: np.ndarray, direction: Direction,
               p: MeasureParams) -> Confidence:
    """How much to trust the result: the estimated probability that it is not a gross error.

    ``quality = 1 / (1 + exp(-(b0 + sum_i b_i f_i)))`` over the scale-free evidence features
    :data:`QUALITY_FEATURES`: the band spectrum's one-sided contrast (log), the other
    direction's and the best other orientation's contrast relative to it, the deep
    aponeurosis's prominence (log), the brightest band inside the muscle relative to the
    superficial aponeurosis's, and the band's area in working pixels (log). The weights
    ``MeasureParams.quality_weights`` were fitted (logistic regression) to whether each result
    on ``us-labelled`` and ``us-masks`` was a gross error: fascicle angle more than 5 deg off,
    the wrong direction, or thickness more than 15 % off. Below ``warn_quality`` a warning says
    so and names the one or two features furthest below a typical good result
    (``MeasureParams.quality_typical``).

    Parameters
    ----------
    orientation : Orientation
    pair : Pair
    bands : Bands
    mask : ndarray of bool, shape (rows, cols)
        The muscle band (:func:`muscle_window`): its area is a feature.
    direction : Direction
    p : MeasureParams

    Returns
    -------
    Confidence
    """
    est = orientation.estimate
    warnings = []
    if direction.contradicted:
        other = "left" if direction.sign > 0 else "right"
        if direction.source == "loop":
            warnings.append(f"this frame's fascicles look as if they rise to the {other}, against the "
                            f"direction decided for the loop")
        else:
            warnings.append(f"the fascicles look as if they rise to the {other}, against the given direction: "
                            "check `rise`")
    if not orientation.measured:
        return Confidence(0.0, {}, tuple(warnings))
    c = max(est.direction_margin, 1e-3)
    typical = dict(zip(QUALITY_FEATURES, p.quality_typical, strict=True))
    f = {
        "log_contrast": math.log(c),
        "opposite_ratio": est.opposite_contrast / c,
        "runner_up_ratio": est.runner_up_contrast / c,
        # without a pair nothing rests on an aponeurosis: the typical values (no contribution)
        "log_deep_prominence": math.log(pair.deep.prominence) if pair.found else typical["log_deep_prominence"],
        "inner_band_ratio": _inner_band_ratio(bands, pair, mask.shape[0]) if pair.found else typical["inner_band_ratio"],
        "log_band_area": math.log(max(float(mask.sum()), 1.0)),
    }
    b0, *b = p.quality_weights
    z = b0 + sum(bi * f[k] for bi, k in zip(b, QUALITY_FEATURES, strict=True))
    q = 1.0 / (1.0 + math.exp(-z))
    ambiguous = f["opposite_ratio"] >= p.ambiguous_direction_ratio
    if direction.source == "detected" and (ambiguous or direction.set_aside):
        # two oblique textures leaning opposite ways about equally: which is the muscle's is not
        # decidable from the spectrum (tilted septa against steep fascicles, two muscles); or the
        # stronger one ran along an aponeurosis and was set aside, a judgement worth checking
        q = min(q, p.warn_quality * (1 - 1e-6))
        if direction.set_aside:
            warnings.append("direction uncertain: stronger lines leaning the other way run along an aponeurosis "
                            "and were set aside as not fascicles (give `rise` if you know it)")
        else:
            warnings.append(f"direction uncertain: lines leaning the other way are "
                            f"{_strength_words(f['opposite_ratio'])} (give `rise` if you know it)")
    if q < p.warn_quality:
        cost = {k: bi * (f[k] - typical[k]) for bi, k in zip(b, QUALITY_FEATURES, strict=True)}
        if est.runner_up_contrast == est.opposite_contrast or warnings:
            cost.pop("runner_up_ratio")  # the same peak as the other direction: told once
        worst = [k for k in sorted(cost, key=cost.get) if cost[k] < 0][:2]
        values = dict(contrast=est.direction_margin, opposite=_strength_words(f["opposite_ratio"]),
                      runner=_strength_words(f["runner_up_ratio"]))
        why = ", ".join(_REASONS[k].format(**values) for k in worst) or "weak evidence"
        warnings.append(f"likely wrong (quality {_below(q)}): {why} (check the overlay)")
    return Confidence(q, f, tuple(warnings))


# |log| of a contrast ratio beyond this is no more telling (one side has no peak at all)
_EVIDENCE_CLIP = 3.0


def direction_evidence(orientation: Orientation, direction: Direction) -> float:
    """How clearly the band leans the chosen way: ``log(contrast / opposite contrast)``.

    Clipped to ``+-3``; negative when the other direction's one-sided texture is the stronger,
    ``-3`` when the chosen direction has no peak at all and the spectrum decisively leans the
    other way, NaN when nothing was measured. A cine loop sums it over frames to decide its one
    direction (:mod:`pennaview.cine.direction`).

    Parameters
    ----------
    orientation : Orientation
    direction : Direction
        The chosen direction; its ``contradicted`` counts when nothing was measured.

    Returns
    -------
    float
        In ``-3 .. 3``, or NaN.

    Examples
    --------
    >>> from pennaview.detection.spectral import SpectralOrientation
    >>> est = SpectralOrientation(0.3, 1.0, 0.6, np.zeros(0), np.zeros(0), opposite_contrast=0.2)
    >>> round(direction_evidence(Orientation(est), Direction(1, "loop")), 4)  # log(0.6 / 0.2)
    1.0986
    """
    est = orientation.estimate
    if not orientation.measured:
        return -_EVIDENCE_CLIP if direction.contradicted else math.nan
    ratio = max(est.direction_margin, 1e-6) / max(est.opposite_contrast, 1e-6)
    return float(np.clip(math.log(ratio), -_EVIDENCE_CLIP, _EVIDENCE_CLIP))
