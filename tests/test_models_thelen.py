"""The ``thelen`` model: against OpenSim's own numbers (tests/data, written by
scripts/crosscheck_opensim.py), and its forward and inverse problems against each other."""

from __future__ import annotations

import json
import math
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest

from pennaview.errors import GeometricLimitError, ModelParameterError
from pennaview.models import (Function, Problem, Sampled, Thelen2003, build_model,
                              fibre_length_from_pennation_m, fibre_state, simulate,
                              static_equilibrium, x_from_fibre_length)

REF = json.loads((Path(__file__).parent / "data" / "opensim_thelen.json").read_text())


def _model():
    p = REF["params"]
    return Thelen2003(F_max_n=p["F_max_n"], l_opt_m=p["l_opt_m"], l_slack_m=p["l_slack_m"],
                      alpha_opt_rad=p["alpha_opt_rad"], l_mt0_m=p["l_mt0_m"], a0=p["a0"])


def test_defaults_are_opensim_4_6s():
    d = REF["opensim_defaults"]
    assert REF["opensim_version"].startswith("4.6")
    dflt = {f.name: f.default for f in fields(Thelen2003)}
    for ours, theirs in [("FmaxTendonStrain", "FmaxTendonStrain"), ("FmaxMuscleStrain", "FmaxMuscleStrain"),
                         ("KshapeActive", "KshapeActive"), ("KshapePassive", "KshapePassive"),
                         ("Af", "Af"), ("Flen", "Flen"),
                         ("fv_linear_extrap_threshold", "fv_linear_extrap_threshold"),
                         ("v_max_lopt_per_s", "max_contraction_velocity"),
                         ("tau_act_s", "activation_time_constant"),
                         ("tau_deact_s", "deactivation_time_constant"), ("a_min", "minimum_activation")]:
        assert dflt[ours] == d[theirs], ours
    assert dflt["max_pennation_rad"] == pytest.approx(d["maximum_pennation_angle"], abs=1e-5)


def test_curves_and_equilibrium_velocity_equal_opensims():
    st = REF["states"]
    ours = fibre_state(_model(), activation=[r["activation"] for r in st],
                       fibre_length_m=[r["fibre_length_m"] for r in st],
                       musculotendon_length_m=[r["musculotendon_length_m"] for r in st])
    for k in ("active_fl", "passive_fl", "tendon", "norm_fibre_velocity", "pennation_rad"):
        np.testing.assert_allclose(ours[k], [r[k] for r in st], rtol=0, atol=1e-9, err_msg=k)
    # the grid reaches every branch: toe and linear tendon, passive stretch, both
    # force-velocity branches and the linear extension beyond them
    v = np.array([r["norm_fibre_velocity"] for r in st])
    assert v.min() < -0.5 and v.max() > 1.0
    assert max(r["tendon"] for r in st) > 1.0 and max(r["passive_fl"] for r in st) > 0.1


def test_static_equilibrium_equals_opensims():
    m = _model()
    for r in REF["equilibrium"]:
        e = static_equilibrium(m, activation=r["activation"], l_mt_m=r["musculotendon_length_m"])
        assert abs(e["fibre_length_m"] - r["fibre_length_m"]) < 1e-4 * m.l_opt_m
        assert abs(e["tendon_force_n"] - r["tendon_force_n"]) < 1e-4 * m.F_max_n


@pytest.mark.parametrize("name", list(REF["forward"]))
def test_forward_run_follows_opensim(name):
    f = REF["forward"][name]
    spec = f["spec"]
    if spec["kind"] == "constant":
        u = spec["value"]
    else:
        a, w, p, o = spec["amplitude"], spec["omega"], spec["phase"], spec["offset"]
        u = Function(lambda t: a * math.sin(w * t + p) + o)
    m = _model()
    t = np.array(f["t_s"])
    r = simulate(m, problem=Problem.EXTERNAL_FORCE, x_m=0.0, excitation=u, t_eval_s=t,
                 t_end_s=float(t[-1]))
    rms = np.sqrt(np.mean((r.extra["tendon_force_n"] - np.array(f["tendon_force_n"])) ** 2))
    assert rms < 0.005 * m.F_max_n
    assert np.max(np.abs(np.degrees(r.alpha_rad[0] - np.array(f["pennation_rad"])))) < 0.05
    # isometric: the external force is the tendon force
    np.testing.assert_allclose(r.f_ext_n, r.extra["tendon_force_n"])


def _smooth_excitation(t):
    return 0.05 + 0.25 * (1.0 - math.cos(2 * math.pi * 2.0 * t)) * min(t / 0.2, 1.0) ** 3


def test_inverse_recovers_the_forward_runs_activation_and_excitation():
    m = Thelen2003.table1()
    t = np.linspace(0.0, 1.0, 401)
    fwd = simulate(m, excitation=Function(_smooth_excitation), f_ext_n=30.0, t_eval_s=t,
                   rtol=1e-10, atol=1e-13)
    assert fwd.status == "ok" and fwd.final["x_m"] > 0.005  # it moved
    back = simulate(m, problem=Problem.INTERNAL_FORCE, x_m=Sampled(t, fwd.x_m), f_ext_n=30.0,
                    t_eval_s=t)
    inner = (t > 0.05) & (t < 0.95)
    np.testing.assert_allclose(back.extra["activation"][inner], fwd.extra["activation"][inner],
                               atol=1e-3)
    np.testing.assert_allclose(back.extra["excitation"][inner],
                               [_smooth_excitation(v) for v in t[inner]], atol=5e-3)
    assert back.warnings == ()


def test_inverse_from_a_pennation_series():
    m = Thelen2003.table1()
    t = np.linspace(0.0, 1.0, 201)
    fwd = simulate(m, excitation=Function(_smooth_excitation), f_ext_n=30.0, t_eval_s=t,
                   rtol=1e-10, atol=1e-13)
    lm = fibre_length_from_pennation_m(m, fwd.alpha_rad[0])
    np.testing.assert_allclose(lm, fwd.extra["fibre_length_m"], rtol=1e-12)
    x = x_from_fibre_length(m, t, lm, 30.0)
    np.testing.assert_allclose(x.sample(t), fwd.x_m, atol=1e-9)
    back = simulate(m, problem=1, x_m=x, f_ext_n=30.0, t_eval_s=t)
    inner = (t > 0.05) & (t < 0.95)
    np.testing.assert_allclose(back.extra["activation"][inner], fwd.extra["activation"][inner],
                               atol=1e-3)


def test_inverse_warns_where_no_activation_can_do_it():
    m = Thelen2003.table1()
    t = np.linspace(0.0, 0.03, 31)
    # shortening at 3 m/s, 20 optimal lengths per second: faster than v_max at any activation
    r = simulate(m, problem=1, x_m=Sampled(t, 3.0 * t), f_ext_n=10.0, t_eval_s=t)
    assert r.warnings and "no activation" in r.warnings[0]
    assert np.isnan(r.extra["activation"]).any()


def test_excitation_to_geometric_limit_is_a_terminal_event():
    m = Thelen2003.table1()
    r = simulate(m, excitation=1.0, f_ext_n=1.0)
    assert r.status == "geometric_limit" and "maximum pennation angle" in r.message
    assert r.final["alpha_deg"] == pytest.approx(math.degrees(m.max_pennation_rad), abs=0.01)
    assert r.t_s[-1] < 1.0


def test_insertion_mass_follows_the_massless_model():
    # Table 1's 0.021 kg on the tendon rings at first, then lags the massless motion slightly
    m = Thelen2003.table1()
    light = simulate(m, excitation=0.05, f_ext_n=10.0)
    heavy = simulate(replace(m, m_kg=0.021), excitation=0.05, f_ext_n=10.0)
    assert heavy.status == light.status == "ok"
    assert abs(heavy.final["x_m"] - light.final["x_m"]) < 2e-4
    assert heavy.final["alpha_deg"] == pytest.approx(light.final["alpha_deg"], abs=0.05)
    assert heavy.final["tendon_force_n"] == pytest.approx(10.0, abs=0.05)


def test_thelen_from_image_numbers_and_bad_input():
    m = build_model("thelen", alpha0_deg=20.0, tt_m=0.02)
    assert m.height_m == pytest.approx(0.02) and m.l_opt_m == pytest.approx(0.02 / math.sin(math.radians(20)))
    assert m.l_slack_m == pytest.approx(1.25 * m.l_opt_m)
    with pytest.raises(ModelParameterError, match="Flen"):
        replace(m, Flen=1.0)
    with pytest.raises(ModelParameterError, match="x_m"):
        simulate(m, problem=2)
    with pytest.raises(ModelParameterError, match="excitation"):
        simulate(m, excitation="high")
    with pytest.raises(ModelParameterError, match=r"\[0, 1\]"):
        simulate(m, excitation=lambda t: 1.5 * t)
    with pytest.raises(GeometricLimitError, match="no static equilibrium"):
        static_equilibrium(m, activation=1.0, l_mt_m=m.l_slack_m * 0.5)
