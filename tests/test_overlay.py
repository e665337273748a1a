"""Overlays: text in a strip below the image (never on it), a legend, mm with a scale, warnings,
PNG or JPEG by name; overlay videos of `cine` and `compare`, frame by frame."""

from __future__ import annotations

import csv
import math

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from pennaview.cli import app
from pennaview.measurement import measure
from pennaview.measurement.result import LineFit, Measurement, Rise
from pennaview.phantom import make_phantom, phantom_frames
from pennaview.plot.overlay import Predicted, render_overlay, strip_lines, write_overlay
from pennaview.types import Roi
from writers import error_line, to_u8, write_avi

runner = CliRunner()


@pytest.fixture(scope="module")
def phantom():
    return make_phantom(fascicle_angle_deg=20.0, seed=4)


def _bare(shape, **kw) -> Measurement:
    """A measurement with no lines: only the region's frame is drawn on the image."""
    args = dict(roi=Roi.full(shape), fascicles_rise=Rise.RIGHT, fascicle_angle_rad=None, superficial=None,
                deep=None, thickness_px=None, fascicle_length_px=None, quality=0.5)
    args.update(kw)
    return Measurement(**args)


def test_no_text_is_drawn_on_the_image(phantom):
    px = phantom.pixels
    m = _bare(px.shape, warnings=("a warning that must show",))
    out = render_overlay(px, m)
    rows, cols = px.shape
    grey = np.clip(px * 255.0, 0, 255).astype(np.uint8)
    inner = out[3:rows - 3, 3:cols - 3]  # inside the region's frame
    assert np.array_equal(inner, cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)[3:rows - 3, 3:cols - 3])
    strip = out[rows:]
    assert strip.shape[0] > 40
    # a solid box: mostly its own colour, with light text on it
    assert np.mean(np.all(strip == 32, axis=2)) > 0.7 and strip.max() > 200


def test_strip_shows_mm_length_scale_warnings_and_legend(phantom):
    m = measure(phantom.pixels, mm_per_px=0.1)
    text = " | ".join(t for t, _ in strip_lines(m))
    d = m.to_dict()
    assert f"thickness {d['thickness_mm']:.1f} mm" in text
    assert f"fascicle length {d['fascicle_length_mm']:.1f} mm" in text
    assert "0.1000 mm/px (given)" in text
    px_only = " | ".join(t for t, _ in strip_lines(measure(phantom.pixels)))
    assert f"thickness {d['thickness_px']:.0f} px" in px_only and "mm" not in px_only
    warned = _bare(phantom.pixels.shape, warnings=("fascicles not found",))
    assert "warning: fascicles not found" in [t for t, _ in strip_lines(warned)]
    # each warning adds a line to the strip
    assert render_overlay(phantom.pixels, warned).shape[0] > render_overlay(phantom.pixels, _bare(phantom.pixels.shape)).shape[0]


def test_the_predicted_fascicle_is_drawn_in_its_own_colour(phantom):
    m = measure(phantom.pixels, mm_per_px=0.1)
    rows = phantom.pixels.shape[0]
    plain = render_overlay(phantom.pixels, m)[:rows]
    pred = render_overlay(phantom.pixels, m, predicted=Predicted(35.0, 40.0))[:rows].astype(int)
    magenta = (pred[..., 0] > 200) & (pred[..., 1] < 140) & (pred[..., 2] > 200)
    assert magenta.sum() > 100 and not ((plain[..., 0] > 200) & (plain[..., 1] < 140) & (plain[..., 2] > 200)).any()
    # through the measured fascicle's midpoint, at deep + 35 deg, 40 mm long
    x1, y1, x2, y2 = m.fascicle_line_px
    ys, xs = np.nonzero(magenta)
    assert np.hypot(xs.mean() - (x1 + x2) / 2, ys.mean() - (y1 + y2) / 2) < 15
    assert np.ptp(xs) == pytest.approx(400 * math.cos(m.deep.angle_rad + math.radians(35)), abs=8)


def test_png_and_jpeg_by_name_and_a_clear_error_otherwise(phantom, tmp_path):
    m = measure(phantom.pixels)
    assert write_overlay(tmp_path / "a.jpg", phantom.pixels, m).read_bytes()[:3] == b"\xff\xd8\xff"
    assert (write_overlay(tmp_path / "a.JPEG", phantom.pixels, m).read_bytes()[:3]) == b"\xff\xd8\xff"
    assert write_overlay(tmp_path / "a.png", phantom.pixels, m).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match=r"\.png, \.jpg or \.jpeg"):
        write_overlay(tmp_path / "a.tif", phantom.pixels, m)
    assert not (tmp_path / "a.tif").exists()


def test_angle_overlay_jpeg_and_bad_extension(tmp_path, phantom):
    img = tmp_path / "ph.png"
    cv2.imwrite(str(img), to_u8(phantom.pixels))
    res = runner.invoke(app, ["angle", str(img), "--overlay", str(tmp_path / "o.jpg")])
    assert res.exit_code == 0 and (tmp_path / "o.jpg").read_bytes()[:3] == b"\xff\xd8\xff"
    line = error_line(runner.invoke(app, ["angle", str(img), "--overlay", str(tmp_path / "o.bmp")]))
    assert "--overlay" in line and ".png, .jpg or .jpeg" in line
    assert not (tmp_path / "o.bmp").exists()


@pytest.fixture(scope="module")
def loop_avi(tmp_path_factory):
    frames = [to_u8(f.pixels) for f in phantom_frames([18.0 + 0.2 * k for k in range(12)], shape=(240, 300),
                                                       thickness_px=120, seed=2)]
    return write_avi(tmp_path_factory.mktemp("loop") / "loop.avi", frames, fps=20.0), frames


def test_cine_overlay_video_has_every_frame_with_its_lines(loop_avi, tmp_path):
    avi, frames = loop_avi
    out, video = tmp_path / "res.csv", tmp_path / "new" / "ov.mp4"
    video.parent.mkdir()  # an output's folder must exist (a missing one is an error before the run)
    res = runner.invoke(app, ["cine", str(avi), "--out", str(out), "--overlay-video", str(video),
                              "--workers", "1", "--mm-per-px", "0.1"])
    assert res.exit_code == 0, res.stderr
    rows = list(csv.DictReader(open(out)))
    cap = cv2.VideoCapture(str(video))
    decoded = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        decoded.append(f)
    assert len(decoded) == len(rows) == len(frames)
    f0 = decoded[0].astype(int)
    rows_px, cols_px = frames[0].shape
    assert f0.shape[1] == cols_px and f0.shape[0] > rows_px  # the strip below
    # the decoded frame is the overlay drawn for that frame (written as PNG by a second run),
    # up to the codec's loss
    folder = tmp_path / "png"
    assert runner.invoke(app, ["cine", str(avi), "--out", str(tmp_path / "r2.csv"), "--overlay-video", str(folder),
                               "--workers", "1", "--mm-per-px", "0.1"]).exit_code == 0
    for k in (0, len(frames) - 1):
        png = cv2.imread(str(folder / f"frame_{k:06d}.png")).astype(int)
        assert np.abs(decoded[k].astype(int) - png).mean() < 6
    # coloured lines on the image, the frame itself elsewhere, a dark strip below
    assert np.count_nonzero(np.ptp(f0[:rows_px], axis=2) > 60) > 200
    assert np.median(np.abs(f0[:rows_px, :, 1] - frames[0].astype(int))) < 8
    assert np.median(f0[rows_px + 2:, :, 1]) < 60


def test_cine_overlay_to_a_folder_and_bad_names(loop_avi, tmp_path):
    avi, frames = loop_avi
    folder = tmp_path / "frames"
    res = runner.invoke(app, ["cine", str(avi), "--out", str(tmp_path / "r.csv"), "--overlay-video", str(folder),
                              "--workers", "1", "--quiet"])
    assert res.exit_code == 0, res.stderr
    pngs = sorted(folder.glob("frame_*.png"))
    assert len(pngs) == len(frames)
    first = cv2.imread(str(pngs[0]))
    red = (first[..., 2] > 200) & (first[..., 1] < 90) & (first[..., 0] < 90)
    assert red.sum() > 50  # the fascicle drawn
    line = error_line(runner.invoke(app, ["cine", str(avi), "--out", str(tmp_path / "x.csv"),
                                          "--overlay-video", str(tmp_path / "v.gif")]))
    assert "--overlay-video" in line and ".mp4 or .avi" in line
    assert not (tmp_path / "x.csv").exists()  # refused before the run


def test_compare_overlay_video_draws_the_predicted_fascicle(loop_avi, tmp_path):
    avi, frames = loop_avi
    folder = tmp_path / "cmp"
    res = runner.invoke(app, ["compare", str(avi), "--model", "ww-uni", "--mm-per-px", "0.1",
                              "--out", str(tmp_path / "c.csv"), "--overlay-video", str(folder)])
    assert res.exit_code == 0, res.stderr
    pngs = sorted(folder.glob("frame_*.png"))
    assert len(pngs) == len(frames)
    last = cv2.imread(str(pngs[-1])).astype(int)[: frames[0].shape[0]]
    magenta = (last[..., 0] > 200) & (last[..., 1] < 140) & (last[..., 2] > 200)
    assert magenta.sum() > 30
    assert str(folder) in res.stdout


def test_overlay_video_runs_at_the_loop_s_own_rate_when_fps_disagrees(loop_avi, tmp_path):
    """The video's own timing wins over --fps (as for the rows): the overlay video plays at 20 Hz."""
    avi, frames = loop_avi
    video = tmp_path / "ov.mp4"
    res = runner.invoke(app, ["cine", str(avi), "--fps", "100", "--out", str(tmp_path / "r.csv"),
                              "--overlay-video", str(video), "--workers", "1", "--quiet"])
    assert res.exit_code == 0, res.stderr
    assert "`--fps` 100 Hz ignored" in res.stderr
    cap = cv2.VideoCapture(str(video))
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(20.0, rel=1e-3)
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == len(frames)
    cap.release()
    cmp = tmp_path / "cmp.mp4"
    res = runner.invoke(app, ["compare", str(avi), "--model", "ww-uni", "--mm-per-px", "0.1", "--fps", "100",
                              "--out", str(tmp_path / "c.csv"), "--overlay-video", str(cmp), "--quiet"])
    assert res.exit_code == 0, res.stderr
    cap = cv2.VideoCapture(str(cmp))
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(20.0, rel=1e-3)
    cap.release()


def test_frames_without_own_timing_take_the_given_rate(tmp_path):
    """A folder of frames records no timing: --fps is the overlay video's rate."""
    folder = tmp_path / "frames"
    folder.mkdir()
    for k, ph in enumerate(phantom_frames([18.0, 18.5, 19.0], shape=(200, 240), thickness_px=100, seed=3)):
        cv2.imwrite(str(folder / f"f_{k}.png"), to_u8(ph.pixels))
    video = tmp_path / "ov.avi"
    res = runner.invoke(app, ["cine", str(folder), "--fps", "12", "--out", str(tmp_path / "r.csv"),
                              "--overlay-video", str(video), "--workers", "1", "--quiet"])
    assert res.exit_code == 0, res.stderr
    cap = cv2.VideoCapture(str(video))
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(12.0, rel=1e-3)
    cap.release()


def test_cine_overlay_video_labels_each_frame_with_its_tracked_values(loop_avi, tmp_path, monkeypatch):
    """The strip of frame k shows the tracked values of row k (not the single-frame ones)."""
    import pennaview.plot.video as video_mod

    shown = []
    real = video_mod.render_overlay

    def spy(pixels, m, *, values=None, **kw):
        shown.append(values)
        return real(pixels, m, values=values, **kw)

    monkeypatch.setattr(video_mod, "render_overlay", spy)
    avi, frames = loop_avi
    out = tmp_path / "r.csv"
    res = runner.invoke(app, ["cine", str(avi), "--out", str(out), "--overlay-video", str(tmp_path / "png"),
                              "--workers", "1", "--mm-per-px", "0.1", "--quiet"])
    assert res.exit_code == 0, res.stderr
    rows = list(csv.DictReader(open(out)))
    assert len(shown) == len(rows) == len(frames)
    for k, (v, row) in enumerate(zip(shown, rows)):
        assert v is not None and v.heading.startswith(f"frame {k}") and "tracked:" in v.heading
        for name in ("fascicle_angle_deg", "pennation_angle_deg", "thickness_mm", "fascicle_length_mm"):
            assert getattr(v, name) == pytest.approx(float(row[name]), abs=1e-3), (k, name)
    # the raw values differ from the tracked ones somewhere, so the check above tells them apart
    assert any(abs(float(r["fascicle_angle_raw_deg"]) - float(r["fascicle_angle_deg"])) > 1e-2 for r in rows)
    text = " | ".join(t for t, _ in strip_lines(measure(to_u8(frames[0]) / 255.0), values=shown[0]))
    assert "tracked:" in text and f"fascicle {float(rows[0]['fascicle_angle_deg']):.1f} deg" in text
