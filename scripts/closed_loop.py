"""Closed loop on phantoms: simulate a model, render its motion as a cine, compare the model with it.

1. Simulate the unipennate WW model (Table 1 mechanics; the paper's step loads P = 50 N,
   F_ext = 10 N) at alpha_p0 = 15 deg and, by default, thickness tt = 35 mm imaged at
   0.1 mm/px (350 px), so l0 = tt / sin(alpha_p0) = 135.2 mm and the pennation goes
   15 -> 21.0 deg: the geometry in which both targets below hold at once. --thickness-mm 20
   gives the small image-sized muscle (15 -> 29.4 deg, 200 px); --paper-geometry the paper's
   own l0 = 0.3429 m (tt = 88.7 mm at 0.25 mm/px, pennation 15 -> 16.92 deg, Table 2).
2. Render its pennation and thickness trajectory as a phantom cine (ImageJ TIFF stack that
   records its frame interval and mm per pixel).
3. Measure every frame, start the model from frame 0 with the *measured* initial conditions and
   the model's own loads (``alpha_p0`` settled on the first --init-frames frames, default 6 =
   0.1 s at 50 fps; 1 takes frame 0 alone), and print how far prediction and measurement are apart; estimate the
   step P from the measured motion (problem 1) and fit it (least squares).

Targets (issue 6), both in the same run: predicted and measured pennation within 0.5 deg over the
loop; the estimated step P within 5 % of the P that made the motion.

Run: ``.venv/bin/python scripts/closed_loop.py [--seeds N] [--thickness-mm 35] [--mm-per-px 0.1]
[--fps 50] [--noise 0.3] [--no-fit] [--out-dir DIR]``
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
import tifffile

from pennaview.coupling import compare, estimate_force, fit, measure_series
from pennaview.models import Problem, build_model, simulate
from pennaview.phantom import phantom_frames


def render_loop(path: Path, *, alpha_deg: np.ndarray, thickness_px: np.ndarray, fps_hz: float,
                mm_per_px: float, noise: float, seed: int) -> None:
    """Write the phantom cine of a pennation/thickness trajectory as an ImageJ TIFF stack."""
    frames = [np.clip(ph.pixels * 255.0 + 0.5, 0, 255).astype(np.uint8)
              for ph in phantom_frames(list(alpha_deg), thickness_px=list(thickness_px),
                                       noise=noise, seed=seed)]
    path.parent.mkdir(parents=True, exist_ok=True)
    tifffile.imwrite(path, np.stack(frames), imagej=True,
                     resolution=(1.0 / mm_per_px, 1.0 / mm_per_px),
                     metadata={"unit": "mm", "finterval": 1.0 / fps_hz, "axes": "TYX"})


def run_once(a, seed: int, *, verbose: bool) -> dict:
    """One closed loop; returns its figures (and prints the details when ``verbose``)."""
    say = print if verbose else (lambda *_: None)
    out_dir = a.out_dir if verbose else a.out_dir / f"seed{seed}"
    tt_m = a.thickness_mm * 1e-3
    truth_model = build_model("ww-uni", alpha0_deg=a.alpha0, tt_m=tt_m)  # l0 = tt / sin(alpha_p0)
    l0_m = truth_model.l0_m
    n = int(round(a.t_end * a.fps)) + 1
    t = np.arange(n) / a.fps
    sim = simulate(truth_model, problem=Problem.DISPLACEMENT, p_n=a.p, f_ext_n=a.fext, t_eval_s=t,
                   t_end_s=float(t[-1]))
    alpha_true = np.degrees(sim.alpha_rad[0])
    thick_px = np.full(n, a.thickness_mm / a.mm_per_px)  # the model's thickness is constant
    stack = out_dir / "closed_loop.tif"
    t0 = time.perf_counter()
    render_loop(stack, alpha_deg=alpha_true, thickness_px=thick_px, fps_hz=a.fps,
                mm_per_px=a.mm_per_px, noise=a.noise, seed=seed)
    t_render = time.perf_counter() - t0
    say(f"truth: ww-uni Table 1, alpha_p0 {a.alpha0} deg, tt {tt_m * 1e3:.1f} mm, l0 {l0_m * 1e3:.2f} mm, "
        f"P {a.p} N, F_ext {a.fext} N; pennation {alpha_true[0]:.2f} -> {alpha_true[-1]:.2f} deg")
    say(f"cine:  {stack} ({n} frames, {a.fps:g} fps, {a.mm_per_px} mm/px, noise {a.noise}, seed {seed}), "
        f"rendered in {t_render:.1f} s")

    t0 = time.perf_counter()
    series = measure_series(stack, tracked=not a.raw)
    t_meas = time.perf_counter() - t0
    meas_err = np.degrees(series.pennation_rad) - alpha_true
    th_err = series.thickness_m * 1e3 - a.thickness_mm
    say(f"measurement ({'tracked' if not a.raw else 'raw'}, {t_meas:.1f} s): pennation error vs truth "
        f"mean {np.nanmean(meas_err):+.3f}, MAE {np.nanmean(np.abs(meas_err)):.3f}, "
        f"max |err| {np.nanmax(np.abs(meas_err)):.3f} deg; thickness error mean {np.nanmean(th_err):+.3f} mm")

    c = compare(series, model="ww-uni", p_n=a.p, f_ext_n=a.fext, initial_frames=a.init_frames)
    ic = c.initial[0]
    say(f"initial from frames 0..{a.init_frames - 1}: alpha_p0 {ic.alpha_p0_deg:.3f} deg, tt {ic.tt_m * 1e3:.3f} mm, "
        f"l0 {ic.l0_m * 1e3:.2f} mm (measured fascicle length {ic.fascicle_length_measured_m * 1e3:.2f} mm)")
    pred_err = np.degrees(c.parts[0].pennation_predicted_rad) - alpha_true
    say(f"prediction vs truth (initial-condition error carried forward): mean {np.nanmean(pred_err):+.3f}, "
        f"max |err| {np.nanmax(np.abs(pred_err)):.3f} deg")
    ok = c.pennation_max_abs_diff_deg <= 0.5
    say(f"compare: pennation MAE {c.pennation_mae_deg:.3f} deg, max |diff| "
        f"{c.pennation_max_abs_diff_deg:.3f} deg over {n} frames  [target <= 0.5: {'PASS' if ok else 'FAIL'}]")
    f = estimate_force(series, f_ext_n=a.fext)
    err = 100 * (f.step_force_n - a.p) / a.p
    say(f"estimate-force: step P {f.step_force_n:.2f} N ({err:+.2f} % of {a.p} N)  "
        f"[target within 5 %: {'PASS' if abs(err) <= 5 else 'FAIL'}]; thickness up to "
        f"{f.thickness_max_abs_deviation_pct:.2f} % off tt")
    r = None if a.no_fit else fit(series, p_n=0.6 * a.p, f_ext_n=a.fext)
    if r is not None:
        say(f"fit (start {0.6 * a.p:g} N): P {r.p_n:.2f} N ({100 * (r.p_n - a.p) / a.p:+.2f} %), sd {r.p_sd_n:.2f} N, "
        f"residual RMS {r.residual_rms_deg:.3f} deg (start {r.initial_residual_rms_deg:.3f}), nfev {r.nfev}")
    both = ok and abs(err) <= 5
    say(f"both targets in this run: {'PASS' if both else 'FAIL'}")
    say("CLI:   .venv/bin/pennaview compare " + str(stack) + f" --model ww-uni --p {a.p:g} --fext {a.fext:g} "
        f"--init-frames {a.init_frames} --estimate-force --out {out_dir / 'closed_loop.csv'} --plot {out_dir / 'closed_loop.png'} --json")
    return {"seed": seed, "meas_mae": float(np.nanmean(np.abs(meas_err))),
            "alpha0_err": float(ic.alpha_p0_deg - a.alpha0), "mae": c.pennation_mae_deg,
            "max": c.pennation_max_abs_diff_deg, "p_err": err,
            "fit_err": float("nan") if r is None else 100 * (r.p_n - a.p) / a.p,
            "swing": float(alpha_true[-1] - alpha_true[0])}


def _pct(v: float) -> str:
    return "n/a" if not math.isfinite(v) else f"{v:+8.2f}%"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out-dir", type=Path, default=Path("/tmp/pennaview-closed-loop"))
    ap.add_argument("--fps", type=float, default=50.0)
    ap.add_argument("--t-end", type=float, default=1.0)
    ap.add_argument("--mm-per-px", type=float, default=0.1)
    ap.add_argument("--alpha0", type=float, default=15.0)
    ap.add_argument("--thickness-mm", type=float, default=35.0)
    ap.add_argument("--p", type=float, default=50.0)
    ap.add_argument("--fext", type=float, default=10.0)
    ap.add_argument("--noise", type=float, default=0.3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--seeds", type=int, default=1, help="run seeds seed..seed+N-1 and print a table")
    ap.add_argument("--raw", action="store_true", help="single-frame values instead of tracked")
    ap.add_argument("--init-frames", type=int, default=6,
                    help="frames from the start that set alpha_p0 under the given loads (1: frame 0 alone)")
    ap.add_argument("--no-fit", action="store_true", help="skip the least-squares fit of P (faster)")
    ap.add_argument("--paper-geometry", action="store_true",
                    help="the paper's own l0 = 0.3429 m (tt = l0 sin(alpha_p0) = 88.7 mm at 15 deg) "
                    "imaged at 0.25 mm/px: pennation 15 -> 16.92 deg as in Table 2")
    a = ap.parse_args()
    if a.paper_geometry:
        a.thickness_mm = 342.9 * math.sin(math.radians(a.alpha0))
        a.mm_per_px = 0.25
    if a.seeds <= 1:
        run_once(a, a.seed, verbose=True)
        return
    rows = [run_once(a, s, verbose=False) for s in range(a.seed, a.seed + a.seeds)]
    print(f"tt {a.thickness_mm:.1f} mm = {a.thickness_mm / a.mm_per_px:.0f} px at {a.mm_per_px} mm/px, "
          f"pennation {a.alpha0:g} -> {a.alpha0 + rows[0]['swing']:.2f} deg, {a.fps:g} fps, noise {a.noise}, "
          f"P {a.p} N, F_ext {a.fext} N ({'raw' if a.raw else 'tracked'}), init frames {a.init_frames}")
    print("seed  meas MAE  alpha0 err  compare MAE  compare max  est. P err  fit P err  both")
    for r in rows:
        both = r["max"] <= 0.5 and abs(r["p_err"]) <= 5
        print(f"{r['seed']:>4}  {r['meas_mae']:8.3f}  {r['alpha0_err']:+10.3f}  {r['mae']:11.3f}  "
              f"{r['max']:11.3f}  {r['p_err']:+9.2f}%  {_pct(r['fit_err']):>9}  {'yes' if both else 'no'}")
    mx = np.array([r["max"] for r in rows])
    pe = np.abs([r["p_err"] for r in rows])
    both = (mx <= 0.5) & (pe <= 5)
    print(f"compare max |diff| <= 0.5 deg: {int((mx <= 0.5).sum())}/{len(rows)} (worst {mx.max():.3f}); "
          f"|est. P err| <= 5 %: {int((pe <= 5).sum())}/{len(rows)} (worst {pe.max():.2f} %); "
          f"both in the same run: {int(both.sum())}/{len(rows)}")


if __name__ == "__main__":
    main()
