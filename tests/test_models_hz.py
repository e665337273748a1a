"""Hill-Zajac model (eq. 6-8) and the Thelen 2003 curves."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pennaview.models import HillZajac, ThelenCurves, simulate


def test_curves_known_values():
    c = ThelenCurves()
    assert c.active_fl(1.0) == 1.0
    assert c.active_fl(1.0 + math.sqrt(0.45)) == pytest.approx(math.exp(-1))
    assert c.passive_fl(1.0) == 0.0 and c.passive_fl(0.7) == 0.0
    assert c.passive_fl(1.6) == pytest.approx(1.0)          # F = F_max at strain e0 = 0.6
    assert c.tendon(0.033) == pytest.approx(1.0)             # F = F_max at FmaxTendonStrain
    assert c.tendon(-0.01) == 0.0
    assert c.force_velocity(0.0) == pytest.approx(1.0)
    assert c.force_velocity(-1.0) == pytest.approx(0.0)
    assert c.force_velocity(1e6) == pytest.approx(1.8, rel=1e-4)   # Flen asymptote
    v = np.linspace(-1, 1, 201)
    assert np.all(np.diff(c.force_velocity(v)) > 0)


def test_tendon_curve_is_continuous_at_the_toe():
    c = ThelenCurves()
    e3 = math.exp(3.0)
    e_toe = 99 * 0.033 * e3 / (166 * e3 - 67)
    assert c.tendon(e_toe - 1e-12) == pytest.approx(c.tendon(e_toe + 1e-12), abs=1e-9)
    assert c.tendon(e_toe) == pytest.approx(0.33)


def test_hill_zajac_follows_ww_and_eq1_at_rest():
    r = simulate(HillZajac.table1())
    f = r.final
    assert (round(f["alpha_deg"], 2), round(f["stiffness_n_per_m"], 1)) == (16.92, 275.1)
    # at rest eq. (6) reduces to eq. (1): F_m = F_ext / cos(alpha_p)
    assert f["F_m_n"] == pytest.approx(10.0 / math.cos(math.radians(f["alpha_deg"])), rel=1e-4)
    # eq. (7): F_CE = F_m + K_PE x0 (+ L xdot0 ~ 0 at rest)
    m = HillZajac.table1()
    assert f["F_CE_n"] == pytest.approx(f["F_m_n"] + m.K_PE_n_per_m * f["x0_m"], rel=1e-4)


def test_activation_jumps_then_settles():
    r = simulate(HillZajac.table1(), n_samples=401)
    act = r.extra["Act"][1:]   # t = 0 is the load on the insertion mass before the muscle acts
    t = r.t_s[1:]
    peak = int(np.argmax(act))
    assert t[peak] < 0.1                               # the jump is at the start
    assert act[peak] > 1.3 * act[-1]                  # ... well above the final level
    tail = act[t > 0.6]
    assert np.ptp(tail) < 1e-3 * tail[-1]             # ... which is constant
    assert np.all(act > 0)


def test_pluggable_curves():
    class Flat(ThelenCurves):
        def active_fl(self, l_norm):
            return np.ones_like(np.asarray(l_norm, dtype=float))

    a = simulate(HillZajac(ww=HillZajac.table1().ww, curves=Flat(), use_force_velocity=False)).final
    m = HillZajac.table1()
    assert a["Act"] == pytest.approx(a["F_CE_n"] / m.F_max_n, rel=1e-9)


def test_tendon_strain_inverts_the_tendon_curve():
    c = ThelenCurves()
    f = np.linspace(0.0, 1.5, 61)
    np.testing.assert_allclose(c.tendon(c.tendon_strain(f)), f, atol=1e-12)
    r = simulate(HillZajac.table1()).final
    m = HillZajac.table1()
    assert r["tendon_elongation_thelen_m"] == pytest.approx(
        m.l_slack_m * float(c.tendon_strain(10.0 / m.F_max_n)))


def test_the_muscle_force_at_the_geometric_limit_is_undefined():
    # eq. (6) divides by cos(alpha_p): at 90 deg that is 0 (6e-17 in floating point), and the
    # last sample read F_m = -1.9e17 N and Act = -1.1e15, plotted and reported as numbers
    r = simulate(HillZajac.table1(), p_n=400.0, f_ext_n=10.0)
    assert r.status == "geometric_limit"
    for name in ("F_m_n", "F_CE_n"):
        v = r.extra[name]
        assert np.isnan(v[-1]) and np.isfinite(v[:-1]).all(), name
    assert np.isnan(r.extra["Act"][-1])  # (also nan where f_L f_V <= f_PE, as documented)
