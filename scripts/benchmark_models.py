"""Speed of the muscle models (prints its figures; not a test).

    .venv/bin/python scripts/benchmark_models.py [--runs 50] [--sweep 1000] [--naive] [--breakdown]
        [--tolerances]

1. The paper's unipennate WW case (Table 1, P = 50 N, F_ext = 10 N steps, 1 s simulated):
   median wall time of ``simulate`` over ``--runs`` runs (target <= 1 ms) with the default
   method (compiled Rodas4 where numba is installed, which the script names) and with
   ``method="LSODA"``; the first run in a new process (imports and, with numba, loading the
   compiled code from its cache), with and without numba; and the ``thelen`` model's forward
   problem (Table 1 muscle, excitation step to 0.3, F_ext = 20 N, 1 s; target <= 5 ms).
2. A sweep of ``--sweep`` random parameter sets (pennation 5-35 deg, length, stiffness,
   damping, loads), each 1 s simulated: total wall time (target <= 5 s).
3. With ``--naive``: the same case with ``solve_ivp`` and a root solve of (4A)-(4B) inside the
   right-hand side, for comparison.
4. With ``--breakdown``: where the paper case's time goes, each part timed in turn within one
   loop (so that load affects them alike): ``simulate``; the compiled integration alone;
   ``simulate(method="LSODA")``; ``odeint`` alone with the same
   right-hand side and Jacobian (all ``simulate`` adds is around it); ``odeint`` replaying the
   recorded derivatives (LSODA and scipy's C callback layer, with a trivial Python callback);
   and the recorded right-hand-side and Jacobian calls (595 and 39) made from a Python loop.
5. With ``--tolerances``: the paper case at other integrator tolerances than ``simulate``'s
   defaults (``rtol = 1e-7``, ``atol = 1e-10``): median wall time, right-hand-side evaluations,
   and the largest error over the 201 output times against an ``rtol = 1e-12`` run, in the
   pennation angle (deg) and in ``x`` (relative to its largest value): what speed costs in
   accuracy. With ``--sweep`` above 0 also the same errors over the sweep's parameter sets
   (median, 99th percentile and largest) and their evaluations in all.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import time

import numpy as np
from scipy.integrate import odeint, solve_ivp
from scipy.optimize import brentq

from pennaview.models import Problem, Thelen2003, UnipennateWW, compiled, simulate
from pennaview.models import geometry as g
from pennaview.models.driver import Loads


def paper_case(runs: int, model=None, **kw) -> tuple[list[float], list[float]]:
    """Wall and CPU seconds of each run (CPU time shows what other processes took away)."""
    m = UnipennateWW.table1() if model is None else model
    simulate(m, **kw)  # warm-up
    wall, cpu = [], []
    for _ in range(runs):
        t0, c0 = time.perf_counter(), time.process_time()
        simulate(m, **kw)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return wall, cpu


def integrator() -> str:
    """What the default method runs for the paper case."""
    if not compiled.AVAILABLE:
        return "LSODA through odeint (numba is not installed)"
    import numba

    return f"compiled Rodas4 (numba {numba.__version__})"


#: A new process's first run of the paper case: imports, the model, ``simulate`` (seconds).
_FIRST_RUN = ("import time; t0 = time.perf_counter(); {hide}"
              "from pennaview.models import UnipennateWW, simulate; simulate(UnipennateWW.table1()); "
              "print(time.perf_counter() - t0)")


def first_run(processes: int = 5) -> tuple[float, float]:
    """Median seconds of the first run in a new process, with numba (its compiled code loaded
    from the cache the warm-up writes) and with numba hidden."""
    def median_of(hide):
        code = _FIRST_RUN.format(hide=hide)
        subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)  # warm-up
        return statistics.median(
            float(subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                                 text=True).stdout) for _ in range(processes))
    return median_of(""), median_of("import sys; sys.modules['numba'] = None; ")


def sweep_models(n: int, seed: int = 0) -> list[tuple[UnipennateWW, float, float]]:
    """The sweep's ``n`` random parameter sets: ``(model, P, F_ext)`` each."""
    rng = np.random.default_rng(seed)
    models = []
    for _ in range(n):
        k = rng.uniform(500.0, 8000.0, 3)
        c = k * rng.uniform(0.01, 0.2)
        models.append((UnipennateWW(
            alpha_p0_rad=math.radians(rng.uniform(5.0, 35.0)), l0_m=rng.uniform(0.2, 0.5),
            m0_kg=rng.uniform(0.01, 0.05), m1_kg=rng.uniform(0.1, 0.5), m2_kg=rng.uniform(0.01, 0.05),
            K0_n_per_m=k[0], K1_n_per_m=k[1], K2_n_per_m=k[2],
            L0_ns_per_m=c[0], L1_ns_per_m=c[1], L2_ns_per_m=c[2]),
            rng.uniform(20.0, 60.0), rng.uniform(0.0, 15.0)))
    return models


def sweep(n: int, seed: int = 0) -> tuple[float, float, int, int]:
    models = sweep_models(n, seed)
    t0, c0 = time.perf_counter(), time.process_time()
    ok = limit = 0
    for m, p, f in models:
        r = simulate(m, p_n=p, f_ext_n=f)
        ok += r.status == "ok"
        limit += r.status == "geometric_limit"
    return time.perf_counter() - t0, time.process_time() - c0, ok, limit


def naive_case() -> tuple[float, float]:
    m = UnipennateWW.table1()
    a0, l0 = m.alpha_p0_rad, m.l0_m

    def x0_of_x(x):
        # (4B) with (4A) substituted, solved for x0 by a root search at every call
        def r(x0):
            al = g.paper_alpha_4a(x0, l0_m=l0, alpha_p0_rad=a0)
            return x0 - g.paper_x0_4b(x, al, l0_m=l0, alpha_p0_rad=a0)
        return brentq(r, -0.5 * l0, (l0 - l0 * math.sin(a0)) * 0.999999, xtol=1e-14)

    def rhs(t, y):
        x, x1, x2, v, v1, v2 = y
        x0 = x0_of_x(x)
        al = float(g.paper_alpha_4a(x0, l0_m=l0, alpha_p0_rad=a0))
        x0d = float(g.paper_x0dot_4c(v, x0, al, l0_m=l0, alpha_p0_rad=a0))
        c = math.cos(al)
        s0 = m.L0_ns_per_m * (x0d - v1) + m.K0_n_per_m * (x0 - x1)
        s1 = m.L1_ns_per_m * (v1 - v2) + m.K1_n_per_m * (x1 - x2)
        return [v, v1, v2, (-10.0 - s0 * c) / m.m0_kg, (50.0 + s0 - s1) / m.m1_kg,
                (-50.0 + s1 - m.L2_ns_per_m * v2 - m.K2_n_per_m * x2) / m.m2_kg]

    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, 1.0), np.zeros(6), method="LSODA", rtol=1e-8, atol=1e-11)
    return time.perf_counter() - t0, float(sol.y[0, -1])


def breakdown(runs: int) -> dict[str, tuple[float, float]]:
    """Median wall and CPU seconds of each part of the paper case (see the module docstring)."""
    m = UnipennateWW.table1()
    t = np.linspace(0.0, 1.0, 201)
    setup = m.setup(Problem.DISPLACEMENT, Loads(50.0, 10.0, None, None, t))
    fast = setup.fast
    kw = dict(tfirst=True, rtol=1e-7, atol=1e-10, full_output=True, mxstep=50000)
    rec = {"rhs": ([], []), "jac": ([], [])}

    def recorder(name, fn):
        def f(t_, y):
            out = np.array(fn(t_, y))
            rec[name][0].append(np.array(y))
            rec[name][1].append(out)
            return out
        return f

    odeint(recorder("rhs", fast.rhs), np.zeros(6), t, Dfun=recorder("jac", fast.jac), **kw)

    def replay():
        r, j = iter(rec["rhs"][1]).__next__, iter(rec["jac"][1]).__next__
        odeint(lambda t_, y: r(), np.zeros(6), t, Dfun=lambda t_, y: j(), **kw)

    def callbacks():
        for y in rec["rhs"][0]:
            fast.rhs(0.0, y)
        for y in rec["jac"][0]:
            fast.jac(0.0, y)

    parts = {"simulate": lambda: simulate(m)}
    if fast.compiled is not None:
        parts["compiled alone"] = lambda: fast.compiled(setup.y0, t, 1e-7, 1e-10)
    parts |= {"simulate LSODA": lambda: simulate(m, method="LSODA"),
             "odeint alone": lambda: odeint(fast.rhs, np.zeros(6), t, Dfun=fast.jac, **kw),
             "odeint replayed": replay, "callbacks alone": callbacks}
    times = {k: ([], []) for k in parts}
    for i in range(runs + 1):
        for k, fn in parts.items():
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            if i:  # the first round warms up
                times[k][0].append(time.perf_counter() - t0)
                times[k][1].append(time.process_time() - c0)
    return {k: (statistics.median(w), statistics.median(c)) for k, (w, c) in times.items()}


#: (rtol, atol) pairs of ``--tolerances``: the defaults, then looser ones
TOLERANCES = ((1e-7, 1e-10), (1e-6, 1e-9), (3e-6, 3e-9), (1e-5, 1e-8), (1e-4, 1e-7))


def run_errors(r, ref) -> tuple[float, float]:
    """Largest error of run ``r`` against ``ref`` over their common output times: pennation
    (deg) and ``x`` relative to its largest value (a terminal event's own time left out)."""
    n = min(r.t_s.size, ref.t_s.size) - (r.status != "ok" or ref.status != "ok")
    da = float(np.degrees(np.abs(r.alpha_rad[:, :n] - ref.alpha_rad[:, :n])).max())
    dx = float(np.abs(r.x_m[:n] - ref.x_m[:n]).max() / np.abs(ref.x_m[:n]).max())
    return da, dx


def tolerances(runs: int) -> list[tuple[float, float, float, int, float, float]]:
    """Per ``TOLERANCES`` pair: rtol, atol, median wall seconds, nfev, alpha error deg, x error."""
    m = UnipennateWW.table1()
    ref = simulate(m, rtol=1e-12, atol=1e-15)
    out = []
    for rtol, atol in TOLERANCES:
        wall, _ = paper_case(runs, rtol=rtol, atol=atol)
        r = simulate(m, rtol=rtol, atol=atol)
        out.append((rtol, atol, statistics.median(wall), r.nfev, *run_errors(r, ref)))
    return out


def sweep_tolerances(n: int) -> list[tuple[float, float, int, tuple, tuple]]:
    """Per ``TOLERANCES`` pair over the sweep's ``n`` parameter sets: rtol, atol, evaluations in
    all, and (median, 99th percentile, largest) of the alpha error (deg) and the x error."""
    models = sweep_models(n)
    refs = [simulate(m, p_n=p, f_ext_n=f, rtol=1e-12, atol=1e-15) for m, p, f in models]
    out = []
    for rtol, atol in TOLERANCES:
        nfev, errs = 0, []
        for (m, p, f), ref in zip(models, refs):
            r = simulate(m, p_n=p, f_ext_n=f, rtol=rtol, atol=atol)
            nfev += r.nfev
            errs.append(run_errors(r, ref))
        e = np.array(errs)
        out.append((rtol, atol, nfev, *(tuple(float(v) for v in (np.median(col), np.percentile(col, 99), col.max()))
                                       for col in e.T)))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--sweep", type=int, default=1000)
    ap.add_argument("--naive", action="store_true")
    ap.add_argument("--breakdown", action="store_true")
    ap.add_argument("--tolerances", action="store_true")
    a = ap.parse_args()
    if a.runs < 1 or a.sweep < 0:
        ap.error("--runs must be at least 1 and --sweep at least 0")
    wall, cpu = paper_case(a.runs)
    med = statistics.median(wall)
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(f"paper unipennate WW, 1 s simulated, {integrator()}: median {med * 1e3:.2f} ms wall over "
          f"{a.runs} runs (min {min(wall) * 1e3:.2f}, max {max(wall) * 1e3:.2f}; median CPU "
          f"{statistics.median(cpu) * 1e3:.2f} ms); target <= 1 ms: {'OK' if med <= 1e-3 else 'MISSED'}")
    wall, cpu = paper_case(a.runs, method="LSODA")
    print(f"  the same through LSODA (method='LSODA'): median {statistics.median(wall) * 1e3:.2f} ms "
          f"(min {min(wall) * 1e3:.2f}; median CPU {statistics.median(cpu) * 1e3:.2f} ms)")
    if compiled.AVAILABLE:
        with_numba, without = first_run()
        print(f"  first run in a new process, imports included: {with_numba * 1e3:.0f} ms with numba "
              f"(compiled code from its cache), {without * 1e3:.0f} ms without")
    wall, cpu = paper_case(a.runs, Thelen2003.table1(), excitation=0.3, f_ext_n=20.0)
    med = statistics.median(wall)
    print(f"thelen forward, 1 s simulated: median {med * 1e3:.2f} ms wall over {a.runs} runs "
          f"(min {min(wall) * 1e3:.2f}; median CPU {statistics.median(cpu) * 1e3:.2f} ms); "
          f"target <= 5 ms: {'OK' if med <= 5e-3 else 'MISSED'}")
    if a.sweep:
        total, total_cpu, ok, limit = sweep(a.sweep)
        print(f"sweep of {a.sweep} parameter sets, 1 s each: {total:.2f} s wall, {total_cpu:.2f} s CPU "
              f"({total / a.sweep * 1e3:.2f} ms each; {ok} ok, {limit} stopped at the geometric limit)"
              + (f"; target <= 5 s: {'OK' if total <= 5.0 else 'MISSED'}" if a.sweep == 1000 else ""))
    if a.breakdown:
        parts = breakdown(a.runs)
        print("paper unipennate WW, where the time goes (medians, wall / CPU): " + "; ".join(
            f"{k} {w * 1e3:.3f} / {c * 1e3:.3f} ms" for k, (w, c) in parts.items()))
    if a.tolerances:
        print("paper unipennate WW at other tolerances (median wall, evaluations, largest error over the "
              "output times against rtol = 1e-12):")
        for rtol, atol, med, nfev, da, dx in tolerances(a.runs):
            print(f"  rtol {rtol:g}, atol {atol:g}: {med * 1e3:.2f} ms, {nfev} evaluations, "
                  f"alpha {da:.1e} deg, x {dx:.1e} (relative)")
        if a.sweep:
            print(f"the sweep's {a.sweep} parameter sets at the same tolerances (evaluations in all; "
                  "error against rtol = 1e-12, median / 99th percentile / largest over the sets):")
            for rtol, atol, nfev, da, dx in sweep_tolerances(a.sweep):
                print(f"  rtol {rtol:g}, atol {atol:g}: {nfev} evaluations, alpha "
                      f"{' / '.join(f'{v:.1e}' for v in da)} deg, x {' / '.join(f'{v:.1e}' for v in dx)}")
    if a.naive:
        tn, xn = naive_case()
        print(f"naive solve_ivp with a root solve inside the rhs: {tn * 1e3:.0f} ms (x(1 s) = {xn:.5f} m)")


if __name__ == "__main__":
    main()
