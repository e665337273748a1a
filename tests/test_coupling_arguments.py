"""Coupling entries: inputs of the wrong kind and the image's geometry (a new user's report,
items 4, 6, 10, 14, 16)."""

from __future__ import annotations

import numpy as np
import pytest

import pennaview as pv
from pennaview.coupling import MeasuredSeries
from pennaview.errors import ArgumentError, MeasurementError, ModelParameterError, TimingError
from pennaview.phantom import make_phantom, phantom_frames


@pytest.fixture(scope="module")
def stack():
    return np.stack([p.pixels for p in phantom_frames([18.0, 18.5, 19.0], shape=(240, 280), thickness_px=120)])


def test_a_stack_without_fps_hz_stops_before_measuring(stack):
    for call in (lambda: pv.measure_series(stack, mm_per_px=0.08),
                 lambda: pv.compare(stack, mm_per_px=0.08, roi="0,0,280,240")):
        with pytest.raises(TimingError, match="give `fps_hz`"):
            call()


@pytest.mark.parametrize("scale", [-1, 0, float("nan"), "0.1"])
def test_a_bad_scale_with_an_image_is_named(scale):
    with pytest.raises(ArgumentError, match=r"^`mm_per_px` must be a positive number \(mm per pixel\)"):
        pv.simulate("ww-uni", image=make_phantom(seed=1).pixels, roi="0,0,560,480", mm_per_px=scale)


def test_series_times_must_be_finite():
    with pytest.raises(ValueError, match="`time_s` must be finite and strictly increasing"):
        MeasuredSeries.from_arrays(time_s=[np.nan, np.nan], pennation_deg=[15, 16], thickness_mm=[20, 20])


@pytest.mark.parametrize("call", [pv.estimate_force, pv.fit, pv.coupling.compare])
def test_an_array_where_a_series_belongs_says_so(stack, call):
    with pytest.raises(TypeError, match="`series` must be a MeasuredSeries .* got ndarray; measure the loop first "
                                        "with pennaview.measure_series"):
        call(stack)
    with pytest.raises(TypeError, match="got a list of ndarray"):
        call(list(stack))


def test_alpha0_deg_with_an_image_is_refused():
    px = make_phantom(fascicle_angle_deg=18.0, thickness_px=200.0, seed=3).pixels
    for name in ("alpha0_deg", "tt_m", "l0_m"):
        with pytest.raises(ModelParameterError, match=f"^`{name}` comes from the measured image"):
            pv.simulate("ww-uni", image=px, mm_per_px=0.1, **{name: 0.02})


def test_a_bipennate_model_from_one_region_names_roi():
    px = make_phantom(fascicle_angle_deg=18.0, thickness_px=200.0, seed=3).pixels
    with pytest.raises(ModelParameterError, match="give two `roi` values") as exc:
        pv.simulate("ww-bi", image=px, mm_per_px=0.1, roi="0,0,560,480")
    assert "--roi" not in str(exc.value)
    # a region as four integers is one region, for one part
    r = pv.simulate("ww-uni", image=px, mm_per_px=0.1, roi=(0, 0, 560, 480), n_samples=3)
    assert r.status.value == "ok"


def test_compare_takes_a_region_as_four_integers(stack):
    c = pv.compare(stack, roi=(0, 0, 280, 240), fps_hz=10, mm_per_px=0.1)
    assert c.summary()["frames"] == 3 and len(c.parts) == 1


def test_start_frame_message_names_from_frame():
    t = np.arange(5) / 10
    s = MeasuredSeries.from_arrays(time_s=t, pennation_deg=[np.nan, 15, 15, 15, 15], thickness_mm=[20] * 5)
    with pytest.raises(MeasurementError, match="choose another start with `from_frame`$"):
        pv.coupling.compare(s)


def test_series_arrays_are_read_only():
    given = np.array([0.0, 0.1])
    s = MeasuredSeries.from_arrays(time_s=given, pennation_deg=[15, 16], thickness_mm=[20, 20])
    for name in ("frame", "time_s", "pennation_rad", "thickness_m", "fascicle_length_m"):
        assert not getattr(s, name).flags.writeable, name
    assert given.flags.writeable  # the caller's own array is left as it was
    with pytest.raises(ValueError):
        s.pennation_rad[0] = 0.0
