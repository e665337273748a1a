"""`measure`'s contract: argument checks, weak evidence gives None + warnings, never a crash."""

from __future__ import annotations

import json
import math
import pickle

import numpy as np
import pytest

from pennaview.errors import ArgumentError, RoiError
from pennaview.measurement import CONTRACT_KEYS, MeasureParams, Measurement, measure
from pennaview.measurement.result import Rise
from pennaview.phantom import make_phantom
from pennaview.types import Roi


@pytest.fixture(scope="module")
def phantom():
    return make_phantom(fascicle_angle_deg=24.0, rise=Rise.LEFT, deep_angle_deg=-2.0, seed=6)


def test_result_contract(phantom):
    m = measure(phantom.pixels, mm_per_px=0.08)
    assert isinstance(m, Measurement)
    d = m.to_dict()
    assert tuple(d) == CONTRACT_KEYS
    assert d["fascicles_rise"] == "left"
    assert d["thickness_mm"] == pytest.approx(d["thickness_px"] * 0.08, rel=1e-3)
    assert d["pennation_angle_deg"] == pytest.approx(d["fascicle_angle_deg"] - d["deep_aponeurosis_angle_deg"], abs=1e-3)
    assert 0.0 <= d["quality"] <= 1.0
    assert d["quality"] > 0.5  # a clean phantom is trustworthy
    assert m.segments_px.ndim == 2 and m.segments_px.shape[1] == 4 and len(m.segments_px) > 0
    assert m.superficial.curve and m.deep.curve


def test_without_scale_mm_are_none(phantom):
    m = measure(phantom.pixels)
    assert m.thickness_mm is None and m.fascicle_length_mm is None


@pytest.mark.parametrize(
    "roi, match",
    [
        (Roi(0, 0, 0, 10), "is empty"),
        (Roi(500, 0, 100, 100), "lies outside"),
        (Roi(-1, 0, 100, 100), "lies outside"),
        (Roi(0, 0, 4, 4), "too small"),
    ],
)
def test_bad_roi_raises_roi_error(phantom, roi, match):
    with pytest.raises(RoiError, match=match):
        measure(phantom.pixels, roi=roi)


def test_bad_pixels_and_scale_are_named(phantom):
    # the project's own error (also a ValueError), and a colour array says how to make it grey
    with pytest.raises(ArgumentError, match="`pixels`.*colour image.*load_image"):
        measure(np.zeros((10, 10, 3), np.float32))
    with pytest.raises(ArgumentError, match="`pixels`") as info:
        measure(np.zeros((2, 10, 10), np.float32))
    assert "colour" not in str(info.value)
    with pytest.raises(ArgumentError, match="`mm_per_px`"):
        measure(phantom.pixels, mm_per_px=0.0)
    with pytest.raises(ValueError, match="`mm_per_px`"):
        measure(phantom.pixels, mm_per_px=float("nan"))
    with pytest.raises(ArgumentError, match="`rise`"):
        measure(phantom.pixels, rise="up")


@pytest.mark.parametrize(
    "pixels",
    [
        np.zeros((200, 300), np.float32),
        np.ones((200, 300), np.float32),
        np.random.default_rng(0).random((200, 300)).astype(np.float32),
    ],
    ids=["black", "white", "noise"],
)
def test_no_structure_gives_warnings_not_errors(pixels):
    m = measure(pixels, roi=Roi.full(pixels.shape))
    assert isinstance(m, Measurement)
    assert m.warnings, "weak evidence must say why"
    assert m.quality < 0.5
    assert m.fascicles_rise in (Rise.RIGHT, Rise.LEFT)
    # whatever was measured is finite
    for v in (m.fascicle_angle_rad, m.thickness_px, m.fascicle_length_px):
        assert v is None or math.isfinite(v)
    d = m.to_dict()
    assert tuple(d) == CONTRACT_KEYS


def test_integer_and_float64_input(phantom):
    m8 = measure((phantom.pixels * 255).astype(np.uint8).astype(np.float64) / 255.0)
    m = measure(phantom.pixels)
    assert m8.fascicle_angle_rad == pytest.approx(m.fascicle_angle_rad, abs=math.radians(0.2))


def test_prior_fixes_direction_and_narrows_search(phantom):
    first = measure(phantom.pixels)
    again = measure(phantom.pixels, prior=first)
    assert again.fascicles_rise is first.fascicles_rise
    assert again.fascicle_angle_rad == pytest.approx(first.fascicle_angle_rad, abs=1e-6)
    assert again.thickness_px == pytest.approx(first.thickness_px, abs=0.5)


def test_params_change_the_working_resolution(phantom):
    coarse = measure(phantom.pixels, params=MeasureParams(work_size_px=192))
    assert math.degrees(coarse.fascicle_angle_rad) == pytest.approx(24.0, abs=0.5)


@pytest.mark.parametrize("roi", [Roi(0, 0, 8, 8), Roi(10, 10, 500, 12), Roi(0, 0, 560, 30), Roi(10, 10, 12, 460)])
def test_slivers_are_handled(phantom, roi):
    m = measure(phantom.pixels, roi=roi)
    assert m.roi == roi
    if m.thickness_px is not None:
        assert m.thickness_px > 0
    # a sliver holds too little to trust
    assert m.quality < 0.5
    assert m.fascicle_angle_rad is None or m.warnings or m.quality < 0.5


@pytest.mark.parametrize("with_prior", [False, True], ids=["still", "cine"])
def test_without_segments_every_other_field_is_the_default_calls(phantom, with_prior):
    prior = measure(phantom.pixels, mm_per_px=0.08) if with_prior else None
    full = measure(phantom.pixels, mm_per_px=0.08, prior=prior)
    lean = measure(phantom.pixels, mm_per_px=0.08, prior=prior, segments=False)
    assert len(full.segments_px) > 0  # the default call does detect segments
    assert lean.segments_px.shape == (0, 4)
    # the dataclass equality leaves the overlay fields out: compare them apart
    assert lean == full
    assert lean.fascicle_line_px == full.fascicle_line_px
    assert lean.to_dict() == full.to_dict()


def test_image_and_text_region_are_accepted(phantom):
    """The package's own Image (its scale used unless one is given) and a region as typed."""
    from pennaview.types import Image

    arr = measure(phantom.pixels, roi=phantom.truth.roi)
    img = measure(Image(phantom.pixels, mm_per_px=0.1), roi=",".join(map(str, phantom.truth.roi.as_list())))
    assert img.fascicle_angle_rad == pytest.approx(arr.fascicle_angle_rad, abs=1e-12)
    assert img.mm_per_px == 0.1 and img.thickness_mm == pytest.approx(arr.thickness_px * 0.1)
    assert measure(Image(phantom.pixels, mm_per_px=0.1), mm_per_px=0.2).mm_per_px == 0.2
    with pytest.raises(RoiError, match="X,Y,W,H"):
        measure(phantom.pixels, roi="1,2,3")
    # four integers are a region, as in analyse_cine (pennaview.arguments.as_roi)
    box = phantom.truth.roi
    tup = measure(phantom.pixels, roi=(box.x, box.y, box.w, box.h))
    assert tup.fascicle_angle_rad == arr.fascicle_angle_rad and tup.roi == box
    with pytest.raises(TypeError, match="`roi` must be a Roi, 'x,y,w,h' or four integers"):
        measure(phantom.pixels, roi=(0, 0, 10))


def test_public_api_from_the_package():
    import subprocess
    import sys

    import pennaview

    for name in pennaview.__all__:
        assert getattr(pennaview, name) is not None
    assert pennaview.measure is measure
    with pytest.raises(AttributeError):
        pennaview.no_such_name  # noqa: B018
    # importing the package alone loads none of the numerics (the command line starts fast)
    code = "import sys, pennaview; print(int(any(m in sys.modules for m in ('numpy', 'cv2', 'scipy'))))"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout.strip() == "0"


def test_a_file_is_measured_as_its_loaded_image(tmp_path, phantom):
    """The library takes an image file as it takes an Image (docs/design.md, "The library")."""
    import cv2

    from pennaview.errors import ImageReadError
    from pennaview.io import load_image

    path = tmp_path / "still.png"
    cv2.imwrite(str(path), np.clip(phantom.pixels * 255.0, 0, 255).astype(np.uint8))
    want = measure(load_image(path), mm_per_px=0.1).to_dict()
    assert measure(path, mm_per_px=0.1).to_dict() == want
    assert measure(str(path), mm_per_px=0.1).to_dict() == want
    with pytest.raises(ImageReadError, match="no such file"):
        measure(tmp_path / "missing.png")


@pytest.mark.realdata
def test_a_prior_that_leads_to_no_pair_gives_way_to_the_still_measurement(labelled_dir):
    """Two frames of a vl-ge-logiq series 50 steps apart: the first frame's aponeurosis lines,
    as the prior, kept only bands that make no pair in the second ("aponeuroses not found"),
    while the frame alone is measured fine. The frame is then measured as a still."""
    first, second = (labelled_dir / "vl-ge-logiq" / "S1" / f"S1_L20_step_{k}.png" for k in ("025", "075"))
    still = measure(second, segments=False)
    assert still.thickness_px is not None
    with_prior = measure(second, prior=measure(first, segments=False), segments=False)
    assert with_prior.thickness_px == pytest.approx(still.thickness_px)
    assert not any("aponeuroses not found" in w for w in with_prior.warnings)


def test_a_float_image_in_0_255_is_scaled_as_the_cine_path_scales_it(phantom):
    """One rule (``io.convert.grey_pixels``) for `measure`, `Image` and a cine stack."""
    from pennaview.io.frames import array_frames
    from pennaview.types import Image

    ref = measure(phantom.pixels)
    big = phantom.pixels.astype(np.float64) * (255.0 / float(phantom.pixels.max()))
    framed = array_frames(big[None])[0].image.pixels
    for m in (measure(big), measure(Image(big))):
        assert m.roi == ref.roi
        assert m.fascicle_angle_rad == pytest.approx(ref.fascicle_angle_rad, abs=1e-4)
        assert m.thickness_px == pytest.approx(ref.thickness_px, abs=0.05)
    np.testing.assert_array_equal(Image(big).pixels, framed)
    u8 = (phantom.pixels * 255).round().astype(np.uint8)
    np.testing.assert_array_equal(Image(u8).pixels, array_frames(u8[None])[0].image.pixels)
    assert measure(u8).fascicle_angle_rad == pytest.approx(ref.fascicle_angle_rad, abs=math.radians(0.2))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nan_or_infinite_pixels_are_refused(phantom, bad):
    from pennaview.types import Image

    px = phantom.pixels.copy()
    px[::50, ::50] = bad
    n = int(np.count_nonzero(~np.isfinite(px)))
    with pytest.raises(ArgumentError, match=rf"`pixels` holds {n} NaN or infinite values; replace them"):
        measure(px)
    with pytest.raises(ArgumentError, match="`pixels` holds"):
        Image(px)


@pytest.mark.parametrize(
    "pixels, match",
    [
        (None, "`pixels` must be a 2-D array, an Image or a path .*got NoneType"),
        (123, "got int"),
        (b"/some/image.png", "got bytes; decode a path given as bytes with os.fsdecode"),
        (np.array([["a"] * 50] * 50), "`pixels` must hold real numbers .*strings"),
        (np.zeros((50, 50), complex), "complex numbers; take np.abs"),
        (np.zeros((0, 50)), "`pixels` is empty"),
    ],
    ids=["none", "int", "bytes", "strings", "complex", "empty"],
)
def test_pixels_of_the_wrong_kind_say_what_to_pass(pixels, match):
    with pytest.raises(ArgumentError, match=match):
        measure(pixels)


@pytest.mark.parametrize("value", ["0.1", [0.1], (0.1, 0.2), True, -1.0, float("inf")])
def test_mm_per_px_must_be_a_positive_number(phantom, value):
    with pytest.raises(ArgumentError, match="`mm_per_px` must be a positive number"):
        measure(phantom.pixels, mm_per_px=value)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"prior": "x"}, "`prior` must be a Measurement .* got str"),
        ({"params": {}}, "`params` must be a MeasureParams, got dict; build one with pennaview.MeasureParams"),
        ({"segments": "no"}, "`segments` must be True or False, got 'no'"),
        ({"mm_per_px": 0.1, "scale_source": "bogus"}, "`scale_source` must be one of 'given', .* got 'bogus'"),
    ],
)
def test_other_arguments_of_the_wrong_kind_are_named(phantom, kwargs, match):
    with pytest.raises(ArgumentError, match=match):
        measure(phantom.pixels, **kwargs)


def test_scale_source_takes_the_documented_values(phantom):
    assert measure(phantom.pixels, mm_per_px=0.1, scale_source="ruler").to_dict()["scale_source"] == "ruler"


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("work_size_px", 0, "`work_size_px` must be a positive integer, got 0"),
        ("work_size_px", -1, "`work_size_px` must be a positive integer"),
        ("work_size_px", 256.0, "`work_size_px` must be a positive integer"),
        ("apo_strips", True, "`apo_strips` must be a positive integer"),
        ("fas_max_angle_deg", float("nan"), r"`fas_max_angle_deg` must lie in \(0, 90\), got nan"),
        ("fas_min_angle_deg", 80.0, "`fas_min_angle_deg` must be below `fas_max_angle_deg`"),
        ("fas_r_lo", 0.4, "`fas_r_lo` must be below `fas_r_hi`"),
        ("fas_r_hi", 0.7, r"`fas_r_hi` must lie in \(0, 0.5\]"),
        ("apo_sigma_x_work_px", float("inf"), "`apo_sigma_x_work_px` must be a positive number"),
        ("apo_sigma_x_work_px", "6", "`apo_sigma_x_work_px` must be a positive number"),
        ("pair_tau", -0.1, "`pair_tau` must be a number >= 0"),
        ("warn_quality", 1.5, r"`warn_quality` must lie in \[0, 1\]"),
        ("fas_lobe_frac", 1.0, r"`fas_lobe_frac` must lie in \[0, 1\)"),
        ("fas_compensate_psf", "no", "`fas_compensate_psf` must be True or False"),
        ("quality_typical", (0.0,) * 5 + (float("nan"),), "`quality_typical` must be a sequence of finite numbers"),
    ],
)
def test_measure_params_are_checked_field_by_field(field, value, match):
    with pytest.raises(ValueError, match=match):
        MeasureParams(**{field: value})


def test_measure_params_accept_their_defaults_and_edges():
    MeasureParams()
    MeasureParams(pair_margin_work_px=0.0, fas_lobe_frac=0.0, fas_tie_ratio=1.0, length_min_insertion_deg=-2.0)


@pytest.mark.parametrize("field", ["x", "y", "w", "h"])
@pytest.mark.parametrize("value", [0.5, float("nan"), "a", True, None])
def test_roi_fields_must_be_integers(field, value):
    kw = {"x": 0, "y": 0, "w": 10, "h": 10, field: value}
    with pytest.raises(RoiError, match=f"`roi` {field} must be an integer number of pixels"):
        Roi(**kw)


def test_an_implausible_pixel_size_given_to_measure_is_warned(phantom):
    """As the command line warns it: 1000 mm per pixel is a unit typed by mistake."""
    (w,) = [w for w in measure(phantom.pixels, mm_per_px=1000.0).warnings if "pixel size" in w]
    assert w.startswith("a pixel size of 1000 mm is outside") and w.endswith("check `mm_per_px`")
    assert not [w for w in measure(phantom.pixels, mm_per_px=0.1).warnings if "pixel size" in w]


def test_roi_as_an_integer_array(phantom):
    roi = phantom.truth.roi
    got = measure(phantom.pixels, roi=np.array([roi.x, roi.y, roi.w, roi.h]))
    assert got.roi == roi
    with pytest.raises(TypeError, match="four integers"):
        measure(phantom.pixels, roi=np.array([roi.x, roi.y, roi.w, roi.h], float))


def test_roi_stores_python_ints_and_the_result_dumps_to_json(labelled_dir):
    r = Roi(np.int64(245), np.int32(48), np.uint16(743), np.int64(640))
    assert all(type(v) is int for v in r.as_list())
    m = measure(str(labelled_dir / "gm-telemed" / "GM_T_1.png"), roi=r)
    d = m.to_dict()
    assert json.loads(json.dumps(d)) == d

    def native(v):
        return v is None or type(v) in (str, int, float, bool) or (type(v) is list and all(map(native, v)))

    assert all(native(v) for v in d.values()), {k: type(v) for k, v in d.items()}


def test_results_are_frozen_all_the_way_down(phantom):
    m = measure(phantom.pixels, mm_per_px=0.1)
    assert m.quality_features and not m.segments_px.flags.writeable
    with pytest.raises(TypeError):
        m.quality_features["x"] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        m.segments_px[0, 0] = -1.0
    # cine workers send results between processes
    back = pickle.loads(pickle.dumps(m))
    assert back == m and dict(back.quality_features) == dict(m.quality_features)
    assert not back.segments_px.flags.writeable
    np.testing.assert_array_equal(back.segments_px, m.segments_px)


def test_measure_params_take_a_numpy_array_of_weights():
    import numpy as np

    p = MeasureParams()
    q = MeasureParams(quality_weights=np.array(p.quality_weights))
    assert q == p and isinstance(q.quality_weights, tuple)
    with pytest.raises(ValueError, match="`quality_weights` must be a sequence of finite numbers"):
        MeasureParams(quality_weights=[1.0, float("nan")] + [0.0] * 5)
