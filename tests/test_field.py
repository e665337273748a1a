"""Automatic ultrasound-field detection: synthetic screenshots and the labelled real sets."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pennaview.detection.field import find_ultrasound_field, region_outside_field, speckle_mask, starts_at_probe
from pennaview.types import Roi


def _speckle(rng, rows, cols):
    # Rayleigh-distributed speckle, the texture of B-mode images
    return np.clip(rng.rayleigh(0.25, (rows, cols)), 0, 1).astype(np.float32)


def test_rectangle_field_in_a_flat_screen_with_text_and_bars():
    rng = np.random.default_rng(0)
    screen = np.full((480, 640), 0.15, np.float32)
    screen[60:440, 150:520] = _speckle(rng, 380, 370)
    screen[70:200, 20:40] = np.linspace(0, 1, 130)[:, None]  # grey-scale bar
    for y in range(80, 300, 14):  # a column of "text"
        screen[y : y + 2, 560:620] = 1.0
        screen[y : y + 8, 560 + (y % 5) : 562 + (y % 5)] = 1.0
    screen[20, :] = 0.8  # a thin UI line across the whole screen
    roi = find_ultrasound_field(screen)
    assert roi.iou(Roi(150, 60, 370, 380)) >= 0.97


def test_colour_input_and_colour_bar():
    rng = np.random.default_rng(1)
    screen = np.zeros((300, 400, 3), np.float32)
    screen[30:270, 80:330] = _speckle(rng, 240, 250)[..., None]
    # A colour bar with texture-like stripes: coloured, so not speckle
    screen[40:260, 350:370, 0] = rng.random((220, 20))
    roi = find_ultrasound_field(screen)
    assert roi.iou(Roi(80, 30, 250, 240)) >= 0.97


def test_whole_image_field_gives_the_full_frame():
    rng = np.random.default_rng(2)
    img = _speckle(rng, 200, 260)
    img[60:120, 150:260] = 0.0  # clipped-black tissue touching the border
    assert find_ultrasound_field(img) == Roi(0, 0, 260, 200)


def test_steered_parallelogram_field_is_trimmed_inside():
    rng = np.random.default_rng(3)
    rows, cols = 400, 600
    img = np.zeros((rows, cols), np.float32)
    sp = _speckle(rng, rows, cols)
    for y in range(40, 360):
        shift = int((y - 40) * 0.3)
        img[y, 200 - shift : 500 - shift] = sp[y, 200 - shift : 500 - shift]
    roi = find_ultrasound_field(img)
    # inside the parallelogram's full-depth core (x 200..404) and the right depth
    assert roi.y == pytest.approx(40, abs=4) and roi.y + roi.h == pytest.approx(360, abs=4)
    assert 150 <= roi.x <= 230 and 380 <= roi.x + roi.w <= 460


def test_textureless_dark_tissue_still_belongs_to_the_field():
    """Deep tissue clipped to the darkest grey (1 of 255) on a black (0) screen: no texture,
    but not background either, so the field reaches down to where the screen starts."""
    rng = np.random.default_rng(6)
    screen = np.zeros((300, 400), np.uint8)
    screen[30:270, 60:340] = 1
    screen[30:170, 60:340] = rng.integers(1, 200, (140, 280))
    roi = find_ultrasound_field(screen)
    assert roi.iou(Roi(60, 30, 280, 240)) >= 0.97


def test_thin_black_side_strips_of_a_cropped_export_are_kept():
    rng = np.random.default_rng(7)
    img = _speckle(rng, 240, 300)
    img[:, :15] = 0.0  # the scanner's black edge, with a label on it
    img[100:110, 3:12] = 1.0
    img[:, 290:] = 0.0
    assert find_ultrasound_field(img) == Roi(0, 0, 300, 240)
    # A grey UI panel of the same width is not slack: it stays out.
    img[:, :15] = 0.3
    img[100:110, 3:12] = 1.0
    roi = find_ultrasound_field(img)
    assert roi.x == pytest.approx(15, abs=2)


def test_integer_input_and_blank_image():
    rng = np.random.default_rng(4)
    img = np.zeros((100, 120), np.uint8)
    img[10:90, 20:100] = rng.integers(0, 256, (80, 80))
    assert find_ultrasound_field(img).iou(Roi(20, 10, 80, 80)) >= 0.95
    assert find_ultrasound_field(np.zeros((50, 60))) == Roi(0, 0, 60, 50)
    with pytest.raises(ValueError, match=r"`pixels` must be an image"):
        find_ultrasound_field(np.zeros(10))


def test_speckle_mask_ignores_flat_and_saturated():
    rng = np.random.default_rng(5)
    img = np.ones((40, 40), np.float32)
    img[:, :20] = rng.random((40, 20)) * 0.5
    m = speckle_mask(img)
    assert m[:, 3:17].all() and not m[:, 25:].any()


def test_a_region_begins_at_the_probe_only_below_the_screen():
    """The rows above the region decide: the flat screen (text and a UI line over it are sparse)
    says the region begins under the probe, tissue says it does not, and the image's top row
    says nothing. A colour or integer image reads as the same grey."""
    rng = np.random.default_rng(3)
    screen = np.full((300, 400), 0.15, np.float32)
    screen[40:280, 60:360] = _speckle(rng, 240, 300)
    screen[20, :] = 0.8  # a UI line
    screen[30:32, 100:140] = 1.0  # a word of text just above the field
    at = {y: starts_at_probe(screen, Roi(80, y, 250, 100)) for y in (36, 40, 42, 44, 52, 70)}
    assert at == {36: True, 40: True, 42: True, 44: False, 52: False, 70: False}
    assert not starts_at_probe(_speckle(rng, 200, 200), Roi(10, 0, 100, 100))
    as_uint8 = np.round(screen * 255).astype(np.uint8)
    for img in (as_uint8, np.repeat(as_uint8[..., None], 3, axis=2), np.repeat(screen[..., None], 3, axis=2)):
        assert [starts_at_probe(img, Roi(80, y, 250, 100)) for y in (40, 70)] == [True, False]


@pytest.mark.realdata
def test_labelled_regions_inside_the_field_do_not_begin_at_the_probe(labelled_dir, labelled_rows):
    """Every labelled region moved 15 px down into its field has tissue above it."""
    from pennaview.io import load_image

    for r in labelled_rows:
        px = load_image(labelled_dir / r["path"]).pixels
        f = find_ultrasound_field(px)
        assert starts_at_probe(px, Roi(f.x + 10, f.y + 15, f.w - 20, f.h // 2)) is False, r["path"]
        if f.y > 0:
            assert starts_at_probe(px, Roi(f.x + 10, f.y, f.w - 20, f.h // 2)) is True, r["path"]


@pytest.mark.realdata
def test_a_region_over_the_scanner_screen_is_warned(labelled_dir, labelled_rows):
    """A box over the whole Telemed screenshot put the deep line on the screen's lower edge
    (13.1 deg pennation for 19.5, unwarned); the labelled regions of every real image lie inside
    their field (a 10 px margin beyond it too), and are not warned."""
    from typer.testing import CliRunner

    from pennaview.cli import app
    from pennaview.io import load_image

    path = labelled_dir / "gm-telemed" / "GM_T_14.png"
    res = CliRunner().invoke(app, ["angle", str(path), "--roi", "0,0,1234,688", "--json"])
    assert res.exit_code == 0
    (w,) = [w for w in json.loads(res.stdout)["warnings"] if w.startswith("the region reaches beyond")]
    assert "42 % of it lies outside the field found at 236,40,762,648" in w and "`--roi`" in w
    for r in labelled_rows:
        px = load_image(labelled_dir / r["path"]).pixels
        roi = Roi.parse(r["roi"]) if r["roi"] else Roi.full(px.shape)
        assert region_outside_field(px, roi) is None, r["path"]
        x, y = max(roi.x - 10, 0), max(roi.y - 10, 0)
        grown = Roi(x, y, min(roi.x + roi.w + 10, px.shape[1]) - x, min(roi.y + roi.h + 10, px.shape[0]) - y)
        assert region_outside_field(px, grown) is None, r["path"]


@pytest.fixture(scope="module")
def labelled_rows(labelled_dir):
    """The rows of ``labels.csv`` (conftest's ``labelled_dir`` skips without the data)."""
    with open(labelled_dir / "labels.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def iou_by_set(labelled_dir, labelled_rows):
    from pennaview.io import load_image

    out: dict[str, list[tuple[str, float]]] = {}
    for r in labelled_rows:
        img = load_image(labelled_dir / r["path"])
        truth = Roi.parse(r["roi"]) if r["roi"] else Roi.full(img.shape)
        out.setdefault(r["set"], []).append((r["path"], find_ultrasound_field(img.pixels).iou(truth)))
    return out


@pytest.mark.realdata
@pytest.mark.parametrize("name", ["gm-telemed", "vl-ge-logiq"])
def test_real_sets_reach_iou_target(iou_by_set, name):
    worst = min(iou_by_set[name], key=lambda t: t[1])
    assert worst[1] >= 0.9, f"{name}: {worst[0]} IoU {worst[1]:.3f}"


@pytest.mark.realdata
@pytest.mark.xfail(
    reason="gm-philips labels are one fixed 350x427 crop on all 15 images, while the steered "
    "(parallelogram) field differs between images: its inner rectangle is 346-462 px wide",
    strict=True,
)
def test_philips_reaches_iou_target(iou_by_set):
    assert min(v for _, v in iou_by_set["gm-philips"]) >= 0.9


@pytest.mark.realdata
def test_philips_field_contains_the_labelled_crop_vertically(labelled_dir, labelled_rows):
    """What can be asked of a field detector on gm-philips: the right depth range and a
    region overlapping most of the labelled crop."""
    from pennaview.io import load_image

    truth = Roi(250, 79, 350, 427)
    for r in labelled_rows:
        if r["set"] != "gm-philips":
            continue
        roi = find_ultrasound_field(load_image(labelled_dir / r["path"]).pixels)
        ix = max(0, min(roi.x + roi.w, truth.x + truth.w) - max(roi.x, truth.x))
        assert ix >= 0.85 * truth.w, (r["path"], roi)
        assert abs(roi.y - truth.y) <= 15, (r["path"], roi)


@settings(max_examples=60, deadline=None)
@given(
    rows=st.integers(2, 120),
    cols=st.integers(2, 120),
    seed=st.integers(0, 2**32 - 1),
    density=st.floats(0, 1),
)
def test_any_image_gives_a_region_inside_it(rows, cols, seed, density):
    rng = np.random.default_rng(seed)
    img = np.where(rng.random((rows, cols)) < density, rng.random((rows, cols)), 0.2)
    roi = find_ultrasound_field(img.astype(np.float32))
    assert roi.w > 0 and roi.h > 0
    assert roi.x >= 0 and roi.y >= 0 and roi.x + roi.w <= cols and roi.y + roi.h <= rows
    assert min(roi.w, roi.h) >= min(8, rows, cols)
