"""Choose the superficial and deep aponeurosis among the band candidates.

The muscle is the layer between two bright bands in which oblique lines of ONE sign dominate:
subcutaneous fat above holds near-horizontal or wavy septa, a second muscle below (the soleus
under the gastrocnemius, the intermedius under the vastus lateralis) holds fascicles of the
other sign or weaker texture. Each candidate pair is scored by the sign-consistent fascicle
evidence between the two lines, scaled by a typical muscle row's, minus a fixed cost ``tau``
per row (so rows without fascicles make a pair worse), plus a small term for the bands' own
strength; the best pair wins, unless a muscle above it scores nearly as well (the superficial
muscle is the one imaged). The scale is shared by both signs, so a second muscle of weak
texture below cannot rival the imaged muscle's strong one, and the direction need not be known
beforehand. The deep line may come from its own candidates (``deep_bands``): the muscle-side
edges of the deep aponeurosis, which is often a wide diffuse bright zone.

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
    """The chosen aponeuroses, the fascicles' sign and the pair's score.

    Attributes
    ----------
    superficial, deep : Band
        The upper and the lower aponeurosis line.
    sign : {+1, -1}
        +1: the fascicles rise to the right on screen; -1: to the left.
    score : float
        The pair's score (see :func:`choose_pair`).
    runner_up_score : float
        Score of the best other pair (the score less 1 when there is none), for the quality.
    """

    superficial: Band
    deep: Band
    sign: int
    score: float
    runner_up_score: float


def _column_cumsum(v: np.ndarray) -> np.ndarray:
    # float32 is precise enough over a few hundred rows, and much cheaper than a float64 sum;
    # row by row, since numpy's accumulate down the columns of a C-ordered array is more than
    # twice as slow (the same sums, in the same order)
    v = np.asarray(v, dtype=np.float32)
    out = np.zeros((v.shape[0] + 1, v.shape[1]), np.float32)
    for i in range(v.shape[0]):
        np.add(out[i], v[i], out=out[i + 1])
    return out


def _rows(line: np.ndarray, rows: int) -> np.ndarray:
    return np.clip(np.rint(line).astype(np.intp), 0, rows)


def _shared_rows(top: float, bottom: float, other_top: float, other_bottom: float) -> float:
    """How many rows two layers share."""
    return max(0.0, min(bottom, other_bottom) - max(top, other_top))


def _sat(strength: float, strongest: float) -> float:
    """Band strength relative to the strongest, saturating at half of it: a clearly strong band
    counts fully, so a brighter skin line cannot outbid the aponeurosis below it."""
    return min(1.0, strength / max(0.5 * strongest, 1e-12))


def choose_pair(
    bands: list[Band],
    evidence: np.ndarray,
    *,
    min_thickness_px: float,
    margin_px: float,
    tau: float = 0.3,
    band_weight: float = 0.1,
    sign: int | None = None,
    deep_bands: list[Band] | None = None,
    upper_rel_score: float = 0.8,
    exclude_layer: tuple[float, float] | None = None,
    strongest: float | None = None,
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
        the row means, of either sign): rows without fascicles make a band worse.
    band_weight : float
        Weight of the two bands' strengths (relative to half the strongest candidate's,
        saturating at 1), in units of ``rows`` rows of typical muscle evidence.
    sign : {+1, -1} or None
        Force the direction; None tries both.
    deep_bands : list of Band, optional
        Candidates for the deep line (default: ``bands``); strengths are taken relative to
        the strongest of their own list.
    upper_rel_score : float
        A pair lying above the best one (its deep line no lower than the best's superficial
        line) wins when it scores at least this share of the best, repeatedly upwards: of two
        stacked muscles with similar evidence the superficial one is the one imaged (a few rows
        more or less of the lower muscle in the region must not swap them); 1 turns this off.
    exclude_layer : (float, float), optional
        Rows ``(top, bottom)`` of a layer known not to be the muscle: a pair whose layer (between
        the two bands' ``y_centre``) shares more than ``margin_px`` rows with it is not
        considered (one bounding it, or beyond it, is).
    strongest : float, optional
        The strength that the superficial candidates' strengths are relative to (default: the
        strongest of ``bands``): the strongest band in the region, when some are left out of
        ``bands`` (what counts as clearly strong does not change with which bands may bound the
        muscle).

    Returns
    -------
    BandPair or None
        None when there are too few candidates or no pair is ``min_thickness_px`` apart.
    """
    deep = bands if deep_bands is None else deep_bands
    if len(bands) < 1 or len(deep) < 1 or (deep_bands is None and len(bands) < 2):
        return None
    rows, cols = evidence.shape
    row_mean = evidence.mean(axis=1)
    xs = np.arange(cols, dtype=float)
    smax = max(b.strength for b in bands) if strongest is None else max(strongest, 1e-12)
    dmax = max(b.strength for b in deep)
    tops = [_rows(np.asarray(b.y_at(xs), dtype=float) + margin_px, rows) for b in bands]
    bottoms = [_rows(np.asarray(b.y_at(xs), dtype=float) - margin_px, rows) for b in deep]
    signs = (1, -1) if sign is None else (sign,)
    scored: list[tuple[float, int, int, int]] = []
    # one scale for both signs: a layer of weak texture must not rival a muscle of strong texture
    scale = max(float(np.quantile(row_mean, 0.9)), float(np.quantile(-row_mean, 0.9)), 1e-12)
    top_idx = np.stack(tops)  # (n_sup, cols)
    bot_idx = np.maximum(np.stack(bottoms)[None, :, :], top_idx[:, None, :])  # (n_sup, n_deep, cols)
    col_idx = np.arange(cols)
    ok = np.array([[bj.y_centre - bi.y_centre >= min_thickness_px for bj in deep] for bi in bands])
    if exclude_layer is not None:
        ok &= np.array([[_shared_rows(bi.y_centre, bj.y_centre, *exclude_layer) <= margin_px for bj in deep]
                        for bi in bands])
    strength = band_weight * rows * (np.array([_sat(b.strength, smax) for b in bands])[:, None]
                                     + np.array([_sat(b.strength, dmax) for b in deep])[None, :])
    # every pair at once, both signs from one cumulative sum: the rows between the two lines
    cum = _column_cumsum(evidence)
    ev_sum = (cum[bot_idx, col_idx].sum(axis=2) - cum[top_idx, col_idx].sum(axis=1)[:, None]) / (scale * cols)
    n_rows = (bot_idx - top_idx[:, None, :]).sum(axis=2) / cols
    for sg in signs:
        score = sg * ev_sum - tau * n_rows + strength
        for i, j in zip(*np.nonzero(ok)):
            scored.append((float(score[i, j]), int(i), int(j), sg))
    if not scored:
        return None
    scored.sort(reverse=True)
    best = scored[0]
    if best[0] > 0:
        near = [t for t in scored if t[0] >= upper_rel_score * best[0]]
        while above := [t for t in near if deep[t[2]].y_centre <= bands[best[1]].y_centre]:
            best = above[0]
    # the runner-up with a clearly different pair (for the quality score)
    runner = next((s for s in scored[1:] if (s[1], s[2]) != (best[1], best[2])), (best[0] - 1.0,))
    return BandPair(bands[best[1]], deep[best[2]], best[3], best[0], runner[0])

