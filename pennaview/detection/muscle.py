"""Choose the superficial and deep aponeurosis among the band candidates.

The muscle is the layer between two bright bands in which oblique ridges of ONE sign dominate:
subcutaneous fat above holds near-horizontal ridges, a second muscle below (the soleus under
the gastrocnemius) holds other or weaker oblique texture. Each candidate pair and each sign is
scored by the sign-consistent oblique evidence between the two lines (minus a fixed share
``tau`` of all ridge evidence there, so adding rows without fascicles costs) plus the bands' own
strength; the best pair wins.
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


def _band_sum(cum: np.ndarray, top: np.ndarray, bottom: np.ndarray) -> float:
    rows = cum.shape[0] - 1
    t = np.clip(np.round(top).astype(int), 0, rows)
    b = np.clip(np.round(bottom).astype(int), 0, rows)
    b = np.maximum(b, t)
    cols = np.arange(cum.shape[1])
    return float((cum[b, cols] - cum[t, cols]).sum())


def choose_pair(
    bands: list[Band],
    signed: np.ndarray,
    total: np.ndarray,
    *,
    min_thickness_px: float,
    margin_px: float,
    tau: float = 0.2,
    band_weight: float = 0.15,
    sign: int | None = None,
) -> BandPair | None:
    """The best (superficial, deep, sign) among the candidates, or None if no pair fits.

    Parameters
    ----------
    bands : list of Band
        Candidates, any order.
    signed, total : ndarray, shape (rows, cols)
        From :func:`pennaview.detection.fascicle.signed_oblique`.
    min_thickness_px : float
        Smallest allowed distance between the two lines at the centre.
    margin_px : float
        Rows next to each line left out of the texture sum (the bands' own blur).
    sign : {+1, -1} or None
        Force the direction; None tries both.
    """
    if len(bands) < 2:
        return None
    rows, cols = signed.shape
    cs = _column_cumsum(signed)
    ct = _column_cumsum(total)
    norm = max(float(total.mean()) * cols, 1e-12)
    xs = np.arange(cols, dtype=float)
    smax = max(b.strength for b in bands)
    lines = [np.asarray(b.y_at(xs), dtype=float) for b in bands]
    signs = (1, -1) if sign is None else (sign,)
    scored: list[tuple[float, int, int, int]] = []
    for i, bi in enumerate(bands):
        for j, bj in enumerate(bands):
            if bj.y_centre - bi.y_centre < min_thickness_px:
                continue
            top = lines[i] + margin_px
            bot = lines[j] - margin_px
            s_sum = _band_sum(cs, top, bot) / norm
            t_sum = _band_sum(ct, top, bot) / norm
            for sg in signs:
                texture = sg * s_sum - tau * t_sum
                score = texture + band_weight * rows * (bi.strength + bj.strength) / smax
                scored.append((score, i, j, sg))
    if not scored:
        return None
    scored.sort(reverse=True)
    best = scored[0]
    # the runner-up with a clearly different pair (for the quality score)
    runner = next((s for s in scored[1:] if (s[1], s[2]) != (best[1], best[2])), (best[0] - 1.0,))
    return BandPair(bands[best[1]], bands[best[2]], best[3], best[0], runner[0])
