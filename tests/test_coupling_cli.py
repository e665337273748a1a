"""``pennaview compare`` and ``pennaview simulate --from-image`` through the command line:
the CSV and JSON contract, bad input, a bipennate run, and the real vl-ge-logiq series."""

from __future__ import annotations

import csv
import json
import math
import shutil

import cv2
import numpy as np
import pytest
import tifffile
from typer.testing import CliRunner

from pennaview.cli import app
from pennaview.cli.compare import CSV_COLUMNS, RIGHT_PART_COLUMNS
from pennaview.measurement.result import Rise
from pennaview.phantom import phantom_frames
from writers import to_u8, write_avi, write_tiff_stack

CONTRACT = ("frame,time_s,pennation_measured_deg,pennation_predicted_deg,pennation_diff_deg,"
            "fascicle_length_measured_mm,fascicle_length_predicted_mm,thickness_measured_mm,"
            "thickness_model_mm").split(",")


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    """Six frames, pennation rising 16 -> 21 deg, thickness 200 px; 10 fps; 0.1 mm/px recorded."""
    d = tmp_path_factory.mktemp("cine")
    frames = [to_u8(ph.pixels) for ph in phantom_frames(np.linspace(16.0, 21.0, 6), thickness_px=200.0, seed=2)]
    return write_tiff_stack(d / "loop.tif", frames, interval_s=0.1, mm_per_px=0.1)


@pytest.fixture(scope="module")
def folder(tmp_path_factory, stack):
    """The same frames as a folder of PNGs: no timing and no scale of its own."""
    d = tmp_path_factory.mktemp("frames")
    for i, page in enumerate(tifffile.imread(stack)):
        cv2.imwrite(str(d / f"frame_{i}.png"), page)
    return d


def _invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def _read(path):
    with open(path, newline="") as f:
        r = csv.reader(f)
        head = next(r)
        return head, list(r)


def test_csv_columns_and_json_summary(stack, tmp_path):
    out = tmp_path / "c.csv"
    res = _invoke("compare", stack, "--model", "ww-uni", "--out", out, "--json")
    assert res.exit_code == 0, res.output
    s = json.loads(res.stdout)
    assert {"model", "initial", "pennation_mae_deg", "pennation_max_abs_diff_deg"} <= set(s)
    assert s["model"] == "ww-uni" and set(s["initial"]) == {"alpha_p0_deg", "l0_m", "tt_m"}
    assert "estimated_step_force_n" not in s and "fitted" not in s
    ini = s["initial"]
    assert ini["l0_m"] == pytest.approx(ini["tt_m"] / math.sin(math.radians(ini["alpha_p0_deg"])), rel=1e-5)
    head, rows = _read(out)
    assert head == CONTRACT + ["warning"] and tuple(CONTRACT) == CSV_COLUMNS
    assert len(rows) == 6
    assert [float(r[1]) for r in rows] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4, 0.5])
    first = dict(zip(head, rows[0]))
    assert float(first["pennation_measured_deg"]) == pytest.approx(ini["alpha_p0_deg"], abs=1e-3)
    assert float(first["thickness_model_mm"]) == pytest.approx(ini["tt_m"] * 1e3, abs=1e-3)
    assert float(first["fascicle_length_predicted_mm"]) == pytest.approx(ini["l0_m"] * 1e3, abs=1e-3)
    diffs = [float(dict(zip(head, r))["pennation_diff_deg"]) for r in rows]
    assert max(abs(d) for d in diffs) == pytest.approx(s["pennation_max_abs_diff_deg"], abs=1e-3)


def test_estimate_force_and_fit_columns_and_keys(stack, tmp_path):
    out = tmp_path / "f.csv"
    fig = tmp_path / "f.png"
    res = _invoke("compare", stack, "--model", "ww-uni", "--estimate-force", "--fit", "--out", out,
                  "--plot", fig, "--json")
    assert res.exit_code == 0, res.output
    s = json.loads(res.stdout)
    assert isinstance(s["estimated_step_force_n"], float)
    assert {"p_n", "f_ext_n", "residual_rms_deg"} <= set(s["fitted"])
    assert s["predicted_with"] == "fitted" and s["p_n"] == pytest.approx(s["fitted"]["p_n"], abs=1e-3)
    head, rows = _read(out)
    assert head == CONTRACT + ["force_estimated_n", "warning"]
    assert all(r[head.index("force_estimated_n")] != "" for r in rows)
    assert fig.stat().st_size > 10_000 and fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_human_output(stack, tmp_path):
    res = _invoke("compare", stack, "--model", "ww-uni", "--out", tmp_path / "h.csv")
    assert res.exit_code == 0, res.output
    assert "l0 = tt/sin(alpha_p0)" in res.stdout and "pennation" in res.stdout


def test_frame_folder_needs_a_scale_and_a_frame_rate(folder, tmp_path):
    out = tmp_path / "x.csv"
    res = _invoke("compare", folder, "--model", "ww-uni", "--fps", "10", "--out", out, "--quiet")
    assert res.exit_code == 2
    assert res.stderr.startswith("error:") and "--mm-per-px" in res.stderr
    assert "Traceback" not in res.output and not out.exists()
    res = _invoke("compare", folder, "--model", "ww-uni", "--mm-per-px", "0.1", "--out", out)
    assert res.exit_code == 2 and "--fps" in res.stderr
    res = _invoke("compare", folder, "--model", "ww-uni", "--mm-per-px", "0.1", "--fps", "10", "--out", out)
    assert res.exit_code == 0, res.output
    assert len(_read(out)[1]) == 6


@pytest.mark.parametrize("args, needle", [
    (["--model", "hill-zajac"], "driven by"),
    (["--model", "nope"], "must be one of"),
    (["--model", "ww-uni", "--from-frame", "99"], "--from-frame"),
    (["--model", "ww-uni", "--fit-fext"], "--fit"),
    (["--model", "ww-uni", "--mm-per-px", "-1"], "--mm-per-px"),
    (["--model", "ww-bi", "--roi", "0,0,560,480"], "two regions"),
    (["--model", "ww-uni", "--init-frames", "0"], "--init-frames"),
    (["--model", "ww-uni", "--init-frames", "3", "--fit"], "--init-frames"),
    (["--model", "ww-uni", "--init-frames", "6"], "`--init-frames`"),
    # thelen is compared under a given excitation: the option in conflict is named, not --model
    (["--model", "thelen", "--fit"], "Invalid value for '--fit': is for the ww-uni, ww-bi, bz-uni and bz-bi models"),
    (["--model", "thelen", "--estimate-force"], "Invalid value for '--estimate-force': is for the ww-uni model"),
    (["--model", "thelen", "--init-frames", "3"], "Invalid value for '--init-frames': is for the ww-uni, ww-bi"),
])
def test_bad_options_exit_2_with_one_line(stack, tmp_path, args, needle):
    res = _invoke("compare", stack, *args, "--out", tmp_path / "bad.csv", "--quiet")
    assert res.exit_code == 2, res.output
    assert res.stderr.startswith("error:") and needle in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_a_negative_internal_force_is_warned_in_the_summary(stack, tmp_path):
    res = _invoke("compare", stack, "--model", "ww-uni", "--p", "-10", "--out", tmp_path / "n.csv", "--json", "--quiet")
    assert res.exit_code == 0, res.output
    (w,) = [w for w in json.loads(res.stdout)["warnings"] if w.startswith("internal force P is negative")]
    assert w.endswith("give a `--p` of 0 or more")  # the option, not the library's `p_n`


def test_quiet_keeps_the_warnings(stack, tmp_path):
    """--quiet silences the progress only: an --fps the video overrides is still warned (as by cine)."""
    avi = write_avi(tmp_path / "loop.avi", list(tifffile.imread(stack)), fps=30.0)
    res = _invoke("compare", avi, "--model", "ww-uni", "--mm-per-px", "0.1", "--fps", "50",
                  "--out", tmp_path / "c.json", "--quiet")
    assert res.exit_code == 0, res.output
    assert res.stderr.splitlines() == ["warning: `--fps` 50 Hz ignored: the video records its own timing (30 Hz), "
                                       "which is used"]


def test_a_start_frame_past_the_end_fails_before_any_frame_is_measured(stack, tmp_path, monkeypatch):
    import pennaview.coupling

    def must_not_run(*a, **k):
        raise AssertionError("measured the loop before checking --from-frame")

    monkeypatch.setattr(pennaview.coupling, "measure_series", must_not_run)
    res = _invoke("compare", stack, "--model", "ww-uni", "--from-frame", "99", "--out", tmp_path / "x.csv")
    assert res.exit_code == 2 and "--from-frame" in res.stderr and "frames)" in res.stderr


def test_bipennate_compare_with_two_regions(tmp_path):
    """Two parts stacked in each frame (fascicles rising right above, left below)."""
    top = phantom_frames(np.linspace(15.0, 18.0, 5), shape=(300, 400), thickness_px=150.0, seed=4)
    bottom = phantom_frames(np.linspace(20.0, 24.0, 5), shape=(300, 400), thickness_px=150.0, seed=5,
                            rise=Rise.LEFT)
    frames = [to_u8(np.vstack([a.pixels, b.pixels])) for a, b in zip(top, bottom)]
    p = write_tiff_stack(tmp_path / "bi.tif", frames, interval_s=0.1, mm_per_px=0.1)
    out = tmp_path / "bi.csv"
    res = _invoke("compare", p, "--model", "ww-bi", "--roi", "0,0,400,300", "--roi", "0,300,400,300",
                  "--p", "20", "--out", out, "--json")
    assert res.exit_code == 0, res.output
    s = json.loads(res.stdout)
    assert s["initial"]["alpha_p0_deg"] == pytest.approx([15.0, 20.0], abs=1.0)
    assert s["initial"]["tt_m"] == pytest.approx([0.015, 0.015], rel=0.05)
    head, rows = _read(out)
    assert head == CONTRACT + list(RIGHT_PART_COLUMNS) + ["warning"]
    assert len(rows) == 5
    # each region's own direction on stderr (the second region's was not told)
    told = [line for line in res.stderr.splitlines() if line.startswith("region ") and "rise" in line]
    assert [t.split(":")[0] for t in told] == ["region 1/2", "region 2/2"], res.stderr
    assert "right" in told[0] and "left" in told[1]
    res = _invoke("compare", p, "--model", "ww-bi", "--roi", "0,0,400,300", "--roi", "0,300,400,300",
                  "--estimate-force", "--out", out)
    assert res.exit_code == 2 and "unipennate" in res.stderr


def test_simulate_from_image(tmp_path):
    from pennaview.phantom import make_phantom

    p = tmp_path / "still.png"
    cv2.imwrite(str(p), to_u8(make_phantom(fascicle_angle_deg=18.0, thickness_px=200.0, seed=3).pixels))
    res = _invoke("simulate", "ww-uni", "--from-image", p, "--mm-per-px", "0.1", "--json")
    assert res.exit_code == 0, res.output
    s = json.loads(res.stdout)
    ini = s["params"]["from_image"]["initial"]
    assert s["params"]["alpha0_deg"][0] == pytest.approx(ini["alpha_p0_deg"], abs=1e-3)
    assert s["params"]["tt_m"] == pytest.approx(ini["tt_m"], rel=1e-5)
    assert ini["fascicle_length_diff_m"] == pytest.approx(ini["fascicle_length_measured_m"] - ini["l0_m"], abs=1e-6)
    res = _invoke("simulate", "ww-uni", "--from-image", p)
    assert res.exit_code == 2 and "--mm-per-px" in res.stderr
    # what the image measures cannot also be given (--alpha0 was silently replaced)
    for model, opt, value in (("ww-uni", "--alpha0", "15"), ("ww-uni", "--tt", "0.02"), ("ww-uni", "--l0", "0.05"),
                              ("thelen", "--l0", "0.05")):
        res = _invoke("simulate", model, "--from-image", p, "--mm-per-px", "0.1", opt, value)
        assert res.exit_code == 2 and f"`{opt}` is measured from the image" in res.stderr, res.stderr


@pytest.mark.realdata
def test_real_vl_ge_logiq_series_end_to_end(labelled_dir, tmp_path):
    """S1, left leg: 9 frames, no scale and no timing in the files: assumed 0.08 mm/px, 1 fps."""
    src = sorted((labelled_dir / "vl-ge-logiq" / "S1").glob("S1_L20_step_*.png"))
    assert len(src) == 9
    d = tmp_path / "S1_L20"
    d.mkdir()
    for f in src:
        shutil.copy(f, d / f.name)
    out = tmp_path / "vl.csv"
    res = _invoke("compare", d, "--model", "ww-uni", "--fps", "1", "--mm-per-px", "0.08",
                  "--estimate-force", "--fit", "--out", out, "--plot", tmp_path / "vl.png", "--json")
    assert res.exit_code == 0, res.output
    s = json.loads(res.stdout)
    assert s["frames"] == 9
    assert 0.0 < s["initial"]["alpha_p0_deg"] < 45.0 and 0.0 < s["initial"]["tt_m"] < 0.05
    assert math.isfinite(s["pennation_mae_deg"]) and math.isfinite(s["fitted"]["p_n"])
    head, rows = _read(out)
    assert len(rows) == 9 and [int(r[0]) for r in rows] == list(range(9))
    assert (tmp_path / "vl.png").stat().st_size > 10_000


def test_the_models_own_warnings_reach_the_output(stack, tmp_path):
    """Loads far too large for the measured muscle: ``simulate`` warns that the fibre leaves its
    working range, and ``compare`` says so too (it printed the mismatch alone)."""
    import openpyxl

    res = _invoke("compare", stack, "--model", "ww-uni", "--p", 2000, "--out", tmp_path / "w.xlsx")
    assert res.exit_code == 0, res.output
    assert any(line.startswith("warning: fibre length") for line in res.stdout.splitlines())
    run = {r[0].value: r[1].value for r in openpyxl.load_workbook(tmp_path / "w.xlsx")["run"].iter_rows()}
    assert run["summary.status"] == "geometric_limit"  # the word, not the enum's repr
    s = json.loads(_invoke("compare", stack, "--model", "ww-uni", "--p", 2000, "--out", tmp_path / "w.csv",
                           "--json").stdout)
    assert any("fibre length" in w for w in s["warnings"])
    assert "warnings" not in json.loads(_invoke("compare", stack, "--model", "ww-uni", "--out", tmp_path / "ok.csv",
                                                "--json").stdout)
