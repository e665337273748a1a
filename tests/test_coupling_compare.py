"""compare / estimate_force / fit on measured series made from known model trajectories.

The truth is a model simulated independently of the coupling code (``pennaview.models``
directly); the coupling must give it back: its own pennation, its fibre length, the step P
that made it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pennaview.coupling import MeasuredSeries, compare, estimate_force, fit
from pennaview.errors import MeasurementError, ModelParameterError
from pennaview.models import BipennateWW, Problem, UnipennateWW, WWPart, simulate

TT_M = 0.02
ALPHA0_DEG = 15.0
L0_M = TT_M / math.sin(math.radians(ALPHA0_DEG))


def _truth(*, p_n=50.0, f_ext_n=10.0, fps=50.0, t_end=1.0, alpha0=ALPHA0_DEG, tt=TT_M):
    t = np.arange(int(round(t_end * fps)) + 1) / fps
    m = UnipennateWW.table1(alpha_p0_deg=alpha0, l0_m=tt / math.sin(math.radians(alpha0)))
    r = simulate(m, problem=Problem.DISPLACEMENT, p_n=p_n, f_ext_n=f_ext_n, t_eval_s=t, t_end_s=float(t[-1]))
    return t, np.degrees(r.alpha_rad[0]), m.l0_m - r.x0_m[0]


def _series(t, alpha_deg, *, tt_mm=TT_M * 1e3, length_mm=None):
    return MeasuredSeries.from_arrays(time_s=t, pennation_deg=alpha_deg,
                                      thickness_mm=np.full(t.size, tt_mm) if np.ndim(tt_mm) == 0 else tt_mm,
                                      fascicle_length_mm=length_mm, mm_per_px=0.1)


def test_round_trip_model_against_its_own_motion():
    t, a, length = _truth()
    c = compare(_series(t, a, length_mm=length * 1e3), model="ww-uni", p_n=50.0, f_ext_n=10.0)
    assert c.initial[0].l0_m == pytest.approx(L0_M, rel=1e-9)
    assert a[-1] - a[0] > 10.0  # a real motion, not a constant
    assert c.pennation_max_abs_diff_deg < 1e-5
    assert c.pennation_mae_deg < 1e-5
    p = c.parts[0]
    np.testing.assert_allclose(p.fascicle_length_predicted_m, length, rtol=1e-7)
    # the model's fibre length is tt / sin(alpha) (fixed thickness) at every frame
    np.testing.assert_allclose(p.fascicle_length_predicted_m, TT_M / np.sin(p.pennation_predicted_rad), rtol=1e-9)
    assert p.thickness_model_m == pytest.approx(TT_M)
    assert c.status == "ok" and all(w == () for w in c.warnings)
    # the densely sampled model (for figures) passes through the frame predictions
    td, ad, ld = c.dense
    assert td.size > 4 * t.size
    np.testing.assert_allclose(np.interp(t, td, ad[0]), p.pennation_predicted_rad, atol=1e-9)
    np.testing.assert_allclose(np.interp(t, td, ld[0]), length, rtol=1e-7)


def test_wrong_load_is_seen_as_a_difference():
    t, a, _ = _truth(p_n=50.0)
    c = compare(_series(t, a), model="ww-uni", p_n=40.0, f_ext_n=10.0)
    assert c.pennation_max_abs_diff_deg > 2.0
    # at the start frame both agree by construction
    assert c.parts[0].pennation_diff_rad[0] == pytest.approx(0.0, abs=1e-12)


def test_from_frame_starts_the_model_later():
    t, a, _ = _truth(fps=50.0)
    rest = 10  # the muscle at rest before the step
    t_all = np.arange(t.size + rest) / 50.0
    a_all = np.concatenate([np.full(rest, ALPHA0_DEG), a])
    c = compare(_series(t_all, a_all), model="ww-uni", from_frame=rest)
    pred = np.degrees(c.parts[0].pennation_predicted_rad)
    assert np.all(np.isnan(pred[:rest]))
    assert np.all(np.isnan(c.model_time_s[:rest])) and c.model_time_s[rest] == 0.0
    assert c.pennation_max_abs_diff_deg < 1e-5
    assert all("before the model's start frame" in " ".join(w) for w in c.warnings[:rest])
    assert c.summary()["from_frame"] == rest


def test_start_frame_without_measurement_is_refused():
    t, a, _ = _truth(fps=10.0)
    a = a.copy()
    a[0] = np.nan
    with pytest.raises(MeasurementError, match="`from_frame`"):
        compare(_series(t, a), model="ww-uni")
    # a missing later frame is only a warning and a gap
    t, a, _ = _truth(fps=10.0)
    a = a.copy()
    a[3] = np.nan
    c = compare(_series(t, a), model="ww-uni")
    assert math.isnan(c.parts[0].pennation_diff_rad[3]) and "pennation not measured" in c.warnings[3]


def test_start_window_tempers_the_start_frames_error():
    # a large excursion (15 -> 29.4 deg) amplifies an error at the start frame about four-fold
    t, a, _ = _truth()
    seen = a.copy()
    seen[0] += 0.3
    one = compare(_series(t, seen), model="ww-uni", p_n=50.0, f_ext_n=10.0)
    assert one.initial_frames == 1 and one.initial[0].alpha_p0_deg == pytest.approx(ALPHA0_DEG + 0.3)
    assert one.pennation_max_abs_diff_deg > 0.9
    six = compare(_series(t, seen), model="ww-uni", p_n=50.0, f_ext_n=10.0, initial_frames=6)
    assert abs(six.initial[0].alpha_p0_deg - ALPHA0_DEG) < 0.1
    ic = six.initial[0]
    assert ic.l0_m == pytest.approx(ic.tt_m / math.sin(ic.alpha_p0_rad), rel=1e-12)
    assert ic.tt_m == pytest.approx(TT_M)  # the thickness stays the start frame's
    assert six.pennation_max_abs_diff_deg < 0.4 * one.pennation_max_abs_diff_deg
    assert six.summary()["initial_frames"] == 6
    # on exact motion the window changes nothing; the given loads still matter beyond it
    exact = compare(_series(t, a), model="ww-uni", p_n=50.0, f_ext_n=10.0, initial_frames=6)
    assert exact.initial[0].alpha_p0_deg == pytest.approx(ALPHA0_DEG, abs=1e-4)
    assert exact.pennation_max_abs_diff_deg < 1e-3
    wrong = compare(_series(t, a), model="ww-uni", p_n=40.0, f_ext_n=10.0, initial_frames=6)
    assert wrong.pennation_max_abs_diff_deg > 2.0
    with pytest.raises(ValueError, match="initial_frames"):
        compare(_series(t, a), model="ww-uni", initial_frames=t.size)
    with pytest.raises(ValueError, match="initial_frames"):
        compare(_series(t, a), model="ww-uni", initial_frames=0)


def test_thickness_departing_from_the_constant_assumption_is_reported():
    t, a, _ = _truth(fps=10.0)
    th = TT_M * 1e3 * (1.0 + 0.12 * t)  # thickening by up to 12 %
    c = compare(_series(t, a, tt_mm=th), model="ww-uni")
    dev = c.parts[0].thickness_deviation_frac
    np.testing.assert_allclose(dev, 0.12 * t, atol=1e-12)
    assert c.thickness_max_abs_deviation_pct == pytest.approx(12.0)
    flagged = [i for i, w in enumerate(c.warnings) if any("off the model's constant thickness" in x for x in w)]
    assert flagged == [i for i in range(t.size) if 0.12 * t[i] > 0.05]  # 4.8 % at frame 4, 6 % at 5


@pytest.mark.parametrize("p_n", [30.0, 50.0])
def test_estimate_force_recovers_the_step_from_exact_motion(p_n):
    t, a, _ = _truth(p_n=p_n)
    est = estimate_force(_series(t, a), f_ext_n=10.0)
    assert est.step_force_n == pytest.approx(p_n, rel=0.01)
    # x(t) from the fixed-thickness geometry: x = 0 at the start, x0 = l0 - tt/sin(alpha)
    assert est.x_m[0] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(est.x0_m, L0_M - TT_M / np.sin(np.radians(a)), rtol=1e-9, atol=1e-12)
    # after the onset transient P(t) is flat at the step value
    late = est.p_n[t > 0.3]
    assert np.max(np.abs(late - p_n)) < 0.02 * p_n


def test_estimate_force_with_measurement_noise():
    t, a, _ = _truth()
    rng = np.random.default_rng(7)
    errs = []
    for _ in range(5):
        est = estimate_force(_series(t, a + rng.normal(0.0, 0.2, a.size)), f_ext_n=10.0)
        errs.append(abs(est.step_force_n - 50.0) / 50.0)
    assert max(errs) < 0.05


def test_estimate_force_needs_a_unipennate_model():
    t, a, _ = _truth(fps=10.0)
    s = _series(t, a)
    with pytest.raises(ModelParameterError, match="ww-uni"):
        estimate_force((s, s), model="ww-bi")


def test_fit_recovers_the_step_and_reports_the_residual():
    t, a, _ = _truth(p_n=40.0, fps=25.0)
    r = fit(_series(t, a), model="ww-uni", p_n=60.0, f_ext_n=10.0)
    assert r.success
    assert r.p_n == pytest.approx(40.0, rel=1e-3)
    assert r.residual_rms_deg < 1e-3 < r.initial_residual_rms_deg
    assert r.comparison.p_n == pytest.approx(r.p_n)
    assert r.comparison.pennation_max_abs_diff_deg == pytest.approx(r.residual_max_abs_deg, abs=1e-6)
    d = r.to_dict()
    assert set(d) >= {"p_n", "f_ext_n", "residual_rms_deg", "p_sd_n", "success"}


def test_fit_both_loads_reports_their_uncertainty():
    t, a, _ = _truth(p_n=40.0, f_ext_n=8.0, fps=25.0)
    rng = np.random.default_rng(3)
    r = fit(_series(t, a + rng.normal(0, 0.1, a.size)), model="ww-uni", p_n=50.0, f_ext_n=10.0, fit_f_ext=True)
    assert r.fitted_f_ext and math.isfinite(r.f_ext_sd_n) and r.f_ext_sd_n > 0
    assert r.residual_rms_deg < 0.15
    # the fitted pair must explain the motion at least as well as the true one does
    true_rms = math.sqrt(np.mean(np.square(0.1)))
    assert r.residual_rms_deg <= true_rms * 1.5


def test_bipennate_round_trip_one_series_per_part():
    fps = 25.0
    t = np.arange(26) / fps
    tt_left, tt_right = 0.02, 0.018
    a_left, a_right = 15.0, 20.0
    left = WWPart.table1(alpha_p0_deg=a_left, l0_m=tt_left / math.sin(math.radians(a_left)))
    right = WWPart.table1(alpha_p0_deg=a_right, l0_m=tt_right / math.sin(math.radians(a_right)))
    truth = BipennateWW(m_kg=0.021, left=left, right=right)
    r = simulate(truth, problem=Problem.DISPLACEMENT, p_n=20.0, f_ext_n=10.0, t_eval_s=t, t_end_s=float(t[-1]))
    s_left = _series(t, np.degrees(r.alpha_rad[0]), tt_mm=tt_left * 1e3)
    s_right = _series(t, np.degrees(r.alpha_rad[1]), tt_mm=tt_right * 1e3)
    c = compare((s_left, s_right), model="ww-bi", p_n=20.0, f_ext_n=10.0)
    assert len(c.parts) == 2
    assert c.pennation_max_abs_diff_deg < 1e-5
    assert [ic.l0_m for ic in c.initial] == pytest.approx([left.l0_m, right.l0_m], rel=1e-9)
    assert np.degrees(r.alpha_rad[1, -1]) - a_right > 1.0  # both parts move
    summ = c.summary()
    assert summ["initial"]["alpha_p0_deg"] == pytest.approx([a_left, a_right])
    # the start window settles both parts' alpha_p0 together; on exact motion it keeps them
    c4 = compare((s_left, s_right), model="ww-bi", p_n=20.0, f_ext_n=10.0, initial_frames=4)
    assert [ic.alpha_p0_deg for ic in c4.initial] == pytest.approx([a_left, a_right], abs=1e-4)
    assert c4.pennation_max_abs_diff_deg < 1e-3
    # one shared step P fitted to both parts
    f = fit((s_left, s_right), model="ww-bi", p_n=35.0, f_ext_n=10.0)
    assert f.p_n == pytest.approx(20.0, rel=1e-3)
    with pytest.raises(ModelParameterError, match="two measured regions"):
        compare(s_left, model="ww-bi")
