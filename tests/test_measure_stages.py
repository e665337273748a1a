"""Each stage of the measurement on its own, on synthetic inputs with exact truth.

The stages are those of :mod:`pennaview.measurement.stages`; ``measure`` runs them in order. Also
here: the direction override (``rise=``), a region inside the muscle, and the confidence's
warnings on results that are known to be wrong.
"""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np
import pytest

from pennaview.detection.aponeurosis import Band
from pennaview.detection.muscle import BandPair
from pennaview.detection.spectral import spectral_orientation
from pennaview.measurement import MeasureParams, measure
from pennaview.measurement import stages as st
from pennaview.measurement.geometry import line_fit
from pennaview.measurement.result import Rise
from pennaview.phantom import make_phantom
from pennaview.types import Roi

P = MeasureParams()
KW = dict(min_angle_rad=math.radians(3), max_angle_rad=math.radians(75))


def _lines(shape, angle_deg, spacing, width=1, value=1.0):
    """Bright straight lines at screen ``angle_deg`` (rising right when positive), every ``spacing`` px."""
    img = np.zeros(shape, np.float32)
    rows, cols = shape
    t = math.tan(math.radians(angle_deg))
    for c in range(-3 * max(shape), 3 * max(shape), spacing):
        cv2.line(img, (0, rows - 1 - c), (cols - 1, int(round(rows - 1 - c - t * (cols - 1)))), value, width)
    return img


def _lateral_speckle(shape, seed, sx=4.0, sy=0.8):
    """Speckle as a scanner blurs it: far wider across the beam than along it (symmetric)."""
    rng = np.random.default_rng(seed)
    n = rng.standard_normal(shape).astype(np.float32)
    return cv2.GaussianBlur(n, (0, 0), sigmaX=sx, sigmaY=sy)


# -- the antisymmetric spectrum


@pytest.mark.parametrize("angle", [8.0, 20.0, 35.0, 50.0])
@pytest.mark.parametrize("sign", [1, -1])
def test_weak_lines_beat_a_strong_symmetric_speckle_lobe(angle, sign):
    """Laterally smeared speckle puts a broad, strong lobe near the horizontal on both sides; it is
    mirror-symmetric, so it cancels, and weak oblique lines of one sign are found under it."""
    shape = (128, 256)
    speckle = _lateral_speckle(shape, seed=int(angle))
    lines = _lines(shape, sign * angle, spacing=9)
    img = speckle / speckle.std() + 0.5 * lines / lines.std()
    est = spectral_orientation(img, np.ones(shape, np.float32), **KW)
    assert np.sign(est.angle_rad) == sign
    assert math.degrees(est.angle_rad) == pytest.approx(sign * angle, abs=0.5)


def test_mirror_image_gives_the_mirror_angle_exactly():
    img = _lateral_speckle((96, 160), seed=3) + 0.4 * _lines((96, 160), 27.0, spacing=8)
    win = np.ones_like(img)
    a = spectral_orientation(img, win, **KW)
    b = spectral_orientation(np.ascontiguousarray(img[:, ::-1]), win, **KW)
    assert b.angle_rad == pytest.approx(-a.angle_rad, abs=1e-9)
    # the margin to the float32 transform's rounding (the mirrored spectrum is summed in another order)
    assert b.direction_margin == pytest.approx(a.direction_margin, abs=1e-7)


def test_pure_symmetric_speckle_has_no_direction():
    """Speckle alone leans neither way: its best one-sided contrast (the largest of many noisy
    bins) stays well below that of real lines, and about as strong a peak leans the other way."""
    win = np.ones((128, 256), np.float32)
    for seed in range(4):
        est = spectral_orientation(_lateral_speckle((128, 256), seed=seed), win, **KW)
        assert est.direction_margin < 0.5
        assert est.opposite_contrast > 0.5 * est.direction_margin
    lines = spectral_orientation(_lines((128, 256), 20.0, 9) + 0.5 * _lateral_speckle((128, 256), 0), win, **KW)
    assert lines.direction_margin > 0.8


def test_a_given_sign_is_kept_and_the_other_side_reported():
    img = _lines((128, 256), 30.0, spacing=9) + 0.3 * _lateral_speckle((128, 256), seed=1)
    forced = spectral_orientation(img, np.ones_like(img), sign=-1, **KW)
    # nothing leans that way: no angle, and how strong the other side was
    assert not math.isfinite(forced.angle_rad) or forced.angle_rad < 0
    assert forced.opposite_contrast > max(2 * forced.direction_margin, 0.8)


# -- the stages on a phantom


@pytest.fixture(scope="module")
def phantom():
    return make_phantom(fascicle_angle_deg=25.0, rise=Rise.LEFT, noise=0.4, seed=11, superficial_angle_deg=1.0,
                        deep_angle_deg=-2.0)


@pytest.fixture(scope="module")
def staged(phantom):
    region = phantom.truth.roi
    crop = phantom.pixels[region.slices].astype(np.float32)
    w = st.working_region(crop, region, P)
    bands = st.find_bands(w, P)
    theta0 = st.first_orientation(w, bands, P)
    pair = st.aponeurosis_pair(w, bands, theta0, P)
    mask, window = st.muscle_window(w, bands, pair, P)
    direction = st.fascicle_direction(w, window, pair, P)
    orientation = st.fascicle_orientation(w, window, direction, P)
    derived = st.derived_values(w, pair, direction, orientation, P)
    conf = st.confidence(orientation, pair, bands, mask, direction, P)
    return dict(w=w, bands=bands, theta0=theta0, pair=pair, mask=mask, direction=direction,
                orientation=orientation, derived=derived, conf=conf)


def test_working_region_round_trips_coordinates(staged):
    w = staged["w"]
    for x in (0.0, 17.5, 300.0):
        assert float(w.to_full_x(w.to_work_x(x))) == pytest.approx(x, abs=1e-9)
        assert float(w.to_full_y(w.to_work_y(x))) == pytest.approx(x, abs=1e-9)
    assert w.angle_to_full(w.angle_to_work(0.4)) == pytest.approx(0.4, abs=1e-12)
    assert max(w.shape) == P.work_size_px


def test_bands_include_both_aponeuroses_and_stand_out(staged, phantom):
    w, bands = staged["w"], staged["bands"]
    t = phantom.truth
    ys = [float(w.to_full_y(b.y_centre)) for b in bands.bright]
    for y_true in (t.superficial_y_px, t.superficial_y_px + t.thickness_px):
        near = [b for b, y in zip(bands.bright, ys) if abs(y - y_true) < 15]
        assert near and max(b.prominence for b in near) >= P.apo_min_prominence


def test_first_orientation_is_the_fascicles_magnitude(staged, phantom):
    w = staged["w"]
    got = abs(w.angle_to_full(staged["theta0"]))
    assert math.degrees(got) == pytest.approx(math.degrees(phantom.truth.fascicle_angle_rad), abs=1.5)


def _tilted_over_a_flat_layer(tilt_deg: float, seed: int) -> np.ndarray:
    """A muscle 110 px thick (fascicles rising right at 25 deg) between aponeuroses tilted by
    ``tilt_deg``; beneath its deep line a thinner layer of lines leaning left at 6 deg, closed by
    a bright band, then nothing."""
    shape = (480, 560)
    px = make_phantom(shape=shape, thickness_px=110.0, superficial_y_px=90.0, fascicle_angle_deg=25.0,
                      superficial_angle_deg=tilt_deg, deep_angle_deg=tilt_deg, seed=seed).pixels.astype(np.float32)
    other = make_phantom(shape=shape, thickness_px=400.0, superficial_y_px=40.0, fascicle_angle_deg=6.0,
                         rise=Rise.LEFT, seed=seed + 1).pixels.astype(np.float32)
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]]
    below = yy - (200.0 - math.tan(math.radians(tilt_deg)) * (xx - (shape[1] - 1) / 2))  # under the deep line
    px[below > 12] = other[below > 12]
    px[(below > 80) & (below <= 86)] = 0.9
    px[below > 86] = 0.05
    return px


@pytest.mark.parametrize("tilt", [0.0, -6.0, -12.0, 12.0])
@pytest.mark.parametrize("seed", [0, 1])
def test_first_orientation_judges_a_tilted_layer_by_its_own_area(tilt, seed):
    """The upper, larger layer gives the first orientation however its lines tilt: a layer between
    tilted lines fills only part of its bounding rows, which must not count against it (it did:
    at 12 deg the layer beneath gave 12 deg instead of 25)."""
    px = _tilted_over_a_flat_layer(tilt, seed)
    w = st.working_region(px, Roi.full(px.shape), P)
    theta = st.first_orientation(w, st.find_bands(w, P), P)
    assert math.degrees(abs(w.angle_to_full(theta))) == pytest.approx(25.0, abs=1.0)


def test_pair_is_the_muscle(staged, phantom):
    pair, w = staged["pair"], staged["w"]
    assert pair.found and pair.sign == -1
    t = phantom.truth
    assert float(w.to_full_y(pair.superficial.y_at(w.centre_x))) == pytest.approx(t.superficial_y_px, abs=3)
    thick = float(pair.deep.y_at(w.centre_x) - pair.superficial.y_at(w.centre_x)) / w.scale_y
    assert thick == pytest.approx(t.thickness_px, rel=0.02)


def _septum_muscle(layer: str, rows: slice = slice(233, 378)) -> tuple[st.Working, st.Bands]:
    """A muscle (fascicles rising right at 15 deg) from y 80 to 380 with a bright septum at 230;
    in ``rows`` (below the septum by default) ``layer`` is the same muscle, a muscle leaning the
    other way, or speckle without fascicles (as fat); or the same muscle, and beneath its deep
    aponeurosis a muscle leaning the other way."""
    kw = dict(shape=(480, 560), thickness_px=300.0, superficial_y_px=80.0, fascicle_angle_deg=15.0, seed=3)
    px = make_phantom(**kw).pixels.astype(np.float32)
    if layer == "other muscle beneath":
        px[390:480] = make_phantom(**kw, rise=Rise.LEFT).pixels[150:240]
        px[440:443] = 0.8  # a septum of the muscle beneath: a deeper candidate
    if layer == "other muscle":
        px[rows] = make_phantom(**kw, rise=Rise.LEFT).pixels[rows]
    elif layer == "speckle":
        rng = np.random.default_rng(3)
        speckle = cv2.GaussianBlur(rng.rayleigh(1.0, (rows.stop - rows.start, 560)).astype(np.float32), (0, 0), 1.0)
        px[rows] = 0.3 * speckle / speckle.mean()
    px[227:233] = 0.9
    w = st.working_region(px, Roi.full(px.shape), P)
    return w, st.find_bands(w, P)


@pytest.mark.parametrize(("lower", "deep_y"), [("same muscle", 380.0), ("other muscle", 227.0), ("speckle", 227.0),
                                               ("other muscle beneath", 380.0)])
def test_the_deep_line_moves_past_a_septum_with_the_muscle_beneath(lower, deep_y):
    """A deep line chosen at a septum goes down to the aponeurosis when the same fascicles go on
    beneath it, and stays where another muscle, or tissue without fascicles, lies beneath."""
    w, bands = _septum_muscle(lower)
    full_y = [float(w.to_full_y(b.y_centre)) for b in bands.steps]
    sup = min(bands.bright, key=lambda b: abs(float(w.to_full_y(b.y_centre)) - 80.0))
    septum = bands.steps[int(np.argmin(np.abs(np.array(full_y) - 227.0)))]
    assert abs(float(w.to_full_y(septum.y_centre)) - 227.0) < 6 and any(abs(y - 380.0) < 6 for y in full_y)
    chosen = BandPair(sup, septum, 1, 0.0, -1.0)
    # the candidates at the septum, the aponeurosis and (the last case) the septum of the muscle
    # beneath; the phantom's own faint ones left out, so that the layers between are the cases'
    steps = [b for b in bands.steps if min(abs(float(w.to_full_y(b.y_centre)) - y) for y in (227, 380, 440)) < 8]
    got = st._continued(chosen, steps, w, P, deep=True)
    assert float(w.to_full_y(got.deep.y_centre)) == pytest.approx(deep_y, abs=6)
    assert got.superficial is sup


@pytest.mark.parametrize(("upper", "moves"), [("same muscle", True), ("other muscle", False), ("speckle", False)])
def test_the_superficial_line_moves_up_past_a_septum_with_the_muscle_above(upper, moves):
    """A superficial line chosen at a septum goes up to the aponeurosis when the same fascicles go
    on above it, and stays where another muscle, or tissue without fascicles, lies above."""
    w, bands = _septum_muscle(upper, rows=slice(86, 227))  # between the aponeurosis and the septum

    def nearest(cands, y):
        return min(cands, key=lambda b: abs(float(w.to_full_y(b.y_centre)) - y))

    # the aponeurosis band is centred above its inner edge at y 80; the septum at 230
    apo, septum, deep = nearest(bands.bright, 72.0), nearest(bands.bright, 230.0), nearest(bands.steps, 380.0)
    assert [round(float(w.to_full_y(b.y_centre)) / 10) for b in (apo, septum, deep)] == [7, 23, 38]
    chosen = BandPair(septum, deep, 1, 0.0, -1.0)
    # the candidates at the aponeurosis and the septum (the phantom's own faint ones left out)
    got = st._continued(chosen, [apo, septum], w, P, deep=False)
    assert got.superficial is (apo if moves else septum)
    assert got.deep is deep


def test_the_superficial_line_does_not_climb_a_tilted_bands_own_edge():
    """Above a superficial aponeurosis tilted 6 deg lie fat and skin; the layer between it and the
    skin shows one clear one-sided peak, the tilted band's own edge, leaning the fascicles' way
    (8 deg) and within the septum rule's 5 deg of them: it runs along the band, so the line
    stays (it had climbed to the skin)."""
    ph = make_phantom(fascicle_angle_deg=8.0, superficial_angle_deg=6.0, deep_angle_deg=-3.0, seed=2)
    w = st.working_region(ph.pixels.astype(np.float32), Roi.full(ph.pixels.shape), P)
    bands = st.find_bands(w, P)

    def nearest(cands, y):
        return min(cands, key=lambda b: abs(float(w.to_full_y(b.y_centre)) - y))

    # the skin, a line in the fat, the aponeurosis band (centred above its inner edge at y 96)
    skin, fat, apo = (nearest(bands.bright, y) for y in (14.0, 55.0, 86.0))
    deep = nearest(bands.steps, 345.0)
    assert [round(float(w.to_full_y(b.y_centre)) / 10) for b in (skin, fat, apo, deep)] == [1, 6, 9, 34]
    got = st._continued(BandPair(apo, deep, 1, 0.0, -1.0), [skin, fat, apo], w, P, deep=False)
    assert got.superficial is apo


def _laminated_muscle(lamination_deg: float, mirror: bool,
                      rise: Rise = Rise.RIGHT) -> tuple[st.Working, st.Pair, np.ndarray]:
    """A muscle between aponeuroses falling 5 deg to the right (screen angle -5 deg), faint
    fascicles rising ``rise`` at 25 deg, and strong straight lines at ``lamination_deg`` (before any
    mirroring) in its band;
    the pair as the stages would pass it (lines at the phantom's aponeuroses, the evidence's
    sign +1), and the band's window. ``mirror`` flips it all left-right."""
    shape = (480, 560)
    ph = make_phantom(shape=shape, fascicle_angle_deg=25.0, superficial_angle_deg=-5.0, deep_angle_deg=-5.0,
                      thickness_px=260.0, superficial_y_px=110.0, fascicle_density=0.4, rise=rise, seed=5)
    px = ph.pixels.astype(np.float32) + _lines(shape, lamination_deg, spacing=11, width=1, value=0.5)
    if mirror:
        px = np.ascontiguousarray(px[:, ::-1])
    w = st.working_region(px, Roi.full(shape), P)
    slope = math.tan(math.radians(5.0)) * (-1 if mirror else 1)  # dy/dx: falling right is y growing with x
    sup = Band(y_centre=110.0 * w.scale_y, slope=slope, strength=1.0, x_centre=w.centre_x, prominence=10.0)
    deep = Band(y_centre=370.0 * w.scale_y, slope=slope, strength=1.0, x_centre=w.centre_x, prominence=10.0)
    pair = st.Pair(sup, deep, -1 if mirror else 1)
    _, window = st.muscle_window(w, st.find_bands(w, P), pair, P)
    return w, pair, window


@pytest.mark.parametrize("mirror", [False, True])
def test_lines_along_an_aponeurosis_do_not_overrule_the_pairs_direction(mirror):
    """Strong lines parallel to the aponeuroses (their lamination, septa lying along them) lean
    the other way than the fascicles: they are not fascicles, which cross from one aponeurosis
    to the other, so the pair's direction stands, with the fascicles' own angle; lines at 12 deg
    against aponeuroses at 5 deg cross the muscle and do decide."""
    sign = -1 if mirror else 1
    w, pair, window = _laminated_muscle(-5.0, mirror)
    free = spectral_orientation(w.contrast, window, **st._spec_kw(P))
    assert np.sign(free.angle_rad) == -sign  # the spectrum alone: the lamination wins
    d = st.fascicle_direction(w, window, pair, P)
    assert d.sign == sign and d.set_aside
    orientation = st.fascicle_orientation(w, window, d, P)
    assert math.degrees(abs(orientation.estimate.angle_rad)) == pytest.approx(25.0, abs=1.5)
    # the lamination set aside counts against the direction nowhere: a cine loop sums this evidence
    assert st.direction_evidence(orientation, d) > 0
    given = st.fascicle_direction(w, window, pair, P, given=st.Direction(sign, "given"))
    assert given.estimate is not None and not given.contradicted
    w, pair, window = _laminated_muscle(-12.0, mirror)
    assert st.fascicle_direction(w, window, pair, P).sign == -sign


@pytest.mark.parametrize("mirror", [False, True])
def test_lines_along_an_aponeurosis_stand_when_the_pairs_direction_has_no_fascicles(mirror):
    """The fascicles lean the lamination's way too: the pair's direction has no peak of its own
    crossing the muscle, so nothing is set aside and the spectrum's direction stands."""
    sign = -1 if mirror else 1
    w, pair, window = _laminated_muscle(-5.0, mirror, rise=Rise.LEFT)
    d = st.fascicle_direction(w, window, pair, P)
    assert d.sign == -sign and not d.set_aside


def _fat_wedge(mirror: bool, wedge_lines_deg: float) -> tuple[st.Working, st.Bands, st.Pair]:
    """A muscle (fascicles rising right at 20 deg, 260 px thick) under a superficial aponeurosis
    falling 9 deg to the right (at y 130 in the middle), a skin line at y 30, and between the two
    a wedge of fat holding strong lines at ``wedge_lines_deg``; ``mirror`` flips it left-right.
    With the pair the skin and the tilted band would make, its sign that of the wedge's lines."""
    shape = (480, 560)
    ph = make_phantom(shape=shape, fascicle_angle_deg=20.0, superficial_angle_deg=-9.0, thickness_px=260.0,
                      superficial_y_px=130.0, seed=4)
    px = ph.pixels.astype(np.float32)
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]]
    wedge = (yy > 34) & (yy < 130.0 + math.tan(math.radians(9.0)) * (xx - (shape[1] - 1) / 2) - 8)
    px[wedge] = 0.25 * px[wedge] + _lines(shape, wedge_lines_deg, spacing=9, value=0.6)[wedge]
    px[28:32] = 0.9
    if mirror:
        px = np.ascontiguousarray(px[:, ::-1])
    w = st.working_region(px, Roi.full(shape), P)
    bands = st.find_bands(w, P)

    def nearest(y):
        return min(bands.bright, key=lambda b: abs(float(w.to_full_y(b.y_centre)) - y))

    sign = (1 if wedge_lines_deg > 0 else -1) * (-1 if mirror else 1)
    return w, bands, st.Pair(nearest(30.0), nearest(122.0), sign)  # the band is centred above its edge


@pytest.mark.parametrize("mirror", [False, True])
def test_the_muscle_lies_beside_a_layer_whose_lines_run_along_its_bounding_line(mirror):
    """A pair of the skin and a tilted band encloses a wedge whose lines run along the band: they
    are not fascicles (which cross from one aponeurosis to the other), so the muscle is the pair
    beneath, with its own direction. A wedge holding the muscle's own crossing lines stands."""
    sign = -1 if mirror else 1
    w, bands, wedge = _fat_wedge(mirror, -9.0)
    _, window = st.muscle_window(w, bands, wedge, P)
    along = st.fascicle_direction(w, window, wedge, P)
    assert along.sign == -sign  # the wedge's own lines decide its direction
    theta0 = st.first_orientation(w, bands, P)
    got = st.pair_beside_lamination(w, bands, theta0, wedge, along, P)
    assert got is not None and got.sign == sign
    xc = w.centre_x
    assert float(w.to_full_y(got.superficial.y_at(xc))) == pytest.approx(130.0, abs=4)
    assert float(w.to_full_y(got.deep.y_at(xc))) == pytest.approx(390.0, abs=4)
    w, bands, layer = _fat_wedge(mirror, 20.0)
    _, window = st.muscle_window(w, bands, layer, P)
    crossing = st.fascicle_direction(w, window, layer, P)
    assert crossing.sign == sign
    assert st.pair_beside_lamination(w, bands, st.first_orientation(w, bands, P), layer, crossing, P) is None


def test_window_lies_between_the_aponeuroses(staged):
    pair, mask, w = staged["pair"], staged["mask"], staged["w"]
    rows = np.flatnonzero(mask[:, int(w.centre_x)])
    assert rows.min() > pair.superficial.y_at(w.centre_x)
    assert rows.max() < pair.deep.y_at(w.centre_x)


def test_direction_is_detected_and_a_given_one_kept(staged):
    assert staged["direction"].rise is Rise.LEFT and staged["direction"].source == "detected"
    w, pair = staged["w"], staged["pair"]
    _, window = st.muscle_window(w, staged["bands"], pair, P)
    agreeing = st.fascicle_direction(w, window, pair, P, given=st.Direction(-1, "given"))
    assert (agreeing.sign, agreeing.source, agreeing.contradicted) == (-1, "given", False)
    assert agreeing.estimate is not None and agreeing.estimate.angle_rad < 0
    wrong = st.fascicle_direction(w, window, pair, P, given=st.Direction(1, "given"))
    assert (wrong.sign, wrong.source, wrong.contradicted) == (1, "given", True)


def test_orientation_and_derived_values(staged, phantom):
    t = phantom.truth
    d = staged["derived"]
    assert math.degrees(d.fascicle_angle_rad) == pytest.approx(math.degrees(t.fascicle_angle_rad), abs=0.3)
    assert d.thickness_px == pytest.approx(t.thickness_px, rel=0.01)
    assert d.fascicle_length_px == pytest.approx(t.fascicle_length_px, rel=0.02)
    assert staged["orientation"].estimate.angle_rad < 0  # rises left


def test_confidence_of_a_clean_phantom(staged):
    conf = staged["conf"]
    assert conf.quality > 0.9 and conf.warnings == ()
    assert set(conf.features) == set(st.QUALITY_FEATURES)


# -- the override, a region inside the muscle, warnings on known failures


@pytest.mark.parametrize("rise", [Rise.RIGHT, Rise.LEFT])
def test_given_rise_is_reported_as_given(rise):
    ph = make_phantom(fascicle_angle_deg=30.0, rise=rise, seed=2)
    detected = measure(ph.pixels, roi=ph.truth.roi)
    given = measure(ph.pixels, roi=ph.truth.roi, rise=rise.value)
    assert detected.rise_source == "detected" and given.rise_source == "given"
    assert given.fascicles_rise is rise
    assert given.fascicle_angle_rad == pytest.approx(detected.fascicle_angle_rad, abs=1e-9)
    assert given.to_dict()["rise_source"] == "given"


@pytest.mark.parametrize("seed", [1, 2])
def test_a_wrong_given_rise_says_so(seed):
    ph = make_phantom(fascicle_angle_deg=30.0, rise=Rise.RIGHT, seed=seed)
    m = measure(ph.pixels, roi=ph.truth.roi, rise="left")
    assert m.fascicles_rise is Rise.LEFT and m.rise_source == "given"
    assert any("against the given direction" in w for w in m.warnings)
    assert m.quality < P.warn_quality


def test_bad_rise_is_named():
    ph = make_phantom(seed=1)
    with pytest.raises(ValueError, match="`rise` must be 'right' or 'left'"):
        measure(ph.pixels, rise="up")


def test_a_prior_passes_a_given_direction_on():
    ph = make_phantom(fascicle_angle_deg=20.0, rise=Rise.RIGHT, seed=4)
    first = measure(ph.pixels, roi=ph.truth.roi, rise="right")
    nxt = measure(ph.pixels, roi=ph.truth.roi, prior=first)
    assert nxt.rise_source == "given" and nxt.fascicles_rise is Rise.RIGHT


@pytest.mark.parametrize("angle", [20.0, 30.0, 45.0])
@pytest.mark.parametrize("rise", [Rise.RIGHT, Rise.LEFT])
def test_region_inside_the_muscle_gives_the_angle_and_nulls(angle, rise):
    """No aponeurosis in the region: the mean fascicle angle of the lines in it; thickness,
    pennation and fascicle length are null, and a warning says why. (A phantom fascicle flatter
    than ``apo_max_angle_deg`` is one long bright line and may pass for an aponeurosis.)"""
    ph = make_phantom(fascicle_angle_deg=angle, rise=rise, seed=int(angle), noise=0.4)
    t = ph.truth
    top = int(t.superficial_y_px + 0.2 * t.thickness_px)
    inner = Roi(t.roi.x + 20, top, t.roi.w - 40, int(0.6 * t.thickness_px))
    m = measure(ph.pixels, roi=inner)
    assert m.fascicles_rise is rise
    assert math.degrees(m.fascicle_angle_rad) == pytest.approx(angle, abs=0.5)
    assert m.superficial is None and m.deep is None
    assert m.thickness_px is None and m.fascicle_length_px is None and m.pennation_angle_rad is None
    assert any("need both aponeuroses" in w for w in m.warnings)


@pytest.mark.parametrize("tilt", [0.0, 2.0])
@pytest.mark.parametrize("angle", [40.0, 55.0])
def test_steep_fascicles_under_near_horizontal_septa_keep_their_direction(angle, tilt):
    """Bright near-horizontal septa (fat, aponeurosis texture, reverberation) inside the region
    must not turn a steep muscle into a flat one, either way round."""
    ph = make_phantom(fascicle_angle_deg=angle, rise=Rise.LEFT, seed=7, noise=0.4)
    px = np.clip(ph.pixels.astype(np.float32) + _lines(ph.pixels.shape, tilt, spacing=23, width=2, value=0.6), 0, 1)
    for img, rise in ((px, Rise.LEFT), (np.ascontiguousarray(px[:, ::-1]), Rise.RIGHT)):
        m = measure(img, roi=Roi.full(img.shape))
        assert m.fascicles_rise is rise
        assert math.degrees(m.fascicle_angle_rad) == pytest.approx(angle, abs=1.5)


@pytest.mark.parametrize("angle", [40.0, 55.0])
def test_septa_leaning_the_other_way_make_the_direction_uncertain(angle):
    """Clean septa tilted 4 deg one way against steep fascicles leaning the other: the spectrum
    cannot tell which is the muscle, and the result says so instead of a confident number."""
    ph = make_phantom(fascicle_angle_deg=angle, rise=Rise.LEFT, seed=7, noise=0.4)
    px = np.clip(ph.pixels.astype(np.float32) + _lines(ph.pixels.shape, 4.0, spacing=23, width=2, value=0.6), 0, 1)
    m = measure(px, roi=Roi.full(px.shape))
    # either the fascicles win, or the septa do and the result says it is unsure
    right_and_sure = m.fascicles_rise is Rise.LEFT and math.degrees(m.fascicle_angle_rad) == pytest.approx(angle, abs=1.5)
    warned = any(w.startswith("direction uncertain") for w in m.warnings) and m.quality < P.warn_quality
    assert right_and_sure or warned
    assert all(w.endswith("(give `rise` if you know it)") for w in m.warnings if w.startswith("direction uncertain"))
    given = measure(px, roi=Roi.full(px.shape), rise="left")
    assert math.degrees(given.fascicle_angle_rad) == pytest.approx(angle, abs=1.5)


def test_texture_free_region_warns():
    rng = np.random.default_rng(0)
    noise = cv2.GaussianBlur(rng.random((300, 400)).astype(np.float32), (0, 0), sigmaX=3, sigmaY=1)
    m = measure(noise)
    assert m.quality < P.warn_quality
    assert any(w.startswith(("likely wrong", "direction uncertain")) for w in m.warnings)


@pytest.mark.parametrize("shape", [(300, 400), (12, 700), (480, 560)])
def test_blank_region_measures_nothing(shape):
    m = measure(np.full(shape, 0.5, np.float32), roi=Roi.full(shape))
    assert m.fascicle_angle_rad is None and m.thickness_px is None and m.quality == 0.0
    assert m.warnings == ("nothing measured: the region is blank (no texture)",)


def test_a_prior_of_the_other_direction_does_not_spoil_the_pair():
    """A cine frame whose previous frame had the other direction: when the band clearly
    disagrees, the direction flips and the aponeuroses are chosen again for it."""
    left = make_phantom(fascicle_angle_deg=20.0, rise=Rise.LEFT, seed=3)
    prior = measure(left.pixels, roi=left.truth.roi)
    ph = make_phantom(fascicle_angle_deg=20.0, rise=Rise.RIGHT, seed=4)
    m = measure(ph.pixels, roi=ph.truth.roi, prior=prior)
    assert m.fascicles_rise is Rise.RIGHT
    assert m.thickness_px == pytest.approx(ph.truth.thickness_px, rel=0.02)


@pytest.mark.parametrize("bad", [float("nan"), math.inf, math.pi / 2, 0.0])
def test_a_prior_with_an_unusable_angle_is_ignored(bad):
    ph = make_phantom(fascicle_angle_deg=25.0, seed=5)
    good = measure(ph.pixels, roi=ph.truth.roi)
    prior = replace(good, fascicle_angle_rad=bad)
    m = measure(ph.pixels, roi=ph.truth.roi, prior=prior)
    assert math.degrees(m.fascicle_angle_rad) == pytest.approx(25.0, abs=0.5)


def test_quality_weights_match_the_features():
    assert len(P.quality_weights) == len(st.QUALITY_FEATURES) + 1
    assert len(P.quality_typical) == len(st.QUALITY_FEATURES)
    with pytest.raises(ValueError, match="`quality_weights` needs 7 values"):
        MeasureParams(quality_weights=(1.0, 2.0))


@pytest.mark.parametrize("fascicle_deg, superficial_deg, warned", [(8.0, 6.0, True), (6.0, 4.5, True), (20.0, 1.0, False)])
def test_a_fascicle_nearly_parallel_to_an_aponeurosis_warns_of_its_length(fascicle_deg, superficial_deg, warned):
    """Phantoms whose fascicles meet the superficial aponeurosis at 2, 1.5 and 19 deg: below
    ``length_min_insertion_deg`` (3 deg) a 1 deg error moves the length by more than a third."""
    ph = make_phantom(fascicle_angle_deg=fascicle_deg, superficial_angle_deg=superficial_deg, deep_angle_deg=-3.0,
                      seed=2)
    m = measure(ph.pixels, roi=ph.truth.roi)
    assert m.fascicle_length_px is not None
    got = [w for w in m.warnings if w.startswith("fascicle length ill-conditioned")]
    assert bool(got) is warned, m.warnings
    if warned:
        assert "superficial aponeurosis at only" in got[0]


def test_a_fascicle_flatter_than_an_aponeurosis_cannot_insert_into_it():
    sup = line_fit(x_centre_px=0, y_centre_px=0, slope=-math.tan(math.radians(6.0)), rise=Rise.RIGHT)
    deep = line_fit(x_centre_px=0, y_centre_px=200, slope=math.tan(math.radians(2.0)), rise=Rise.RIGHT)
    (msg,) = st.insertion_warnings(math.radians(5.0), sup, deep, P)
    assert "flatter than the superficial aponeurosis (-1.0 deg)" in msg
    assert st.insertion_warnings(math.radians(5.0), sup, deep, MeasureParams(length_min_insertion_deg=-2.0)) == []


def test_a_fascicle_spanning_many_region_widths_warns_of_its_extrapolated_length():
    """Shallow fascicles between lines far apart in a narrow region: the straight line between
    the aponeuroses spans several region widths, most of it never seen, and says so."""
    ph = make_phantom(shape=(480, 560), fascicle_angle_deg=12.0, thickness_px=320.0, seed=2)
    t = ph.truth
    narrow = Roi(230, t.roi.y, 100, t.roi.h)  # 100 px wide: the fascicle spans about 15 widths
    m = measure(ph.pixels, roi=narrow, segments=False)
    assert m.fascicle_length_px is not None and m.fascicle_length_px * math.cos(m.fascicle_angle_rad) > 3 * 100
    assert any(w.startswith("fascicle length extrapolated") for w in m.warnings), m.warnings
    wide = measure(ph.pixels, roi=t.roi, segments=False)
    assert not any(w.startswith("fascicle length extrapolated") for w in wide.warnings)
    assert st.extrapolation_warnings(1000.0, 0.0, 100.0, MeasureParams(length_max_span=20.0)) == []
