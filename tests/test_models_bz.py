"""BZ models (eq. 5, 11): statics of the implemented reading, the constraint, the sign issue."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from pennaview.models import BipennateBZ, BZLaw, UnipennateBZ, simulate


def _bz_uni_static(m, P, F):
    """Rest state of eq. (5) with the eq. (11) tendon sign: S = -F, K_w(x_w) x_w = P + S/cos."""
    tt = m.tt_m

    def resid(xw):
        c = math.sqrt(1 - (tt / (m.l0_m - xw)) ** 2)
        return (m.K_w_n_per_m + m.k_w_n_per_m3 * xw**2) * xw - P + F / c

    return brentq(resid, 0.0, 0.5 * (m.l0_m - tt))


@pytest.mark.parametrize("law", [BZLaw.LINEAR_PLUS_CUBIC, BZLaw.LINEAR])
def test_unipennate_bz_settles_to_its_statics(law):
    # (the pure cubic reading has no damping at rest, C = c xdot^2: it never settles)
    m = UnipennateBZ.table1(law=law)
    res = simulate(m, t_end_s=16.0, n_samples=5)  # C/K = 1.1 s: slow, hence 16 s
    xw = _bz_uni_static(m, 50.0, 10.0)
    assert res.status == "ok"
    assert res.final["x_w_m"] == pytest.approx(xw, rel=1e-5)
    # tendon spring carries F_ext: K_z(d) d = -F at rest
    d = res.final["x_z_m"] - res.final["x1_m"]
    assert (m.K_z_n_per_m + m.k_z_n_per_m3 * d * d) * d == pytest.approx(-10.0, rel=1e-5)


def test_unipennate_bz_is_not_at_rest_at_one_second():
    # Part of why Table 2's BZ numbers cannot be matched: C_w / K_w = 1000/900 s.
    m = UnipennateBZ.table1()
    one = simulate(m).final["x_w_m"]
    assert one < 0.7 * _bz_uni_static(m, 50.0, 10.0)


def test_printed_tendon_sign_is_unstable():
    m = UnipennateBZ.table1(law=BZLaw.LINEAR)
    from dataclasses import replace

    bad = replace(m, printed_tendon_sign=True)
    # linearised statics: stiffness matrix with one negative eigenvalue (a saddle)
    c = math.cos(m.alpha_p0_rad)
    Kz, Kw = m.K_z_n_per_m, m.K_w_n_per_m
    K = np.array([[Kw + Kz, -Kz / c], [Kz * c, -Kz]])  # -(d force / d (x_w, x_z))
    assert np.linalg.det(K) < 0
    res = simulate(bad, t_end_s=1.0)
    assert res.status == "diverged" and "saddle" in res.message
    assert np.all(np.isfinite(res.x_m))
    assert simulate(m, t_end_s=1.0).status == "ok"


@pytest.mark.parametrize("beta", [15.0, 20.0])
def test_bipennate_bz_constraint_holds(beta):
    res = simulate(BipennateBZ.table1(beta_deg=beta))
    assert res.status == "ok"
    assert np.max(np.abs(res.extra["constraint_residual_m"])) < 1e-9
    # eq. (11) line 4: F1 cos(alpha) + F2 cos(beta) equals the tendon force = -(F_ext + m_z a_z)
    f = res.final
    s = f["F1_n"] * math.cos(math.radians(f["alpha_deg"][0])) + f["F2_n"] * math.cos(math.radians(f["alpha_deg"][1]))
    assert s == pytest.approx(-10.0, abs=0.05)


def test_bipennate_bz_symmetric_parts_are_equal():
    f = simulate(BipennateBZ.table1()).final
    assert f["x2_m"] == pytest.approx(f["x3_m"], rel=1e-9)
    assert f["F1_n"] == pytest.approx(f["F2_n"], rel=1e-9)


def test_bipennate_bz_stiffness_is_equal_across_parts_by_construction():
    # x2 cos(alpha) = x3 cos(beta) makes F_ext/(x cos) the same for both parts: Table 2's
    # 76.9 vs 275.0 N/m (15/20 case) contradicts the model's own constraint.
    f = simulate(BipennateBZ.table1(beta_deg=20.0)).final
    assert f["stiffness_n_per_m"][0] == pytest.approx(f["stiffness_n_per_m"][1], rel=1e-7)


def test_bz_right_length_of_15_20_case():
    assert BipennateBZ.table1(beta_deg=20.0).l0_right_m == 0.2822
    assert BipennateBZ.table1(beta_deg=15.0).l0_right_m == 0.4029


@pytest.mark.parametrize("model", [UnipennateBZ.table1(), BipennateBZ.table1(beta_deg=20.0)])
def test_overload_ends_loudly_not_silently(model):
    # 2000 N drives the fibre towards 90 deg: either a terminal event with a message or a clear
    # error; never NaN handed on, never a stalled solver
    from pennaview.errors import GeometricLimitError

    try:
        res = simulate(model, p_n=2000.0)
    except GeometricLimitError as exc:
        assert "ran away" in str(exc) and "deg" in str(exc)
    else:
        assert res.status in ("geometric_limit", "diverged") and res.message
        assert np.all(np.isfinite(res.x_m)) and np.all(np.isfinite(res.alpha_rad))


def test_bipennate_bz_takes_a_sampled_load():
    # problems.simulate documents p_n as a (t_s, values) pair; a constant one equals the steps
    m = BipennateBZ.table1(beta_deg=20.0)
    t = np.linspace(0.0, 1.0, 51)
    sampled = simulate(m, p_n=(t, np.full(t.size, 50.0)))
    steps = simulate(m, p_n=(50.0, 50.0))
    assert sampled.status == steps.status == "ok"
    np.testing.assert_allclose(sampled.x0_m, steps.x0_m, rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(sampled.p_n, 50.0, rtol=1e-12)
    np.testing.assert_allclose(sampled.extra["F1_n"], steps.extra["F1_n"], rtol=1e-7, atol=1e-9)
    with pytest.raises(Exception, match=r"needs 2 internal forces \(P2, P3\), got 3"):
        simulate(m, p_n=(50.0, 50.0, 50.0))
