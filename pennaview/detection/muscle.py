"""Choose the superficial and deep aponeurosis among the band candidates.

The muscle is the layer between two bright bands in which oblique lines of ONE sign dominate:
subcutaneous fat above holds near-horizontal or wavy septa, a second muscle below (the soleus
under the gastrocnemius, the intermedius under the vastus lateralis) holds fascicles of the
other sign or weaker texture. Each candidate pair is scored by the sign-consistent fascicle
evidence between the two lines, scaled by a typical muscle row's, minus a fixed cost ``tau``
per row (so rows without fascicles make a pair worse), plus a small term for the bands' own
strength; the best pair wins.

Examples
--------
>>> ev = np.zeros((100, 50)); ev[30:70] = 1.0          # fascicle evidence in rows 30-70
>>> bands = [Band(y, 0.0, 1.0, 25.0) for y in (10.0, 28.0, 72.0, 90.0)]
>>> pair = choose_pair(bands, ev, min_thickness_px=20, margin_px=1, sign=1)
>>> pair.superficial.y_centre, pair.deep.y_centre
(28.0, 72.0)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pennaview.detection.aponeurosis import Band

__all__ = ["BandPair", "choose_pair"]


@dataclass(frozen=True)
class BandPair:
    """The chosen aponeuroses, the fascicles' sign (+1 rising right) and the pair's score."""

    superficial: Band
    deep: Band
    sign: int
    score: float
    runner_up_score: float


def _column_cumsum(v: np.ndarray) -> np.ndarray:
    return np.concatenate([np.zeros((1, v.shape[1]), np.float64), np.cumsum(v, axis=0, dtype=np.float64)], axis=0)


def _rows(line: np.ndarray, rows: int) -> np.ndarray:
    return np.clip(np.rint(line).astype(np.intp), 0, rows)


def _band_sum(cum: np.ndarray, t: np.ndarray, b: np.ndarray) -> float:
    cols = np.arange(cum.shape[1])
    return float((cum[np.maximum(b, t), cols] - cum[t, cols]).sum())


def _sat(strength: float, strongest: float, frac: float = 0.5) -> float:
    """Band strength relative to the strongest, saturating at ``frac`` of it: a clearly strong
    band counts fully, so a brighter skin line cannot outbid the aponeurosis below it."""
    return min(1.0, strength / max(frac * strongest, 1e-12))


def choose_pair(
    bands: list[Band],
    evidence: np.ndarray,
    *,
    min_thickness_px: float,
    margin_px: float,
    tau: float = 0.3,
    band_weight: float = 0.1,
    sign: int | None = None,
    sat_frac: float = 0.5,
    deep_bands: list[Band] | None = None,
    below_rows: int = 0,
    below_weight: float = 0.0,
) -> BandPair | None:
    """The best (superficial, deep, sign) among the candidates, or None if no pair fits.

    Parameters
    ----------
    bands : list of Band
        Candidates, any order.
    evidence : ndarray, shape (rows, cols)
        Signed oblique evidence: positive where lines rising to the right dominate their
        mirror image, negative for the reverse.
    min_thickness_px : float
        Smallest allowed distance between the two lines at the centre.
    margin_px : float
        Rows next to each line left out of the texture sum (the bands' own blur).
    tau : float
        Cost of a row, as a share of a typical muscle row's evidence (the 90th percentile of
        the row means): rows without fascicles make a band worse.
    band_weight : float
        Weight of the two bands' strengths (relative to half the strongest candidate's,
        saturating at 1), in units of ``rows`` rows of typical muscle evidence.
    sign : {+1, -1} or None
        Force the direction; None tries both.
    """
    deep = bands if deep_bands is None else deep_bands
    if len(bands) < 1 or len(deep) < 1 or (deep_bands is None and len(bands) < 2):
        return None
    rows, cols = evidence.shape
    row_mean = evidence.mean(axis=1)
    xs = np.arange(cols, dtype=float)
    smax = max(b.strength for b in bands)
    dmax = max(b.strength for b in deep)
    tops = [_rows(np.asarray(b.y_at(xs), dtype=float) + margin_px, rows) for b in bands]
    bottoms = [_rows(np.asarray(b.y_at(xs), dtype=float) - margin_px, rows) for b in deep]
    signs = (1, -1) if sign is None else (sign,)
    scored: list[tuple[float, int, int, int]] = []
    # one scale for both signs: a layer of weak texture must not rival a muscle of strong texture
    scale = max(float(np.quantile(row_mean, 0.9)), float(np.quantile(-row_mean, 0.9)), 1e-12)
    for sg in signs:
        cum = _column_cumsum(sg * evidence / scale - tau)
        cum0 = _column_cumsum(sg * evidence / scale) if below_weight > 0 else None
        # the deep aponeurosis bounds the muscle: same-sign texture going on below it counts against
        below = [0.0 if cum0 is None else below_weight * max(
            _band_sum(cum0, np.minimum(bottoms[j] + 2 * int(margin_px), rows),
                      np.minimum(bottoms[j] + 2 * int(margin_px) + below_rows, rows)) / cols, 0.0)
            for j in range(len(deep))]
        for i, bi in enumerate(bands):
            for j, bj in enumerate(deep):
                if bj.y_centre - bi.y_centre < min_thickness_px:
                    continue
                texture = _band_sum(cum, tops[i], bottoms[j]) / cols
                score = texture - below[j] + band_weight * rows * (_sat(bi.strength, smax, sat_frac) + _sat(bj.strength, dmax, sat_frac))
                scored.append((score, i, j, sg))
    if not scored:
        return None
    scored.sort(reverse=True)
    best = scored[0]
    # the runner-up with a clearly different pair (for the quality score)
    runner = next((s for s in scored[1:] if (s[1], s[2]) != (best[1], best[2])), (best[0] - 1.0,))
    return BandPair(bands[best[1]], deep[best[2]], best[3], best[0], runner[0])

