"""Aponeurosis candidates: long, near-horizontal bright bands found by a small line Hough.

The region is cut into vertical strips; each strip's mean horizontal-ridge profile is one
column of a ``(rows, strips)`` matrix. A straight band ``y = b + tan(a) (x - x_centre)`` is
scored by a low quantile of the profile values it crosses, so it must be bright across most of
the width (a fascicle or a blob bright in a few strips does not count). Peaks of that score
over ``b`` are the candidates; each is then refined by sub-pixel peak picking per strip and a
robust (Huber) straight-line fit, with a quadratic kept for drawing.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

__all__ = ["Band", "strip_profiles", "band_candidates", "refine_band", "inner_edge", "huber_line"]


@dataclass(frozen=True)
class Band:
    """A near-horizontal band in working pixels: ``y = y_centre + slope * (x - x_centre)``.

    Attributes
    ----------
    y_centre : float
        The line's ``y`` at ``x_centre`` (y down).
    slope : float
        ``dy/dx`` on screen (y down: a line rising to the right has a negative slope).
    strength : float
        The band's ridge score.
    x_centre : float
        Where ``y_centre`` is taken (the region's horizontal centre).
    curve : tuple of float
        Quadratic coefficients (highest power first) in ``x - x_centre``, for drawing; empty
        before :func:`refine_band`.
    residual_px : float
        Robust spread of the per-strip peaks about the line.
    support : float
        Fraction of strips that found the band, 0..1.
    prominence : float
        Its score over the median best-line score across the region's rows (how far it stands
        out from the texture around it).

    Examples
    --------
    >>> float(Band(y_centre=40.0, slope=0.1, strength=1.0, x_centre=50.0).y_at(60.0))
    41.0
    """

    y_centre: float
    slope: float
    strength: float
    x_centre: float
    curve: tuple[float, ...] = ()
    residual_px: float = 0.0
    support: float = 0.0
    prominence: float = 0.0

    def y_at(self, x: np.ndarray | float) -> np.ndarray | float:
        """The straight line's ``y`` at ``x`` (working pixels).

        Parameters
        ----------
        x : float or ndarray

        Returns
        -------
        float or ndarray
            Shaped like ``x``.
        """
        return self.y_centre + self.slope * (np.asarray(x, dtype=float) - self.x_centre)


def strip_profiles(ridge: np.ndarray, *, n_strips: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean of ``ridge`` over ``n_strips`` vertical strips.

    Parameters
    ----------
    ridge : ndarray, shape (rows, cols)
        A per-pixel ridge response (or the smoothed image, for intensity profiles).
    n_strips : int
        Number of strips, clipped to ``2..cols``; strips are as equal in width as pixels allow.

    Returns
    -------
    profiles : ndarray, shape (rows, n_strips)
    x_centres : ndarray, shape (n_strips,)
        Strip centres in working pixels.
    """
    rows, cols = ridge.shape
    n = max(2, min(n_strips, cols))
    edges = np.linspace(0, cols, n + 1).round().astype(int)
    widths = np.maximum(edges[1:] - edges[:-1], 1)
    prof = np.add.reduceat(ridge, edges[:-1], axis=1) / widths
    return prof, 0.5 * (edges[:-1] + edges[1:]) - 0.5


@functools.lru_cache(maxsize=16)
def _line_samples(rows: int, dx: tuple[float, ...], max_angle_rad: float, angle_step_rad: float, min_coverage: float):
    """Flat gather indices and interpolation weights of every (angle, intercept, strip) sample."""
    n = len(dx)
    angles = np.arange(-max_angle_rad, max_angle_rad + 1e-12, angle_step_rad)
    b = np.arange(rows, dtype=np.float64)
    yy = b[None, :, None] + np.tan(angles)[:, None, None] * np.asarray(dx)[None, None, :]
    y0 = np.floor(yy).astype(np.intp)
    frac = (yy - y0).astype(np.float32)
    valid = (y0 >= 0) & (y0 < rows - 1)
    y0c = np.clip(y0, 0, rows - 2)
    idx = (y0c * n + np.arange(n)[None, None, :]).astype(np.intp)
    # invalid samples get zero weight: lines leaving the region score as no evidence there
    w1 = np.where(valid, frac, 0.0).astype(np.float32)
    w0 = np.where(valid, 1.0 - frac, 0.0).astype(np.float32)
    covered = valid.sum(axis=2) >= min_coverage * n
    return angles, idx, idx + n, w0, w1, covered


def band_candidates(
    profiles: np.ndarray,
    x_centres: np.ndarray,
    x_centre: float,
    *,
    max_angle_rad: float,
    angle_step_rad: float,
    n_candidates: int,
    min_separation_px: float,
    quantile: float = 0.3,
    min_coverage: float = 0.6,
) -> list[Band]:
    """The strongest straight bands, at most one per ``min_separation_px`` of height.

    Parameters
    ----------
    profiles : ndarray, shape (rows, strips)
    x_centres : ndarray, shape (strips,)
    x_centre : float
        Where ``y_centre`` of each band is taken (the region's horizontal centre).
    max_angle_rad, angle_step_rad : float
        Band angles tried: ``-max .. +max`` in steps of ``angle_step_rad``.
    n_candidates : int
        At most this many bands.
    min_separation_px : float
        Smallest distance between two candidates' ``y_centre``.
    quantile : float
        A line's score is this quantile of the profile values it crosses, 0..1.
    min_coverage : float
        Share of the strips a line must cross inside the region to be scored.

    Returns
    -------
    list of Band
        Top to bottom, with ``strength`` and ``prominence`` set.

    Examples
    --------
    >>> prof = np.zeros((100, 8)); prof[30, :] = 1.0; prof[70, :] = 0.5
    >>> [round(b.y_centre) for b in band_candidates(prof, np.arange(8.0) * 10, 35.0,
    ...     max_angle_rad=0.2, angle_step_rad=0.02, n_candidates=4, min_separation_px=5)]
    [30, 70]
    """
    rows, n = profiles.shape
    dx = tuple(float(v) for v in np.asarray(x_centres, dtype=float) - x_centre)
    angles, idx, idx_below, w0, w1, covered = _line_samples(rows, dx, float(max_angle_rad), float(angle_step_rad),
                                                            float(min_coverage))
    flat = np.ascontiguousarray(profiles, dtype=np.float32).ravel()
    vals = flat[idx] * w0 + flat[idx_below] * w1
    k = int(np.clip(round(quantile * (n - 1)), 0, n - 1))
    # the k-th smallest value (a low quantile) of each line's profile samples (a full sort of
    # the few strips is cheaper than np.partition here)
    score = np.sort(vals, axis=2)[:, :, k]
    score = np.where(covered, score, 0.0)
    best = score.max(axis=0)
    best_a = angles[score.argmax(axis=0)]
    # only positive local maxima of the score profile are candidates, strongest first
    peak = best > 0
    peak[1:] &= best[1:] >= best[:-1]
    peak[:-1] &= best[:-1] >= best[1:]
    order = np.argsort(-best)
    picked: list[int] = []
    for i in order[peak[order]].tolist():
        if len(picked) >= n_candidates:
            break
        if all(abs(i - j) >= min_separation_px for j in picked):
            picked.append(i)
    picked.sort()
    # the typical straight line through the region (its texture): what a band must stand out from
    typical = float(np.median(best[best > 0])) if (best > 0).any() else 0.0
    return [
        Band(y_centre=float(i), slope=float(np.tan(best_a[i])), strength=float(best[i]), x_centre=x_centre,
             prominence=float(best[i]) / max(typical, 1e-12))
        for i in picked
    ]


def refine_band(
    band: Band,
    profiles: np.ndarray,
    x_centres: np.ndarray,
    *,
    search_px: float,
    huber_px: float = 1.5,
    intensity: np.ndarray | None = None,
    centroid_half_px: int = 5,
) -> Band:
    """Sub-pixel per-strip peaks near ``band``, then a Huber line fit and a quadratic.

    With ``intensity`` (strip profiles of the smoothed image, shape as ``profiles``) each peak
    is moved to the centroid of the band's intensity above the straight line joining the
    window's ends: the ridge filter's peak is pushed away from the brighter side of a band on
    an uneven background, the background-corrected centroid is not.

    Parameters
    ----------
    band : Band
        A candidate of :func:`band_candidates`.
    profiles : ndarray, shape (rows, strips)
        The ridge profiles it was found in.
    x_centres : ndarray, shape (strips,)
    search_px : float
        Half-height of the window searched about the band in each strip.
    huber_px : float
        Huber threshold of the line fit (:func:`huber_line`).
    intensity : ndarray, shape (rows, strips), optional
        Strip profiles of the smoothed image, for the centroid correction.
    centroid_half_px : int
        Half-height of the centroid's window; 0 turns the correction off.

    Returns
    -------
    Band
        The fitted line with ``curve``, ``residual_px`` and ``support``; ``band`` unchanged
        when fewer than half the strips (or 3) find a peak.
    """
    rows, n = profiles.shape
    r = max(2, int(np.ceil(search_px)))
    centre = np.rint(np.asarray(band.y_at(x_centres), dtype=float)).astype(np.intp)
    offs = np.arange(-r, r + 1)
    win = np.clip(centre[:, None] + offs[None, :], 1, rows - 2)  # (n, 2r+1)
    cols = np.arange(n)[:, None]
    vals = profiles[win, cols]
    j = win[np.arange(n), np.argmax(vals, axis=1)]
    lo, hi = win[:, 0], win[:, -1]
    # a maximum on the window's edge is no peak (unless the edge is the region's)
    ok = ~(((j <= lo) & (lo > 1)) | ((j >= hi) & (hi < rows - 2)))
    sidx = np.arange(n)
    a, b0, c0 = profiles[j - 1, sidx], profiles[j, sidx], profiles[j + 1, sidx]
    den = a - 2 * b0 + c0
    off = np.where(den < 0, 0.5 * (a - c0) / np.where(den < 0, den, -1.0), 0.0)
    y = j + np.clip(off, -0.5, 0.5)
    h = int(centroid_half_px)
    if intensity is not None and h > 0:
        inside = (j - h >= 0) & (j + h < rows)
        jj = np.clip(j, h, rows - 1 - h)
        t = np.arange(-h, h + 1, dtype=np.float64)
        seg = intensity[jj[:, None] + t.astype(np.intp)[None, :], sidx[:, None]].astype(np.float64)
        base = seg[:, :1] + (seg[:, -1:] - seg[:, :1]) * (t[None, :] + h) / (2 * h)
        excess = np.maximum(seg - base, 0.0)
        tot = excess.sum(axis=1)
        cen = jj + (excess * t[None, :]).sum(axis=1) / np.where(tot > 0, tot, 1.0)
        y = np.where(inside & (tot > 0), cen, y)
    if ok.sum() < max(3, n // 2):
        return band
    x = np.asarray(x_centres, dtype=float)[ok] - band.x_centre
    y = y[ok]
    w = np.maximum(b0[ok].astype(float), 1e-9)
    slope, icpt = band.slope, band.y_centre
    slope, icpt = huber_line(x, y, slope, icpt, huber_px=huber_px, weights=w)
    res = y - (slope * x + icpt)
    inl = np.abs(res) <= 3 * huber_px
    curve: tuple[float, ...] = (0.0, float(slope), float(icpt))
    if inl.sum() >= 5:
        q = np.polyfit(x[inl], y[inl], 2, w=np.sqrt(w[inl]))
        curve = tuple(float(v) for v in q)
    mad = float(np.median(np.abs(res))) * 1.4826
    return Band(
        y_centre=float(icpt),
        slope=float(slope),
        strength=band.strength,
        x_centre=band.x_centre,
        curve=curve,
        residual_px=mad,
        support=float(inl.sum()) / n,
        prominence=band.prominence,
    )


def inner_edge(
    band: Band,
    intensity: np.ndarray,
    x_centres: np.ndarray,
    *,
    toward: int,
    reach_px: float,
    peak_px: float = 2.0,
    level: float = 0.5,
    fit_slope: bool = False,
    huber_px: float = 1.5,
) -> Band:
    """Move a band's line to its muscle-side edge, where observers draw the aponeurosis.

    In every strip the band's level ``P`` is the brightest value within ``peak_px`` of the line
    and the muscle's level ``B`` the mean (blurring preserves means) of the ``reach_px`` rows beyond ``reach_px`` on the
    muscle side; the edge is the first crossing of ``B + level (P - B)`` going from the line
    towards the muscle (linear interpolation). The line moves by the median offset over the
    strips where a crossing was found (thick, diffuse bands move most); with ``fit_slope`` its
    slope is then refitted (Huber) to the edge points.

    Parameters
    ----------
    band : Band
    intensity : ndarray, shape (rows, strips)
        Strip profiles of the smoothed image.
    x_centres : ndarray, shape (strips,)
    toward : {+1, -1}
        +1: the muscle lies below the band (the superficial aponeurosis); -1: above (deep).
    reach_px : float
        How far the edge is looked for.
    peak_px : float
        Half-height about the line within which the band's level is taken.
    level : float
        Where between the muscle's and the band's level the edge lies, 0..1.
    fit_slope : bool
        Refit the slope to the edge points (needs at least half the strips).
    huber_px : float
        Huber threshold of that fit.

    Returns
    -------
    Band
        The moved line (``curve`` moved alike); ``band`` unchanged when fewer than a third of
        the strips (or 3) find the edge.

    Examples
    --------
    >>> prof = np.full((60, 4), 0.2); prof[20:30, :] = 1.0
    >>> b = Band(y_centre=25.0, slope=0.0, strength=1.0, x_centre=0.0)
    >>> round(inner_edge(b, prof, np.arange(4.0), toward=+1, reach_px=10).y_centre, 2)
    29.5
    >>> round(inner_edge(b, prof, np.arange(4.0), toward=-1, reach_px=10).y_centre, 2)
    19.5
    """
    rows, n = intensity.shape
    reach = max(2, int(round(reach_px)))
    y0 = np.asarray(band.y_at(x_centres), dtype=float)
    cols = np.arange(n)
    t = np.arange(0, 2 * reach + 1)
    yy = np.rint(y0)[:, None] + toward * t[None, :]
    inside = (yy >= 0) & (yy <= rows - 1)
    vals = intensity[np.clip(yy, 0, rows - 1).astype(np.intp), cols[:, None]].astype(np.float64)
    vals = np.where(inside, vals, np.nan)
    pk = int(max(1, round(peak_px)))
    # the band's level about the line (both sides), the muscle's level beyond the reach
    around = intensity[np.clip(np.rint(y0)[:, None] + np.arange(-pk, pk + 1)[None, :], 0, rows - 1).astype(np.intp),
                       cols[:, None]]
    p_level = around.max(axis=1)
    beyond = vals[:, reach:]
    count = np.isfinite(beyond).sum(axis=1)
    b_level = np.where(count > 0, np.nansum(beyond, axis=1) / np.maximum(count, 1), np.nan)
    thr = b_level + level * (p_level - b_level)
    near = vals[:, : reach + 1]
    # start from the brightest sample near the line, then walk to the muscle
    start = np.nanargmax(np.where(np.isfinite(near[:, : pk + 1]), near[:, : pk + 1], -np.inf), axis=1)
    steps = np.arange(reach + 1)[None, :]
    crossed = (near <= thr[:, None]) & (steps > start[:, None])
    has = crossed.any(axis=1) & np.isfinite(b_level) & (p_level - b_level > 1e-6)
    k = np.argmax(crossed, axis=1)
    ok = has & (k > 0)
    kk = np.maximum(k, 1)
    a = near[np.arange(n), kk - 1]
    bb = near[np.arange(n), kk]
    with np.errstate(all="ignore"):
        frac = np.where(a != bb, (a - thr) / (a - bb), 0.0)
    all_offsets = (kk - 1 + np.clip(np.nan_to_num(frac), 0.0, 1.0)) + (np.rint(y0) - y0) * toward
    xs_ok = np.flatnonzero(ok)
    offsets = all_offsets[ok]
    if offsets.size < max(3, n // 3):
        return band
    d = toward * float(np.median(offsets))
    slope, icpt = band.slope, band.y_centre + d
    if fit_slope and offsets.size >= max(5, n // 2):
        x = np.asarray(x_centres, dtype=float)[xs_ok] - band.x_centre
        y = y0[xs_ok] + toward * np.asarray(offsets)
        slope, icpt = huber_line(x, y, slope, icpt, huber_px=huber_px)
    d_curve = icpt - band.y_centre
    curve = band.curve
    if len(curve) == 3:
        curve = (curve[0], curve[1] + (slope - band.slope), curve[2] + d_curve)
    return Band(
        y_centre=float(icpt),
        slope=float(slope),
        strength=band.strength,
        x_centre=band.x_centre,
        curve=curve,
        residual_px=band.residual_px,
        support=band.support,
        prominence=band.prominence,
    )


def huber_line(x, y, slope, icpt, *, huber_px, weights=None, iterations=5):
    """Robust line ``y = slope * x + icpt``: iteratively reweighted least squares, Huber weights.

    Starts from ``(slope, icpt)``; residuals beyond ``huber_px`` count as ``huber_px / |r|``,
    so an outlying strip cannot pull the aponeurosis.

    Parameters
    ----------
    x, y : ndarray, shape (n,)
        The points.
    slope, icpt : float
        Starting line.
    huber_px : float
        Residual beyond which a point's weight falls off.
    weights : ndarray, shape (n,), optional
        Each point's vote (default: equal).
    iterations : int
        Reweighting passes; stops early when the fit is degenerate (then the last line stays).

    Returns
    -------
    slope, icpt : float

    Examples
    --------
    >>> x = np.arange(10.0); y = 2 * x + 1; y[3] = 40.0
    >>> [round(float(v), 1) for v in huber_line(x, y, 0.0, 0.0, huber_px=1.0, iterations=30)]
    [2.0, 1.2]
    """
    w = 1.0 if weights is None else weights
    for _ in range(iterations):
        res = y - (slope * x + icpt)
        ww = w * np.where(np.abs(res) <= huber_px, 1.0, huber_px / np.maximum(np.abs(res), 1e-9))
        sw, sx_, sy_ = ww.sum(), (ww * x).sum(), (ww * y).sum()
        sxx, sxy = (ww * x * x).sum(), (ww * x * y).sum()
        det = sw * sxx - sx_ * sx_
        if det <= 1e-12:
            break
        slope = (sw * sxy - sx_ * sy_) / det
        icpt = (sy_ - slope * sx_) / sw
    return slope, icpt
