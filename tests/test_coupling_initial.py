"""Image -> model initial conditions: the mapping, the scale requirement, images with one and two
regions (unipennate and bipennate)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pennaview.coupling import from_image, from_image_bipennate, initial_conditions
from pennaview.coupling.engine import build_from_initial
from pennaview.coupling.initial import initial_conditions_from_values
from pennaview.errors import MeasurementError, ModelParameterError, ScaleRequiredError
from pennaview.measurement import measure
from pennaview.measurement.result import LineFit, Measurement, Rise
from pennaview.models import BipennateWW, UnipennateWW
from pennaview.phantom import make_phantom
from pennaview.types import Roi
from writers import to_u8


def _measurement(*, fascicle_deg=22.0, deep_deg=-3.0, thickness_px=180.0, length_px=500.0,
                 mm_per_px=None, warnings=()):
    sup = LineFit(100.0, 40.0, 0.0, 0.0)
    deep = LineFit(100.0, 40.0 + thickness_px, -math.tan(math.radians(deep_deg)), math.radians(deep_deg))
    return Measurement(Roi(0, 0, 200, 300), Rise.RIGHT,
                       None if fascicle_deg is None else math.radians(fascicle_deg), sup, deep,
                       thickness_px, length_px, 0.9, mm_per_px=mm_per_px, warnings=tuple(warnings))


def test_mapping_pennation_thickness_and_derived_length():
    m = _measurement(fascicle_deg=22.0, deep_deg=-3.0, thickness_px=180.0, length_px=500.0)
    ic = initial_conditions(m, mm_per_px=0.125)
    # pennation is the fascicle against the deep aponeurosis: 22 - (-3) = 25 deg
    assert ic.alpha_p0_deg == pytest.approx(25.0, abs=1e-12)
    assert ic.tt_m == pytest.approx(180.0 * 0.125e-3, rel=1e-12)
    assert ic.l0_m == pytest.approx(ic.tt_m / math.sin(math.radians(25.0)), rel=1e-12)
    # the measured fascicle length is reported beside l0, with the difference
    assert ic.fascicle_length_measured_m == pytest.approx(500.0 * 0.125e-3)
    assert ic.fascicle_length_diff_m == pytest.approx(500.0 * 0.125e-3 - ic.l0_m)
    d = ic.to_dict()
    assert d["alpha_p0_deg"] == pytest.approx(25.0) and d["tt_m"] == pytest.approx(0.0225)


@settings(max_examples=40, deadline=None)
@given(alpha_deg=st.floats(1.0, 80.0), tt_mm=st.floats(2.0, 120.0))
def test_model_built_from_mapping_has_the_measured_geometry(alpha_deg, tt_mm):
    ic = initial_conditions_from_values(pennation_rad=math.radians(alpha_deg), thickness_m=tt_mm * 1e-3)
    m = build_from_initial("ww-uni", (ic,))
    assert isinstance(m, UnipennateWW)
    assert math.degrees(m.alpha_p0_rad) == pytest.approx(alpha_deg, rel=1e-12)
    assert m.l0_m * math.sin(m.alpha_p0_rad) == pytest.approx(tt_mm * 1e-3, rel=1e-9)
    assert m.l0_m == pytest.approx(ic.l0_m, rel=1e-12)


def test_scale_is_required_and_the_message_says_how_to_give_it():
    m = _measurement(mm_per_px=None)
    with pytest.raises(ScaleRequiredError, match="`mm_per_px`"):
        initial_conditions(m)
    with pytest.raises(ScaleRequiredError, match="PixelSpacing"):
        initial_conditions(m, mm_per_px=None)


def test_scale_from_the_measurement_and_the_argument_overrides_it():
    m = _measurement(thickness_px=200.0, mm_per_px=0.2)
    assert initial_conditions(m).tt_m == pytest.approx(0.04)
    assert initial_conditions(m, mm_per_px=0.1).tt_m == pytest.approx(0.02)
    with pytest.raises(ValueError, match="mm_per_px"):
        initial_conditions(m, mm_per_px=-1.0)


def test_unmeasured_or_out_of_range_pennation_is_refused_with_the_reason():
    with pytest.raises(MeasurementError, match="no fascicles found"):
        initial_conditions(_measurement(fascicle_deg=None, warnings=["no fascicles found"]), mm_per_px=0.1)
    with pytest.raises(MeasurementError, match=r"\(0, 90\)"):
        initial_conditions(_measurement(fascicle_deg=-5.0, deep_deg=0.0), mm_per_px=0.1)


def _write(path, pixels):
    cv2.imwrite(str(path), to_u8(pixels))
    return path


def test_from_image_uses_the_measurement_of_the_region(tmp_path):
    ph = make_phantom(fascicle_angle_deg=18.0, thickness_px=200.0, seed=3)
    p = _write(tmp_path / "still.png", ph.pixels)
    st_ = from_image(p, mm_per_px=0.1, model="ww-uni")
    again = measure(cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) / 255.0, mm_per_px=0.1)
    ic = st_.initial[0]
    assert ic.alpha_p0_rad == pytest.approx(again.pennation_angle_rad, abs=1e-6)
    assert ic.tt_m == pytest.approx(again.thickness_px * 0.1e-3, rel=1e-6)
    assert st_.model.l0_m == pytest.approx(ic.l0_m, rel=1e-9)
    # and the measurement sees the phantom's truth (loosely: this is not the measurement's test)
    assert ic.alpha_p0_deg == pytest.approx(18.0, abs=1.0)
    assert ic.tt_m == pytest.approx(0.02, rel=0.05)


def test_from_image_measures_without_the_overlay_segments(tmp_path):
    ph = make_phantom(fascicle_angle_deg=18.0, thickness_px=200.0, seed=3)
    p = _write(tmp_path / "still.png", ph.pixels)
    (m,) = from_image(p, mm_per_px=0.1, model="ww-uni").measurements
    full = measure(cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) / 255.0, mm_per_px=0.1)
    assert len(full.segments_px) > 0 and m.segments_px.shape == (0, 4)
    assert m.to_dict() == full.to_dict()


def test_from_image_without_scale_fails_before_measuring(tmp_path):
    p = _write(tmp_path / "still.png", make_phantom(seed=1).pixels)
    with pytest.raises(ScaleRequiredError, match="`mm_per_px`"):
        from_image(p, model="ww-uni")


def _bipennate_image(tmp_path):
    """Two parts stacked: fascicles rising right (15 deg) above, rising left (20 deg) below."""
    top = make_phantom(shape=(300, 400), fascicle_angle_deg=15.0, thickness_px=150.0, seed=4)
    bottom = make_phantom(shape=(300, 400), fascicle_angle_deg=20.0, thickness_px=150.0, seed=5,
                          rise=Rise.LEFT)
    return _write(tmp_path / "bipennate.png", np.vstack([top.pixels, bottom.pixels]))


def test_bipennate_takes_one_region_per_part(tmp_path):
    p = _bipennate_image(tmp_path)
    rois = ["0,0,400,300", "0,300,400,300"]
    st_ = from_image_bipennate(p, rois=rois, mm_per_px=0.1)
    assert isinstance(st_.model, BipennateWW)
    left, right = st_.initial
    for part, ic, truth in ((st_.model.left, left, 15.0), (st_.model.right, right, 20.0)):
        assert math.degrees(part.alpha_p0_rad) == pytest.approx(ic.alpha_p0_deg, rel=1e-12)
        assert part.l0_m == pytest.approx(ic.l0_m, rel=1e-9)
        assert ic.alpha_p0_deg == pytest.approx(truth, abs=1.0)
        assert ic.tt_m == pytest.approx(0.015, rel=0.05)
    assert [m.fascicles_rise for m in st_.measurements] == [Rise.RIGHT, Rise.LEFT]
    d = st_.to_dict()
    assert isinstance(d["initial"], list) and len(d["initial"]) == 2


def test_bipennate_with_one_region_is_refused(tmp_path):
    p = _bipennate_image(tmp_path)
    with pytest.raises(ModelParameterError, match="two regions"):
        from_image(p, roi="0,0,400,300", mm_per_px=0.1, model="ww-bi")
    with pytest.raises(ModelParameterError, match="one region"):
        from_image(p, roi=["0,0,400,300", "0,300,400,300"], mm_per_px=0.1, model="ww-uni")


def test_a_pennation_no_model_starts_from_names_the_region_argument():
    with pytest.raises(MeasurementError, match=r"check the region \(`roi`\) or the frame"):
        initial_conditions_from_values(pennation_rad=0.0, thickness_m=0.02)


def test_models_that_cannot_start_from_an_image_are_refused():
    ic = initial_conditions_from_values(pennation_rad=0.3, thickness_m=0.02)
    with pytest.raises(ModelParameterError, match="fusiform"):
        build_from_initial("fusiform", (ic,))
    with pytest.raises(ModelParameterError, match="hill-zajac"):
        build_from_initial("hill-zajac", (ic,))
