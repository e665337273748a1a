"""Aponeurosis candidates: long, near-horizontal bright bands found by a small line Hough.

The region is cut into vertical strips; each strip's mean horizontal-ridge profile is one
column of a ``(rows, strips)`` matrix. A straight band ``y = b + tan(a) (x - x_centre)`` is
scored by a low quantile of the profile values it crosses, so it must be bright across most of
the width (a fascicle or a blob bright in a few strips does not count). Peaks of that score
over ``b`` are the candidates; each is then refined by sub-pixel peak picking per strip and a
robust (Huber) straight-line fit, with a quadratic kept for drawing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Band", "strip_profiles", "band_candidates", "refine_band"]


@dataclass(frozen=True)
class Band:
    """A near-horizontal band in working pixels: ``y = y_centre + slope * (x - x_centre)``.

    ``curve`` holds quadratic coefficients (highest power first) in ``x - x_centre``;
    ``strength`` is the band's ridge score; ``residual_px`` the robust spread of the per-strip
    peaks about the line; ``support`` the fraction of strips that found the band.
    """

    y_centre: float
    slope: float
    strength: float
    x_centre: float
    curve: tuple[float, ...] = ()
    residual_px: float = 0.0
    support: float = 0.0

    def y_at(self, x: np.ndarray | float) -> np.ndarray | float:
        return self.y_centre + self.slope * (np.asarray(x, dtype=float) - self.x_centre)


def strip_profiles(ridge: np.ndarray, *, n_strips: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean of ``ridge`` over ``n_strips`` vertical strips.

    Returns
    -------
    profiles : ndarray, shape (rows, n_strips)
    x_centres : ndarray, shape (n_strips,)
        Strip centres in working pixels.
    """
    rows, cols = ridge.shape
    n = max(2, min(n_strips, cols))
    edges = np.linspace(0, cols, n + 1).round().astype(int)
    csum = np.concatenate([np.zeros((rows, 1), ridge.dtype), np.cumsum(ridge, axis=1)], axis=1)
    widths = np.maximum(edges[1:] - edges[:-1], 1)
    prof = (csum[:, edges[1:]] - csum[:, edges[:-1]]) / widths
    return prof, 0.5 * (edges[:-1] + edges[1:]) - 0.5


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

    Returns
    -------
    list of Band, top to bottom.
    """
    rows, n = profiles.shape
    angles = np.arange(-max_angle_rad, max_angle_rad + 1e-12, angle_step_rad)
    b = np.arange(rows, dtype=np.float64)
    dx = x_centres - x_centre
    yy = b[None, :, None] + np.tan(angles)[:, None, None] * dx[None, None, :]
    y0 = np.floor(yy).astype(np.intp)
    frac = yy - y0
    valid = (y0 >= 0) & (y0 < rows - 1)
    y0c = np.clip(y0, 0, rows - 2)
    si = np.arange(n)[None, None, :]
    vals = profiles[y0c, si] * (1.0 - frac) + profiles[y0c + 1, si] * frac
    # invalid samples count as zero evidence, so short lines leaving the image score low
    vals = np.where(valid, vals, 0.0)
    k = int(np.clip(round(quantile * (n - 1)), 0, n - 1))
    # the k-th smallest value (a low quantile) of each line's profile samples
    score = np.partition(vals, k, axis=2)[:, :, k]
    score = np.where(valid.sum(axis=2) >= min_coverage * n, score, 0.0)
    best = score.max(axis=0)
    best_a = angles[score.argmax(axis=0)]
    order = np.argsort(-best)
    picked: list[int] = []
    for i in order:
        if best[i] <= 0 or len(picked) >= n_candidates:
            break
        if all(abs(int(i) - j) >= min_separation_px for j in picked):
            # keep only local maxima of the score profile
            lo, hi = max(0, i - 1), min(rows, i + 2)
            if best[i] >= best[lo:hi].max():
                picked.append(int(i))
    picked.sort()
    return [
        Band(y_centre=float(i), slope=float(np.tan(best_a[i])), strength=float(best[i]), x_centre=x_centre)
        for i in picked
    ]


def refine_band(
    band: Band,
    profiles: np.ndarray,
    x_centres: np.ndarray,
    *,
    search_px: float,
    huber_px: float = 1.5,
) -> Band:
    """Sub-pixel per-strip peaks near ``band``, then a Huber line fit and a quadratic.

    Returns the band unchanged when fewer than half the strips find a peak.
    """
    rows, n = profiles.shape
    y_pred = band.y_at(x_centres)
    ys, xs, ws = [], [], []
    r = max(2, int(np.ceil(search_px)))
    for s in range(n):
        c = int(round(y_pred[s]))
        lo, hi = max(1, c - r), min(rows - 2, c + r)
        if hi <= lo:
            continue
        col = profiles[:, s]
        seg = col[lo : hi + 1]
        j = int(np.argmax(seg)) + lo
        if j <= lo and lo > 1 or j >= hi and hi < rows - 2:
            continue  # the maximum sits on the window's edge: no peak here
        a, b0, c0 = col[j - 1], col[j], col[j + 1]
        den = a - 2 * b0 + c0
        off = 0.5 * (a - c0) / den if den < 0 else 0.0
        ys.append(j + float(np.clip(off, -0.5, 0.5)))
        xs.append(x_centres[s])
        ws.append(max(float(b0), 1e-9))
    if len(ys) < max(3, n // 2):
        return band
    x = np.asarray(xs) - band.x_centre
    y = np.asarray(ys)
    w = np.asarray(ws)
    coef = np.array([band.slope, band.y_centre])
    for _ in range(6):
        res = y - (coef[0] * x + coef[1])
        hub = np.where(np.abs(res) <= huber_px, 1.0, huber_px / np.maximum(np.abs(res), 1e-9))
        ww = w * hub
        coef = np.polyfit(x, y, 1, w=np.sqrt(ww))
    res = y - (coef[0] * x + coef[1])
    inl = np.abs(res) <= 3 * huber_px
    curve: tuple[float, ...] = (0.0, float(coef[0]), float(coef[1]))
    if inl.sum() >= 5:
        q = np.polyfit(x[inl], y[inl], 2, w=np.sqrt(w[inl]))
        curve = tuple(float(v) for v in q)
    mad = float(np.median(np.abs(res))) * 1.4826
    return Band(
        y_centre=float(coef[1]),
        slope=float(coef[0]),
        strength=band.strength,
        x_centre=band.x_centre,
        curve=curve,
        residual_px=mad,
        support=float(inl.sum()) / n,
    )
