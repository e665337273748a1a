"""The one model driver: protocol, typed results, failure handling; the paper model's warnings."""

from __future__ import annotations

import numpy as np
import pytest

from pennaview.errors import GeometricLimitError, IntegratorError
from pennaview.models import (BipennateBZ, BipennateWW, FusiformWW, HillZajac, MuscleModel,
                              RunStatus, Setup, Thelen2003, UnipennateBZ, UnipennateWW, integrate,
                              simulate)
from pennaview.models.hill_zajac import hill_zajac_warnings

MODELS = [UnipennateWW.table1(), UnipennateBZ.table1(), HillZajac.table1(), BipennateWW.table1(),
          BipennateBZ.table1(beta_deg=20.0), FusiformWW.table1(), Thelen2003.table1()]


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.kind.value)
def test_every_model_follows_the_protocol_and_returns_a_typed_result(model):
    assert isinstance(model, MuscleModel)
    r = simulate(model, n_samples=21)
    assert isinstance(r.status, RunStatus) and r.status is RunStatus.OK and r.message == ""
    assert r.nfev > 10 and r.t_s.size == 21
    assert len(model.state_names) >= 2


def test_fast_path_is_the_general_right_hand_side():
    # the benchmark's inlined rhs and Jacobian against the ones built on fragment_forces
    m = UnipennateWW.table1()
    fast, fast_jac = m._fast_uni_steps(50.0, 10.0)
    rhs, jac = m.make_rhs(50.0, 10.0), m.make_jac()
    rng = np.random.default_rng(3)
    for _ in range(20):
        y = rng.normal(0.0, 0.01, 6)
        t = float(rng.uniform(0.0, 1.0))
        np.testing.assert_allclose(np.array(fast(t, y)), rhs(t, y), rtol=1e-13, atol=1e-9)
        np.testing.assert_allclose(np.array(fast_jac(t, y)), jac(t, y), rtol=1e-13, atol=1e-9)


@pytest.mark.parametrize("method", [None, "LSODA"], ids=["default", "lsoda"])
def test_fast_and_event_paths_agree(method):
    m = UnipennateWW.table1()
    fast = simulate(m, method=method)
    slow = simulate(m, f_ext_n=lambda t: 10.0)  # a callable load takes solve_ivp with the event
    np.testing.assert_allclose(fast.x_m, slow.x_m, rtol=2e-6, atol=1e-9)


def test_integrator_failure_is_its_own_error():
    # a right-hand side that turns NaN half way: the step size collapses, no geometry involved
    s = Setup(state_names=("y",), y0=np.ones(1), outputs=dict,
              rhs=lambda t, y: np.array([np.nan]) if t > 0.5 else -y)
    with pytest.raises(IntegratorError, match="integrat") as exc:
        integrate(s, np.linspace(0.0, 1.0, 5), method="RK45")
    assert not isinstance(exc.value, GeometricLimitError)


def test_runaway_declared_by_the_model_is_a_geometric_limit():
    def rhs(t, y):
        return np.array([np.inf]) if t > 0.5 else y * 0 + 1.0

    s = Setup(state_names=("y",), y0=np.zeros(1), rhs=rhs, outputs=dict,
              runaway=lambda y: f"at y = {y[0]:.2f}", runaway_text="it leaves the geometry")
    with pytest.raises(GeometricLimitError, match="ran away .* at y = .*it leaves the geometry"):
        integrate(s, np.linspace(0.0, 1.0, 5), method="RK45")


def test_paper_hill_zajac_warns_on_non_physical_outputs_naming_the_equation():
    r = simulate(HillZajac.table1())
    text = "\n".join(r.warnings)
    # at t = 0 the load acts on the insertion before the muscle: Act -0.25, F_CE -141 N
    assert r.extra["Act"][0] < 0 and r.extra["F_CE_n"][0] < 0
    assert "eq. (8)" in text and "outside [0, 1]" in text and "-0.247" in text
    assert "eq. (7)" in text and "F_CE" in text and "-141.6" in text
    assert "eq. (6)" in text
    # the outputs themselves are the paper's, unchanged
    assert round(r.final["F_m_n"], 2) == 10.45


def test_hill_zajac_warnings_only_for_what_is_out_of_range():
    t = np.linspace(0.0, 1.0, 5)
    ok = {"F_m_n": np.full(5, 10.0), "F_CE_n": np.full(5, 40.0), "Act": np.full(5, 0.1)}
    assert hill_zajac_warnings(t, ok) == ()
    high = dict(ok, Act=np.array([0.1, 0.1, 1.3, 0.1, np.nan]))
    w = hill_zajac_warnings(t, high)
    assert len(w) == 2 and w[0].startswith("eq. (8)") and "1.3 at t = 0.5 s" in w[0]
    assert "f_L f_V <= f_PE" in w[1]


def test_output_grid_is_linspace_bit_for_bit():
    from pennaview.models.problems import _grid
    rng = np.random.default_rng(5)
    cases = [(1.0, 201), (1.0, 2), (0.3, 7), (2.5, 1001), (1e-3, 3)]
    cases += [(float(rng.uniform(1e-4, 50.0)), int(rng.integers(2, 5000))) for _ in range(200)]
    for t_end, n in cases:
        assert np.array_equal(_grid(t_end, n), np.linspace(0.0, t_end, n)), (t_end, n)


def test_fibre_range_check_at_the_edge_of_the_range():
    # the cheap common-case test must not pass a run the exact ratio flags, nor flag one it passes
    from pennaview.models.problems import FIBRE_RANGE, fibre_range_warnings
    lo, hi = FIBRE_RANGE
    t = np.linspace(0.0, 1.0, 3)
    a0 = np.radians(15.0)
    s0 = np.sin(a0)
    for ratio in (hi * (1 - 1e-15), hi, hi * (1 + 1e-12), lo * (1 - 1e-12), lo, lo * (1 + 1e-15)):
        a = np.array([[a0, a0, np.arcsin(s0 / ratio)]])
        want = bool(np.any((s0 / np.abs(np.sin(a[0])) > hi) | (s0 / np.abs(np.sin(a[0])) < lo)))
        assert bool(fibre_range_warnings(t, a)) == want, ratio


@pytest.mark.parametrize("model", [m for m in MODELS if m.kind.value != "hill-zajac"], ids=lambda m: m.kind.value)
def test_the_papers_case_and_thelens_default_carry_no_sign_or_strain_warning(model):
    # the start at rest (x0 = 0 up to rounding, e.g. 1e-19 m in ww-bi's right part) is not judged
    assert simulate(model).warnings == ()


def test_a_negative_internal_force_is_warned_for_each_part_it_is_given_to():
    r = simulate(BipennateWW.table1(alpha_p01_deg=15, alpha_p02_deg=20), p_n=(50.0, -20.0))
    p_warn = [w for w in r.warnings if w.startswith("internal force P")]
    assert p_warn == ["internal force P of part 2 is negative from t = 0 s (-20 N): P is the contractile "
                      "element's force, which only pulls (P >= 0); give a `p_n` of 0 or more"]
    # found by problem 1 rather than given, P is the inverse's output and is not judged here
    fwd = simulate(UnipennateWW.table1(), p_n=-5.0, n_samples=2001)
    inv = simulate(UnipennateWW.table1(), problem=1, x_m=(fwd.t_s, fwd.x_m), f_ext_n=10.0)
    assert not any(w.startswith("internal force P") for w in inv.warnings)


def test_negative_stiffness_is_warned_with_when_it_first_goes_negative():
    r = simulate(UnipennateWW.table1(), f_ext_n=1000.0)
    (w,) = [w for w in r.warnings if w.startswith("stiffness")]
    k = r.stiffness_n_per_m[0]
    first = int(np.flatnonzero(k < 0)[0])
    assert f"negative from t = {r.t_s[first]:.4g} s" in w and "-707.5 N/m at t = 1 s" in w
    # the numbers themselves are untouched
    assert round(r.final["stiffness_n_per_m"], 1) == -707.5 and round(r.final["x_m"], 3) == -1.425


def test_thelen_tendon_strain_beyond_fmax_tendon_strain_is_warned():
    from pennaview.models.problems import tendon_strain_warnings

    m = Thelen2003.table1()
    assert m.FmaxTendonStrain == 0.04
    r = simulate(m, f_ext_n=1e5)
    (w,) = r.warnings
    strain = r.extra["tendon_length_m"] / m.l_slack_m - 1.0
    assert w.startswith(f"tendon strain reaches {strain.max():.3g} (from t = 0 s): beyond FmaxTendonStrain = 0.04")
    # at the edge: up to FmaxTendonStrain the strain is on the curve
    t = np.array([0.0, 1.0])
    assert tendon_strain_warnings(t, np.array([0.2, 0.2 * 1.0399]), 0.2, 0.04) == ()
    (over,) = tendon_strain_warnings(t, np.array([0.2, 0.2 * 1.0401]), 0.2, 0.04)
    assert over.startswith("tendon strain reaches 0.0401 (from t = 1 s)")


@pytest.mark.parametrize("f_ext_n", [10.0, 20.0, 30.0])
def test_the_transient_after_a_step_is_not_a_negative_stiffness(f_ext_n):
    """Right after a step load the fibre lengthens by microns for up to 5 ms before it shortens:
    a dense output grid samples that transient, and the muscle still holds its load."""
    from pennaview.models import UnipennateWW, simulate

    r = simulate(UnipennateWW.table1(), f_ext_n=f_ext_n, n_samples=20001)
    assert float(np.min(r.stiffness_n_per_m[0][1:])) < 0 or f_ext_n == 10.0  # the transient is there
    assert r.final["stiffness_n_per_m"] > 0
    assert not [w for w in r.warnings if w.startswith("stiffness")]
