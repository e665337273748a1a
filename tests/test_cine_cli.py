"""``pennaview cine`` on inputs the tests build: AVI, multi-frame DICOM, TIFF stack, frame folder."""

from __future__ import annotations

import csv
import io
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import tifffile
from typer.testing import CliRunner

from pennaview.cine.table import COLUMNS, part_path
from pennaview.cli import app
from pennaview.phantom import phantom_frames
from writers import sigterm_once_rows, to_u8, write_avi, write_dicom

runner = CliRunner()
SHAPE = (240, 280)
ANGLES = [18.0 + 0.5 * k for k in range(12)]


@pytest.fixture(scope="module")
def loop():
    """Twelve 240x280 phantom frames (uint8) with a rising fascicle angle, and their truth."""
    ph = list(phantom_frames(ANGLES, shape=SHAPE, thickness_px=120, seed=4))
    return [to_u8(p.pixels) for p in ph], [p.truth for p in ph]


def _run(args):
    res = runner.invoke(app, ["cine", *map(str, args)])
    assert res.exit_code == 0, (res.exit_code, res.stderr, res.exception)
    return res


def _rows(path_or_text):
    text = Path(path_or_text).read_text() if isinstance(path_or_text, Path) else path_or_text
    reader = csv.DictReader(io.StringIO(text))
    assert tuple(reader.fieldnames) == COLUMNS
    return list(reader)


def _angles(rows, col="fascicle_angle_deg"):
    return np.array([float(r[col]) if r[col] else np.nan for r in rows])


def test_avi(tmp_path, loop):
    frames, truth = loop
    avi = write_avi(tmp_path / "loop.avi", frames, fps=25.0)
    out = tmp_path / "res.csv"
    plot = tmp_path / "fig.png"
    res = _run([avi, "--out", out, "--plot", plot, "--mm-per-px", "0.1", "--workers", "2"])
    rows = _rows(out)
    assert len(rows) == 12 and [int(r["frame"]) for r in rows] == list(range(12))
    assert [float(r["time_s"]) for r in rows] == pytest.approx([k / 25 for k in range(12)], abs=1e-6)
    assert all(r["tracked"] == "1" and r["warning"] == "" for r in rows)
    th_px, th_mm = _angles(rows, "thickness_px"), _angles(rows, "thickness_mm")
    assert th_mm == pytest.approx(th_px * 0.1, abs=2e-3)
    assert th_px == pytest.approx(120, abs=8)
    err = np.abs(_angles(rows) - ANGLES)
    assert err.mean() < 1.0
    assert plot.read_bytes()[:4] == b"\x89PNG"
    assert "12 frames" in res.stderr and str(out) in res.stderr
    assert not part_path(out).exists()


def test_stdout_without_out_and_quiet(tmp_path, loop):
    frames, _ = loop
    avi = write_avi(tmp_path / "loop.avi", frames[:6], fps=30.0)
    res = _run([avi, "--quiet", "--workers", "1"])
    rows = _rows(res.stdout)
    assert len(rows) == 6 and res.stderr == ""


def test_multiframe_dicom_uneven_times_and_scale(tmp_path, loop):
    frames, _ = loop
    steps_ms = [0, 33, 40, 33, 20, 33, 33, 50, 33, 33, 33, 25]
    dcm = write_dicom(tmp_path / "loop.dcm", frames, FrameTimeVector=steps_ms, PixelSpacing=[0.2, 0.2])
    out = tmp_path / "res.csv"
    _run([dcm, "--out", out, "--quiet"])
    rows = _rows(out)
    assert [float(r["time_s"]) for r in rows] == pytest.approx(np.cumsum(steps_ms) / 1000.0, abs=1e-6)
    assert _angles(rows, "fascicle_length_mm") == pytest.approx(_angles(rows, "fascicle_length_px") * 0.2, abs=2e-3)


def test_tiff_stack_needs_fps(tmp_path, loop):
    frames, _ = loop
    tif = tmp_path / "loop.tif"
    tifffile.imwrite(tif, np.stack(frames[:8]))
    res = runner.invoke(app, ["cine", str(tif), "--out", str(tmp_path / "x.csv")])
    assert res.exit_code == 2 and res.stderr.startswith("error: ") and "--fps" in res.stderr
    assert not (tmp_path / "x.csv").exists()
    out = tmp_path / "res.csv"
    _run([tif, "--fps", "50", "--out", out, "--quiet"])
    rows = _rows(out)
    assert [float(r["time_s"]) for r in rows] == pytest.approx([k / 50 for k in range(8)])
    assert all(r["thickness_mm"] == "" for r in rows)  # no scale known: millimetres left empty


def test_folder_with_a_broken_frame(tmp_path, loop):
    frames, _ = loop
    d = tmp_path / "frames"
    d.mkdir()
    for k, f in enumerate(frames[:10], start=1):
        cv2.imwrite(str(d / f"frame_{k}.png"), f)
    (d / "frame_4.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"garbage" * 10)
    (d / "notes.txt").write_text("not a frame")
    out = tmp_path / "res.csv"
    _run([d, "--fps", "20", "--out", out, "--quiet", "--roi", "0,0,280,240"])
    rows = _rows(out)
    assert len(rows) == 10
    assert [float(r["time_s"]) for r in rows] == pytest.approx([k / 20 for k in range(10)])
    broken = rows[3]  # frame_4.png in natural order (frame_10 comes last)
    assert broken["fascicle_angle_deg"] == "" and broken["tracked"] == "0" and "frame_4.png" in broken["warning"]
    others = [r for i, r in enumerate(rows) if i != 3]
    assert all(r["fascicle_angle_deg"] and r["roi_w"] == "280" for r in others)
    # natural order: the angles rise with the frame number, frame_10 last
    got = _angles(others)
    want = np.array([ANGLES[i] for i in range(10) if i != 3])
    assert np.mean(np.abs(got - want)) < 1.0


def test_a_frame_of_another_size_is_skipped_with_a_warning(tmp_path, loop):
    """One region is measured in every frame: a frame of another size is not measured in it."""
    frames, _ = loop
    d = tmp_path / "frames"
    d.mkdir()
    for k in range(3):
        cv2.imwrite(str(d / f"f{k}.png"), frames[k] if k != 1 else cv2.resize(frames[k], (340, 260)))
    rows = _rows(_run([d, "--fps", "20", "--quiet", "--workers", "1"]).stdout)
    assert [bool(r["fascicle_angle_raw_deg"]) for r in rows] == [True, False, True]
    assert rows[1]["warning"] == (f"frame 1: {d / 'f1.png'} is 340x260 px, unlike the frames before it (280x240 px): "
                                  "the frames of a loop share one size; skipped")


def test_truncated_video_ends_with_a_warning(tmp_path, loop):
    frames, _ = loop
    avi = write_avi(tmp_path / "full.avi", frames * 2)
    cut = tmp_path / "cut.avi"
    data = avi.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.6)])
    out = tmp_path / "res.csv"
    res = _run([cut, "--out", out, "--quiet"])
    rows = _rows(out)
    assert 5 < len(rows) < 24
    assert "ended after" in rows[-1]["warning"] and rows[-1]["fascicle_angle_deg"] == ""
    # a warning line too, even with --quiet (which silences progress only)
    assert any(ln.startswith("warning: ") and "ended after" in ln for ln in res.stderr.splitlines())
    assert all(r["fascicle_angle_deg"] for r in rows[:-1])


def test_bad_input_is_one_error_line(tmp_path):
    still = tmp_path / "still.png"
    cv2.imwrite(str(still), np.zeros((50, 60), np.uint8))
    for args in ([still], [tmp_path / "missing.avi"], [still, "--fps", "-3"], [still, "--plot", "fig.xyz"]):
        res = runner.invoke(app, ["cine", *map(str, args)])
        assert res.exit_code == 2, (args, res.stderr)
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in res.stderr


def test_roi_outside_the_frames_leaves_no_file(tmp_path, loop):
    frames, _ = loop
    avi = write_avi(tmp_path / "loop.avi", frames[:4])
    out = tmp_path / "res.csv"
    res = runner.invoke(app, ["cine", str(avi), "--roi", "100,100,400,400", "--out", str(out)])
    assert res.exit_code == 2 and "outside" in res.stderr
    assert not out.exists() and not part_path(out).exists()


def test_sigterm_keeps_the_finished_frames(tmp_path, loop):
    frames, _ = loop
    avi = write_avi(tmp_path / "long.avi", frames * 40)  # 480 frames
    out = tmp_path / "res.csv"
    part = part_path(out)
    code, err = sigterm_once_rows([sys.executable, "-m", "pennaview", "cine", str(avi), "--out", str(out),
                                   "--workers", "2"], part)
    assert code == 130, err
    assert not part.exists()
    rows = _rows(out)
    assert 20 <= len(rows) < 480
    assert [int(r["frame"]) for r in rows] == list(range(len(rows)))
    assert all(r["fascicle_angle_deg"] and r["tracked"] == "0" for r in rows)
    assert b"finished frames are in" in err


def test_progress_line_shows_frames_rate_and_time_left(capsys):
    from pennaview.cli._progress import ProgressLine as _Progress

    p = _Progress("frames", enabled=True, tty=True, every_s=0.0)
    p.start(100)
    for _ in range(40):
        p.step()
    p.done()
    err = capsys.readouterr().err
    last = err.strip().split("\r")[-1]
    assert last.startswith("40/100 frames") and "frames/s" in last and "left" in last
    quiet = _Progress("frames", enabled=False)
    quiet.start(10)
    quiet.step()
    quiet.done()
    assert capsys.readouterr().err == ""


def test_no_track_keeps_raw_values(tmp_path, loop):
    frames, _ = loop
    avi = write_avi(tmp_path / "loop.avi", frames[:8])
    out = tmp_path / "res.csv"
    _run([avi, "--out", out, "--quiet", "--no-track", "--workers", "1"])
    rows = _rows(out)
    assert all(r["tracked"] == "0" and r["fascicle_angle_deg"] == r["fascicle_angle_raw_deg"] for r in rows)


@pytest.mark.parametrize("rise", [None, "right", "left"])
def test_rise_is_given_to_every_frame(tmp_path, loop, rise):
    """The phantom loop rises right: without --rise it is detected, with it every frame is
    measured with the given direction (a wrong one is said to be against the image)."""
    frames, _ = loop
    avi = write_avi(tmp_path / "loop.avi", frames[:6], fps=30.0)
    out = tmp_path / "res.csv"
    _run([avi, "--out", out, "--workers", "1", "--quiet"] + (["--rise", rise] if rise else []))
    rows = _rows(out)
    assert {r["rise_source"] for r in rows} == {"given" if rise else "loop"}
    assert {r["fascicles_rise"] for r in rows} == {rise or "right"}
    assert all(("check `--rise`" in r["warning"]) == (rise == "left") for r in rows)


def test_a_truncated_video_leaks_no_decoder_log(tmp_path, loop):
    """FFmpeg's own lines (``[mjpeg @ 0x...] ...``) go to the process's stderr, past Python:
    run the command as a user does, without the variable that silences them."""
    import os
    import subprocess

    frames, _ = loop
    data = write_avi(tmp_path / "full.avi", frames * 2).read_bytes()
    for k, share in enumerate((0.3, 0.45, 0.6, 0.75)):  # cuts inside a frame's JPEG data
        cut = tmp_path / f"cut{k}.avi"
        cut.write_bytes(data[: int(len(data) * share)])
        env = {key: v for key, v in os.environ.items() if key != "OPENCV_FFMPEG_LOGLEVEL"}
        res = subprocess.run([sys.executable, "-m", "pennaview", "cine", str(cut), "--out", str(tmp_path / f"r{k}.csv"),
                              "--quiet", "--workers", "1"], capture_output=True, text=True, env=env, timeout=120)
        assert res.returncode == 0, res.stderr
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("warning: ") and "ended after" in lines[0], res.stderr


@pytest.mark.parametrize("n_frames", [3, 12])  # fewer, and more, than the frames tried as the reference
def test_a_loop_where_no_frame_is_measured_decides_no_direction(tmp_path, n_frames):
    blank = tmp_path / "blank"
    blank.mkdir()
    for k in range(n_frames):
        cv2.imwrite(str(blank / f"frame_{k}.png"), np.full(SHAPE, 90, np.uint8))
    out = tmp_path / "res.csv"
    res = _run([blank, "--fps", "30", "--out", out, "--workers", "1"])
    assert "no fascicle direction could be decided (no frame was measured)" in res.stderr.splitlines()
    assert "fascicles rise to the" not in res.stderr
    rows = _rows(out)
    assert len(rows) == n_frames and all(r["fascicle_angle_deg"] == "" for r in rows)
    assert {(r["fascicles_rise"], r["rise_source"]) for r in rows} == {("", "")}
    given = _run([blank, "--fps", "30", "--rise", "left", "--workers", "1"])
    assert {(r["fascicles_rise"], r["rise_source"]) for r in _rows(given.stdout)} == {("left", "given")}
    assert "given (`--rise`) (no frame was measured)" in given.stderr


def test_a_single_frame_dicom_is_not_a_loop(tmp_path, loop):
    frames, _ = loop
    one = write_dicom(tmp_path / "one.dcm", frames[0])
    res = runner.invoke(app, ["cine", str(one)])
    assert res.exit_code == 2, (res.stdout, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert lines == [f"error: {one} is a single DICOM image, not a cine loop; measure it with `pennaview angle`, "
                     "or give a video, a multi-frame DICOM, a TIFF stack or a folder of frames"]


def test_a_single_page_tiff_is_not_a_loop(tmp_path, loop):
    import tifffile

    frames, _ = loop
    one = tmp_path / "one.tif"
    tifffile.imwrite(one, frames[0])
    res = runner.invoke(app, ["cine", str(one), "--fps", "30"])
    assert res.exit_code == 2
    assert res.stderr.strip().splitlines() == [
        f"error: {one} is a single TIFF image, not a cine loop; measure it with `pennaview angle`, "
        "or give a video, a multi-frame DICOM, a TIFF stack or a folder of frames"]
