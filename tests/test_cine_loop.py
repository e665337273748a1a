"""What time adds: one direction per loop, jumps refused, fast contractions followed without lag."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from pennaview.cine.direction import LoopDirection, LoopDirectionParams, loop_direction
from pennaview.cine.run import write_cine_csv
from pennaview.cine.tracking import smooth_series
from pennaview.io.frames import Frame
from pennaview.phantom import lag_frames, phantom_frames, stretched_loop, sweep_angles
from pennaview.measurement.result import Rise
from pennaview.types import Image, Roi


def _loop(images, fps):
    return [Frame(k, k / fps, Image(np.asarray(p, np.float32))) for k, p in enumerate(images)]


def _csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _col(rows, name):
    return np.array([float(r[name]) if r[name] else np.nan for r in rows])


# -- the loop's direction, decided once


def test_loop_direction_counts_and_flips():
    d = loop_direction([1.0, 0.5, np.nan, -0.2], rise="left", source="loop", frame_index=[3, 4, 5, 6])
    assert (d.frames_measured, d.frames_agree, d.frames_against, d.flip) == (3, 2, 1, False)
    assert d.evidence_sum == pytest.approx(1.3) and d.warnings == ()
    assert "rise to the left in every frame" in d.describe() and "2 of 3" in d.describe()
    against = loop_direction([-1.0, -0.5, 0.3], rise="right", source="loop")
    assert against.flip and against.other == "left"
    # a given direction and a second pass are never overturned; most frames against is not enough
    # when the summed evidence is for it
    assert not loop_direction([-1.0, -0.5, 0.3], rise="right", source="given").flip
    assert not loop_direction([-1.0, -0.5, 0.3], rise="right", source="loop", revised=True).flip
    assert not loop_direction([-0.1, -0.1, 2.0], rise="right", source="loop").flip


def test_runs_against_the_loop_are_named_not_flipped():
    ev = [1.0] * 30 + [-0.8] * 12 + [1.0] * 20 + [-0.5, -0.5] + [1.0] * 6
    d = loop_direction(ev, rise="right", source="loop", frame_index=range(100, 100 + len(ev)))
    assert not d.flip
    assert d.runs_against == ((130, 141),)  # the two-frame slip is not a run
    assert "frames 130-141" in d.warnings[0] and "left" in d.warnings[0]
    short = loop_direction(ev, rise="right", source="loop", params=LoopDirectionParams(min_run_frames=2, min_run_share=0.0))
    assert len(short.runs_against) == 2


def test_loop_direction_rejects_bad_arguments():
    with pytest.raises(ValueError, match="rise"):
        loop_direction([1.0], rise="up", source="loop")
    with pytest.raises(ValueError, match="source"):
        loop_direction([1.0], rise="right", source="detected")
    with pytest.raises(ValueError, match="frame_index"):
        loop_direction([1.0, 2.0], rise="right", source="loop", frame_index=[0])
    with pytest.raises(ValueError, match="min_run_share"):
        LoopDirectionParams(min_run_share=2.0)


@pytest.mark.parametrize("first", ["right", "left"])
def test_a_misleading_first_frame_does_not_set_the_loop(first, tmp_path):
    # frame 0 rises the other way from the 15 frames after it: the loop is measured again
    # with the direction of the frames, and every row says so
    other = "left" if first == "right" else "right"
    head = next(phantom_frames([20.0], shape=(240, 280), thickness_px=120, seed=5, rise=Rise(first))).pixels
    rest = [p.pixels for p in phantom_frames([20.0 + 0.2 * k for k in range(15)], shape=(240, 280),
                                             thickness_px=120, seed=6, rise=Rise(other))]
    done = write_cine_csv(_loop([head, *rest], 30.0), tmp_path / "r.csv", workers=1)
    rows = _csv(done.path)
    assert {r["fascicles_rise"] for r in rows} == {other} and {r["rise_source"] for r in rows} == {"loop"}
    assert done.direction.rise == other and done.direction.revised and not done.direction.flip
    assert "decided from all frames, after a second pass" in done.direction.describe()
    assert "against the direction decided for the loop" in rows[0]["warning"]
    assert np.nanmax(np.abs(_col(rows, "fascicle_angle_raw_deg")[1:] - (20.0 + 0.2 * np.arange(15)))) < 1.0


def test_direction_messages_name_the_argument_as_python_spells_it():
    given = loop_direction([-1.0] * 12, rise="right", source="given")
    assert "given (`rise`)" in given.describe() and given.warnings[0].endswith("(check `rise`)")
    found = loop_direction([1.0] * 30 + [-0.8] * 12 + [1.0] * 20, rise="right", source="loop")
    assert found.warnings[0].endswith("or give `rise`)")
    assert not any("--" in w for w in (given.describe(), *given.warnings, *found.warnings))


def test_a_loop_read_once_against_its_first_frame_says_which_rise_to_give(tmp_path):
    """Frames that cannot be read again are not measured the other way: the warning says which
    direction to give, in the library's words, or in the caller's (``wording``)."""
    from pennaview.cli import option_words

    head = next(phantom_frames([20.0], shape=(240, 280), thickness_px=120, seed=5, rise=Rise.RIGHT)).pixels
    rest = [p.pixels for p in phantom_frames([20.0 + 0.2 * k for k in range(15)], shape=(240, 280),
                                             thickness_px=120, seed=6, rise=Rise.LEFT)]
    for wording, said in ((None, "give `rise` left if they do"), (option_words, "give `--rise` left if they do")):
        done = write_cine_csv(iter(_loop([head, *rest], 30.0)), tmp_path / "r.csv", workers=1, wording=wording)
        assert done.direction.flip and any(w.endswith(said) for w in done.warnings), done.warnings
        assert _csv(done.path)[-1]["warning"].endswith(said)


def test_two_recordings_joined_keep_one_direction_and_name_the_frames(tmp_path):
    angles = [18.0 + 0.1 * k for k in range(24)]
    right = [p.pixels for p in phantom_frames(angles, shape=(240, 280), thickness_px=120, seed=7)]
    left = [np.ascontiguousarray(p[:, ::-1]) for p in right[:10]]  # the probe turned over
    done = write_cine_csv(_loop(right + left, 30.0), tmp_path / "r.csv", workers=1)
    rows = _csv(done.path)
    assert {r["fascicles_rise"] for r in rows} == {"right"}  # never flipped silently
    assert done.direction.runs_against == ((24, 33),)
    assert any("frames 24-33" in w for w in done.warnings)
    assert "frames 24-33" in rows[-1]["warning"]


def test_a_given_direction_holds_for_every_frame_and_is_checked(tmp_path):
    imgs = [p.pixels for p in phantom_frames([22.0] * 8, shape=(240, 280), thickness_px=120, seed=8, rise=Rise.LEFT)]
    done = write_cine_csv(_loop(imgs, 30.0), tmp_path / "r.csv", workers=1, rise="right")
    rows = _csv(done.path)
    assert {r["fascicles_rise"] for r in rows} == {"right"} and {r["rise_source"] for r in rows} == {"given"}
    assert done.direction.source == "given" and done.direction.frames_against == 8
    assert any("frames 0-7" in w and "check `rise`" in w for w in done.warnings)


# -- continuity


def test_a_jump_no_muscle_makes_is_refused_and_a_fast_contraction_is_not():
    fps = 60.0
    truth = sweep_angles(fps, 1.14)  # 12 -> 50 -> 12 deg, 20 deg in 0.3 s on average
    t = np.arange(truth.size) / fps
    z = truth + np.random.default_rng(1).normal(0.0, 0.3, truth.size)
    z[40] += 25.0  # one wild frame: 25 deg in 17 ms
    tr = smooth_series(t, np.radians(z), max_rate=math.radians(300.0))
    assert np.flatnonzero(tr.refused).tolist() == [40]
    assert abs(math.degrees(tr.value[40]) - truth[40]) < 1.0  # the track is not pulled
    assert tr.weight[40] == 0.0
    clean = smooth_series(t, np.radians(truth), max_rate=math.radians(300.0))
    assert not clean.refused.any()
    assert not smooth_series(t, np.radians(z)).refused.any()  # no rate: nothing refused


def test_a_refused_frame_keeps_its_raw_value_with_a_warning(tmp_path):
    angles = [20.0 + 0.1 * k for k in range(20)]
    imgs = [p.pixels for p in phantom_frames(angles, shape=(240, 280), thickness_px=120, seed=9)]
    imgs[10] = next(phantom_frames([40.0], shape=(240, 280), thickness_px=120, seed=9)).pixels
    rows = _csv(write_cine_csv(_loop(imgs, 30.0), tmp_path / "r.csv", workers=1).path)
    raw, trk = _col(rows, "fascicle_angle_raw_deg"), _col(rows, "fascicle_angle_deg")
    assert raw[10] == pytest.approx(40.0, abs=1.0)
    assert trk[10] == pytest.approx(21.0, abs=1.0)
    assert "single-frame fascicle angle refused" in rows[10]["warning"]
    assert "fascicle_angle_raw_deg" in rows[10]["warning"]
    assert not any("refused" in r["warning"] for k, r in enumerate(rows) if k != 10)


@pytest.mark.parametrize(("fps", "rise"), [(30.0, "right"), (30.0, "left"), (60.0, "right")])
def test_a_fast_contraction_is_followed_without_lag(fps, rise, tmp_path):
    # (all rates and both directions, fast and slow: scripts/benchmark_cine.py)
    truth = sweep_angles(fps, 1.14)
    imgs = [p.pixels for p in phantom_frames(list(truth), shape=(240, 280), thickness_px=120, noise=0.5,
                                             seed=3, rise=Rise(rise))]
    done = write_cine_csv(_loop(imgs, fps), tmp_path / "r.csv", workers=2)
    rows = _csv(done.path)
    assert {r["fascicles_rise"] for r in rows} == {rise}
    trk = _col(rows, "fascicle_angle_deg")
    assert np.mean(np.abs(trk - truth)) <= 0.5
    assert abs(lag_frames(trk, truth)) <= 1.0
    peak = int(np.argmax(truth))
    assert abs(trk[peak] - truth[peak]) <= 1.0  # the peak is not cut
    assert not any("refused" in r["warning"] for r in rows)


def _labelled_sample(labelled_dir, per_set=2):
    import cv2

    from pennaview.io.convert import to_grey

    with open(labelled_dir / "labels.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    picked = []
    for name in ("vl-ge-logiq", "gm-telemed", "gm-philips"):
        of_set = [r for r in rows if r["set"] == name]
        picked += of_set[:: max(1, len(of_set) // per_set)][:per_set]
    for r in picked:
        raw = cv2.imread(str(labelled_dir / r["path"]), cv2.IMREAD_UNCHANGED)
        pixels = to_grey(raw, channel_order="bgr", source=r["path"])
        roi = Roi.parse(r["roi"]) if r["roi"].strip() else Roi.full(pixels.shape)
        yield r["path"], pixels, roi, r["fascicles_rise"]


@pytest.mark.realdata
def test_real_images_steepened_frame_by_frame_keep_their_direction_and_follow(labelled_dir, tmp_path):
    errors = []
    for k, (name, pixels, roi, rise) in enumerate(_labelled_sample(labelled_dir)):
        frames, region, s = stretched_loop(pixels, roi, 16)
        rows = _csv(write_cine_csv(_loop(frames, 30.0), tmp_path / f"{k}.csv", roi=region, workers=1).path)
        assert {r["fascicles_rise"] for r in rows} == {rise}, name
        raw, trk = np.radians(_col(rows, "fascicle_angle_raw_deg")), _col(rows, "fascicle_angle_deg")
        # the loop's own angle at s = 1 (label-free), then atan(s tan a) frame by frame
        a0 = np.nanmedian(np.arctan(np.tan(raw) / s))
        errors.append(np.nanmean(np.abs(trk - np.degrees(np.arctan(s * np.tan(a0))))))
    assert np.mean(errors) <= 1.5, errors


def test_compare_measures_a_loop_with_the_same_one_direction(tmp_path):
    # pennaview compare's series (coupling.measure_series) decides the direction as cine does
    import cv2

    from pennaview.coupling import measure_series

    head = next(phantom_frames([20.0], shape=(240, 280), thickness_px=120, seed=5, rise=Rise.LEFT)).pixels
    rest = [p.pixels for p in phantom_frames([20.0 + 0.2 * k for k in range(11)], shape=(240, 280),
                                             thickness_px=120, seed=6)]
    for k, img in enumerate([head, *rest]):
        cv2.imwrite(str(tmp_path / f"frame_{k:02d}.png"), np.clip(img * 255 + 0.5, 0, 255).astype(np.uint8))
    s = measure_series(tmp_path, fps_hz=30.0, mm_per_px=0.1, tracked=False)
    truth = 20.0 + 0.2 * np.arange(11)
    assert np.nanmax(np.abs(np.degrees(s.pennation_rad[1:]) - truth)) < 1.0
