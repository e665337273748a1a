"""WW models: Table 2 rows, statics for random parameters, problems 1-3 round trips."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import fsolve

from pennaview.models import (BipennateWW, FusiformWW, Function, Problem, Sampled, UnipennateWW,
                              simulate, static_equilibrium_ww)
from pennaview.models import geometry as g


def _r(v, nd):
    return round(float(v), nd)


def test_unipennate_table2_row():
    f = simulate(UnipennateWW.table1()).final
    assert (_r(f["alpha_deg"], 2), _r(f["stiffness_n_per_m"], 1), _r(f["x_m"], 5), _r(f["x0_m"], 5)) == \
        (16.92, 275.1, 0.03952, 0.03800)


@pytest.mark.parametrize("a,b,want", [
    (15.0, 15.0, ((17.37, 17.37), (229.5, 229.5), 0.04752, (0.04565, 0.04565))),
    (15.0, 20.0, ((17.41, 23.16), (226.7, 243.0), 0.04812, (0.04622, 0.04476))),
])
def test_bipennate_table2_rows(a, b, want):
    f = simulate(BipennateWW.table1(alpha_p01_deg=a, alpha_p02_deg=b)).final
    got = (tuple(_r(v, 2) for v in f["alpha_deg"]), tuple(_r(v, 1) for v in f["stiffness_n_per_m"]),
           _r(f["x_m"], 5), tuple(_r(v, 5) for v in f["x0_m"]))
    assert got == want


def test_fusiform_table2_row():
    f = simulate(FusiformWW.table1()).final
    assert (_r(f["stiffness_n_per_m"], 1), _r(f["x_m"], 5), _r(f["x0_m"], 5)) == (258.6, 0.03867, 0.03867)
    assert f["alpha_deg"] == 0.0


def _paper_static(m, P, F):
    """Independent statics of eq. (3) with the printed (4A), (4B): fsolve in (x, x0, x1, x2)."""
    a0, l0 = m.alpha_p0_rad, m.l0_m
    k0, k1, k2 = m.K0_n_per_m, m.K1_n_per_m, m.K2_n_per_m

    def eqs(z):
        x, x0, x1, x2 = z
        al = g.paper_alpha_4a(x0, l0_m=l0, alpha_p0_rad=a0)
        return [k0 * (x0 - x1) * math.cos(al) + F,
                k0 * (x1 - x0) + k1 * (x1 - x2) - P,
                k1 * (x2 - x1) + k2 * x2 + P,
                x0 - g.paper_x0_4b(x, al, l0_m=l0, alpha_p0_rad=a0)]

    f = -F / math.cos(a0)  # small-displacement guess
    x2 = f / k2
    x1 = x2 + (P + f) / k1
    x0 = x1 + f / k0
    # (4A) reaches 90 deg at x0 = l0 (1 - sin alpha_p0): a draw whose springs alone put x0 near
    # or past it has no static state for fsolve to find, and is not this test's case
    assume(x0 < 0.8 * l0 * (1 - math.sin(a0)))
    def scaled(z):  # forces / K1 so every residual is in metres
        r = eqs(z)
        return [r[0] / k1, r[1] / k1, r[2] / k1, r[3]]

    with np.errstate(invalid="ignore"):  # fsolve may probe past 90 deg
        z = fsolve(scaled, [x0 / math.cos(a0), x0, x1, x2], xtol=1e-14, full_output=True)[0]
    assert max(abs(v) for v in scaled(z)) < 1e-12
    return z


@settings(max_examples=25, deadline=None)
@given(a0=st.floats(5.0, 40.0), l0=st.floats(0.15, 0.5), k=st.tuples(*[st.floats(800.0, 8000.0)] * 3),
       c_over_k=st.floats(0.01, 0.05), m=st.floats(0.005, 0.05), P=st.floats(10.0, 60.0),
       F=st.floats(0.0, 20.0))
def test_final_state_is_static_equilibrium(a0, l0, k, c_over_k, m, P, F):
    model = UnipennateWW(alpha_p0_rad=math.radians(a0), l0_m=l0, m0_kg=m / 10, m1_kg=m, m2_kg=m / 10,
                         K0_n_per_m=k[0], K1_n_per_m=k[1], K2_n_per_m=k[2], L0_ns_per_m=c_over_k * k[0],
                         L1_ns_per_m=c_over_k * k[1], L2_ns_per_m=c_over_k * k[2])
    x, x0, x1, x2 = _paper_static(model, P, F)
    assume(x < 0.8 * g.limit_x_m(l0, model.alpha_p0_rad))
    # overdamped (masses small against L^2/K): settled to ~1e-9 long before 10 s
    res = simulate(model, p_n=P, f_ext_n=F, t_end_s=10.0, n_samples=3)
    assert res.status == "ok"
    fin = res.final
    for name, want in (("x_m", x), ("x0_m", x0), ("x1_m", x1), ("x2_m", x2)):
        assert fin[name] == pytest.approx(want, rel=1e-6, abs=1e-8), name
    # the library's own static solve agrees too
    st_ = static_equilibrium_ww(model, p_n=P, f_ext_n=F)
    assert st_["x_m"] == pytest.approx(x, rel=1e-8, abs=1e-12)


def _smooth(amp, tau=0.05):
    return Function(lambda t: amp * (1 - math.exp(-t / tau)),
                    derivatives=(lambda t: amp / tau * math.exp(-t / tau),
                                 lambda t: -amp / tau**2 * math.exp(-t / tau)))


T = np.linspace(0.0, 1.0, 2001)


@pytest.mark.parametrize("kind", ["uni", "fusiform"])
def test_problem3_then_problem1_returns_p(kind):
    m = UnipennateWW.table1() if kind == "uni" else FusiformWW.table1()
    P, F = _smooth(50.0), _smooth(10.0, tau=0.08)
    fwd = simulate(m, problem=Problem.DISPLACEMENT, p_n=P, f_ext_n=F, t_eval_s=T)
    back = simulate(m, problem=Problem.INTERNAL_FORCE, x_m=Sampled.from_arrays(fwd.t_s, fwd.x_m),
                    f_ext_n=F, t_eval_s=T)
    np.testing.assert_allclose(back.p_n[0], fwd.p_n[0], atol=0.02)
    np.testing.assert_allclose(back.extra["x1_m"], fwd.extra["x1_m"], atol=1e-6)
    np.testing.assert_allclose(back.alpha_rad, fwd.alpha_rad, atol=1e-9)


def test_round_trip_with_the_papers_steps():
    m = UnipennateWW.table1()
    fwd = simulate(m, t_eval_s=T)
    back = simulate(m, problem=1, x_m=Sampled.from_arrays(fwd.t_s, fwd.x_m), f_ext_n=10.0, t_eval_s=T)
    late = T > 0.01  # the first ~0.1 ms (m0/L0 = 42 us boundary layer) is not resolved by samples
    np.testing.assert_allclose(back.p_n[0][late], 50.0, atol=1e-3)


@pytest.mark.parametrize("model", [UnipennateWW.table1(), BipennateWW.table1(alpha_p02_deg=20.0)])
def test_problem3_then_problem2_returns_fext(model):
    F = _smooth(10.0, tau=0.08)
    fwd = simulate(model, p_n=_smooth(50.0), f_ext_n=F, t_eval_s=T)
    back = simulate(model, problem=2, x_m=Sampled.from_arrays(fwd.t_s, fwd.x_m), p_n=_smooth(50.0),
                    t_eval_s=T)
    np.testing.assert_allclose(back.f_ext_n, fwd.f_ext_n, atol=0.01)


@pytest.mark.parametrize("method", [None, "LSODA"], ids=["default", "lsoda"])
@pytest.mark.parametrize("model", [UnipennateWW.table1(), BipennateWW.table1(alpha_p02_deg=20.0),
                                   FusiformWW.table1()], ids=["uni", "bi-15/20", "fusiform"])
def test_default_tolerances_hold_the_documented_accuracy(model, method):
    # simulate's docstring: at the defaults Table 2's WW cases are within 1e-9 of an rtol = 1e-12
    # run at 1 s and within 1e-7 of x's largest value and 3e-7 deg in pennation over the run
    # (measured up to 9e-10, 7.7e-8 and 2.6e-7 deg through LSODA; the one-part models' compiled
    # path, the default with numba, 4.5e-11, 1.4e-8 and 4.5e-8 deg); held within twice that.
    # rtol = 1e-6 would fail (x 3.3e-7 to 6.7e-7, pennation 6.7e-7 to 2.3e-6 deg through LSODA;
    # docs/models.md, "Speed"). Both references through LSODA: the two paths agree to 2e-12.
    run = simulate(model, method=method)
    ref = simulate(model, rtol=1e-12, atol=1e-15, method="LSODA")
    assert run.status == ref.status == "ok" and np.array_equal(run.t_s, ref.t_s)
    assert np.abs(run.x_m - ref.x_m).max() <= 2e-7 * np.abs(ref.x_m).max()
    assert np.degrees(np.abs(run.alpha_rad - ref.alpha_rad)).max() <= 6e-7
    finals = [("x_m", run.x_m, ref.x_m), ("x0_m", run.x0_m, ref.x0_m),
              ("stiffness", run.stiffness_n_per_m, ref.stiffness_n_per_m)]
    finals += [(k, run.extra[k], v) for k, v in ref.extra.items()]
    for name, a, b in finals:
        a, b = np.atleast_2d(a)[:, -1], np.atleast_2d(b)[:, -1]
        np.testing.assert_allclose(a, b, rtol=2e-9, atol=0, err_msg=name)


def test_analytic_jacobian_matches_finite_differences():
    rng = np.random.default_rng(0)
    for model in (UnipennateWW.table1(), BipennateWW.table1(alpha_p02_deg=20.0)):
        rhs, jac = model.make_rhs(50.0, 10.0), model.make_jac()
        y = rng.normal(0, 0.01, model.initial_state().size)
        h = 1e-7
        num = np.array([(rhs(0.3, y + h * e) - rhs(0.3, y - h * e)) / (2 * h)
                        for e in np.eye(y.size)]).T
        np.testing.assert_allclose(jac(0.3, y), num, rtol=1e-5, atol=1e-3)


def test_state_names_and_rhs_shape():
    m = UnipennateWW.table1()
    assert m.state_names == ("x_m", "x1_m", "x2_m", "xdot_m_per_s", "x1dot_m_per_s", "x2dot_m_per_s")
    d = m.rhs(0.0, np.zeros(6))
    assert d.shape == (6,) and d[3] == pytest.approx(-10.0 / m.m0_kg)
    assert len(BipennateWW.table1().state_names) == 10


@pytest.mark.parametrize("method", [None, "LSODA"], ids=["default", "lsoda"])
def test_lsoda_and_bdf_agree(method):
    m = UnipennateWW.table1()
    a, b = simulate(m, method=method).final, simulate(m, method="BDF").final
    assert a["x_m"] == pytest.approx(b["x_m"], rel=1e-6)


def test_symmetric_bipennate_equals_two_unipennate_halves():
    # equal parts share the load: each carries F_ext / 2 like a unipennate model with half F_ext
    bi = simulate(BipennateWW.table1()).final
    uni = simulate(UnipennateWW.table1(), f_ext_n=5.0, t_end_s=1.0).final
    # masses differ (one insertion mass for two parts) only in the transient
    assert bi["x0_m"][0] == pytest.approx(uni["x0_m"], rel=1e-4)
