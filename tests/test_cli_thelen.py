"""``thelen`` at the command line: simulate (also from an image) and compare; the paper
model's warnings on stderr."""

from __future__ import annotations

import csv
import json

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from pennaview.cli import app
from pennaview.phantom import make_phantom, phantom_frames
from writers import error_line, to_u8, write_tiff_stack

runner = CliRunner()


def _invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_simulate_thelen_json_and_csv(tmp_path):
    out = tmp_path / "th.csv"
    res = _invoke("simulate", "thelen", "--excitation", "0.3", "--fext", "20", "--json", "--out", out)
    assert res.exit_code == 0, res.output
    s = json.loads(res.stdout)
    assert s["params"]["excitation"] == 0.3 and s["params"]["p_n"] is None
    assert s["status"] == "ok" and s["nfev"] > 0
    # massless insertion: the tendon carries the load; activation reached the excitation
    assert s["final"]["tendon_force_n"] == pytest.approx(20.0, rel=1e-9)
    assert s["final"]["activation"] == pytest.approx(0.3, abs=1e-6)
    with open(out, newline="") as f:
        head = next(csv.reader(f))
    assert {"activation", "excitation", "tendon_force_n", "fibre_length_m"} <= set(head)


def test_simulate_thelen_excitation_csv_and_bad_input(tmp_path):
    p = tmp_path / "u.csv"
    p.write_text("time_s,u\n0,0.05\n0.5,0.4\n1,0.4\n")
    res = _invoke("simulate", "thelen", "--excitation-csv", p, "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["final"]["excitation"] == pytest.approx(0.4)
    for args, needle in [(["thelen", "--excitation", "1.5"], "--excitation"),
                         (["ww-uni", "--excitation", "0.2"], "thelen model only")]:
        res = _invoke("simulate", *args)
        assert res.exit_code == 2 and res.stderr.startswith("error:") and needle in res.stderr


def test_hill_zajac_warnings_reach_stderr():
    res = _invoke("simulate", "hill-zajac", "--json")
    assert res.exit_code == 0
    s = json.loads(res.stdout)
    assert any(w.startswith("eq. (8)") for w in s["warnings"])
    assert "warning: eq. (7)" in res.stderr


def test_thelen_from_an_image_and_compared_with_a_loop(tmp_path):
    still = tmp_path / "still.png"
    cv2.imwrite(str(still), to_u8(make_phantom(fascicle_angle_deg=18.0, thickness_px=200.0, seed=3).pixels))
    res = _invoke("simulate", "thelen", "--from-image", still, "--mm-per-px", "0.1", "--json")
    assert res.exit_code == 0, res.output
    s = json.loads(res.stdout)
    ini = s["params"]["from_image"]["initial"]
    # the image's fibre is the optimal fibre: the run starts at its pennation
    assert s["params"]["alpha0_deg"][0] == pytest.approx(ini["alpha_p0_deg"], abs=1e-3)
    frames = [to_u8(ph.pixels) for ph in phantom_frames(np.linspace(16.0, 21.0, 6), thickness_px=200.0, seed=2)]
    loop = write_tiff_stack(tmp_path / "loop.tif", frames, interval_s=0.1, mm_per_px=0.1)
    res = _invoke("compare", loop, "--model", "thelen", "--excitation", "0.1", "--out", tmp_path / "c.csv",
                  "--json")
    assert res.exit_code == 0, res.output
    c = json.loads(res.stdout)
    assert c["model"] == "thelen" and c["p_n"] == 0.1
    assert c["pennation_mae_deg"] is not None and c["pennation_mae_deg"] < 20
    res = _invoke("compare", loop, "--model", "thelen", "--fit", "--out", tmp_path / "c.csv")
    assert res.exit_code == 2 and "thelen" in res.stderr


@pytest.mark.parametrize("fext", ["0", "-5"])
def test_a_thelen_muscle_with_no_load_to_hold_it_is_one_error_line(fext):
    """With F_ext <= 0 the tendon goes slack and the fibre shortens off its force-length curve,
    where no velocity follows: one error line, exit status 2, not a ZeroDivisionError."""
    res = runner.invoke(app, ["simulate", "thelen", "--fext", fext])
    assert res.exit_code == 2
    line = error_line(res)
    assert line.startswith("error: the integration produced non-finite values") and "thelen" in line


def test_a_pennation_beyond_thelens_maximum_is_named_as_the_option():
    # it named the library's fields (`max_pennation_rad` must exceed `alpha_opt_rad`)
    res = runner.invoke(app, ["simulate", "thelen", "--alpha0", "84.5"])
    assert res.exit_code == 2
    line = error_line(res)
    assert line.startswith("error: `--alpha0` must be below") and "84.26 deg" in line and "84.50 deg" in line
