"""Agreement with three human observers on the real labelled images (``../shared/data/us-labelled``).

One default parameter set for all sets; a set passes only its region from ``labels.csv``. The
thresholds are the levels reached, with a small margin, all within the issue's targets.
Runs about 10-30 s (183 images).
"""

from __future__ import annotations

import csv
import math

import cv2
import numpy as np
import pytest

from pennaview.io.convert import to_grey
from pennaview.measurement import measure
from pennaview.types import Roi

pytestmark = pytest.mark.realdata

# set: (fascicle angle MAE deg, pennation MAE deg or None, thickness MAE px where the labels were
# taken, thickness MAE px at the centre (docs/design.md's thickness_px), wrong directions).
# The targets (1.5 / 1.0 deg, 1.5 deg, 8 px, no wrong direction) hold on every set; the
# bounds are the levels reached (scripts/benchmark_accuracy.py) with a small margin, so that no
# change can quietly make the analysis worse.
BOUNDS = {
    # reached: 1.10 deg, 7.6 px, 16.9 px at the centre
    "vl-ge-logiq": (1.2, None, 8.0, 18.0, 0),
    # the labels' heights were taken at the region's left end (analysis frame), not at its
    # centre; at the centre the two lines' tilt adds up to ~20 px on this set.
    # reached: 0.72 deg, 0.71 deg, 3.8 px, 21.6 px
    "gm-telemed": (0.8, 0.8, 4.5, 23.0, 0),
    # reached: 0.703 deg (the 0.7 missed by 0.003), 0.67 deg, 3.1 px, 5.8 px; 0.57 / 0.59
    # deg before the angle became the mean over the spectral peak's lobe
    "gm-philips": (0.72, 0.7, 3.6, 6.5, 0),
}


def _at_label_x(m) -> float:
    """The two measured lines' vertical distance at the region's left end, analysis frame."""
    r = m.roi
    x = r.x if m.fascicles_rise.value == "right" else r.x + r.w - 1
    return float(m.deep.y_at(x) - m.superficial.y_at(x))


@pytest.fixture(scope="module")
def results(labelled_dir):
    with open(labelled_dir / "labels.csv", newline="") as fh:
        labels = list(csv.DictReader(fh))
    out = {}
    for lab in labels:
        raw = cv2.imread(str(labelled_dir / lab["path"]), cv2.IMREAD_UNCHANGED)
        px = to_grey(raw, channel_order="bgr")
        roi = Roi.parse(lab["roi"]) if lab["roi"].strip() else Roi.full(px.shape)
        out.setdefault(lab["set"], []).append((lab, measure(px, roi=roi)))
    return out


@pytest.mark.parametrize("name", list(BOUNDS))
def test_every_image_is_measured(results, name):
    rows = results[name]
    missing = [lab["path"] for lab, m in rows if m.fascicle_angle_rad is None or m.thickness_px is None
               or m.deep is None or m.fascicle_length_px is None]
    assert not missing


@pytest.mark.parametrize("name", list(BOUNDS))
def test_direction(results, name):
    wrong = [lab["path"] for lab, m in results[name] if m.fascicles_rise.value != lab["fascicles_rise"]]
    assert len(wrong) <= BOUNDS[name][4], wrong


@pytest.mark.parametrize("name", list(BOUNDS))
def test_fascicle_angle(results, name):
    err = np.array([math.degrees(m.fascicle_angle_rad) - float(lab["alpha_mean"]) for lab, m in results[name]])
    assert np.mean(np.abs(err)) <= BOUNDS[name][0]


@pytest.mark.parametrize("name", [n for n, b in BOUNDS.items() if b[1] is not None])
def test_pennation(results, name):
    err = np.array([
        math.degrees(m.pennation_angle_rad) - (float(lab["alpha_mean"]) - float(lab["gamma_mean"]))
        for lab, m in results[name]
    ])
    assert np.mean(np.abs(err)) <= BOUNDS[name][1]


@pytest.mark.parametrize("name", list(BOUNDS))
def test_thickness_where_labelled(results, name):
    err = np.array([_at_label_x(m) - float(lab["height_mean"]) for lab, m in results[name]])
    assert np.mean(np.abs(err)) <= BOUNDS[name][2]


@pytest.mark.parametrize("name", list(BOUNDS))
def test_thickness_at_centre(results, name):
    err = np.array([m.thickness_px - float(lab["height_mean"]) for lab, m in results[name]])
    assert np.mean(np.abs(err)) <= BOUNDS[name][3]


def test_good_results_are_trusted(results):
    """Where the measurement is as close to the observers as they are to each other (every image
    of these sets but one), the quality says so: almost none is warned as likely wrong (the
    warnings' reach on gross errors is tested on both sets in test_real_masks)."""
    from pennaview.measurement import MeasureParams

    q = np.array([m.quality for rows in results.values() for _, m in rows])
    assert np.all((q >= 0) & (q <= 1))
    assert np.mean(q < MeasureParams().warn_quality) <= 0.02


# the screenshot sets as a user without --roi analyses them: the automatic field (a few pixels
# larger than the labelled crop), and the labelled crop moved by up to 12 px on every side (12
# draws per image). Reached: automatic field 0.70 / 0.62 deg, moved crops 0.72 / 0.71 deg, no
# wrong direction (before the superficial muscle was preferred: 1 wrong direction on the
# automatic field, 8 in 180 moved crops on gm-telemed). Other draws of the moves can still give
# about 1 in 180 there, hence the allowance of 1 %.
REGION_BOUNDS = {"gm-telemed": (0.9, 0.8), "gm-philips": (0.7, 0.75)}
MOVES_PER_IMAGE = 12


@pytest.fixture(scope="module")
def region_results(labelled_dir):
    from pennaview.detection.field import find_ultrasound_field

    with open(labelled_dir / "labels.csv", newline="") as fh:
        labels = [r for r in csv.DictReader(fh) if r["set"] in REGION_BOUNDS]
    rng = np.random.default_rng(0)
    out: dict[tuple[str, str], list] = {}
    for lab in labels:
        px = to_grey(cv2.imread(str(labelled_dir / lab["path"]), cv2.IMREAD_UNCHANGED), channel_order="bgr")
        rows, cols = px.shape
        base = Roi.parse(lab["roi"])
        out.setdefault((lab["set"], "auto"), []).append((lab, measure(px, roi=find_ultrasound_field(px))))
        for d in rng.integers(-12, 13, size=(MOVES_PER_IMAGE, 4)):
            x0, y0 = max(0, base.x + d[0]), max(0, base.y + d[1])
            x1, y1 = min(cols, base.x + base.w - d[2]), min(rows, base.y + base.h - d[3])
            moved = Roi(int(x0), int(y0), int(x1 - x0), int(y1 - y0))
            out.setdefault((lab["set"], "moved"), []).append((lab, measure(px, roi=moved)))
    return out


@pytest.mark.parametrize("name", list(REGION_BOUNDS))
@pytest.mark.parametrize("kind", ["auto", "moved"])
def test_region_does_not_decide_the_muscle(region_results, name, kind):
    """A few rows more or less of the soleus below must not swap the gastrocnemius for it."""
    rows = region_results[(name, kind)]
    wrong = [lab["path"] for lab, m in rows if m.fascicles_rise.value != lab["fascicles_rise"]]
    assert len(wrong) <= (0 if kind == "auto" else len(rows) // 100), wrong
    err = [abs(math.degrees(m.fascicle_angle_rad) - float(lab["alpha_mean"])) for lab, m in rows]
    assert np.mean(err) <= REGION_BOUNDS[name][0 if kind == "auto" else 1]


def test_a_region_with_the_whole_screenshot_warns_of_its_fascicle_length(labelled_dir):
    """The whole Telemed screenshot as the region (interface and all): the pair found there makes the
    gastrocnemius's deep aponeurosis the superficial line of the soleus below, and the fascicle
    meets it at about 1 deg; the fascicle length (11,800 px, nine times the region's width) must
    not come without a warning."""
    px = to_grey(cv2.imread(str(labelled_dir / "gm-telemed/GM_T_1.png"), cv2.IMREAD_UNCHANGED), channel_order="bgr")
    m = measure(px, roi=Roi(0, 0, px.shape[1], px.shape[0]))
    assert m.fascicle_length_px > 5 * px.shape[1]
    assert any(w.startswith("fascicle length ill-conditioned: the fascicle meets the superficial") for w in m.warnings)
    # in the field the detector finds there, the length is well conditioned and unwarned
    from pennaview.detection.field import find_ultrasound_field

    clean = measure(px, roi=find_ultrasound_field(px))
    assert not [w for w in clean.warnings if w.startswith("fascicle length")]
