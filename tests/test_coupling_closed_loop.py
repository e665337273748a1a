"""The closed loop on phantoms, through the command line.

A unipennate WW model (Table 1 mechanics, the paper's step loads P = 50 N, F_ext = 10 N) is
simulated, its pennation and (constant) thickness trajectory rendered as a phantom cine (an
ImageJ TIFF stack that records its frame interval and mm/px), and ``pennaview compare`` is run
on that stack with the model's own loads. Everything the comparison knows about the model's
geometry comes from measuring the first frame.

The issue's target is both at once, in the same run: predicted and measured pennation within
0.5 deg over the loop, and ``--estimate-force`` recovering the step P within 5 %. They pull in
opposite directions (see docs/coupling.md): the prediction carries the first frame's measurement
error, amplified by a large pennation change, while the force needs the change to be large
against the measurement's error. They meet in a muscle 35 mm thick imaged at 0.1 mm/px (350 px
in the phantom's 480-row frame; pennation 15 -> 21.0 deg), measured with the measurement's
defaults on a phantom at its default speckle (noise 0.3), with the model's initial pennation
settled on the first 6 frames (0.1 s) under the given loads (``--init-frames 6``) rather than
taken from the first frame alone. Two more geometries show each target alone (first frame only):

- the paper's own length l0 = 0.3429 m (tt = 88.7 mm): pennation 15 -> 16.9 deg. The model's
  prediction carries the first frame's measurement error about 1:1, so prediction and
  measurement agree within 0.5 deg; but a 1.9 deg excursion leaves the force estimate exposed
  to the measurement's 0.1-0.2 deg errors.
- image-sized tt = 20 mm (l0 = 77.3 mm): pennation 15 -> 29.4 deg. The force is well
  determined (within 5 %), but the large excursion multiplies the first frame's error about
  four-fold in the prediction.
"""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from pennaview.cli import app
from pennaview.models import Problem, UnipennateWW, simulate
from pennaview.phantom import phantom_frames
from writers import to_u8, write_tiff_stack

P_N, F_EXT_N, ALPHA0_DEG = 50.0, 10.0, 15.0


#: The speckle strength of every phantom here: the phantom's default, not a cleaned-up image.
NOISE = 0.3


def render_model_cine(path, *, tt_mm, mm_per_px, fps_hz, seed=0, t_end_s=1.0):
    """Simulate WW-uni and write its motion as a phantom TIFF stack; return the true pennation."""
    tt_m = tt_mm * 1e-3
    model = UnipennateWW.table1(alpha_p0_deg=ALPHA0_DEG, l0_m=tt_m / math.sin(math.radians(ALPHA0_DEG)))
    t = np.arange(int(round(t_end_s * fps_hz)) + 1) / fps_hz
    r = simulate(model, problem=Problem.DISPLACEMENT, p_n=P_N, f_ext_n=F_EXT_N, t_eval_s=t, t_end_s=float(t[-1]))
    alpha = np.degrees(r.alpha_rad[0])
    frames = [to_u8(ph.pixels)
              for ph in phantom_frames(list(alpha), thickness_px=tt_mm / mm_per_px, noise=NOISE, seed=seed)]
    write_tiff_stack(path, frames, interval_s=1.0 / fps_hz, mm_per_px=mm_per_px)
    return t, alpha


def _run(stack, out, *extra):
    res = CliRunner().invoke(app, ["compare", str(stack), "--model", "ww-uni", "--p", str(P_N),
                                   "--fext", str(F_EXT_N), "--out", str(out), "--json", *extra])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def _rows(out):
    with open(out, newline="") as f:
        return list(csv.DictReader(f))


def test_closed_loop_meets_both_targets_in_one_run(tmp_path):
    stack = tmp_path / "mid.tif"
    t, alpha = render_model_cine(stack, tt_mm=35.0, mm_per_px=0.1, fps_hz=50.0)
    assert 5.0 < alpha[-1] - alpha[0] < 8.0  # the geometry stated above: 15 -> 21.0 deg
    s = _run(stack, tmp_path / "mid.csv", "--estimate-force", "--init-frames", "6")
    # the model's own loads; its geometry comes from the measurement alone (tt from frame 0,
    # alpha_p0 from frames 0-5)
    assert s["predicted_with"] == "given" and s["p_n"] == P_N and s["f_ext_n"] == F_EXT_N
    assert s["from_frame"] == 0 and s["initial_frames"] == 6 and s["frames"] == t.size
    tt_m = s["initial"]["tt_m"]
    assert tt_m == pytest.approx(0.035, rel=0.01)
    assert s["initial"]["l0_m"] == pytest.approx(tt_m / math.sin(math.radians(s["initial"]["alpha_p0_deg"])),
                                                 rel=1e-5)
    # both targets, same run
    assert s["pennation_max_abs_diff_deg"] <= 0.5
    assert s["estimated_step_force_n"] == pytest.approx(P_N, rel=0.05)
    rows = _rows(tmp_path / "mid.csv")
    assert len(rows) == t.size
    diffs = np.array([float(r["pennation_diff_deg"]) for r in rows])
    assert np.max(np.abs(diffs)) == pytest.approx(s["pennation_max_abs_diff_deg"], abs=1e-3)
    # the prediction follows the true motion too (not just a measurement that drifted with it)
    pred = np.array([float(r["pennation_predicted_deg"]) for r in rows])
    assert np.max(np.abs(pred - alpha)) <= 0.5
    forces = np.array([float(r["force_estimated_n"]) for r in rows])
    assert np.median(forces[1:]) == pytest.approx(s["estimated_step_force_n"], abs=1e-2)


def test_closed_loop_paper_geometry_prediction_follows_measurement(tmp_path):
    stack = tmp_path / "paper.tif"
    t, alpha = render_model_cine(stack, tt_mm=342.9 * math.sin(math.radians(ALPHA0_DEG)),
                                 mm_per_px=0.25, fps_hz=25.0)
    s = _run(stack, tmp_path / "paper.csv", "--estimate-force")
    assert s["frames"] == t.size and s["mm_per_px"] == pytest.approx(0.25)
    assert s["initial"]["alpha_p0_deg"] == pytest.approx(ALPHA0_DEG, abs=0.3)
    assert s["initial"]["l0_m"] == pytest.approx(0.3429, rel=0.03)
    # the target: predicted and measured pennation within 0.5 deg over the whole loop
    assert s["pennation_max_abs_diff_deg"] <= 0.5
    rows = _rows(tmp_path / "paper.csv")
    diffs = [abs(float(r["pennation_diff_deg"])) for r in rows]
    assert max(diffs) == pytest.approx(s["pennation_max_abs_diff_deg"], abs=1e-3)
    assert float(rows[-1]["pennation_predicted_deg"]) == pytest.approx(alpha[-1], abs=0.5)
    # the force is exposed to measurement error here (a 1.9 deg excursion): loosely right
    assert s["estimated_step_force_n"] == pytest.approx(P_N, rel=0.10)


def test_closed_loop_image_geometry_force_is_recovered(tmp_path):
    stack = tmp_path / "image.tif"
    t, alpha = render_model_cine(stack, tt_mm=20.0, mm_per_px=0.1, fps_hz=50.0)
    assert alpha[-1] - alpha[0] > 10.0
    s = _run(stack, tmp_path / "image.csv", "--estimate-force", "--fit")
    # the target: --estimate-force recovers the step P within 5 %
    assert s["estimated_step_force_n"] == pytest.approx(P_N, rel=0.05)
    assert s["fitted"]["p_n"] == pytest.approx(P_N, rel=0.05)
    assert s["fitted"]["residual_rms_deg"] < 0.5
    assert s["thickness_max_abs_deviation_pct"] < 5.0  # the phantom keeps the thickness
    # the given loads: the first frame's error is amplified by the large excursion
    assert s["given_loads_pennation_mae_deg"] < 1.5
    rows = _rows(tmp_path / "image.csv")
    forces = np.array([float(r["force_estimated_n"]) for r in rows])
    assert np.median(forces[1:]) == pytest.approx(s["estimated_step_force_n"], abs=1e-2)
