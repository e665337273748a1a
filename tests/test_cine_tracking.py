"""The robust Kalman/RTS smoother: closer to the truth than the raw series, no drift, outliers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pennaview.cine.tracking import TrackParams, smooth_series


def _noisy(n, fps, sd, seed, outlier_frac=0.0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fps
    truth = 18.0 + 4.0 * np.sin(2 * np.pi * 0.4 * t)
    z = truth + rng.normal(0.0, sd, n)
    out = rng.random(n) < outlier_frac
    z[out] += rng.choice([-1, 1], out.sum()) * rng.uniform(8, 20, out.sum())
    return t, truth, z, out


def test_smoother_beats_raw_on_a_moving_angle():
    t, truth, z, _ = _noisy(300, 50.0, 1.0, seed=1)
    tr = smooth_series(t, z)
    raw_err = np.mean(np.abs(z - truth))
    trk_err = np.mean(np.abs(tr.value - truth))
    assert trk_err < 0.4 * raw_err
    # posterior sd is a fair error scale: most errors within 3 sd
    assert np.mean(np.abs(tr.value - truth) < 3 * tr.sd) > 0.9


def test_outliers_barely_pull_the_track():
    t, truth, z, out = _noisy(300, 50.0, 0.5, seed=2, outlier_frac=0.08)
    robust = smooth_series(t, z)
    plain = smooth_series(t, z, params=TrackParams(huber_k=math.inf))
    assert np.mean(np.abs(robust.value - truth)) < np.mean(np.abs(plain.value - truth))
    assert np.mean(np.abs(robust.value - truth)) < 0.5
    # the outliers end with small weights, the others near 1
    assert np.median(robust.weight[out]) < 0.3 < np.median(robust.weight[~out])


def test_low_quality_frames_count_less():
    t, truth, z, _ = _noisy(200, 50.0, 0.3, seed=3)
    q = np.ones_like(z)
    bad = np.arange(0, 200, 5)
    z[bad] += 6.0  # a consistent bias on frames the measurement itself distrusts
    q[bad] = 0.05
    weighted = smooth_series(t, z, quality=q)
    unweighted = smooth_series(t, z)
    assert np.mean(np.abs(weighted.value - truth)) < 0.5 * np.mean(np.abs(unweighted.value - truth))


def test_no_drift_over_a_long_loop():
    rng = np.random.default_rng(4)
    n = 10_000
    t = np.arange(n) / 100.0
    z = 15.0 + rng.normal(0.0, 1.0, n)
    tr = smooth_series(t, z)
    first, last = tr.value[:1000] - 15.0, tr.value[-1000:] - 15.0
    assert abs(first.mean()) < 0.15 and abs(last.mean()) < 0.15
    assert np.max(np.abs(tr.value - 15.0)) < 0.5


def test_missing_values_stay_missing_and_uneven_times_work():
    t, truth, z, _ = _noisy(120, 30.0, 0.5, seed=5)
    t = np.sort(t + np.random.default_rng(5).uniform(0, 0.02, t.size))  # uneven intervals
    z[[10, 11, 50]] = np.nan
    tr = smooth_series(t, z)
    assert np.isnan(tr.value[[10, 11, 50]]).all()
    ok = ~np.isnan(z)
    assert np.isfinite(tr.value[ok]).all()
    assert np.mean(np.abs(tr.value[ok] - truth[ok])) < np.mean(np.abs(z[ok] - truth[ok]))


def test_too_few_values_are_returned_as_they_are():
    tr = smooth_series([0.0, 1.0, 2.0], [np.nan, 3.0, 4.0])
    assert np.isnan(tr.value[0]) and tr.value[1:].tolist() == [3.0, 4.0]
    empty = smooth_series([], [])
    assert empty.value.size == 0


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="times_s"):
        smooth_series([0.0, 2.0, 1.0], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="differ in length"):
        smooth_series([0.0, 1.0], [1.0])
    with pytest.raises(ValueError, match="smoothness"):
        TrackParams(smoothness=-1.0)


@settings(max_examples=25, deadline=None)
@given(
    level=st.floats(-50, 50),
    slope=st.floats(-20, 20),
    n=st.integers(5, 60),
)
def test_a_straight_line_is_kept(level, slope, n):
    # Constant-velocity motion is the model's own: a noiseless line comes back unchanged.
    t = np.arange(n) / 25.0
    z = level + slope * t
    tr = smooth_series(t, z)
    assert np.allclose(tr.value, z, rtol=0, atol=1e-4 * (1 + abs(level) + abs(slope)))
