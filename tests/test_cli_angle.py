"""`pennaview angle` through the CLI: the JSON contract, human output, overlay and bad input."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from pennaview.cli import app
from pennaview.measurement.result import CONTRACT_KEYS, Rise
from pennaview.phantom import make_phantom
from writers import error_line

runner = CliRunner()


@pytest.fixture(scope="module")
def phantom_png(tmp_path_factory):
    ph = make_phantom(fascicle_angle_deg=22.0, rise=Rise.LEFT, deep_angle_deg=-3.0, seed=3)
    path = tmp_path_factory.mktemp("img") / "phantom.png"
    cv2.imwrite(str(path), np.clip(ph.pixels * 255 + 0.5, 0, 255).astype(np.uint8))
    return path, ph.truth


def test_json_contract(phantom_png):
    path, truth = phantom_png
    res = runner.invoke(app, ["angle", str(path), "--json", "--mm-per-px", "0.1"])
    assert res.exit_code == 0, res.stderr
    obj = json.loads(res.stdout)
    assert tuple(obj) == CONTRACT_KEYS
    assert obj["fascicles_rise"] == "left"
    assert obj["fascicle_angle_deg"] == pytest.approx(math.degrees(truth.fascicle_angle_rad), abs=1.0)
    assert obj["pennation_angle_deg"] == pytest.approx(
        obj["fascicle_angle_deg"] - obj["deep_aponeurosis_angle_deg"], abs=1e-3
    )
    assert obj["thickness_mm"] == pytest.approx(obj["thickness_px"] * 0.1, rel=1e-3)
    assert obj["fascicle_length_mm"] == pytest.approx(obj["fascicle_length_px"] * 0.1, rel=1e-3)
    assert 0.0 <= obj["quality"] <= 1.0
    assert isinstance(obj["warnings"], list)


@pytest.mark.parametrize("rise", ["left", "LEFT", "right"])
def test_rise_is_given_and_reported(phantom_png, rise):
    path, _ = phantom_png
    res = runner.invoke(app, ["angle", str(path), "--json", "--rise", rise])
    assert res.exit_code == 0, res.stderr
    obj = json.loads(res.stdout)
    assert obj["fascicles_rise"] == rise.lower() and obj["rise_source"] == "given"
    # the phantom rises left: giving right is contradicted, and says so, naming the option;
    # the library names its argument (`rise`) in the same warning
    assert any("check `--rise`" in w for w in obj["warnings"]) == (rise == "right")
    from pennaview.io import load_image
    from pennaview.measurement import measure

    m = measure(load_image(path).pixels, rise=rise.lower())
    assert [w.replace("`rise`", "`--rise`") for w in m.warnings] == obj["warnings"]


@pytest.mark.parametrize("bad", ["up", "", " "])
def test_bad_rise_is_one_error_line(phantom_png, bad):
    path, _ = phantom_png
    res = runner.invoke(app, ["angle", str(path), "--rise", bad])
    assert res.exit_code == 2
    assert "--rise" in error_line(res) and "right or left" in error_line(res)


def test_without_scale_mm_are_null_and_roi_is_reported(phantom_png):
    path, _ = phantom_png
    res = runner.invoke(app, ["angle", str(path), "--json", "--roi", "20,30,500,400"])
    assert res.exit_code == 0, res.stderr
    obj = json.loads(res.stdout)
    assert obj["thickness_mm"] is None and obj["fascicle_length_mm"] is None
    assert obj["roi"] == [20, 30, 500, 400]


def test_human_output_and_overlay(phantom_png, tmp_path):
    path, _ = phantom_png
    out = tmp_path / "sub" / "overlay.png"
    out.parent.mkdir()  # an output's folder must exist (a missing one is an error, test_cli_outputs)
    res = runner.invoke(app, ["angle", str(path), "--overlay", str(out)])
    assert res.exit_code == 0, res.stderr
    assert "fascicle angle" in res.stdout and "pennation angle" in res.stdout
    pic = cv2.imread(str(out), cv2.IMREAD_COLOR)
    grey = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    # the image, then the strip with the text below it
    assert pic.shape[1] == grey.shape[1] and pic.shape[0] > grey.shape[0]
    # something coloured was drawn over the grey image
    assert np.count_nonzero(np.ptp(pic.astype(int), axis=2) > 60) > 500


@pytest.mark.parametrize(
    "roi, message",
    [
        ("1,2,3", r"`--roi` must be X,Y,W,H"),
        ("a,b,c,d", r"`--roi` must be X,Y,W,H"),
        ("0,0,0,10", r"`--roi` .* is empty"),
        ("500,400,200,200", r"`--roi` .* lies outside the 560x480 image"),
        ("-5,0,50,50", r"lies outside"),
    ],
)
def test_bad_roi(phantom_png, roi, message):
    path, _ = phantom_png
    line = error_line(runner.invoke(app, ["angle", str(path), "--roi", roi]))
    assert __import__("re").search(message, line), line


@pytest.mark.parametrize("value", ["0", "-0.1", "nan"])
def test_bad_scale(phantom_png, value):
    path, _ = phantom_png
    line = error_line(runner.invoke(app, ["angle", str(path), "--mm-per-px", value]))
    assert "--mm-per-px" in line and "positive" in line


def _bad_inputs(tmp_path):
    good = cv2.imencode(".png", np.full((64, 64), 128, np.uint8))[1].tobytes()
    cases = {
        "missing.png": None,
        "empty.png": b"",
        "truncated.png": good[: len(good) // 2],
        "text.png": b"hello, this is not an image\n" * 20,
        "random.dcm": bytes(np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8)),
        "archive.zip": b"PK\x03\x04" + b"\x00" * 200,
    }
    for name, data in cases.items():
        if data is not None:
            (tmp_path / name).write_bytes(data)
    (tmp_path / "folder.png").mkdir()
    return [*cases, "folder.png"]


def test_every_bad_file_is_one_clean_error(tmp_path):
    for name in _bad_inputs(tmp_path):
        res = runner.invoke(app, ["angle", str(tmp_path / name)])
        line = error_line(res)
        assert name in line, line


def test_console_script_bad_option_is_one_line():
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "pennaview", "angle", "x.png", "--no-such-option"],
        capture_output=True, text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().startswith("error: ") and len(proc.stderr.strip().splitlines()) == 1


def test_an_image_too_small_is_named_not_a_roi_nobody_gave(tmp_path):
    tiny = tmp_path / "tiny.png"
    cv2.imwrite(str(tiny), np.full((5, 5), 128, np.uint8))
    line = error_line(runner.invoke(app, ["angle", str(tiny)]))
    assert line == "error: the image is 5x5 px, too small to measure (at least 8x8 px)"
    given = error_line(runner.invoke(app, ["angle", str(tiny), "--roi", "0,0,5,5"]))
    assert given == "error: `--roi` 0,0,5,5 is too small to measure; use at least 8x8 px"
