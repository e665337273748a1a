"""pennaview's ``thelen`` model against OpenSim's own ``Thelen2003Muscle`` (writes the reference).

    pip install opensim          # OpenSim 4.6 from PyPI; optional, never needed by the tests
    python scripts/crosscheck_opensim.py [--out tests/data/opensim_thelen.json]

Builds one OpenSim model, a ``Thelen2003Muscle`` (OpenSim 4.6 defaults) from the ground to a
block on a slider whose coordinate is the musculotendon length, with the parameters of
``Thelen2003.table1()``, and records from OpenSim:

1. the curves and the equilibrium fibre velocity at a grid of states (activation, fibre
   length, musculotendon length): ``f_L``, ``f_PE``, ``f_SE``, normalised fibre velocity,
   pennation;
2. the static equilibrium (``equilibrateMuscles``) over a grid of activations and
   musculotendon lengths: fibre length and tendon force;
3. 1 s isometric forward runs (the coordinate locked at ``l_MT0``) driven by an excitation
   (a step from the initial activation, and a sine), integrated at accuracy 1e-10: tendon
   force and pennation every 5 ms.

The numbers go to a small JSON file that ``tests/test_models_thelen.py`` compares pennaview
with (curves to 1e-9 F_max, equilibrium to 1e-4, forward runs to 0.5 % F_max RMS and 0.05 deg),
and the script prints the comparison table of ``docs/models.md``; ``--plot`` also draws its
figure (needs matplotlib).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from pennaview.models import Function, Problem, Thelen2003, fibre_state, simulate, static_equilibrium

OUT = Path(__file__).resolve().parents[1] / "tests" / "data" / "opensim_thelen.json"

#: Excitations of the forward runs: name -> (OpenSim function maker, pennaview callable).
A0 = 0.05
FORWARD = {
    "step_0.6": dict(kind="constant", value=0.6),
    "sine_0.35+0.25sin(2pi 3t)": dict(kind="sine", amplitude=0.25, omega=2 * math.pi * 3.0,
                                      phase=0.0, offset=0.35),
}


def excitation(spec):
    """The pennaview excitation for a FORWARD entry."""
    if spec["kind"] == "constant":
        return float(spec["value"])
    a, w, p, o = spec["amplitude"], spec["omega"], spec["phase"], spec["offset"]
    return Function(lambda t: a * math.sin(w * t + p) + o,
                    derivatives=(lambda t: a * w * math.cos(w * t + p),))


def opensim_model(osim, m: Thelen2003, spec=None):
    model = osim.Model()
    model.setGravity(osim.Vec3(0, 0, 0))
    body = osim.Body("block", 1.0, osim.Vec3(0), osim.Inertia(1e-3, 1e-3, 1e-3))
    model.addBody(body)
    joint = osim.SliderJoint("slider", model.getGround(), osim.Vec3(0), osim.Vec3(0),
                             body, osim.Vec3(0), osim.Vec3(0))
    coord = joint.updCoordinate()
    coord.setName("l_mt")
    coord.setDefaultValue(m.lmt0_m)
    coord.setDefaultLocked(True)
    model.addJoint(joint)
    mus = osim.Thelen2003Muscle("muscle", m.F_max_n, m.l_opt_m, m.l_slack_m, m.alpha_opt_rad)
    mus.addNewPathPoint("origin", model.updGround(), osim.Vec3(0, 0, 0))
    mus.addNewPathPoint("insertion", body, osim.Vec3(0, 0, 0))
    mus.setDefaultActivation(A0)
    model.addForce(mus)
    if spec is not None:
        ctrl = osim.PrescribedController()
        ctrl.addActuator(mus)
        if spec["kind"] == "constant":
            f = osim.Constant(spec["value"])
        else:
            f = osim.Sine(spec["amplitude"], spec["omega"], spec["phase"], spec["offset"])
        ctrl.prescribeControlForActuator("muscle", f)
        model.addController(ctrl)
    state = model.initSystem()
    return model, mus, coord, state


def opensim_defaults(osim) -> dict:
    d = osim.Thelen2003Muscle()
    names = ("FmaxTendonStrain", "FmaxMuscleStrain", "KshapeActive", "KshapePassive", "Af",
             "Flen", "fv_linear_extrap_threshold", "max_contraction_velocity",
             "activation_time_constant", "deactivation_time_constant", "minimum_activation",
             "maximum_pennation_angle")
    return {n: float(d.getPropertyByName(n).toString()) for n in names}


def run_opensim(out_path: Path) -> dict:
    import opensim as osim

    osim.Logger.removeFileSink()  # no opensim.log in the working directory
    osim.Logger.setLevelString("warn")  # no per-integration report
    m = Thelen2003.table1()
    ref = {"opensim_version": osim.GetVersion(), "opensim_defaults": opensim_defaults(osim),
           "params": {"F_max_n": m.F_max_n, "l_opt_m": m.l_opt_m, "l_slack_m": m.l_slack_m,
                      "alpha_opt_rad": m.alpha_opt_rad, "l_mt0_m": m.lmt0_m, "a0": A0}}

    # 1. curves at a grid of states
    model, mus, coord, s = opensim_model(osim, m)
    coord.setLocked(s, False)
    states = []
    for a in (0.05, 0.3, 1.0):
        for ln in (0.6, 0.9, 1.0, 1.2, 1.45):
            lm = ln * m.l_opt_m
            cos_a = math.sqrt(1.0 - (m.height_m / lm) ** 2)
            for eps in (-0.01, 0.005, 0.02, 0.04, 0.06):
                lmt = m.l_slack_m * (1.0 + eps) + lm * cos_a
                coord.setValue(s, lmt)
                mus.setActivation(s, a)
                mus.setFiberLength(s, lm)
                model.realizeDynamics(s)
                states.append({
                    "activation": a, "fibre_length_m": lm, "musculotendon_length_m": lmt,
                    "active_fl": mus.getActiveForceLengthMultiplier(s),
                    "passive_fl": mus.getPassiveForceMultiplier(s),
                    "tendon": mus.getTendonForce(s) / m.F_max_n,
                    "norm_fibre_velocity": mus.getNormalizedFiberVelocity(s),
                    "pennation_rad": mus.getPennationAngle(s)})
    ref["states"] = states

    # 2. static equilibrium grid
    eq = []
    for a in (0.05, 0.25, 0.5, 1.0):
        for lmt in (0.31, 0.325, 0.3377, 0.35, 0.36):
            coord.setValue(s, lmt)
            mus.setActivation(s, a)
            model.equilibrateMuscles(s)
            model.realizeDynamics(s)
            eq.append({"activation": a, "musculotendon_length_m": lmt,
                       "fibre_length_m": mus.getFiberLength(s),
                       "tendon_force_n": mus.getTendonForce(s)})
    ref["equilibrium"] = eq

    # 3. forward runs, isometric at l_MT0
    t = np.linspace(0.0, 1.0, 201)
    fwd = {}
    for name, spec in FORWARD.items():
        model, mus, coord, s = opensim_model(osim, m, spec)
        mus.setActivation(s, A0)
        model.equilibrateMuscles(s)
        mgr = osim.Manager(model)
        mgr.setIntegratorAccuracy(1e-10)
        s.setTime(0.0)
        mgr.initialize(s)
        ft, pen, lm = [], [], []
        for tk in t:
            if tk > 0:
                s = mgr.integrate(float(tk))
            model.realizeDynamics(s)
            ft.append(mus.getTendonForce(s))
            pen.append(mus.getPennationAngle(s))
            lm.append(mus.getFiberLength(s))
        fwd[name] = {"spec": spec, "t_s": t.tolist(), "tendon_force_n": ft, "pennation_rad": pen,
                     "fibre_length_m": lm}
    ref["forward"] = fwd
    out_path.parent.mkdir(parents=True, exist_ok=True)
    out_path.write_text(json.dumps(ref, separators=(",", ":")) + "\n")
    return ref


def compare(ref: dict) -> dict:
    """pennaview beside the reference: the largest differences of each check."""
    p = ref["params"]
    m = Thelen2003(F_max_n=p["F_max_n"], l_opt_m=p["l_opt_m"], l_slack_m=p["l_slack_m"],
                   alpha_opt_rad=p["alpha_opt_rad"], l_mt0_m=p["l_mt0_m"], a0=p["a0"])
    st = ref["states"]
    ours = fibre_state(m, activation=[r["activation"] for r in st],
                       fibre_length_m=[r["fibre_length_m"] for r in st],
                       musculotendon_length_m=[r["musculotendon_length_m"] for r in st])
    rows = {}
    for k in ("active_fl", "passive_fl", "tendon", "norm_fibre_velocity", "pennation_rad"):
        rows[k] = float(np.max(np.abs(ours[k] - np.array([r[k] for r in st]))))
    eq = ref["equilibrium"]
    dl, df = [], []
    for r in eq:
        e = static_equilibrium(m, activation=r["activation"], l_mt_m=r["musculotendon_length_m"])
        dl.append(abs(e["fibre_length_m"] - r["fibre_length_m"]) / m.l_opt_m)
        df.append(abs(e["tendon_force_n"] - r["tendon_force_n"]) / m.F_max_n)
    rows["equilibrium_fibre_length_per_lopt"] = max(dl)
    rows["equilibrium_tendon_force_per_fmax"] = max(df)
    for name, f in ref["forward"].items():
        t = np.array(f["t_s"])
        r = simulate(m, problem=Problem.EXTERNAL_FORCE, x_m=0.0, excitation=excitation(f["spec"]),
                     t_eval_s=t, t_end_s=float(t[-1]), rtol=1e-9, atol=1e-12)
        dft = r.extra["tendon_force_n"] - np.array(f["tendon_force_n"])
        rows[f"forward {name}: tendon force RMS per fmax"] = float(np.sqrt(np.mean(dft ** 2)) / m.F_max_n)
        rows[f"forward {name}: pennation max deg"] = float(np.max(np.abs(
            np.degrees(r.alpha_rad[0] - np.array(f["pennation_rad"])))))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--compare-only", action="store_true", help="Compare with an existing --out file.")
    ap.add_argument("--plot", type=Path, default=None, help="Figure of the forward runs.")
    a = ap.parse_args()
    ref = json.loads(a.out.read_text()) if a.compare_only else run_opensim(a.out)
    print(f"OpenSim {ref['opensim_version']} Thelen2003Muscle defaults: {ref['opensim_defaults']}")
    print("| check | largest difference |\n| --- | --- |")
    for k, v in compare(ref).items():
        print(f"| {k} | {v:.3g} |")
    if a.plot is not None:
        plot(ref, a.plot)


def plot(ref: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = ref["params"]
    m = Thelen2003(F_max_n=p["F_max_n"], l_opt_m=p["l_opt_m"], l_slack_m=p["l_slack_m"],
                   alpha_opt_rad=p["alpha_opt_rad"], l_mt0_m=p["l_mt0_m"], a0=p["a0"])
    fig, ax = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for name, f in ref["forward"].items():
        t = np.array(f["t_s"])
        r = simulate(m, problem=Problem.EXTERNAL_FORCE, x_m=0.0, excitation=excitation(f["spec"]),
                     t_eval_s=t, t_end_s=float(t[-1]), rtol=1e-9, atol=1e-12)
        line, = ax[0].plot(t, f["tendon_force_n"], lw=3, alpha=0.35, label=f"OpenSim, {name}")
        ax[0].plot(t, r.extra["tendon_force_n"], "--", color=line.get_color(), label=f"pennaview, {name}")
        ax[1].plot(t, np.degrees(f["pennation_rad"]), lw=3, alpha=0.35, color=line.get_color())
        ax[1].plot(t, np.degrees(r.alpha_rad[0]), "--", color=line.get_color())
    ax[0].set_ylabel("tendon force, N")
    ax[1].set_ylabel("pennation, deg")
    ax[1].set_xlabel("time, s")
    ax[0].legend(fontsize=7)
    ax[0].set_title("Thelen2003Muscle, isometric at l_MT0: OpenSim 4.6 (thick) and pennaview (dashed)",
                    fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
