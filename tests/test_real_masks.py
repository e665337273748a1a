"""The measurement on recordings it was not developed on (``../shared/data/us-masks``), the
label-free checks on a sample of every real image, and the warnings where it is known to fail.

One default parameter set; each us-masks image is measured in its labelled region. The bounds
are the levels reached (``scripts/benchmark_accuracy.py``, ``scripts/benchmark_invariance.py``)
with a small margin, so that no change can quietly make the analysis worse; where a level is
short of the issue's target, the comment says by how much.
"""

from __future__ import annotations

import csv
import math
from concurrent.futures import ProcessPoolExecutor

import cv2
import numpy as np
import pytest

from pennaview.io.convert import to_grey
from pennaview.measurement import MeasureParams, measure
from pennaview.types import Roi

pytestmark = pytest.mark.realdata

GROUPS = ("512x512", "660x556", "800x652")
# group: (fascicle-angle MAE deg, median absolute error deg, wrong directions, thickness MAE px)
# reached: 1.32 / 1.14 / 0 / 3.6; 1.53 / 0.75 / 0 / 6.9; 1.79 / 1.17 / 1 / 16.2 (1.504 deg, median
# 0.98, thickness 6.7 px over the set). The targets are MAE 1.5 and median 1.0 deg over the
# set, thickness MAE 5 px: the MAE (by 0.004) and the thickness not met.
BOUNDS = {
    "512x512": (1.45, 1.3, 1, 4.0),
    "660x556": (1.7, 0.85, 1, 8.0),
    "800x652": (2.0, 1.3, 2, 18.0),
}


def _grey(path):
    return to_grey(cv2.imread(str(path), cv2.IMREAD_UNCHANGED), channel_order="bgr")


def _one(args):
    path, roi_text = args
    px = _grey(path)
    m = measure(px, roi=Roi.parse(roi_text), segments=False)
    return m


def _f(v):
    return float(v) if v.strip() else None


@pytest.fixture(scope="module")
def masks(masks_dir):
    with open(masks_dir / "labels.csv", newline="") as fh:
        labels = list(csv.DictReader(fh))
    with ProcessPoolExecutor(2) as ex:
        ms = list(ex.map(_one, [(masks_dir / lab["path"], lab["roi"]) for lab in labels], chunksize=8))
    return list(zip(labels, ms))


@pytest.mark.parametrize("group", GROUPS)
def test_masks_fascicle_angle_and_direction(masks, group):
    mae, med, wrong_max, _ = BOUNDS[group]
    rows = [(lab, m) for lab, m in masks if lab["path"].startswith(group) and lab["fascicle_angle_deg"].strip()]
    assert all(m.fascicle_angle_rad is not None for _, m in rows)
    err = np.array([math.degrees(m.fascicle_angle_rad) - float(lab["fascicle_angle_deg"]) for lab, m in rows])
    wrong = sum(m.fascicles_rise.value != lab["fascicles_rise"] for lab, m in rows)
    assert np.abs(err).mean() <= mae
    assert np.median(np.abs(err)) <= med
    assert wrong <= wrong_max


@pytest.mark.parametrize("group", GROUPS)
def test_masks_thickness(masks, group):
    rows = [(lab, m) for lab, m in masks if lab["path"].startswith(group) and lab["roi_kind"] == "aponeuroses"
            and lab["thickness_px"].strip() and m.thickness_px is not None]
    labelled = [lab for lab, _ in masks if lab["path"].startswith(group) and lab["roi_kind"] == "aponeuroses"
                and lab["thickness_px"].strip()]
    assert len(rows) >= len(labelled) - 1  # dropping hard images must not pass for accuracy
    err = np.array([m.thickness_px - float(lab["thickness_px"]) for lab, m in rows])
    assert np.abs(err).mean() <= BOUNDS[group][3]


def test_gross_errors_mostly_carry_a_warning_and_good_results_rarely(masks):
    """A confident wrong number is the worst output: the calibrated quality warns on most gross
    errors (angle > 5 deg off, wrong direction, thickness > 15 % off). Reached on us-masks: 28 of
    36 gross errors warned (78 %), 73 of 379 good results (19 %); the issue's target over both
    real sets, 90 % and 10 %, is not met."""
    gross = good = gross_warned = good_warned = 0
    for lab, m in masks:
        bad, judged = False, False
        a = _f(lab["fascicle_angle_deg"])
        if a is not None and m.fascicle_angle_rad is not None:
            judged = True
            bad |= abs(math.degrees(m.fascicle_angle_rad) - a) > 5 or m.fascicles_rise.value != lab["fascicles_rise"]
        t = _f(lab["thickness_px"])
        if t is not None and lab["roi_kind"] == "aponeuroses" and m.thickness_px is not None:
            judged = True
            bad |= abs(m.thickness_px - t) > 0.15 * t
        if not judged:
            continue
        warned = m.quality < MeasureParams().warn_quality
        if bad:
            gross, gross_warned = gross + 1, gross_warned + warned
        else:
            good, good_warned = good + 1, good_warned + warned
    assert gross + good >= 400  # of 416 images, nearly all judged
    assert gross_warned >= 0.68 * gross
    assert good_warned <= 0.2 * good


# -- label-free checks on a sample of every real image


def _sample(labelled_dir, masks_dir, step=9):
    out = []
    with open(labelled_dir / "labels.csv", newline="") as fh:
        out += [(labelled_dir / r["path"], r["roi"]) for r in csv.DictReader(fh)][::step]
    with open(masks_dir / "labels.csv", newline="") as fh:
        out += [(masks_dir / r["path"], r["roi"]) for r in csv.DictReader(fh)][::step]
    return out


def _checks(args):
    path, roi_text = args
    px = _grey(path)
    roi = Roi.parse(roi_text) if roi_text.strip() else Roi.full(px.shape)
    base = measure(px, roi=roi, segments=False)
    mir = measure(np.ascontiguousarray(px[:, ::-1]), roi=Roi(px.shape[1] - roi.x - roi.w, roi.y, roi.w, roi.h),
                  segments=False)
    rows = px.shape[0]
    st = cv2.resize(px, (px.shape[1], int(round(1.5 * rows))), interpolation=cv2.INTER_LINEAR)
    y = int(round(1.5 * roi.y))
    stretched = measure(st, roi=Roi(roi.x, y, roi.w, min(int(round(1.5 * roi.h)), st.shape[0] - y)), segments=False)
    return base, mir, stretched


@pytest.fixture(scope="module")
def checks(labelled_dir, masks_dir):
    with ProcessPoolExecutor(2) as ex:
        return list(ex.map(_checks, _sample(labelled_dir, masks_dir), chunksize=4))


def test_mirror_gives_the_same_angle_and_the_other_direction(checks):
    """The issue's check: on at least 99 % of images (reached: all 68 of the sample)."""
    assert all(b.fascicle_angle_rad is not None and m.fascicle_angle_rad is not None for b, m, _ in checks)
    ok = [abs(b.fascicle_angle_rad - m.fascicle_angle_rad) <= math.radians(0.3) and b.fascicles_rise != m.fascicles_rise
          for b, m, _ in checks]
    assert np.mean(ok) >= 0.97


def test_vertical_stretch_steepens_as_a_line_does(checks):
    """Stretched by 1.5 a line at alpha turns to atan(1.5 tan alpha). Reached on the sample (68
    images): MAE 1.13 deg and 1 direction change (the issue's target: 1.5 deg and none)."""
    assert all(b.fascicle_angle_rad is not None and s.fascicle_angle_rad is not None for b, _, s in checks)
    d = [math.degrees(s.fascicle_angle_rad - math.atan(1.5 * math.tan(b.fascicle_angle_rad))) for b, _, s in checks]
    flips = sum(b.fascicles_rise != s.fascicles_rise for b, _, s in checks)
    assert np.abs(d).mean() <= 1.4
    assert flips <= 2


@pytest.mark.parametrize("s", [1.5, pytest.param(2.0, marks=pytest.mark.xfail(strict=True, reason=(
    "stretched x2 the shoulder's contrast comes within the tie of the main peak's, and its lobe holds "
    "more power: 38.9 deg for 29.5 (the tie by lobe power; by the peak bin's power it was 28.7)")))])
def test_the_blur_compensation_keeps_the_lobe_the_contrast_chose(masks_dir, s):
    """A Telemed image whose fascicle lobe has a steeper shoulder. Stretched vertically, the
    point-spread compensation's gain (growing with |fx|, so with the angle) lifted the shoulder:
    the angle came out 9-10 deg past atan(s tan(base)) when the compensated peak could move
    10 deg (31.3 for 22.4 at s = 1.5, 38.9 for 28.7 at s = 2). Kept within the refinement
    window of the contrast's peak, the angle follows the stretch."""
    name = "fasc_00305.png"
    px = _grey(masks_dir / "660x556" / name)
    with open(masks_dir / "labels.csv", newline="") as fh:
        roi = Roi.parse(next(r["roi"] for r in csv.DictReader(fh) if r["path"] == f"660x556/{name}"))
    base = measure(px, roi=roi, segments=False).fascicle_angle_rad
    st = cv2.resize(px, (px.shape[1], int(round(s * px.shape[0]))), interpolation=cv2.INTER_LINEAR)
    y = int(round(s * roi.y))
    m = measure(st, roi=Roi(roi.x, y, roi.w, min(int(round(s * roi.h)), st.shape[0] - y)), segments=False)
    assert math.degrees(abs(m.fascicle_angle_rad - math.atan(s * math.tan(base)))) <= 1.5


def test_a_small_move_of_the_region_does_not_swap_the_fascicle_lobe(masks_dir):
    """A muscle-only crop whose fascicle lobe (about 10 deg) and a sparse steeper texture (about
    31 deg) have one-sided contrasts within 15 % of each other, the lobe with four to five times
    the power. Taking the higher contrast, the angle jumped between them as the region's sides
    moved by 3-10 px (9.6 deg here, 31.2, 29.4 and 31.8 in the others); as a tie, the fascicle
    lobe's power wins in all four."""
    px = _grey(masks_dir / "512x512" / "apo_00036.png")
    angles = [math.degrees(measure(px, roi=r, segments=False).fascicle_angle_rad)
              for r in ("14,0,485,232", "11,0,479,231", "24,0,481,243", "11,2,477,240")]
    assert max(angles) - min(angles) <= 1.5, angles
    assert all(5.0 <= a <= 15.0 for a in angles), angles


@pytest.mark.parametrize(("name", "region", "thickness_px"), [
    ("fasc_00066.png", "123,128,364,271", None), ("apo_00048.png", "113,128,352,288", 139.97),
    ("apo_00141.png", "112,128,311,291", 160.73)])
def test_a_region_with_fat_above_measures_the_muscle_beneath(masks_dir, name, region, thickness_px):
    """800x652 regions grown up to the field's top: between the skin and a tilted fascia lies a
    wedge of fat whose lines run along the fascia. Taken as the superficial muscle, it read 10-14
    deg rising left and 62-68 px thick, unwarned in two of the three; the muscle beneath (rising
    right; the labelled thickness where there is one) is measured instead."""
    m = measure(_grey(masks_dir / "800x652" / name), roi=Roi.parse(region), segments=False)
    assert m.fascicles_rise.value == "right"
    if thickness_px is not None:
        assert m.thickness_px == pytest.approx(thickness_px, rel=0.05)


@pytest.mark.parametrize(("name", "region", "thickness_px"), [
    ("apo_00383.png", "108,42,445,262", 130.64), ("apo_00389.png", "109,42,444,272", 139.53)])
def test_a_region_from_the_field_top_keeps_the_skin_out_of_the_muscle(masks_dir, name, region, thickness_px):
    """660x556 regions grown up to the field's top: the skin's echo lies 6 px below the region's
    top, under the probe (the screen above is flat). Taken for the superficial aponeurosis it made
    the muscle 175-180 px thick, unwarned; the labelled thickness is measured instead."""
    m = measure(_grey(masks_dir / "660x556" / name), roi=Roi.parse(region), segments=False)
    assert m.thickness_px == pytest.approx(thickness_px, rel=0.05)


def test_the_skin_left_out_still_sets_what_counts_as_a_strong_band(masks_dir):
    """660x556 fasc_00259 grown up to the field's top: with the skin left out of the candidates,
    the band strengths were taken relative to the strongest band left, and a septum inside the
    muscle won (74 px thick); relative to the skin, the muscle of the labelled region is found."""
    px = _grey(masks_dir / "660x556" / "fasc_00259.png")
    labelled = measure(px, roi=Roi.parse("142,95,327,175"), segments=False)
    grown = measure(px, roi=Roi.parse("142,42,327,228"), segments=False)
    assert grown.thickness_px == pytest.approx(labelled.thickness_px, rel=0.05)
    assert math.degrees(grown.fascicle_angle_rad) == pytest.approx(math.degrees(labelled.fascicle_angle_rad), abs=0.5)


def test_the_field_found_without_a_region_keeps_the_skin_out(labelled_dir):
    """gm-philips GM_P_12 measured in the field found automatically: the skin's band lies 10 px
    (6.0 working px) below the field's top, at the skin's reach, which counts as the skin. Taken
    for the superficial aponeurosis it made the muscle 242 px thick, unwarned; the labelled
    region's 190 px is measured instead."""
    px = _grey(labelled_dir / "gm-philips" / "GM_P_12.bmp")
    auto = measure(px, segments=False)
    labelled = measure(px, roi=Roi(250, 79, 350, 427), segments=False)
    assert auto.thickness_px == pytest.approx(labelled.thickness_px, rel=0.03)


def test_a_wrong_rise_on_a_real_image_says_so(labelled_dir):
    """GM_T_1 rises left; given right, the pair chosen for that direction holds some texture
    leaning right, so the check asks what the image alone says."""
    px = _grey(labelled_dir / "gm-telemed" / "GM_T_1.png")
    roi = Roi(236, 40, 762, 648)
    m = measure(px, roi=roi, rise="right")
    assert m.rise_source == "given" and m.fascicles_rise.value == "right"
    assert any("check `rise`" in w for w in m.warnings)
    assert not any("check `rise`" in w for w in measure(px, roi=roi, rise="left").warnings)


def test_a_loop_measured_in_processes_sees_what_a_thread_sees_above_the_region(masks_dir):
    """A worker process gets only part of each frame: the region and the rows above it, which
    tell whether the region begins under the probe. With the region alone (zeros above), every
    frame after the first read as beginning at the probe here, 30 px inside the field, and the
    skin rule moved its superficial line (118 px thick for 150)."""
    from pennaview.cine import analyse_cine

    px = _grey(masks_dir / "800x652" / "fasc_00020.png")
    roi = Roi(146, 147, 358, 196)
    stack = np.stack([px] * 4)
    out = {}
    for parallel in ("threads", "processes"):
        with analyse_cine(stack, fps_hz=30.0, roi=roi, workers=2, parallel=parallel, chunk_frames=1) as run:
            out[parallel] = [r.measurement.thickness_px for r in run]
    assert out["processes"] == pytest.approx(out["threads"], abs=1e-6)
    assert out["threads"] == pytest.approx([out["threads"][0]] * 4, abs=1.0)
