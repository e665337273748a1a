"""The compiled path of the one-part WW models (Rodas4 in numba, optional): the solution LSODA
gives at tight tolerances, the driver's fallbacks, and odeint where numba is not installed."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import odeint

from pennaview.errors import IntegratorError, ModelParameterError
from pennaview.models import FusiformWW, HillZajac, UnipennateWW, compiled, simulate

# the test extra installs numba; without it the models use odeint, which the other tests check
needs_numba = pytest.mark.skipif(not compiled.AVAILABLE, reason="numba is not installed")

T = np.linspace(0.0, 1.0, 201)


def _models(n: int, seed: int):
    # the benchmark sweep's ranges: pennation 5-35 deg, lengths, masses, stiffness, damping, loads
    rng = np.random.default_rng(seed)
    for _ in range(n):
        k = rng.uniform(500.0, 8000.0, 3)
        c = k * rng.uniform(0.01, 0.2)
        yield (UnipennateWW(alpha_p0_rad=math.radians(rng.uniform(5.0, 35.0)), l0_m=rng.uniform(0.2, 0.5),
                            m0_kg=rng.uniform(0.01, 0.05), m1_kg=rng.uniform(0.1, 0.5),
                            m2_kg=rng.uniform(0.01, 0.05), K0_n_per_m=k[0], K1_n_per_m=k[1],
                            K2_n_per_m=k[2], L0_ns_per_m=c[0], L1_ns_per_m=c[1], L2_ns_per_m=c[2]),
               rng.uniform(20.0, 60.0), rng.uniform(0.0, 15.0))


def _tight(model, p, f):
    rhs, jac = model._fast_uni_steps(p, f)
    return odeint(rhs, np.zeros(6), T, Dfun=jac, tfirst=True, rtol=1e-13, atol=1e-16, mxstep=10**6).T


def _rodas(model, p, f, rtol=1e-7, atol=1e-10):
    return compiled.rodas4_unipennate(compiled.unipennate_params(model, p, f), np.zeros(6), T, rtol, atol)


CASES = [(UnipennateWW.table1(), 50.0, 10.0), (UnipennateWW.table1(alpha_p0_deg=30.0), 50.0, 10.0),
         (FusiformWW.table1(), 50.0, 10.0), *_models(8, seed=1)]


@needs_numba
@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{math.degrees(c[0].alpha_p0_rad):.1f}deg")
def test_rodas4_follows_a_tight_lsoda_run(case):
    # every state within 2e-7 of its largest value, x within 5e-8 (measured up to 8.6e-8 and
    # 2.2e-8 over 40 of the sweep's sets; LSODA at the same tolerances 5.8e-8 in the paper's
    # x), against LSODA at rtol = 1e-13
    model, p, f = case
    y, nfev = _rodas(model, p, f)
    ref = _tight(model, p, f)
    err = np.abs(y - ref).max(axis=1) / np.abs(ref).max(axis=1)
    assert err[0] <= 5e-8 and err.max() <= 2e-7, err
    assert y.shape == (6, T.size) and nfev > 100


@needs_numba
def test_output_times_are_filled_in_not_stepped_to():
    # the continuous extension fills the output times between steps: a grid 100 times finer
    # takes the same steps (the same evaluations) and gives the same values where they meet
    m = UnipennateWW.table1()
    coarse, fine = simulate(m), simulate(m, n_samples=20001)
    assert coarse.nfev == fine.nfev
    np.testing.assert_allclose(fine.x_m[::100], coarse.x_m, rtol=0, atol=1e-15)
    # and in between it is as accurate as at the steps' ends
    ref = simulate(m, n_samples=20001, method="LSODA", rtol=1e-12, atol=1e-15)
    assert np.abs(fine.x_m - ref.x_m).max() <= 5e-8 * np.abs(ref.x_m).max()


@needs_numba
def test_rodas4_error_falls_with_the_tolerance():
    # an order-4 method with its error controlled: 100 times the tolerance, roughly 100 times
    # the error (a wrong coefficient leaves an error that stops falling, or never converges)
    cases = [CASES[0], *list(_models(6, seed=2))]
    errs = []
    for rtol in (1e-6, 1e-8, 1e-10):
        e = [np.abs(_rodas(m, p, f, rtol, rtol * 1e-3)[0][0] - ref[0]).max() / np.abs(ref[0]).max()
             for (m, p, f), ref in zip(cases, [_tight(*c) for c in cases])]
        errs.append(max(e))
    assert errs[0] > 20 * errs[1] > 400 * errs[2], errs
    assert errs[0] < 1e-6


def test_method_lsoda_does_not_import_numba():
    code = ("import sys\nfrom pennaview.models import UnipennateWW, simulate\n"
            "simulate(UnipennateWW.table1(), method='LSODA'); print('numba' in sys.modules)")
    repo = Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=repo,
                         env={**os.environ, "PYTHONPATH": str(repo)}, check=True).stdout.split()
    assert out == ["False"]


@needs_numba
def test_the_default_method_is_the_compiled_one_and_agrees_with_lsoda():
    m = UnipennateWW.table1()
    run, lsoda = simulate(m), simulate(m, method="LSODA")
    assert run.nfev == _rodas(m, 50.0, 10.0)[1] != lsoda.nfev
    np.testing.assert_allclose(run.x_m, lsoda.x_m, rtol=0, atol=2e-7 * np.abs(lsoda.x_m).max())
    assert run.final["alpha_deg"] == pytest.approx(lsoda.final["alpha_deg"], abs=1e-6)
    # Hill-Zajac runs the same WW model underneath, and so the same path
    hz = simulate(HillZajac.table1())
    np.testing.assert_allclose(hz.x_m, run.x_m, rtol=0, atol=0)


def test_a_run_past_the_geometric_limit_stops_there_as_lsoda_does():
    # the compiled run crosses x = l0 cos(alpha_p0) with nothing to stop it: the driver sees it
    # on the output grid and redoes the run with solve_ivp and the terminal event
    m = UnipennateWW.table1()
    a, b = simulate(m, p_n=400.0, f_ext_n=0.0), simulate(m, p_n=400.0, f_ext_n=0.0, method="LSODA")
    assert a.status == b.status == "geometric_limit" and a.message == b.message
    assert a.t_s[-1] == b.t_s[-1] < 1.0


def test_a_failing_compiled_run_falls_back_to_odeint(monkeypatch):
    def fail(*args):
        raise IntegratorError("Rodas4 stopped: more than 500,000 step attempts")

    monkeypatch.setattr(compiled, "rodas4_unipennate", fail)
    m = UnipennateWW.table1()
    r, lsoda = simulate(m), simulate(m, method="LSODA")
    assert r.status == "ok" and r.nfev == lsoda.nfev  # odeint's run, not solve_ivp's
    np.testing.assert_array_equal(r.x_m, lsoda.x_m)


@needs_numba
def test_tolerances_it_cannot_meet_are_an_integrator_error():
    with pytest.raises(IntegratorError, match="Rodas4 stopped: more than 500,000 step attempts"):
        _rodas(UnipennateWW.table1(), 50.0, 10.0, rtol=1e-16, atol=1e-30)
    # a state at rest with no absolute tolerance has no error scale: the first step is nan,
    # which fails at once rather than after half a million attempts
    with pytest.raises(IntegratorError, match="stopped being finite"):
        _rodas(UnipennateWW.table1(), 50.0, 10.0, rtol=1e-7, atol=0.0)


@pytest.mark.parametrize("args", [dict(y0=np.zeros(4)), dict(params=np.zeros(13)),
                                  dict(t_eval=np.array([0.0, 0.5, 0.5, 1.0])),
                                  dict(t_eval=np.array([0.0])), dict(y0=np.full(6, np.nan))])
def test_the_compiled_run_checks_its_arrays(args):
    # the compiled code checks no bounds: a wrong shape would read and write past the arrays
    kw = dict(params=compiled.unipennate_params(UnipennateWW.table1(), 50.0, 10.0), y0=np.zeros(6),
              t_eval=T) | args
    with pytest.raises(ModelParameterError, match="rodas4_unipennate needs"):
        compiled.rodas4_unipennate(kw["params"], kw["y0"], kw["t_eval"], 1e-7, 1e-10)


@pytest.mark.parametrize("rtol, atol", [(0.0, 1e-10), (1e-15, 1e-10), (1e-7, -1.0), (1e-7, 0.0),
                                        (math.nan, 1e-10), (1e-7, math.inf), (2.0, 1e-10),
                                        (True, 1e-10)])
def test_simulate_refuses_tolerances_no_integrator_can_meet(rtol, atol):
    with pytest.raises(ModelParameterError, match="rtol|atol"):
        simulate(UnipennateWW.table1(), rtol=rtol, atol=atol)


@pytest.mark.parametrize("method", ["lsoda", "", "Euler"])
def test_simulate_refuses_a_method_it_does_not_have(method):
    # "" ran solve_ivp's LSODA without a word, "Euler" raised scipy's own ValueError
    with pytest.raises(ModelParameterError, match="`method` must be None"):
        simulate(UnipennateWW.table1(), method=method)


def test_simulate_takes_numpy_tolerances_and_refuses_times_before_the_start():
    r = simulate(UnipennateWW.table1(), rtol=np.float32(1e-7), atol=np.float64(1e-10),
                 t_end_s=np.float32(0.5))
    assert r.status == "ok" and r.t_s[-1] == 0.5
    # step loads begin at 0: a run from -0.5 s would apply them from its own start
    with pytest.raises(ModelParameterError, match="t_eval_s` must start at 0 or later"):
        simulate(UnipennateWW.table1(), t_eval_s=np.linspace(-0.5, 1.0, 31))


def test_without_numba_the_models_use_odeint():
    # a process where numba cannot be imported: the module still imports, and simulate takes
    # the LSODA path, whose evaluation count and result are those of method="LSODA"
    code = ("import sys; sys.modules['numba'] = None\n"
            "from pennaview.models import UnipennateWW, compiled, simulate\n"
            "m = UnipennateWW.table1(); a, b = simulate(m), simulate(m, method='LSODA')\n"
            "print(compiled.AVAILABLE, a.nfev == b.nfev, bool((a.x_m == b.x_m).all()), "
            "round(a.final['alpha_deg'], 2))")
    repo = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(repo)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         cwd=repo, check=True).stdout.split()
    assert out == ["False", "True", "True", "16.92"]
