"""The scale read off a screenshot's depth ruler: synthetic rulers of known spacing, the real
screenshots against hand-counted tick positions, and where the scale came from (`scale_source`)."""

from __future__ import annotations

import csv
import json

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from pennaview.cli import app
from pennaview.detection.ruler import read_ruler
from pennaview.io import load_image
from pennaview.measurement import measure
from pennaview.measurement.scale import find_scale
from pennaview.phantom import make_phantom, phantom_frames
from pennaview.screenshot import LAYOUTS, make_screenshot
from writers import error_line, to_u8, write_dicom

runner = CliRunner()


@pytest.fixture(scope="module")
def field():
    return make_phantom(shape=(420, 500), seed=3).pixels


@pytest.mark.parametrize("layout", LAYOUTS)
@pytest.mark.parametrize("px_per_cm", [66.3, 90.4, 126.1])
@pytest.mark.parametrize("labels", ["ends", "every", "none"])
def test_synthetic_rulers_give_their_scale(field, layout, px_per_cm, labels):
    shot = make_screenshot(field, layout, px_per_cm=px_per_cm, labels=labels)
    r = read_ruler(shot.pixels)
    assert r.reason is None
    # ticks are drawn at whole pixels: the fit over all of them is well within 0.3 %
    assert r.mm_per_px == pytest.approx(shot.mm_per_px, rel=3e-3)
    per_cm = {"ge": 2, "logiq": 4}.get(layout, 1)
    assert r.tick_mm == 10.0 / per_cm
    assert r.n_ticks == per_cm * int(420 / px_per_cm) + 1


def test_uint8_and_float_screenshots_read_alike(field):
    shot = make_screenshot(field, "philips", px_per_cm=70.0)
    assert read_ruler(to_u8(shot.pixels)).mm_per_px == pytest.approx(read_ruler(shot.pixels).mm_per_px)


def test_no_ruler_irregular_ticks_or_too_few_give_none_with_a_reason(field):
    assert read_ruler(field).mm_per_px is None  # speckle alone holds no ruler
    assert "no depth ruler" in read_ruler(field).reason
    rng = np.random.default_rng(1)
    img = np.full((500, 600), 0.2, np.float32)
    img[40:460, 40:540] = field[:420, :]
    ys = np.cumsum(rng.uniform(30, 90, 8)).astype(int) + 40  # ticks at random depths
    for y in ys[ys < 460]:
        img[y, 20:26] = 0.8
    assert read_ruler(img).mm_per_px is None
    few = np.full((500, 600), 0.2, np.float32)
    few[40:460, 40:540] = field[:420, :]
    for y in (50, 150, 250):  # three ticks are not enough to trust a spacing
        few[y, 20:26] = 0.8
    assert read_ruler(few).mm_per_px is None


def test_a_lateral_ruler_that_disagrees_makes_the_scale_unreadable(field):
    shot = make_screenshot(field, "telemed", px_per_cm=80.0, lateral=False)
    img = shot.pixels.copy()
    yb = shot.field.y + shot.field.h + 12
    img[yb, :] = 0.66
    for k in range(6):  # lateral ticks 1.3 times the depth ruler's spacing
        x = shot.field.x + int(round(k * 104.0))
        img[yb - 5:yb, x:x + 2] = 0.66
    r = read_ruler(img)
    assert r.mm_per_px is None and "disagree" in r.reason


def test_long_ticks_in_no_known_pattern_are_unreadable():
    img = np.full((600, 300), 0.2, np.float32)
    for k, y in enumerate(range(40, 560, 40)):  # long ticks at positions 0, 1, 3, 6, 7: no period
        img[y, 10:(26 if k in (0, 1, 3, 6, 7) else 16)] = 0.8
    r = read_ruler(img)
    assert r.mm_per_px is None and "no known pattern" in r.reason


def test_a_scale_outside_b_mode_range_is_refused():
    img = np.full((600, 300), 0.2, np.float32)
    for y in range(20, 580, 16):  # ticks every 16 px would be 0.625 mm/px
        img[y, 10:16] = 0.8
    r = read_ruler(img)
    assert r.mm_per_px is None and "not a B-mode scale" in r.reason


# Hand measurements: tick rows read off the pixels (column through the ticks, bright rows),
# first and last centimetre tick and the centimetres between them.
HAND = [
    ("us-labelled/gm-telemed/GM_T_1.png", 43.0, 673.5, 5),  # Telemed, 0-50 mm ruler
    ("us-labelled/gm-telemed/GM_T_9.png", 43.0, 673.5, 5),
    ("us-masks/660x556/apo_00308.png", 43.0, 507.5, 6),  # Telemed (mirrored), 0-60 mm
    ("us-masks/660x556/apo_00467.png", 43.0, 507.5, 6),
    ("us-labelled/gm-philips/GM_P_1.bmp", 70.5, 522.5, 4),  # Philips, "4cm"
    ("us-labelled/gm-philips/GM_P_7.bmp", 70.5, 522.5, 4),
    ("us-labelled/gm-philips/GM_P_11.bmp", 70.5, 522.5, 5),  # Philips, "5cm"
    ("us-masks/800x652/apo_00001.png", 129.0, 601.0, 4),  # GE, long ticks at cm
    ("us-masks/800x652/apo_00041.png", 129.0, 601.0, 5),
    ("us-masks/800x652/apo_00083.png", 129.0, 601.0, 6),
    ("us-single/example_ultrasound_image2.png", 6.0, 1235.5, 6),  # Telemed LV8, resampled
    ("us-single/example_ultrasound_image3.png", 0.5, 1228.5, 6),
    ("us-single/example_ultrasound_image4.png", 59.5, 521.5, 4),  # LOGIQ E9 screen, 2.5 mm ticks
]


@pytest.mark.realdata
@pytest.mark.parametrize("rel, first, last, cm", HAND, ids=[h[0].split("/")[-1] for h in HAND])
def test_real_screenshots_agree_with_hand_counted_ticks(labelled_dir, masks_dir, rel, first, last, cm):
    path = labelled_dir.parent / rel
    hand = 10.0 * cm / (last - first)
    r = read_ruler(load_image(path).pixels)
    assert r.mm_per_px == pytest.approx(hand, rel=3e-3), r
    # the ruler read from its zero tick, to its end or to the last tick before (GE's last one
    # touches the lateral ruler's corner)
    assert r.ticks_px[0] == pytest.approx(first, abs=1) and r.ticks_px[-1] >= last - (last - first) / cm - 1


@pytest.mark.realdata
def test_cropped_images_without_a_ruler_give_none(labelled_dir, masks_dir):
    for path in [*sorted((labelled_dir / "vl-ge-logiq" / "S1").glob("*.png"))[:3],
                 *sorted((masks_dir / "512x512").glob("*.png"))[:3]]:
        assert read_ruler(load_image(path).pixels).mm_per_px is None, path


def test_find_scale_order(tmp_path, field):
    shot = make_screenshot(field, "ge", px_per_cm=100.0)
    assert find_scale(shot.pixels, 0.2).source == "given"
    s = find_scale(shot.pixels)
    assert s.source == "ruler" and s.mm_per_px == pytest.approx(0.1, rel=3e-3) and not s.warnings
    dcm = write_dicom(tmp_path / "x.dcm", to_u8(shot.pixels), PixelSpacing=[0.3, 0.3])
    assert find_scale(load_image(dcm)).source == "dicom"  # the header wins over the ruler
    none = find_scale(field)  # no ruler at all: px only, and nothing is wrong
    assert none.mm_per_px is None and none.source is None and none.warnings == ()


def test_an_implausible_pixel_size_is_warned(tmp_path, field):
    """1000 mm per pixel (a unit typed by mistake) measured 209,868 mm thick without a word; any
    pixel size outside ultrasound's and MR's range is warned, saying what to check."""
    assert find_scale(field, 0.1).warnings == () and find_scale(field, 2.0).warnings == ()
    for mm in (1000.0, 10.0, 0.0005):
        (w,) = find_scale(field, mm).warnings
        assert w.startswith(f"a pixel size of {mm:g} mm is outside") and w.endswith("check `mm_per_px`")
    dcm = write_dicom(tmp_path / "cm.dcm", to_u8(field), PixelSpacing=[30.0, 30.0])
    (w,) = find_scale(load_image(dcm)).warnings
    assert "give `mm_per_px` if the file's pixel size is wrong" in w
    res = runner.invoke(app, ["angle", str(dcm)])
    line = [x for x in res.stdout.splitlines() if x.startswith("warning: a pixel size")]
    assert res.exit_code == 0 and line and "give `--mm-per-px`" in line[0]


@pytest.fixture(scope="module")
def screenshot_png(tmp_path_factory):
    ph = make_phantom(shape=(420, 500), fascicle_angle_deg=18.0, seed=5)
    shot = make_screenshot(ph.pixels, "telemed", px_per_cm=84.0)
    path = tmp_path_factory.mktemp("shot") / "telemed.png"
    cv2.imwrite(str(path), to_u8(shot.pixels))
    return path, shot


def test_angle_reports_the_ruler_scale_in_json_and_text(screenshot_png):
    path, shot = screenshot_png
    obj = json.loads(runner.invoke(app, ["angle", str(path), "--json"]).stdout)
    assert obj["scale_source"] == "ruler"
    assert obj["thickness_mm"] == pytest.approx(obj["thickness_px"] * shot.mm_per_px, rel=3e-3)
    given = json.loads(runner.invoke(app, ["angle", str(path), "--json", "--mm-per-px", "0.2"]).stdout)
    assert given["scale_source"] == "given" and given["thickness_mm"] == pytest.approx(given["thickness_px"] * 0.2, rel=1e-3)
    text = runner.invoke(app, ["angle", str(path)]).stdout
    assert f"{shot.mm_per_px:.4f} mm/px (read off the depth ruler)" in text


def test_angle_without_any_scale_measures_in_px(tmp_path):
    path = tmp_path / "crop.png"
    cv2.imwrite(str(path), to_u8(make_phantom(seed=2).pixels))
    obj = json.loads(runner.invoke(app, ["angle", str(path), "--json"]).stdout)
    assert obj["scale_source"] is None and obj["thickness_mm"] is None
    # a crop without a ruler is measured in px, as asked, without a warning; the text says so
    assert not any("no mm scale" in w for w in obj["warnings"])
    text = runner.invoke(app, ["angle", str(path)]).stdout
    assert "none (lengths in px only)" in text


def test_simulate_from_a_screenshot_uses_its_ruler_and_the_error_says_how_to_scale(screenshot_png, tmp_path):
    path, shot = screenshot_png
    res = runner.invoke(app, ["simulate", "ww-uni", "--from-image", str(path), "--json"])
    assert res.exit_code == 0, res.stderr
    start = json.loads(res.stdout)["params"]["from_image"]
    assert start["scale_source"] == "ruler" and start["initial"]["mm_per_px"] == pytest.approx(shot.mm_per_px, rel=3e-3)
    crop = tmp_path / "crop.png"
    cv2.imwrite(str(crop), to_u8(make_phantom(seed=2).pixels))
    res = runner.invoke(app, ["simulate", "ww-uni", "--from-image", str(crop), "--json"])
    assert res.exit_code == 2
    line = error_line(res)
    assert "no depth ruler found" in line and "ticks" in line and "image height in px" not in line


def test_cine_of_screenshots_reads_the_ruler_once_and_reports_it(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    for k, ph in enumerate(phantom_frames([18.0, 18.5, 19.0, 19.5], shape=(300, 360), thickness_px=150, seed=1)):
        shot = make_screenshot(ph.pixels, "ge", px_per_cm=90.0)
        cv2.imwrite(str(folder / f"f_{k}.png"), to_u8(shot.pixels))
    out = tmp_path / "r.csv"
    res = runner.invoke(app, ["cine", str(folder), "--fps", "10", "--out", str(out), "--workers", "1"])
    assert res.exit_code == 0, res.stderr
    rows = list(csv.DictReader(open(out)))
    assert [r["scale_source"] for r in rows] == ["ruler"] * 4
    for r in rows:
        assert float(r["thickness_raw_mm"]) == pytest.approx(float(r["thickness_raw_px"]) * shot.mm_per_px, rel=4e-3)


def test_an_unreadable_ruler_gives_null_and_a_warning_in_every_output(field, tmp_path):
    """A ruler that is there but cannot be read: no scale, never a guess, and the output says why."""
    shot = make_screenshot(field, "telemed", px_per_cm=80.0, lateral=False)
    img = shot.pixels.copy()
    yb = shot.field.y + shot.field.h + 12
    img[yb, :] = 0.66
    for k in range(6):  # a lateral ruler ticking 1.3 times the depth ruler's spacing
        x = shot.field.x + int(round(k * 104.0))
        img[yb - 5:yb, x:x + 2] = 0.66
    path = tmp_path / "disagree.png"
    cv2.imwrite(str(path), to_u8(img))
    s = find_scale(load_image(path))
    assert s.mm_per_px is None and s.source is None and len(s.warnings) == 1 and "disagree" in s.warnings[0]
    assert "give `mm_per_px`" in s.warnings[0]  # the library names its argument, the CLI its option
    for given in (path, load_image(path)):  # measure finds the scale of a path or an Image: it says so too
        assert [w for w in measure(given).warnings if w.startswith("no mm scale")] == list(s.warnings)
    res = runner.invoke(app, ["angle", str(path), "--json"])
    assert res.exit_code == 0, res.stderr
    obj = json.loads(res.stdout)
    assert obj["scale_source"] is None and obj["thickness_mm"] is None and obj["thickness_px"] is not None
    (w,) = [w for w in obj["warnings"] if w.startswith("no mm scale")]
    assert "disagree" in w and "give `--mm-per-px`" in w
    text = runner.invoke(app, ["angle", str(path)]).stdout
    assert "none (lengths in px only)" in text and "warning: no mm scale" in text
    line = error_line(runner.invoke(app, ["simulate", "ww-uni", "--from-image", str(path)]))
    assert "disagree" in line and "`--mm-per-px`" in line


def test_simulate_and_compare_say_where_the_scale_came_from(screenshot_png, tmp_path):
    path, shot = screenshot_png
    first = runner.invoke(app, ["simulate", "ww-uni", "--from-image", str(path)]).stdout.splitlines()[0]
    assert first.startswith(f"started from {path} at ") and "mm/px (read off the depth ruler):" in first
    folder = tmp_path / "frames"
    folder.mkdir()
    for k, ph in enumerate(phantom_frames([18.0, 18.5, 19.0, 19.5], shape=(300, 360), thickness_px=150, seed=1)):
        cv2.imwrite(str(folder / f"f_{k}.png"), to_u8(make_screenshot(ph.pixels, "ge", px_per_cm=90.0).pixels))
    res = runner.invoke(app, ["compare", str(folder), "--model", "ww-uni", "--fps", "10", "--out", str(tmp_path / "c.csv"),
                              "--quiet"])
    assert res.exit_code == 0, res.stderr
    line = next(ln for ln in res.stdout.splitlines() if ln.startswith("scale"))
    assert line.split()[1] == f"{10.0 / 90.0:.4f}" and "(read off the depth ruler)" in line
    res = runner.invoke(app, ["compare", str(folder), "--model", "ww-uni", "--fps", "10", "--mm-per-px", "0.2",
                              "--out", str(tmp_path / "c.json"), "--quiet", "--json"])
    obj = json.loads(res.stdout)
    assert (obj["mm_per_px"], obj["scale_source"]) == (0.2, "given")
    assert json.loads((tmp_path / "c.json").read_text())["summary"]["scale_source"] == "given"
    for cmd in (["compare", "-h"], ["simulate", "-h"]):
        assert "depth ruler" in runner.invoke(app, cmd, terminal_width=200).stdout
