"""Image motion between frames (pennaview.cine.flow) and its use by the tracking."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import cv2
import numpy as np
import pytest

from pennaview.cine.flow import (FlowParams, analysis_gradient, frame_motion, length_ratio, line_angle_change,
                                 thickness_ratio, working_image)
from pennaview.cine.run import write_cine_csv
from pennaview.cine.tracking import smooth_series
from pennaview.io.frames import Frame
from pennaview.measurement.result import Rise
from pennaview.phantom import make_phantom, phantom_frames, stretched_loop, sweep_angles
from pennaview.types import Image, Roi


def _deformed_loop(n=12, stretch_max=1.6, angle_deg=20.0):
    """A phantom whose texture is deformed by a known affine map frame to frame: compressed
    horizontally by ``1 / s_k``, so a line at ``a0`` lies at ``atan(s_k tan a0)``."""
    ph = make_phantom(shape=(300, 420), thickness_px=170, fascicle_angle_deg=angle_deg, seed=5)
    frames, region, s = stretched_loop(ph.pixels, Roi(0, 0, 420, 300), n, stretch_max=stretch_max)
    truth = np.degrees(np.arctan(s * math.tan(math.radians(angle_deg))))
    return frames, region, s, truth, ph


def test_flow_predicts_the_known_turn_of_an_affine_deformation():
    frames, region, s, truth, ph = _deformed_loop()
    works = [working_image(f, region, index=k) for k, f in enumerate(frames)]
    a = math.radians(truth[0])
    for k in range(1, len(frames)):
        mo = frame_motion(works[k - 1], works[k], region, superficial=None, deep=None)
        assert mo is not None and mo.usable and mo.correlation > 0.8
        f = np.asarray(mo.gradient)
        # the map is a horizontal compression by s_{k-1} / s_k, nothing else
        assert f[0, 0] == pytest.approx(s[k - 1] / s[k], abs=0.01)
        assert abs(f[1, 1] - 1.0) < 0.01 and abs(f[0, 1]) < 0.01 and abs(f[1, 0]) < 0.01
        step = math.degrees(line_angle_change(f, math.radians(truth[k - 1])))
        assert step == pytest.approx(truth[k] - truth[k - 1], rel=0.15)
        a += line_angle_change(f, a)
    # carried through the whole loop by the flow alone, the angle ends near the truth
    assert math.degrees(a) == pytest.approx(truth[-1], abs=0.1 * (truth[-1] - truth[0]))


def test_a_frame_of_noise_is_not_usable_motion():
    frames, region, s, truth, _ = _deformed_loop(n=3, stretch_max=1.1)
    noise = np.random.default_rng(0).random(frames[1].shape).astype(np.float32)
    a, b = working_image(frames[0], region, index=0), working_image(noise, region, index=1)
    mo = frame_motion(a, b, region)
    assert mo is not None and not mo.usable and mo.correlation < FlowParams().min_correlation


def test_geometry_of_the_increments():
    # a pure rotation by 3 deg turns every line by 3 deg, keeps lengths and thickness
    r = math.radians(3.0)
    rot = np.array([[math.cos(r), math.sin(r)], [-math.sin(r), math.cos(r)]])  # ccw on a y-down screen
    assert math.degrees(line_angle_change(rot, math.radians(25.0))) == pytest.approx(3.0)
    assert length_ratio(rot, 0.4) == pytest.approx(1.0)
    # thickness between horizontal aponeuroses: the vertical strain
    assert thickness_ratio(np.diag([0.8, 1.1]), 0.0, 0.0) == pytest.approx(1.1)
    # fascicles rising to the left: a line at analysis angle a is the screen direction
    # (-cos a, -sin a); its turn on screen, mirrored back, is the analysis frame's turn
    shear = np.array([[1.0, 0.03], [0.05, 0.97]])
    a = math.radians(20.0)
    d = shear @ np.array([-math.cos(a), -math.sin(a)])
    turned = math.atan2(-d[1], -d[0])  # mirrored back to the analysis frame
    assert line_angle_change(analysis_gradient(shear, "left"), a) == pytest.approx(turned - a)
    assert analysis_gradient(shear, "right").tolist() == shear.tolist()


def _track(frames, fps, region=None, flow=FlowParams(), **kw):
    loop = [Frame(k, k / fps, Image(np.asarray(p, np.float32))) for k, p in enumerate(frames)]
    with tempfile.TemporaryDirectory() as d:
        done = write_cine_csv(loop, Path(d) / "r.csv", roi=region, workers=1, flow=flow, **kw)
    return done


def test_flow_reaches_the_series_and_the_track_follows_the_deformation():
    frames, region, s, truth, _ = _deformed_loop(n=16)
    done = _track(frames, 30.0, region)
    motion = done.series.motion
    assert np.isnan(motion[0]).all() and np.isfinite(motion[1:]).all()
    trk = done.tracked.fascicle_angle_deg
    plain = _track(frames, 30.0, region, flow=None).tracked.fascicle_angle_deg
    err, err_plain = np.mean(np.abs(trk - truth)), np.mean(np.abs(plain - truth))
    assert err < 1.0 and err <= err_plain + 0.05


def test_a_noise_frame_does_not_drag_the_track():
    frames, region, s, truth, _ = _deformed_loop(n=16)
    frames = list(frames)
    frames[8] = np.random.default_rng(3).random(frames[8].shape).astype(np.float32)
    done = _track(frames, 30.0, region)
    motion = done.series.motion
    # neither pair that touches the noise frame gives motion
    assert np.isnan(motion[8]).all() and np.isnan(motion[9]).all()
    trk = done.tracked.fascicle_angle_deg
    keep = np.arange(16) != 8
    assert np.max(np.abs(trk[keep] - truth[keep])) < 2.0


def test_flow_tracks_a_fast_sweep_at_least_as_well_as_without():
    fps = 60.0
    truth = sweep_angles(fps, 1.14)
    imgs = [p.pixels for p in phantom_frames(list(truth), shape=(240, 280), thickness_px=120, noise=0.5, seed=3,
                                             rise=Rise.LEFT)]
    with_flow = _track(imgs, fps).tracked.fascicle_angle_deg
    without = _track(imgs, fps, flow=None).tracked.fascicle_angle_deg
    e_flow, e_plain = np.mean(np.abs(with_flow - truth)), np.mean(np.abs(without - truth))
    assert e_flow <= e_plain + 0.02 and e_flow < 0.5


def test_smoother_with_exact_increments_beats_the_smoother_alone():
    rng = np.random.default_rng(4)
    t = np.arange(120) / 60.0
    truth = 0.3 + 0.3 * np.sin(2 * np.pi * 0.8 * t) ** 2
    z = truth + rng.normal(0.0, 0.02, t.size)
    inc = np.concatenate([[np.nan], np.diff(truth)])
    plain = smooth_series(t, z)
    moved = smooth_series(t, z, increments=inc)
    assert moved.flow_steps > 100
    assert np.mean(np.abs(moved.value - truth)) < 0.5 * np.mean(np.abs(plain.value - truth))


def test_increments_that_miss_the_motion_cost_nothing():
    # a flow that sees no motion while the quantity moves (texture that does not follow the
    # fascicles): the track must stay the one without flow
    rng = np.random.default_rng(5)
    t = np.arange(120) / 60.0
    truth = 0.3 + 0.3 * np.sin(2 * np.pi * 0.8 * t) ** 2
    z = truth + rng.normal(0.0, 0.02, t.size)
    plain = smooth_series(t, z)
    blind = smooth_series(t, z, increments=np.zeros(t.size))
    assert np.mean(np.abs(blind.value - truth)) <= np.mean(np.abs(plain.value - truth)) + 1e-3


def _steepening(n=48, fps=30.0, sd=0.004, seed=6):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fps
    s = 1.0 + 1.2 * np.arange(n) / (n - 1)
    truth = np.arctan(s * math.tan(math.radians(15.0)))
    return t, truth, truth + rng.normal(0.0, sd, n)


@pytest.mark.parametrize("seen, slack_deg, max_deg", [(0.95, 0.02, 0.5), (0.85, 0.15, 1.0)])
def test_a_flow_that_underestimates_the_motion_costs_little(seen, slack_deg, max_deg):
    # DIS missed up to 4 % of the strain on the real sets (pennaview.cine.flow): a flow that sees
    # 95 % of every step is as good as none; even one that sees 85 % stays within a fraction of
    # a degree (the offset takes up the difference within the flow's error allowance)
    t, truth, z = _steepening()
    inc = np.concatenate([[np.nan], seen * np.diff(truth)])
    plain = smooth_series(t, z)
    moved = smooth_series(t, z, increments=inc)
    assert moved.flow_steps == t.size - 1
    assert np.mean(np.abs(moved.value - truth)) <= np.mean(np.abs(plain.value - truth)) + math.radians(slack_deg)
    assert np.max(np.abs(moved.value - truth)) < math.radians(max_deg)


def test_frames_locked_onto_another_structure_are_outvoted_by_the_flow():
    # six early frames read a structure 45 deg steeper (the per-frame estimate's wrong mode):
    # without flow the track ramps down from them; with it they are refused
    t, truth, z = _steepening()
    wrong = np.array([0, 1, 2, 3, 6, 7])
    z = z.copy()
    z[wrong] += math.radians(45.0)
    inc = np.concatenate([[np.nan], np.diff(truth)])
    rate = math.radians(300.0)
    plain = smooth_series(t, z, max_rate=rate)
    moved = smooth_series(t, z, max_rate=rate, increments=inc)
    right = np.setdiff1d(np.arange(t.size), wrong)
    assert np.max(np.abs(moved.value - truth)) < math.radians(1.0)
    assert np.mean(np.abs(moved.value[right] - truth[right])) < np.mean(np.abs(plain.value[right] - truth[right]))
    assert moved.refused[wrong].all()


def test_the_motion_is_mirrored_by_the_loops_direction_not_by_a_blank_first_frame():
    # a blank first frame is measured before the reference, without a direction (Rise.RIGHT by
    # default); the loop's frames rise to the left: their motion must be mirrored
    from pennaview.cine.flow import FrameMotion
    from pennaview.cine.series import CineSeries
    from pennaview.cine.stream import FrameResult
    from pennaview.measurement.result import Measurement

    roi = Roi(0, 0, 10, 10)
    blank = Measurement(roi, Rise.RIGHT, None, None, None, None, None, 0.0)
    left = Measurement(roi, Rise.LEFT, 0.3, None, None, None, None, 0.9)
    mo = FrameMotion(((1.0, 0.02), (0.03, 1.0)), (0.0, 0.0), 0.9, 1000, True, 0.001)
    s = CineSeries()
    s.append(FrameResult(0, 0.0, blank))
    s.append(FrameResult(1, 1 / 30, left, motion=mo))
    s.append(FrameResult(2, 2 / 30, None, motion=mo))  # not measured: the loop's direction
    assert s.motion[1].tolist() == analysis_gradient(mo.gradient, "left").tolist()
    assert s.motion[2].tolist() == analysis_gradient(mo.gradient, "left").tolist()


def test_a_long_still_loop_with_exact_flow_looks_only_at_nearby_frames():
    # repeated frames (a still probe, a screen recording's duplicated frames) give flow steps of
    # exactly zero with no error: the offset's robust start must not take the median of the whole
    # loop at every frame (that made it quadratic: 40,000 frames took 25 s a quantity)
    from pennaview.cine.tracking import _LEVEL_MEDIAN_HALF, _level_median

    n = 2_000
    y = np.random.default_rng(0).normal(0.0, 0.01, n)
    q = np.full(n - 1, 1e-12)
    start = _level_median(y, q, 1e-4)
    assert start.shape == (n,) and np.all(np.abs(start) < 0.01)
    far = y.copy()
    far[1000 + _LEVEL_MEDIAN_HALF + 1:] += 5.0  # frames beyond the window moved far away
    moved = _level_median(far, q, 1e-4)
    assert moved[1000] == start[1000] and moved[0] == start[0]


def test_a_flow_agreement_of_zero_is_accepted_and_does_not_divide_by_it():
    # TrackParams takes any non-negative flow_agreement; 0 must not crash the windows' check
    from pennaview.cine.tracking import TrackParams

    rng = np.random.default_rng(5)
    t = np.arange(120) / 60.0
    z = 0.3 + rng.normal(0.0, 0.02, t.size)
    tr = smooth_series(t, z, increments=np.zeros(t.size), params=TrackParams(flow_agreement=0.0))
    assert np.isfinite(tr.value).all()


@pytest.mark.parametrize("shape", [(3, 30), (2, 29), (29,), (1, 30)])
def test_increments_of_the_wrong_shape_are_refused(shape):
    t = np.arange(30) / 30.0
    with pytest.raises(ValueError, match=r"`increments` must have shape \(30,\) or \(2, 30\), got \(" + ", ".join(map(str, shape))):
        smooth_series(t, np.linspace(0.0, 1.0, 30), increments=np.zeros(shape))
