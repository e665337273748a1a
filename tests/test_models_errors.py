"""Bad input: clear errors naming the argument, or a terminal event with a message; never NaN."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pennaview.errors import GeometricLimitError, ModelParameterError
from pennaview.models import (BipennateBZ, BipennateWW, FusiformWW, HillZajac, Problem, Sampled,
                              UnipennateBZ, UnipennateWW, WWPart, as_signal, build_model, simulate,
                              static_force_ratio)


def _uni(**kw):
    return dataclasses.replace(UnipennateWW.table1(), **kw)


@pytest.mark.parametrize("deg", [0.0, -5.0, 90.0, 120.0, float("nan")])
def test_pennation_outside_open_interval(deg):
    with pytest.raises(ModelParameterError, match="alpha_p0"):
        _uni(alpha_p0_rad=math.radians(deg))
    with pytest.raises(ModelParameterError, match="alpha"):
        build_model("ww-uni", alpha0_deg=deg)
    with pytest.raises(ModelParameterError):
        UnipennateBZ.table1(alpha_p0_deg=deg)


def test_fusiform_allows_zero_only():
    assert FusiformWW.table1().alpha_p0_rad == 0.0
    with pytest.raises(ModelParameterError, match="zero pennation"):
        build_model("fusiform", alpha0_deg=10.0)
    with pytest.raises(ModelParameterError, match="fusiform"):
        FusiformWW.table1(alpha_p0_deg=10.0)


@pytest.mark.parametrize("field", ["l0_m", "m0_kg", "m1_kg", "m2_kg", "K0_n_per_m", "K1_n_per_m",
                                   "K2_n_per_m", "L0_ns_per_m", "L1_ns_per_m", "L2_ns_per_m"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("inf")])
def test_non_positive_parameters(field, value):
    with pytest.raises(ModelParameterError, match=field):
        _uni(**{field: value})


def test_bipennate_part_errors_name_the_part():
    bad = WWPart.table1()
    from dataclasses import replace

    with pytest.raises(ModelParameterError, match="right.K1_n_per_m"):
        BipennateWW(m_kg=0.021, left=bad, right=replace(bad, K1_n_per_m=-3.0))


@pytest.mark.parametrize("kw", [dict(m_w_kg=0.0), dict(l0_m=-1.0)])
def test_bz_bad_parameters(kw):
    from dataclasses import replace

    with pytest.raises(ModelParameterError):
        replace(UnipennateBZ.table1(), **kw)
    with pytest.raises(ModelParameterError):
        replace(BipennateBZ.table1(), m2_kg=0.0)


def test_bz_stiffness_both_zero():
    from dataclasses import replace

    with pytest.raises(ModelParameterError, match="K_w_n_per_m"):
        replace(UnipennateBZ.table1(), K_w_n_per_m=0.0, k_w_n_per_m3=0.0)


def test_thickness_not_below_length():
    with pytest.raises(ModelParameterError, match="tt_m"):
        build_model("ww-uni", alpha0_deg=15.0, l0_m=0.1, tt_m=0.1)
    with pytest.raises(ModelParameterError, match="tt_m"):
        build_model("ww-uni", alpha0_deg=15.0, l0_m=0.1, tt_m=0.2)
    with pytest.raises(ModelParameterError, match="disagree"):
        build_model("ww-uni", alpha0_deg=15.0, l0_m=0.3429, tt_m=0.05)
    m = build_model("ww-uni", alpha0_deg=15.0, tt_m=0.05)
    assert m.l0_m == pytest.approx(0.05 / math.sin(math.radians(15)))


def test_load_to_geometric_limit_is_a_terminal_event():
    m = UnipennateWW.table1()
    res = simulate(m, p_n=2000.0)
    assert res.status == "geometric_limit"
    assert "90 deg" in res.message and "stopped at t =" in res.message
    assert res.t_s[-1] < 1.0
    assert res.final["alpha_deg"] == pytest.approx(90.0, abs=1e-3)
    assert np.all(np.isfinite(res.x_m)) and np.all(np.isfinite(res.alpha_rad))
    # stiffness is undefined at 90 deg: nan there, never a huge finite number
    assert math.isnan(res.final["stiffness_n_per_m"])


def test_bipennate_limit_event():
    res = simulate(BipennateWW.table1(alpha_p02_deg=60.0), p_n=(3000.0, 3000.0))
    assert res.final["alpha_deg"][1] == pytest.approx(90.0, abs=1e-3)
    assert res.status == "geometric_limit" and res.message


def test_prescribed_x_past_the_limit_is_an_error():
    m = UnipennateWW.table1()
    t = np.linspace(0, 1, 11)
    with pytest.raises(GeometricLimitError, match="geometric limit"):
        simulate(m, problem=Problem.INTERNAL_FORCE, x_m=Sampled.from_arrays(t, 0.4 * t))


def test_problem_inputs_required():
    m = UnipennateWW.table1()
    with pytest.raises(ModelParameterError, match="x_m"):
        simulate(m, problem=1)
    with pytest.raises(ModelParameterError, match="underdetermined"):
        simulate(BipennateWW.table1(), problem=1, x_m=0.01)
    with pytest.raises(ModelParameterError, match="problem 3 only"):
        simulate(UnipennateBZ.table1(), problem=2, x_m=0.01)
    with pytest.raises(ModelParameterError, match="problem"):
        simulate(m, problem=4)
    with pytest.raises(ModelParameterError, match="problem 3"):
        simulate(HillZajac.table1(), problem=1, x_m=0.01)


@pytest.mark.parametrize("kw", [dict(t_end_s=0.0), dict(t_end_s=float("nan")), dict(n_samples=1),
                                dict(t_eval_s=[0.0, 0.0, 1.0]), dict(p_n=float("nan")),
                                dict(f_ext_n="ten"), dict(p_n=(50.0, 50.0, 50.0))])
def test_bad_simulate_options(kw):
    with pytest.raises(ModelParameterError):
        simulate(UnipennateWW.table1(), **kw)


def test_bad_signals():
    with pytest.raises(ModelParameterError, match="increasing"):
        Sampled.from_arrays([0.0, 1.0, 0.5], [1.0, 2.0, 3.0])
    with pytest.raises(ModelParameterError, match="NaN"):
        Sampled.from_arrays([0.0, 1.0], [1.0, float("nan")])
    with pytest.raises(ModelParameterError):
        as_signal(object())


def test_unknown_model_kind_and_alpha_format():
    with pytest.raises(ModelParameterError, match="must be one of"):
        build_model("tripennate")
    with pytest.raises(ModelParameterError, match="A,B"):
        build_model("ww-bi", alpha0_deg="15,20,25")
    with pytest.raises(ModelParameterError, match="single angle"):
        build_model("ww-uni", alpha0_deg="15,20")
    with pytest.raises(ModelParameterError):
        build_model("ww-uni", alpha0_deg="abc")


def test_static_force_ratio():
    np.testing.assert_allclose(static_force_ratio([0.0, 60.0]), [1.0, 0.5])
    assert np.all(np.diff(static_force_ratio(np.arange(0, 90, 5.0))) < 0)  # Fig. 17's trend
    with pytest.raises(ModelParameterError):
        static_force_ratio(90.0)


def test_signals_values_and_derivatives():
    t = np.linspace(0.0, 1.0, 101)
    s = Sampled(t, np.sin(2 * t))
    assert s.value(0.37) == pytest.approx(math.sin(0.74), abs=1e-9)
    assert s.derivative(0.37, 1) == pytest.approx(2 * math.cos(0.74), abs=1e-6)
    assert s.derivative(0.37, 3) == pytest.approx(-8 * math.cos(0.74), rel=1e-3)
    assert s.value(5.0) == pytest.approx(math.sin(2.0)) and s.derivative(5.0, 1) == 0.0
    f = as_signal(lambda t: t**3)
    assert f.derivative(0.5, 1) == pytest.approx(0.75, rel=1e-6)
    assert f.derivative(0.5, 2) == pytest.approx(3.0, rel=1e-5)
    assert f.derivative(0.5, 3) == pytest.approx(6.0, rel=1e-3)
    step = as_signal(10.0)
    assert step.value(-0.1) == 0.0 and step.value(0.0) == 10.0 and step.derivative(0.3, 2) == 0.0


def test_build_bipennate_from_per_part_geometry():
    a, b = 15.0, 20.0
    tt = (0.02, 0.03)
    l0 = tuple(t / math.sin(math.radians(x)) for t, x in zip(tt, (a, b)))
    ww = build_model("ww-bi", alpha0_deg=(a, b), l0_m=l0, tt_m=tt)
    assert (ww.left.l0_m, ww.right.l0_m) == pytest.approx(l0)
    bz = build_model("bz-bi", alpha0_deg="15,20", tt_m=tt)
    assert (bz.l0_left_m, bz.l0_right_m) == pytest.approx(l0)
    assert build_model("bz-bi", alpha0_deg="15,20").l0_right_m == 0.2822  # Table 1's 15/20 case
    with pytest.raises(ModelParameterError, match="left, right"):
        build_model("ww-bi", l0_m=(0.3, 0.3, 0.3))
    with pytest.raises(ModelParameterError, match="tt_m"):
        build_model("bz-bi", alpha0_deg="15,20", l0_m=(0.1, 0.1), tt_m=(0.2, 0.01))


def test_build_model_overrides():
    m = build_model("ww-uni", K1_n_per_m=900.0)
    assert m.K1_n_per_m == 900.0
    with pytest.raises(ModelParameterError, match="K1_n_per_m"):
        build_model("ww-uni", K1_n_per_m=-1.0)
    with pytest.raises(ModelParameterError, match="no parameter 'spring'"):
        build_model("bz-uni", spring=1.0)


def test_non_negative_parameters_take_numpy_scalars_and_reject_non_numbers():
    # one check for every ">= 0" parameter: numpy scalars pass as they do for "> 0" ones,
    # anything that is not a number is a ModelParameterError naming the argument
    bz = dataclasses.replace(UnipennateBZ.table1(), K_w_n_per_m=np.float32(900.0))
    assert bz.K_w_n_per_m == 900.0
    with pytest.raises(ModelParameterError, match="`K_PE_n_per_m` must be a finite number >= 0"):
        HillZajac(ww=UnipennateWW.table1(), K_PE_n_per_m="stiff")
    with pytest.raises(ModelParameterError, match="`L_ns_per_m` must be a finite number >= 0"):
        HillZajac(ww=UnipennateWW.table1(), L_ns_per_m=-1.0)


def test_sampled_arrays_match_the_scalar_calls():
    t = np.linspace(0.0, 1.0, 41)
    s = Sampled(t, np.sin(2 * t) + t**3)
    probe = np.array([-0.5, 0.0, 0.013, 0.37, 0.5, 0.999, 1.0, 1.7])
    np.testing.assert_allclose(s.sample(probe), [s.value(v) for v in probe], rtol=1e-14, atol=1e-15)
    for n in (1, 2, 3):
        np.testing.assert_allclose(s.derivative_array(probe, n), [s.derivative(v, n) for v in probe],
                                   rtol=1e-12, atol=1e-12)
    assert s.derivative_array(probe, 1)[0] == 0.0 and s.derivative_array(probe, 1)[-1] == 0.0
    short = Sampled([0.0, 1.0], [0.0, 2.0])  # linear spline: no second derivative
    assert np.all(short.derivative_array(probe, 2) == 0.0)
    step = as_signal(10.0)
    assert step.derivative_array(probe, 1).tolist() == [0.0] * probe.size
    f = as_signal(lambda t: t**2)
    np.testing.assert_allclose(f.derivative_array([0.25, 0.5], 1), [0.5, 1.0], rtol=1e-6)


@pytest.mark.parametrize("model", [UnipennateWW.table1(), UnipennateBZ.table1(), HillZajac.table1(),
                                   BipennateWW.table1(), BipennateBZ.table1()])
def test_the_papers_cases_stay_within_the_fibres_range(model):
    assert not [w for w in simulate(model).warnings if "fibre length" in w]


@pytest.mark.parametrize("model, kw, parts", [
    (UnipennateWW.table1(), dict(f_ext_n=1e9), [""]),  # stretched far past any muscle (x -> -1e6 m)
    # the Table 1 loads on a muscle of an image's size (tt 16.6 mm, alpha 18 deg): shortened to half
    (UnipennateWW.table1(alpha_p0_deg=18.16, l0_m=0.01664 / math.sin(math.radians(18.16))), {}, [""]),
    (BipennateWW.table1(), dict(p_n=(50.0, 500.0)), [" of part 1", " of part 2"]),
    (UnipennateBZ.table1(), dict(p_n=-5e4), [""]),  # pulled apart to 1.6 times its length
])
def test_loads_that_take_a_fibre_out_of_its_range_are_warned(model, kw, parts):
    got = [w for w in simulate(model, **kw).warnings if w.startswith("fibre length")]
    assert [w.split("tt / sin(alpha_p))")[1].split(" reaches")[0] for w in got] == parts
    assert all("0.5-1.6" in w for w in got)
