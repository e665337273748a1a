"""The tunables of :func:`pennaview.measurement.measure`: one frozen default set for every device."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields

__all__ = ["MeasureParams"]

_INF = math.inf
# Ranges (low, high, low included, high included) of the fields that are not simply positive
# (every int field counts or sizes something; every other float field is a positive scale).
_UNIT = (0.0, 1.0, True, True)
_RANGES = {
    "apo_max_angle_deg": (0.0, 90.0, False, False),
    "apo_angle_step_deg": (0.0, 90.0, False, False),
    "fas_min_angle_deg": (0.0, 90.0, True, False),
    "fas_max_angle_deg": (0.0, 90.0, False, False),
    "fallback_angle_deg": (0.0, 90.0, False, False),
    "length_min_insertion_deg": (-90.0, 90.0, False, False),  # below 0: never warned
    "septum_continue_angle_deg": (0.0, 90.0, False, True),
    "fas_r_lo": (0.0, 0.5, False, True),  # cycles per pixel: up to Nyquist
    "fas_r_hi": (0.0, 0.5, False, True),
    "fas_tie_ratio": (0.0, 1.0, False, True),
    "fas_lobe_frac": (0.0, 1.0, True, False),
    "pair_tau": (0.0, _INF, True, False),
    "pair_band_weight": (0.0, _INF, True, False),
    "pair_margin_work_px": (0.0, _INF, True, False),
    "min_texture": (0.0, _INF, True, False),
    **{name: _UNIT for name in ("apo_min_separation_frac", "min_thickness_frac", "apo_outer_opposite_frac",
                                "apo_edge_reach_frac", "apo_edge_level", "pair_upper_rel_score",
                                "septum_continue_margin",
                                "prior_reach_frac", "pre_margin_frac", "pre_band_frac", "layer_min_frac",
                                "layer_min_margin", "layer_rel_score", "fas_margin_frac",
                                "direction_override_margin", "ambiguous_direction_ratio", "warn_quality",
                                "along_aponeurosis_frac")},
}
_ORDERED = (("fas_min_angle_deg", "fas_max_angle_deg"), ("fas_r_lo", "fas_r_hi"),
            ("apo_sigma_y_work_px", "skin_reach_work_px"))


def _interval(lo: float, hi: float, lo_in: bool, hi_in: bool) -> str:
    if hi == _INF:
        return "be a number >= 0" if lo_in else "be a positive number"
    return f"lie in {'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}"


@dataclass(frozen=True)
class MeasureParams:
    """Every tunable of the measurement, with its unit in its name.

    One default set serves every data set (the benchmark and the real-data test use it as is).
    Sizes in ``*_work_px`` are at the reduced working resolution, whose longer side is
    ``work_size_px``; fractions are of the region's or the muscle's height (working rows);
    ``*_deg`` are degrees. The comments in the source give each value's reasons.

    Attributes
    ----------
    work_size_px : int
        The region is area-averaged (never enlarged) so its longer side is this long.
    apo_sigma_x_work_px, apo_sigma_y_work_px : float
        Blur along and across the bands of the horizontal-ridge filter.
    apo_max_angle_deg, apo_angle_step_deg : float
        Band angles tried by the line search: ``-max .. +max`` in these steps.
    apo_strips : int
        Vertical strips of the band profiles.
    apo_candidates : int
        At most this many bright-band candidates.
    apo_min_separation_frac : float
        Least distance between two candidates (at least 2 working pixels).
    min_thickness_frac : float
        Least distance between the paired lines (half of it once they are refined).
    apo_min_prominence : float
        A band qualifies as an aponeurosis when its line score is at least this many times the
        region's median line score.
    skin_reach_work_px : float
        In a region that begins at the top of the ultrasound field, a bright band centred at most
        this far below its top is the skin, taken for the superficial aponeurosis only when no pair is
        found without it (elsewhere: ``apo_sigma_y_work_px``, where the region's border cuts it;
        so more than that).
    apo_outer_rel_prominence, apo_outer_opposite_frac : float
        A band this many times as prominent as a chosen line, beyond it, replaces it, unless
        the layer between has mean fascicle evidence below ``-apo_outer_opposite_frac`` of a
        typical muscle row's (fascicles of the other sign: another muscle).
    septum_continue_margin, septum_continue_angle_deg : float
        The deep line moves down to the next deep candidate, and the superficial line up to the
        next bright band, while the layer between shows the muscle's own fascicles: a one-sided
        spectral peak of the pair's sign with at least this direction margin (0..1) and
        ``layer_min_sharpness``, within this many degrees of the muscle's angle
        (:func:`pennaview.measurement.stages.aponeurosis_pair`).
    apo_search_work_px : float
        Per-strip peak search about the superficial line when refining it.
    apo_edge_reach_frac, apo_edge_level : float
        The superficial line moves to its band's muscle-side edge, looked for within this
        share of the thickness, at this level between the muscle's (0) and the band's (1)
        brightness.
    apo_edge_sigma_y_work_px : float
        Blur across the bands of the image the edge is found on.
    apo_centroid_half_work_px : int
        Half-width of the background-corrected intensity centroid that places a band.
    pair_tau, pair_band_weight : float
        Choosing the pair: a row's cost as a share of a typical muscle row's evidence, and
        the weight of the bands' strength (:func:`pennaview.detection.muscle.choose_pair`).
    pair_upper_rel_score : float
        A muscle above the best pair wins when it scores at least this share of the best.
    deep_step_candidates : int
        At most this many dark-above/bright-below step candidates for the deep aponeurosis.
    deep_step_search_work_px : float
        Per-strip peak search about the deep line when refining it.
    evidence_length_work_px : int
        Length of the line pieces the oblique fascicle evidence is integrated over.
    pair_margin_work_px : float
        Rows next to each line left out of the pair's evidence; a pair chosen beside a layer
        that is no muscle shares at most this many rows with it
        (:func:`pennaview.measurement.stages.pair_beside_lamination`).
    prior_reach_frac : float
        A cine frame keeps the band candidates within this share of the height of the
        previous frame's lines.
    pre_margin_frac : float
        Rows left out at the top and bottom of the region for the first orientation (and the
        window when there is no pair).
    pre_band_frac : float
        Strong bands are at least this strong relative to the strongest.
    layer_min_frac, layer_min_margin, layer_min_sharpness : float
        A layer between strong bands gives the first orientation when its area is this share
        of the region's (its mean height this share of the rows) and its spectral peak has this
        direction margin (0..1) and sharpness.
    layer_rel_score : float
        The uppermost such layer scoring at least this share of the best one's wins.
    pre_band_halfwidth_work_px : float
        Half-width about a strong band left out of the layers.
    fallback_angle_deg : float
        The evidence's angle when the region has no oblique texture at all.
    fas_sigma_work_px : float
        Scale of the fascicle ridge filter (the Hessian).
    fas_margin_frac : float
        Share of the thickness left out of the muscle band at each aponeurosis.
    fas_min_angle_deg, fas_max_angle_deg : float
        Range of the fascicle angle's magnitude searched, working pixels.
    fas_r_lo, fas_r_hi : float
        Radial band of spatial frequencies of the spectra, cycles per working pixel.
    fas_bin_deg, fas_smooth_deg, fas_refine_half_deg : float
        Angle bin width, smoothing of the angular profiles and half-width of the refinement
        (:func:`pennaview.detection.spectral.spectral_orientation`).
    window_sigma_work_px : float
        Blur of the apodised windows' edges.
    min_band_area_work_px : int
        A muscle band smaller than this (working pixels) once its margins are left out is
        taken whole, margins included.
    fas_lobe_frac : float
        In ``[0, 1)``: the fascicle angle is the mean over the spectral peak's lobe, the
        contiguous angles whose one-sided power stays above this share of the peak's.
    fas_compensate_psf : bool
        Divide the point-spread function's lateral excess blur, measured from the speckle, out
        of the muscle band's spectrum before placing the angle.
    fas_tie_ratio : float
        In ``(0, 1]``: spectral peaks of the winning sign with at least this share of the best
        contrast are a tie, won by one with more than ``1 / fas_tie_ratio`` times the best's
        one-sided power over its lobe (at ``fas_lobe_frac`` of its peak; 1: the best contrast
        alone).
    contrast_sigma_work_px : float
        Neighbourhood of the local contrast normalisation before the spectra and the evidence.
    min_texture : float
        A region whose contrast-normalised image has a smaller standard deviation is blank.
    direction_override_margin : float
        The band's spectral contrast (0..1) from which it overrides the pair's or the previous
        frame's direction, and contradicts a given one; a pair chosen beside a layer that is no
        muscle needs it too.
    ambiguous_direction_ratio : float
        Lines leaning the other way at this share of the chosen direction's contrast make a
        detected direction uncertain (warned, quality capped below ``warn_quality``).
    along_aponeurosis_frac : float
        Lines whose slope differs from an aponeurosis's by less than this share of their own run
        along it; such a peak does not overrule the pair's direction when that direction has a
        decisive peak crossing the muscle (:func:`pennaview.measurement.stages.fascicle_direction`),
        does not carry the superficial line up past a band (``septum_continue_*``), and makes a
        layer whose own peak runs so no muscle, giving way to the pair beside it
        (:func:`pennaview.measurement.stages.pair_beside_lamination`).
    quality_weights : tuple of float
        The quality's logistic intercept, then one weight per feature of
        :data:`pennaview.measurement.stages.QUALITY_FEATURES` (7 values).
    quality_typical : tuple of float
        Each feature's value for a typical good result (6 values), from which a warning's
        reasons are told.
    warn_quality : float
        Below this quality (0..1) the result carries a "likely wrong" warning.
    length_min_insertion_deg : float
        A fascicle meeting an aponeurosis at less than this angle gets a warning that its
        length is ill-conditioned.
    length_max_span : float
        A fascicle whose horizontal span between the aponeuroses exceeds this many region widths
        gets a warning that its length is extrapolated far beyond the region.

    Raises
    ------
    ValueError
        A field out of its range, naming it: counts and sizes must be positive integers, every
        other number finite, fractions (``*_frac``, shares, margins, ``warn_quality``) in
        ``[0, 1]``, angles in ``(0, 90)`` deg with ``fas_min_angle_deg < fas_max_angle_deg``,
        ``fas_r_lo < fas_r_hi <= 0.5``, ``apo_sigma_y_work_px < skin_reach_work_px``; or
        ``quality_weights``/``quality_typical`` of the wrong length.

    Examples
    --------
    >>> MeasureParams().work_size_px
    256
    >>> MeasureParams(work_size_px=192).work_size_px
    192
    >>> MeasureParams(work_size_px=0)
    Traceback (most recent call last):
    ...
    ValueError: `work_size_px` must be a positive integer, got 0
    >>> MeasureParams(fas_max_angle_deg=float("nan"))
    Traceback (most recent call last):
    ...
    ValueError: `fas_max_angle_deg` must lie in (0, 90), got nan
    """

    # working resolution: the region is resized (INTER_AREA) so its longer side is this long
    work_size_px: int = 256
    # aponeuroses: horizontal-ridge filter scales and the near-horizontal line search
    apo_sigma_x_work_px: float = 6.0
    apo_sigma_y_work_px: float = 2.0
    apo_max_angle_deg: float = 12.0
    apo_angle_step_deg: float = 1.0
    apo_strips: int = 16
    apo_candidates: int = 8
    apo_min_separation_frac: float = 0.05
    min_thickness_frac: float = 0.2
    # an aponeurosis is a continuous band far brighter along its line than a line through the
    # muscle's own texture: its line score must be this many times the region's median line
    # score (inside a muscle the strongest bands reach 1.5-2.5 times, aponeuroses 4-30 times)
    apo_min_prominence: float = 2.5
    # a region that begins at the top of the field begins under the probe: a bright band centred
    # within the ridge filter's whole reach (3 sigma across, inclusive) of its top is the skin's
    # echo, a superficial candidate only when no pair is found without it
    skin_reach_work_px: float = 6.0
    # ... and an aponeurosis bounding the muscle stands out far more than a septum inside it: a
    # band this many times as prominent beyond a chosen line replaces it, unless the layer between
    # holds fascicles of the other sign (mean evidence below this share of a typical muscle row's,
    # negated: another muscle). With both lines moving past septa (the septum rule below), the
    # lines it is asked about are mostly those whose last layer was too thin to judge. At 3 / 2.5 /
    # 2.2 / 2 times, us-masks thickness MAE 8.2 / 6.8 / 5.7 / 5.2 px, but vl-ge-logiq's where the
    # observers measured it 7.9 / 7.9 / 8.4 / 10.7 px (a band beyond its deep aponeurosis then
    # wins): 2.5 (grown up to the skin 9.7 -> 8.9 px, grown down 30 % 9.2 -> 7.4, the whole field
    # 19.2 -> 19.9)
    apo_outer_rel_prominence: float = 2.5
    apo_outer_opposite_frac: float = 0.3
    # ... and a band with the muscle's own fascicles beyond it is a septum inside the muscle, not
    # its aponeurosis: the fascicles insert on the aponeuroses, so none of them continue beyond
    # them. Beyond a septum the same fascicle field goes on: the same sign, a clear one-sided peak
    # (margin, sharpness) and an angle within a few degrees (a muscle's fascicles vary by that
    # much across its depth; another muscle differs in sign or angle, fat has no clear peak). On
    # us-masks, thickness MAE 9.9 -> 8.9 px for the deep line (800x652: 28.9 -> 24.4; margins
    # 0.3-0.5 and angles 5-90 deg give 8.7-9.1 px), 8.8 -> 8.2 px for the superficial line too (going
    # up, a peak along the layer's bounding lines stops it: above a muscle lie skin and fat, whose
    # only clear one-sided texture is a tilted band's own edge)
    septum_continue_margin: float = 0.4
    septum_continue_angle_deg: float = 5.0
    # per-strip peak search about a candidate line when refining it
    apo_search_work_px: float = 4.0
    # the superficial line is moved to its band's muscle-side edge (where observers draw it),
    # looked for within this share of the thickness
    apo_edge_reach_frac: float = 0.12
    # ... at this level between the muscle's (0) and the band's (1) brightness
    apo_edge_level: float = 0.5
    apo_edge_sigma_y_work_px: float = 0.7
    # half-width of the background-corrected intensity centroid that places a band (the ridge
    # filter's peak is pushed away from the brighter side of a band on an uneven background)
    apo_centroid_half_work_px: int = 5
    # choosing the pair: a row's cost as a share of a typical muscle row's evidence, the weight
    # of the bands' strength
    pair_tau: float = 0.15
    pair_band_weight: float = 0.1
    # ... and a muscle above the best pair wins when it scores at least this share of the best
    pair_upper_rel_score: float = 0.8
    # deep aponeurosis candidates: the strongest long dark-above/bright-below steps (the upper,
    # muscle-side edge of a deep aponeurosis that is often a wide diffuse bright zone, where the
    # observers draw it) instead of the bright bands' centres; how many, and the per-strip
    # search about the chosen one when refining it
    deep_step_candidates: int = 6
    deep_step_search_work_px: float = 6.0
    evidence_length_work_px: int = 31
    pair_margin_work_px: float = 4.0
    # a cine frame keeps the band candidates within this share of the height of the previous
    # frame's lines (a muscle moves less than that between frames)
    prior_reach_frac: float = 0.15
    # first orientation estimate: rows left out at the top and bottom of the region
    pre_margin_frac: float = 0.1
    # ... and bands at least this strong (relative to the strongest) with this half-width
    pre_band_frac: float = 0.2
    # a layer between strong bands decides the first orientation when its own area is this share
    # of the region's (its mean height this share of the rows: a layer between tilted lines fills
    # only part of its bounding rows) and its spectral peak this clear (direction margin 0..1,
    # sharpness over floor)
    layer_min_frac: float = 0.08
    layer_min_margin: float = 0.6
    layer_min_sharpness: float = 3.0
    layer_rel_score: float = 0.8
    pre_band_halfwidth_work_px: float = 6.0
    # the evidence's angle when a region has no oblique texture at all (a typical pennation)
    fallback_angle_deg: float = 15.0
    # fascicles: ridge scale, band margin, orientation range, spectral Hough
    fas_sigma_work_px: float = 1.5
    fas_margin_frac: float = 0.08
    fas_min_angle_deg: float = 3.0
    fas_max_angle_deg: float = 75.0
    fas_r_lo: float = 0.04
    fas_r_hi: float = 0.35
    fas_bin_deg: float = 0.25
    fas_smooth_deg: float = 1.0
    fas_refine_half_deg: float = 3.0
    window_sigma_work_px: float = 4.0
    # a muscle band smaller than this (working pixels) once its margins are left out is taken
    # whole, margins included
    min_band_area_work_px: int = 50
    # divide the point-spread function's lateral excess blur (measured from the speckle) out of
    # the muscle band's spectrum before placing the angle, letting the peak move this far
    # the fascicle angle is the mean over the spectral peak's whole lobe: the contiguous angles
    # whose one-sided power stays above this share of the peak's. Fascicles across a muscle
    # differ by several degrees (curvature, regional architecture), so their spoke is a broad or
    # double lobe; a peak alone jumps between its humps as the image changes slightly (seen on
    # real images steepened frame by frame), the lobe's mean does not. 0.6: the lobe's upper part,
    # so that humps joined by a shallow dip merge but separate structures do not: at half height
    # (0.5) a wide field of view merged the muscle's fascicles with other tissue, and stretching
    # the image (which parts them) moved the angle (us-single, stretched x2: 2.3 deg against 1.2).
    fas_lobe_frac: float = 0.6
    fas_compensate_psf: bool = True
    # spectral peaks of one sign whose contrast is within this share of the best are a tie, won
    # by one with clearly more one-sided power over its lobe (beyond the same ratio: the lobe's
    # total stays when the view widens or narrows it, its peak's power per degree does not). On
    # the real images, moving the region's sides by up to 12 px moves the ratio of the two best
    # peaks' contrasts by 7 % (median) and 15 % (75th percentile): closer contrasts are not
    # ordered by the image, and taking the higher one made the angle jump between a muscle's
    # fascicle lobe and a sparse, steeper texture (9.6 and 31.2 deg for the region moved by 3 px)
    fas_tie_ratio: float = 0.85
    # local contrast normalisation before the spectra and the evidence: equalises depth
    # attenuation and keeps a few bright septa from outweighing a muscle's texture
    contrast_sigma_work_px: float = 8.0
    # a region whose contrast-normalised image varies less than this is blank (unit scale where
    # there is texture; rounding noise of about 1e-4 where there is none)
    min_texture: float = 0.05
    # the band's spectrum overrides the pair's or the previous frame's direction only with at
    # least this contrast (0..1), and contradicts a given direction from this contrast on
    direction_override_margin: float = 0.3
    # lines leaning the other way at this share of the chosen direction's spectral contrast make
    # the direction undecidable (warned; on the real sets 4 good results and 4 gross errors reach it)
    ambiguous_direction_ratio: float = 0.8
    # fascicles cross the muscle from one aponeurosis to the other, so a spectral peak running
    # nearly along one of them (its slope within half its own of the line's: 6 deg against an
    # aponeurosis at 4 deg) is the aponeurosis's lamination or a septum lying on it. It does not
    # overrule the pair's direction when that direction has a decisive peak of its own that crosses
    # the muscle. Slopes, not angles, so that a vertical stretch keeps the test. On us-masks:
    # fascicle angle MAE 1.59 -> 1.50 deg, wrong directions 2 -> 1; 0.35 changes almost nothing,
    # 0.6 the same as 0.5
    along_aponeurosis_frac: float = 0.5
    # quality: a logistic function of the evidence features (``stages.QUALITY_FEATURES``):
    # intercept, then one weight per feature; fitted to whether each result on us-labelled and
    # us-masks (599 images) was a gross error (angle > 5 deg off, wrong direction, thickness
    # > 15 % off), ``scripts/calibrate_quality.py``; the feature values of a typical good result
    # (their medians), from which a warning's reasons are told
    quality_weights: tuple[float, ...] = (-13.4, 0.318, -0.589, -0.985, 0.505, -1.52, 1.64)
    quality_typical: tuple[float, ...] = (-0.482, 0.196, 0.593, 2.59, 0.273, 9.86)
    # below this quality the result is likely wrong and says so: this warning alone reaches 61 %
    # of the gross errors and 10 % of the good results on the two sets (cross-validated, leaving
    # out one of the six groups at a time: 39 % and 12 %)
    warn_quality: float = 0.85
    # the fascicle length is about d / sin(theta) for an insertion angle theta against an
    # aponeurosis, so a 1 deg angle error (the observers' own spread) moves it by
    # 1 deg / tan(theta): more than a third below 3 deg, where the length is ill-conditioned (on
    # the real sets 21 of 600 results, 16 of them already warned for other reasons)
    length_min_insertion_deg: float = 3.0
    # a fascicle spanning more than three region widths between the aponeuroses lies mostly
    # outside the image: its length extends the visible third as a straight line, where real
    # fascicles curve and the aponeuroses need not stay straight (on the real sets 24 of 600
    # results, 14 of them already warned; the fascicles of 472 span more than one width)
    length_max_span: float = 3.0

    def __post_init__(self) -> None:
        # every field checked here, so that a bad value is named, not found later as "aponeuroses
        # not found": bools are bools, ints positive integers, floats finite and in their range
        for f in fields(self):
            v = getattr(self, f.name)
            if f.type == "bool":
                if not isinstance(v, bool):
                    raise ValueError(f"`{f.name}` must be True or False, got {v!r}")
            elif f.type == "int":
                if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v <= 0:
                    raise ValueError(f"`{f.name}` must be a positive integer, got {v!r}")
            elif f.type == "float":
                lo, hi, lo_in, hi_in = _RANGES.get(f.name, (0.0, _INF, False, False))
                ok = (isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)
                      and (lo <= v if lo_in else lo < v) and (v <= hi if hi_in else v < hi))
                if not ok:
                    raise ValueError(f"`{f.name}` must {_interval(lo, hi, lo_in, hi_in)}, got {v!r}")
            else:
                # a sequence of numbers (a tuple, a list, a 1-D array), kept as a tuple of floats
                try:
                    seq = tuple(float(x) for x in v if not isinstance(x, bool))
                    ok = len(seq) == len(v) and all(math.isfinite(x) for x in seq)
                except (TypeError, ValueError):
                    ok = False
                if isinstance(v, (str, bytes)) or not ok:
                    raise ValueError(f"`{f.name}` must be a sequence of finite numbers, got {v!r}")
                object.__setattr__(self, f.name, seq)
        for a, b in _ORDERED:
            if getattr(self, a) >= getattr(self, b):
                raise ValueError(f"`{a}` must be below `{b}`, got {getattr(self, a)!r} and {getattr(self, b)!r}")
        # one weight per quality feature (measurement.stages.QUALITY_FEATURES) plus the intercept
        n = 6
        if len(self.quality_weights) != n + 1 or len(self.quality_typical) != n:
            raise ValueError(f"`quality_weights` needs {n + 1} values (the intercept, then one per quality "
                             f"feature) and `quality_typical` {n}; got {len(self.quality_weights)} and "
                             f"{len(self.quality_typical)}")
