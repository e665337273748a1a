"""Measure one B-mode image: aponeuroses, fascicle angle and direction, thickness, fascicle length.

Pipeline (all at a reduced working resolution, OpenCV primitives and FFTs, milliseconds a frame):

1. crop the region and resize it (area averaging) so its longer side is ``work_size_px``;
2. aponeurosis candidates: a horizontal-ridge filter at a coarse scale, strip profiles and a
   small near-horizontal line Hough scored by a low quantile across the strips (a band must be
   bright across most of the width); for the deep aponeurosis the same search over the
   profiles' downward derivative: long dark-above/bright-below steps, the muscle-side edge of a
   deep aponeurosis that is often a wide diffuse bright zone with more bands beneath;
3. a first fascicle orientation: the spectral Hough (``detection.spectral``) of the layers
   between strong bands, on a contrast-normalised image; the uppermost convincing layer wins
   (the superficial muscle is the one imaged), the whole region when none convinces; only its
   magnitude is used (the direction is decided by the pair and the muscle band);
4. the superficial/deep pair and the direction together: the superficial band and deep edge
   enclosing the most sign-consistent fascicle evidence (Hessian ridge response at +angle
   minus -angle, integrated along the fascicle direction), either sign, on one scale for both,
   each row costing a share; the chosen lines get sub-pixel per-strip peaks and a Huber line
   fit, and the superficial line is moved to its band's muscle-side edge;
5. the fascicle angle and direction: the spectral Hough over the muscle band between the
   aponeuroses (power-spectrum angular profile, grid-density normalised, sub-bin refined);
6. derived values per ``DESIGN.md`` and a quality score from the evidence.

A ``prior`` (the previous cine frame) fixes the direction, seeds the angle and keeps the
aponeurosis search near its lines.
"""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np

from pennaview.detection.aponeurosis import Band, band_candidates, inner_edge, refine_band, strip_profiles
from pennaview.detection.fascicle import fascicle_segments, hessian, line_integral, oriented_ridge
from pennaview.detection.field import find_ultrasound_field
from pennaview.detection.muscle import choose_pair
from pennaview.detection.ridge import horizontal_ridges, local_contrast, to_working
from pennaview.detection.spectral import apodised_window, spectral_orientation
from pennaview.measurement.geometry import line_fit, representative_fascicle, thickness_px
from pennaview.measurement.params import MeasureParams
from pennaview.measurement.result import LineFit, Measurement, Rise
from pennaview.types import Roi

__all__ = ["measure"]

_DEFAULT = MeasureParams()


def _default_roi(pixels: np.ndarray) -> Roi:
    if min(pixels.shape) < 2:
        # no field to find (the finder refuses such arrays): the whole image, so that
        # ``Roi.validate`` reports it as empty or too small like any other region
        return Roi.full(pixels.shape)
    return find_ultrasound_field(pixels)


def measure(
    pixels: np.ndarray,
    *,
    roi: Roi | None = None,
    mm_per_px: float | None = None,
    prior: Measurement | None = None,
    params: MeasureParams = _DEFAULT,
    segments: bool = True,
) -> Measurement:
    """Measure fascicle angle, aponeuroses, thickness and fascicle length in one image.

    Parameters
    ----------
    pixels : ndarray, shape (rows, cols)
        Grey levels, float 0..1 (as ``pennaview.io.convert.to_grey`` gives).
    roi : Roi, optional
        Region to analyse; default: the ultrasound field found automatically
        (``detection.field.find_ultrasound_field``: the whole image when no field stands out).
    mm_per_px : float, optional
        Pixel size; when given, the ``*_mm`` values are filled.
    prior : Measurement, optional
        The previous frame's result in a cine loop: narrows the aponeurosis search and fixes
        the direction unless the evidence clearly disagrees.
    params : MeasureParams
        Tunables; the defaults serve every data set.
    segments : bool
        Detect the fascicle segments drawn on overlays (``segments_px``). They cost an extra
        ridge filter and a line Hough per call and nothing else reads them: pass False when
        no overlay is drawn (cine loops, batches); ``segments_px`` is then empty, shape (0, 4),
        and every other field is the same.

    Returns
    -------
    Measurement
        Never raises for weak evidence: unmeasurable values are None, with warnings.

    Raises
    ------
    RoiError
        ``roi`` is empty or outside the image.
    ValueError
        ``pixels`` is not a 2-D array or ``mm_per_px`` is not positive.

    Examples
    --------
    >>> from pennaview.phantom import make_phantom
    >>> ph = make_phantom(fascicle_angle_deg=20.0, seed=1)
    >>> m = measure(ph.pixels)
    >>> abs(math.degrees(m.fascicle_angle_rad) - 20.0) < 0.5, m.fascicles_rise.value
    (True, 'right')
    """
    arr = np.asarray(pixels)
    if arr.ndim != 2:
        raise ValueError(f"`pixels` must be a 2-D grey image, got an array of shape {arr.shape}")
    if mm_per_px is not None and not (math.isfinite(mm_per_px) and mm_per_px > 0):
        raise ValueError(f"`mm_per_px` must be a positive number, got {mm_per_px!r}")
    region = (roi if roi is not None else _default_roi(arr)).validate(arr.shape)
    crop = arr[region.slices]
    if crop.dtype != np.float32:
        crop = crop.astype(np.float32)
    return _measure_region(crop, region, mm_per_px, prior, params, segments)


def _to_full_x(xw: np.ndarray | float, sx: float, region: Roi) -> np.ndarray | float:
    return (np.asarray(xw, dtype=float) + 0.5) / sx - 0.5 + region.x


def _to_full_y(yw: np.ndarray | float, sy: float, region: Roi) -> np.ndarray | float:
    return (np.asarray(yw, dtype=float) + 0.5) / sy - 0.5 + region.y


def _to_work_x(x_px: float, sx: float, region: Roi) -> float:
    """Inverse of :func:`_to_full_x`: a full-image ``x`` in working pixels."""
    return (x_px - region.x + 0.5) * sx - 0.5


def _to_work_y(y_px: float, sy: float, region: Roi) -> float:
    """Inverse of :func:`_to_full_y`: a full-image ``y`` in working pixels."""
    return (y_px - region.y + 0.5) * sy - 0.5


def _centre_x(region: Roi) -> float:
    """The region's horizontal centre in full-image pixels, where thickness is measured."""
    return region.x + 0.5 * (region.w - 1)


def _band_to_line(band: Band, sx: float, sy: float, region: Roi, rise: Rise) -> LineFit:
    xc = _centre_x(region)
    xcw = _to_work_x(xc, sx, region)
    yw = float(band.y_at(xcw))
    slope = band.slope * sx / sy
    # curve in full pixels about the full-image centre: y = sum c_k (x - xc)^k
    curve: tuple[float, ...] = ()
    if len(band.curve) == 3:
        a, b, c = band.curve
        # work: y_w = a u^2 + b u + c with u = x_w - band.x_centre; x_w = (x - xc) sx + xcw
        d = xcw - band.x_centre
        a2 = a * sx * sx
        b2 = (2 * a * d + b) * sx
        c2 = a * d * d + b * d + c
        curve = (a2 / sy, b2 / sy, float(_to_full_y(c2, sy, region)))
    return line_fit(
        x_centre_px=xc,
        y_centre_px=float(_to_full_y(yw, sy, region)),
        slope=slope,
        rise=rise,
        curve=curve,
        score=band.strength,
    )


def _measure_region(
    crop: np.ndarray, region: Roi, mm_per_px: float | None, prior: Measurement | None, p: MeasureParams,
    segments: bool,
) -> Measurement:
    warnings: list[str] = []
    work, sx, sy = to_working(crop, size_px=p.work_size_px)
    if not np.isfinite(work).all():  # NaN/inf pixels (after resizing: cheaper) count as black
        work = np.nan_to_num(work, nan=0.0, posinf=1.0, neginf=0.0)
    rows, cols = work.shape
    xcw = _to_work_x(_centre_x(region), sx, region)
    lo_a, hi_a = math.radians(p.fas_min_angle_deg), math.radians(p.fas_max_angle_deg)
    spec_kw = dict(min_angle_rad=lo_a, max_angle_rad=hi_a, r_lo=p.fas_r_lo, r_hi=p.fas_r_hi,
                   bin_deg=p.fas_bin_deg, smooth_deg=p.fas_smooth_deg, refine_half_deg=p.fas_refine_half_deg)
    prior_sign = None if prior is None else (1 if prior.fascicles_rise is Rise.RIGHT else -1)

    # -- aponeurosis candidates: long near-horizontal bright bands
    # along-band blur once; the edge search uses it as is, the ridge filter blurs it further across
    edge_img = cv2.GaussianBlur(work, (0, 0), sigmaX=p.apo_sigma_x_work_px, sigmaY=p.apo_edge_sigma_y_work_px)
    extra = math.sqrt(max(p.apo_sigma_y_work_px**2 - p.apo_edge_sigma_y_work_px**2, 0.01))
    hr, smooth = horizontal_ridges(edge_img, sigma_x_px=0.0, sigma_y_px=extra, return_smoothed=True,
                                   scale_sigma_y_px=p.apo_sigma_y_work_px)
    prof, xs = strip_profiles(hr, n_strips=p.apo_strips)
    iprof = strip_profiles(smooth, n_strips=p.apo_strips)[0]
    cands = band_candidates(
        prof, xs, xcw,
        max_angle_rad=math.radians(p.apo_max_angle_deg),
        angle_step_rad=math.radians(p.apo_angle_step_deg),
        n_candidates=p.apo_candidates,
        min_separation_px=max(2.0, p.apo_min_separation_frac * rows),
    )
    if prior is not None:
        cands = _near_prior(cands, prior, sx, sy, region, rows) or cands

    yy = np.arange(rows, dtype=np.float32)[:, None]
    xx = np.arange(cols, dtype=np.float32)[None, :]
    # -- a first fascicle orientation (layer by layer), whose mirror contrast then finds the muscle
    inner = (yy >= p.pre_margin_frac * rows) & (yy <= (1 - p.pre_margin_frac) * rows) & np.ones((1, cols), bool)
    # bright bands would dominate the spectrum with their own (small) tilt: leave them out
    smax = max((b.strength for b in cands), default=0.0)
    band_free = np.ones((rows, cols), bool)
    for b in cands:
        if b.strength >= p.pre_band_frac * smax:
            band_free &= np.abs(yy - np.asarray(b.y_at(xx), dtype=np.float32)) > p.pre_band_halfwidth_work_px
    inner &= band_free
    spec_img = local_contrast(work, sigma_px=p.contrast_sigma_work_px) if p.contrast_sigma_work_px > 0 else work
    if prior is not None and prior.fascicle_angle_rad is not None:
        # a cine loop: the previous frame's angle (in working pixels) replaces the first search
        theta0 = math.atan(math.tan(prior.fascicle_angle_rad) * sy / sx)
    else:
        first = _first_orientation(spec_img, cands, inner, smax, prior_sign, p, spec_kw)
        # its sign is not imposed on the pair: a deeper muscle or a fat layer can give the
        # first estimate, and the pair search weighs both directions anyway
        theta0 = abs(first.angle_rad) if math.isfinite(first.angle_rad) else math.radians(15.0)
    dxx, dyy, dxy = hessian(spec_img if p.evidence_on_contrast else work, sigma_px=p.fas_sigma_work_px)
    e_pos = oriented_ridge(dxx, dyy, dxy, theta0)
    e_neg = oriented_ridge(dxx, dyy, dxy, -theta0)
    # the evidence only has to tell layers apart: half resolution is enough
    half = (max(1, cols // 2), max(1, rows // 2))
    length = max(3, p.evidence_length_work_px // 2)
    evidence = (line_integral(cv2.resize(e_pos, half, interpolation=cv2.INTER_AREA), theta0, length_px=length)
                - line_integral(cv2.resize(e_neg, half, interpolation=cv2.INTER_AREA), -theta0, length_px=length))
    evidence = cv2.resize(evidence, (cols, rows), interpolation=cv2.INTER_LINEAR)
    # the bands' own edges respond to oblique filters (a tilted bright band looks like a line at a
    # small angle): their neighbourhoods carry no fascicle evidence
    evidence[~band_free] = 0.0
    step_cands = sprof = None
    if p.deep_from_step:
        # the deep aponeurosis as observers draw it: the upper edge of its (often wide, diffuse)
        # bright zone, i.e. a long near-horizontal dark-above/bright-below step of the band
        # search's smoothed strip profiles; its centre line would sit inside the zone, and a
        # second bright band beneath (the next muscle's septa) would compete with it
        sprof = np.maximum(np.gradient(iprof, axis=0), 0.0)
        step_cands = band_candidates(
            sprof, xs, xcw,
            max_angle_rad=math.radians(p.apo_max_angle_deg),
            angle_step_rad=math.radians(p.apo_angle_step_deg),
            n_candidates=p.deep_step_candidates,
            min_separation_px=max(2.0, p.apo_min_separation_frac * rows),
        )
        if prior is not None:
            step_cands = _near_prior(step_cands, prior, sx, sy, region, rows) or step_cands
        if not step_cands:  # no step at all (a blank region): the bright bands serve as before
            step_cands = sprof = None
    pair = choose_pair(
        cands, evidence, deep_bands=step_cands,
        min_thickness_px=p.min_thickness_frac * rows,
        margin_px=p.pair_margin_work_px,
        tau=p.pair_tau, band_weight=p.pair_band_weight, upper_rel_score=p.pair_upper_rel_score,
        sign=prior_sign,
    )

    if pair is not None:
        # only the chosen two are refined (sub-pixel per-strip peaks, robust line fit)
        pair = replace(
            pair,
            superficial=refine_band(pair.superficial, prof, xs, search_px=p.apo_search_work_px, intensity=iprof,
                                    centroid_half_px=p.apo_centroid_half_work_px),
            deep=(refine_band(pair.deep, prof, xs, search_px=p.apo_search_work_px, intensity=iprof,
                              centroid_half_px=p.apo_centroid_half_work_px) if sprof is None
                  else refine_band(pair.deep, sprof, xs, search_px=p.deep_step_search_work_px)),
        )
    if pair is not None and p.apo_edge_reach_frac > 0:
        # the aponeurosis lines are the bands' muscle-side edges (where observers draw them)
        reach = p.apo_edge_reach_frac * max(float(pair.deep.y_at(xcw) - pair.superficial.y_at(xcw)), 1.0)
        # little vertical blur here: blur lowers a band's plateau and moves the half-level edge
        eprof = strip_profiles(edge_img, n_strips=p.apo_strips)[0]
        pair = replace(
            pair,
            superficial=inner_edge(pair.superficial, eprof, xs, toward=+1, reach_px=reach, level=p.apo_edge_level,
                                    fit_slope=p.apo_edge_fit_slope),
            deep=pair.deep if sprof is not None else inner_edge(
                pair.deep, eprof, xs, toward=-1, reach_px=reach, level=p.apo_edge_level,
                fit_slope=p.apo_edge_fit_slope),
        )
    if pair is not None and float(pair.deep.y_at(xcw) - pair.superficial.y_at(xcw)) < 0.5 * p.min_thickness_frac * rows:
        pair = None  # the edges met: no muscle layer between these bands
    if pair is None:
        warnings.append("aponeuroses not found: no pair of long bright bands with fascicles between them")
        mask = inner
        sup_b = deep_b = None
    else:
        sup_b, deep_b = pair.superficial, pair.deep
        top = np.asarray(sup_b.y_at(xx), dtype=np.float32)
        bot = np.asarray(deep_b.y_at(xx), dtype=np.float32)
        m = p.fas_margin_frac * max(float(deep_b.y_at(xcw) - sup_b.y_at(xcw)), 1.0)
        mask = (yy >= top + m) & (yy <= bot - m)
        if mask.sum() < 50:
            mask = (yy >= top) & (yy <= bot)

    # -- the fascicle angle: spectral Hough over the muscle band
    win = apodised_window(mask, sigma_px=p.window_sigma_work_px)
    r0, r1, c0, c1 = _bbox(win > 1e-3, rows, cols)
    wk_b, win_b = spec_img[r0:r1, c0:c1], win[r0:r1, c0:c1]
    sign_hint = prior_sign if prior_sign is not None else (pair.sign if pair is not None else None)
    psf_kw = dict(compensate_psf=p.fas_compensate_psf, psf_search_deg=p.fas_psf_search_deg)
    est = spectral_orientation(wk_b, win_b, sign=None, **spec_kw, **psf_kw)
    if sign_hint is not None and math.isfinite(est.angle_rad) and (est.angle_rad > 0) != (sign_hint > 0):
        # the band's own spectrum disagrees with the hint: trust it only when decisive
        if est.direction_margin < p.direction_override_margin:
            est = spectral_orientation(wk_b, win_b, sign=sign_hint, **spec_kw, **psf_kw)
    sign = 1 if not math.isfinite(est.angle_rad) or est.angle_rad > 0 else -1
    rise = Rise.RIGHT if sign > 0 else Rise.LEFT
    subs = _sub_angles(wk_b, win_b, sign, p.n_sub_regions, spec_kw)

    fas_angle: float | None = None
    if math.isfinite(est.angle_rad):
        # working -> full pixels (the two scales differ by rounding only)
        fas_angle = abs(math.atan(math.tan(est.angle_rad) * sx / sy))
    else:
        warnings.append("fascicle angle not measured: no oblique line-like texture in the region")

    sup = deep = None
    thick = length = None
    fline = None
    xc = _centre_x(region)
    if sup_b is not None and deep_b is not None:
        sup = _band_to_line(sup_b, sx, sy, region, rise)
        deep = _band_to_line(deep_b, sx, sy, region, rise)
        thick = thickness_px(sup, deep, xc)
        if fas_angle is not None:
            rep = representative_fascicle(sup, deep, fascicle_angle_rad=fas_angle, rise=rise, x_px=xc)
            if rep is None:
                warnings.append("fascicle length not measured: the fascicle is parallel to an aponeurosis")
            else:
                length, fline = rep

    segs = np.empty((0, 4))
    if segments and fas_angle is not None:
        resp = oriented_ridge(dxx, dyy, dxy, est.angle_rad)
        sw = fascicle_segments(resp, mask, angle_rad=est.angle_rad)
        if sw.size:
            segs = np.column_stack(
                [_to_full_x(sw[:, 0], sx, region), _to_full_y(sw[:, 1], sy, region),
                 _to_full_x(sw[:, 2], sx, region), _to_full_y(sw[:, 3], sy, region)]
            )

    quality = _quality(est, subs, pair, fas_angle is not None)
    # little texture to go on in a small band (working pixels): trust less
    quality *= min(1.0, float(mask.sum()) / p.full_trust_area_work_px) ** 0.5
    if quality < p.low_quality:
        warnings.append(f"low quality ({quality:.2f}): weak or inconsistent evidence; check the overlay")
    return Measurement(
        roi=region,
        fascicles_rise=rise,
        fascicle_angle_rad=fas_angle,
        superficial=sup,
        deep=deep,
        thickness_px=thick,
        fascicle_length_px=length,
        quality=quality,
        mm_per_px=mm_per_px,
        warnings=tuple(warnings),
        segments_px=segs,
        fascicle_line_px=fline,
    )


def _first_orientation(img, cands, inner, smax, prior_sign, p: MeasureParams, spec_kw: dict):
    """Fascicle angle and sign before the aponeuroses are chosen.

    The layers between consecutive strong bands are examined one by one: those whose spectrum
    shows a clear oblique peak of one sign qualify (a muscle, not fat septa or a band's
    leftovers), scored by that margin and the square root of their area; the uppermost layer
    scoring at least ``layer_rel_score`` of the best gives the estimate. Without such a layer,
    the whole region does.
    """
    rows, cols = img.shape
    xx = np.arange(cols, dtype=np.float32)[None, :]
    yy = np.arange(rows, dtype=np.float32)[:, None]
    strong = [b for b in cands if b.strength >= p.pre_band_frac * smax]
    hw = p.pre_band_halfwidth_work_px
    edges = [None, *strong, None]
    lo_deg = p.fas_min_angle_deg + 1.0
    found = []
    for upper, lower in zip(edges[:-1], edges[1:]):
        top = 0 if upper is None else int(max(0, math.floor(min(upper.y_at(0.0), upper.y_at(cols - 1.0)) + hw)))
        bot = rows if lower is None else int(min(rows, math.ceil(max(lower.y_at(0.0), lower.y_at(cols - 1.0)) - hw)))
        if bot - top < p.layer_min_frac * rows:
            continue
        sub_y = yy[top:bot]
        mask = np.ones((bot - top, cols), bool)
        if upper is not None:
            mask &= sub_y >= np.asarray(upper.y_at(xx), dtype=np.float32) + hw
        if lower is not None:
            mask &= sub_y <= np.asarray(lower.y_at(xx), dtype=np.float32) - hw
        mask &= inner[top:bot]
        if mask.mean() < 0.5:
            continue
        est = spectral_orientation(img[top:bot], apodised_window(mask, sigma_px=p.window_sigma_work_px),
                                   sign=prior_sign, square=False, **spec_kw)
        if (math.isfinite(est.angle_rad) and est.direction_margin >= p.layer_min_margin
                and est.sharpness >= p.layer_min_sharpness and abs(math.degrees(est.angle_rad)) >= lo_deg):
            found.append((est.direction_margin * math.sqrt(float(mask.sum()) / (rows * cols)), est))
    if found:
        # the uppermost of the convincing layers: the superficial muscle is the one imaged
        # (gastrocnemius over soleus, vastus lateralis over intermedius), thin fat layers are not
        top_score = max(f[0] for f in found)
        return next(est for score, est in found if score >= p.layer_rel_score * top_score)
    return spectral_orientation(img, apodised_window(inner, sigma_px=p.window_sigma_work_px),
                                sign=prior_sign, **spec_kw)


def _bbox(sel: np.ndarray, rows: int, cols: int) -> tuple[int, int, int, int]:
    r = np.flatnonzero(sel.any(axis=1))
    c = np.flatnonzero(sel.any(axis=0))
    if r.size == 0 or c.size == 0:
        return 0, rows, 0, cols
    return int(r[0]), int(r[-1]) + 1, int(c[0]), int(c[-1]) + 1


def _sub_angles(work: np.ndarray, win: np.ndarray, sign: int, n_sub: int, spec_kw: dict) -> list[float]:
    """The spectral estimate in ``n_sub`` side-by-side parts of the band (nan when empty)."""
    out: list[float] = []
    if n_sub < 2 or work.shape[1] < 6 * n_sub or work.shape[0] < 16:
        return out
    # at half resolution: these only measure agreement (for the quality score)
    half = (work.shape[1] // 2, work.shape[0] // 2)
    work = cv2.resize(work, half, interpolation=cv2.INTER_AREA)
    win = cv2.resize(win, half, interpolation=cv2.INTER_AREA)
    cols = work.shape[1]
    edges = np.linspace(0, cols, n_sub + 1).round().astype(int)
    for a, b in zip(edges[:-1], edges[1:]):
        w = win[:, a:b]
        if float(w.sum()) < 12:
            out.append(float("nan"))
            continue
        out.append(spectral_orientation(work[:, a:b], w, sign=sign, square=False, **spec_kw).angle_rad)
    return out


def _near_prior(cands: list[Band], prior: Measurement, sx: float, sy: float, region: Roi, rows: int) -> list[Band]:
    """Candidates within 15 % of the height of the prior's aponeurosis lines."""
    if prior.superficial is None or prior.deep is None:
        return []
    xc = _centre_x(region)
    keep = []
    for ln in (prior.superficial, prior.deep):
        yw = _to_work_y(float(ln.y_at(xc)), sy, region)
        near = [b for b in cands if abs(b.y_centre - yw) <= 0.15 * rows]
        keep.extend(near)
    uniq = {id(b): b for b in keep}
    out = sorted(uniq.values(), key=lambda b: b.y_centre)
    return out if len(out) >= 2 else []


def _quality(est, subs: list[float], pair, measured: bool) -> float:
    """0..1 from the evidence: peak sharpness, agreement of sub-regions, direction, aponeuroses."""
    if not measured:
        return 0.0
    sharp = 1.0 - math.exp(-est.sharpness / 2.0)
    good = np.array([s for s in subs if math.isfinite(s)])
    agree = 0.5
    if good.size >= 2:
        agree = math.exp(-math.degrees(float(np.std(good))) / 2.0)
    direction = min(1.0, 0.2 + est.direction_margin)
    apo = 0.2
    if pair is not None:
        fit = 0.5 * (pair.superficial.support + pair.deep.support)
        resid = math.exp(-0.25 * (pair.superficial.residual_px + pair.deep.residual_px))
        apo = max(0.05, fit * resid)
    q = (sharp * agree * direction * apo) ** 0.25
    return float(np.clip(q, 0.0, 1.0))
