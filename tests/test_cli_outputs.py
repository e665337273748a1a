"""Output tables by name (.csv, .xlsx, .json) for cine, simulate and compare, and the CLI saying
what it chose: --fps against the input's timing, the frame of a multi-frame file, 4 significant
digits, the paths written, the start measured with --from-image; --version, -h, option words."""

from __future__ import annotations

import csv
import json
import os
import re
from pathlib import Path

import cv2
import numpy as np
import pytest
from openpyxl import load_workbook
from typer.testing import CliRunner

from pennaview.cine.table import COLUMNS
from pennaview.cli import app
from pennaview.phantom import make_phantom, phantom_frames
from writers import error_line, sigterm_once_rows, to_u8, write_avi, write_dicom, write_tiff_stack

# the repository's own sample, wherever the tests run from
SAMPLE = str(Path(__file__).resolve().parents[1] / "sample_images" / "phantom_right_20deg.png")
runner = CliRunner()


@pytest.fixture(scope="module")
def avi(tmp_path_factory):
    """Eight 240x280 phantom frames at 30 Hz."""
    d = tmp_path_factory.mktemp("avi")
    frames = [to_u8(p.pixels) for p in phantom_frames(np.linspace(18, 21, 8), shape=(240, 280), thickness_px=120, seed=4)]
    return write_avi(d / "loop.avi", frames, fps=30.0)


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    """Six frames, 10 fps and 0.1 mm/px recorded in the TIFF."""
    d = tmp_path_factory.mktemp("tif")
    frames = [to_u8(p.pixels) for p in phantom_frames(np.linspace(16.0, 21.0, 6), thickness_px=200.0, seed=2)]
    return write_tiff_stack(d / "loop.tif", frames, interval_s=0.1, mm_per_px=0.1)


def _ok(*args):
    res = runner.invoke(app, [str(a) for a in args])
    assert res.exit_code == 0, (res.stdout, res.stderr, res.exception)
    return res


def _sheet(path):
    wb = load_workbook(path, read_only=True)
    assert wb.sheetnames == ["rows", "run"]
    rows = [list(r) for r in wb["rows"].iter_rows(values_only=True)]
    run = {}
    for r in wb["run"].iter_rows(min_row=2, values_only=True):
        k, v = (list(r) + [None])[:2]  # a read-only sheet leaves an empty last cell out
        run[k] = v
    return rows, run


def test_cine_xlsx_is_a_workbook_with_the_rows_and_the_run(tmp_path, avi):
    csv_out, xlsx = tmp_path / "r.csv", tmp_path / "r.xlsx"
    _ok("cine", avi, "--out", csv_out, "--quiet", "--workers", "1", "--mm-per-px", "0.1")
    res = _ok("cine", avi, "--out", xlsx, "--workers", "1", "--mm-per-px", "0.1")
    assert f"written to {xlsx}" in res.stderr
    rows, run = _sheet(xlsx)
    with open(csv_out, newline="") as f:
        ref = list(csv.reader(f))
    assert tuple(rows[0]) == COLUMNS and len(rows) == len(ref) == 9
    col = COLUMNS.index("fascicle_angle_deg")
    for got, want in zip(rows[1:], ref[1:]):
        assert isinstance(got[col], float) and got[col] == pytest.approx(float(want[col]), abs=1e-9)
        assert got[0] == int(want[0])
    assert run["params.mm_per_px"] == 0.1 and run["summary.frames"] == 8 and run["summary.complete"] is True
    assert run["summary.fascicle_angle_deg_mean"] == pytest.approx(np.mean([float(r[col]) for r in ref[1:]]), abs=1e-3)
    assert not list(tmp_path.glob(".*"))  # the streamed CSV is gone


def test_cine_json_and_a_bad_name_fails_before_the_run(tmp_path, avi):
    out = tmp_path / "r.json"
    _ok("cine", avi, "--out", out, "--quiet", "--workers", "1")
    obj = json.loads(out.read_text())
    assert obj["columns"] == list(COLUMNS) and len(obj["rows"]) == 8
    assert isinstance(obj["rows"][0]["fascicle_angle_deg"], float) and obj["rows"][0]["thickness_mm"] is None
    assert obj["summary"]["frames"] == 8
    for bad in ("r.txt", "r.xls", "r"):
        line = error_line(runner.invoke(app, ["cine", str(avi), "--out", str(tmp_path / bad)]))
        assert "`--out`" in line and ".csv, .xlsx or .json" in line
        assert not (tmp_path / bad).exists()


def test_fps_that_disagrees_with_the_video_is_warned_and_the_video_wins(tmp_path, avi):
    out = tmp_path / "r.csv"
    res = _ok("cine", avi, "--fps", "100", "--out", out, "--workers", "1")
    assert "warning: `--fps` 100 Hz ignored: the video records its own timing (30 Hz)" in res.stderr
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert float(rows[1]["time_s"]) == pytest.approx(1 / 30, abs=1e-6)
    assert "`--fps` 100 Hz ignored" in rows[-1]["warning"]
    res = _ok("cine", avi, "--fps", "30", "--out", out, "--workers", "1")
    assert "ignored" not in res.stderr


def test_cine_progress_every_tenth_when_stderr_is_not_a_terminal(tmp_path, avi):
    res = _ok("cine", avi, "--out", tmp_path / "r.csv", "--workers", "1")
    lines = [ln for ln in res.stderr.splitlines() if "/8 frames (" in ln]
    assert "\r" not in res.stderr
    assert [ln.split(" (")[0] for ln in lines] == [f"{k}/8 frames" for k in range(1, 9)]
    assert _ok("cine", avi, "--out", tmp_path / "q.csv", "--workers", "1", "--quiet").stderr == ""


def test_simulate_out_formats_human_digits_and_paths(tmp_path):
    out_csv, out_x, out_j = tmp_path / "t.csv", tmp_path / "t.xlsx", tmp_path / "t.json"
    res = _ok("simulate", "ww-uni", "--out", out_csv)
    assert f"trajectory written to {out_csv}" in res.stdout
    x0_line = next(ln for ln in res.stdout.splitlines() if ln.strip().startswith("x0_m"))
    assert x0_line.split()[-1] == "0.038"  # 4 significant digits: 0.03800 is printed as 0.038
    alpha = next(ln for ln in res.stdout.splitlines() if ln.strip().startswith("alpha_deg"))
    assert alpha.split()[-1] == "16.92"
    numbers = re.findall(r"\d+\.\d+", res.stdout)
    assert all(len(n.replace(".", "").lstrip("0")) <= 4 for n in numbers), numbers
    _ok("simulate", "ww-uni", "--out", out_x)
    _ok("simulate", "ww-uni", "--out", out_j)
    with open(out_csv, newline="") as f:
        ref = list(csv.reader(f))
    rows, run = _sheet(out_x)
    assert rows[0] == ref[0] and len(rows) == len(ref)
    assert rows[-1][ref[0].index("alpha_deg")] == pytest.approx(float(ref[-1][ref[0].index("alpha_deg")]))
    assert run["params.model"] == "ww-uni" and run["summary.final.alpha_deg"] == pytest.approx(16.92, abs=0.005)
    obj = json.loads(out_j.read_text())
    assert obj["columns"] == ref[0] and obj["summary"]["final"]["alpha_deg"] == pytest.approx(16.92, abs=0.005)
    assert obj["params"]["t_end_s"] == 1.0
    assert obj["rows"][-1]["time_s"] == pytest.approx(1.0)
    assert "`--out`" in error_line(runner.invoke(app, ["simulate", "ww-uni", "--out", str(tmp_path / "t.dat")]))


def test_simulate_from_image_says_what_it_started_from(tmp_path):
    p = tmp_path / "still.png"
    cv2.imwrite(str(p), to_u8(make_phantom(fascicle_angle_deg=18.0, thickness_px=200.0, seed=3).pixels))
    res = _ok("simulate", "ww-uni", "--from-image", p, "--mm-per-px", "0.1", "--plot", tmp_path / "f.png")
    first = res.stdout.splitlines()[0]
    assert first.startswith(f"started from {p} at 0.1 mm/px (given with --mm-per-px): alpha_p0 = ")
    tt_mm = float(re.search(r"tt = ([\d.]+) mm", first).group(1))
    assert tt_mm == pytest.approx(20.0, rel=0.03)  # 200 px at 0.1 mm/px
    assert f"figure written to {tmp_path / 'f.png'}" in res.stdout


def test_simulate_from_image_passes_on_the_images_warnings(tmp_path):
    """A model started from a doubtful measurement says so: the image's warnings (here a
    region too small to trust, and a pixel size no image has) reach stderr and the JSON."""
    p = tmp_path / "still.png"
    cv2.imwrite(str(p), to_u8(make_phantom(fascicle_angle_deg=18.0, thickness_px=200.0, seed=3).pixels))
    res = _ok("simulate", "ww-uni", "--from-image", p, "--roi", "100,40,90,250", "--mm-per-px", "100", "--json")
    told = [line for line in res.stderr.splitlines() if line.startswith("warning: the image: ")]
    got = json.loads(res.stdout)["params"]["from_image"]["warnings"]
    assert [f"warning: the image: {w}" for w in got] == told
    assert told[0].startswith("warning: the image: a pixel size of 100 mm is outside") and "`--mm-per-px`" in told[0]
    assert any("likely wrong" in w for w in got)
    plain = _ok("simulate", "ww-uni", "--from-image", p, "--mm-per-px", "0.1", "--json")
    assert json.loads(plain.stdout)["params"]["from_image"]["warnings"] == []
    assert "warning: the image" not in plain.stderr


def test_compare_xlsx_json_and_progress(tmp_path, stack):
    out = tmp_path / "c.xlsx"
    res = _ok("compare", stack, "--model", "ww-uni", "--out", out)
    assert f"written to {out}" in res.stdout
    progress = [ln.split(" (")[0] for ln in res.stderr.splitlines() if " frames (" in ln and ln[:1].isdigit()]
    assert progress == [f"{k}/6 frames" for k in range(1, 7)]
    assert "fascicles rise to the right in every frame, decided from all frames" in res.stderr
    rows, run = _sheet(out)
    assert rows[0][:3] == ["frame", "time_s", "pennation_measured_deg"] and len(rows) == 7
    assert all(isinstance(r[2], float) for r in rows[1:])
    assert run["params.model"] == "ww-uni" and isinstance(run["summary.pennation_mae_deg"], float)
    j = tmp_path / "c.json"
    quiet = _ok("compare", stack, "--model", "ww-uni", "--out", j, "--quiet", "--json")
    assert quiet.stderr == "" and json.loads(quiet.stdout)["out"] == str(j)
    assert json.loads(j.read_text())["rows"][0]["frame"] == 0
    assert "`--out`" in error_line(runner.invoke(app, ["compare", str(stack), "--model", "ww-uni", "--out", "c.ods"]))


def test_angle_says_which_frame_of_a_multi_frame_file(tmp_path):
    frames = np.stack([to_u8(p.pixels) for p in phantom_frames([18.0, 24.0], shape=(240, 280), thickness_px=120, seed=5)])
    dcm = write_dicom(tmp_path / "loop.dcm", frames)
    d = json.loads(_ok("angle", dcm, "--json").stdout)
    assert any("2-frame file: frame 0 was measured" in w and "--frame" in w for w in d["warnings"])
    d1 = json.loads(_ok("angle", dcm, "--json", "--frame", "1").stdout)
    assert any("frame 1 was measured" in w for w in d1["warnings"])
    assert d1["fascicle_angle_deg"] - d["fascicle_angle_deg"] == pytest.approx(6.0, abs=1.0)
    human = _ok("angle", dcm).stdout
    assert "warning: a 2-frame file: frame 0 was measured" in human


def test_angle_human_output_has_4_significant_digits():
    out = _ok("angle", SAMPLE, "--mm-per-px", "0.1").stdout
    line = next(ln for ln in out.splitlines() if ln.startswith("thickness"))
    px, mm = re.findall(r"([\d.]+) (?:px|mm)", line)
    assert len(px.replace(".", "")) <= 4 and len(mm.replace(".", "")) <= 4


def test_version_and_short_help():
    from pennaview import __version__

    assert _ok("--version").stdout.strip() == f"pennaview {__version__}"
    for args in (["-h"], ["cine", "-h"], ["batch", "-h"]):
        assert "Usage:" in _ok(*args).stdout
    assert "Exit status" in _ok("-h").stdout and "Exit status" in _ok("batch", "-h").stdout


@pytest.mark.parametrize("args, typed, leaked", [
    (["simulate", "ww-uni", "--t-end", "-1"], "`--t-end`", "t_end_s"),
    (["simulate", "ww-uni", "--n-samples", "1"], "`--n-samples`", "n_samples"),
    (["angle", SAMPLE, "--slice", "2"], "`--slice`", "slice_index"),
    (["angle", SAMPLE, "--roi", "1,2"], "`--roi`", "`roi`"),
])
def test_messages_name_the_options_as_typed(args, typed, leaked):
    line = error_line(runner.invoke(app, args))
    assert typed in line and leaked not in line


def test_interrupted_cine_keeps_the_finished_frames_in_the_workbook(tmp_path):
    """Rows stream to a hidden CSV beside the workbook; SIGTERM turns the finished ones into it."""
    import sys

    from pennaview.cine.table import part_path

    frames = [to_u8(p.pixels) for p in phantom_frames(np.linspace(18, 21, 12), shape=(240, 280), thickness_px=120, seed=4)]
    avi = write_avi(tmp_path / "long.avi", frames * 40)  # 480 frames
    out = tmp_path / "res.xlsx"
    code, err = sigterm_once_rows([sys.executable, "-m", "pennaview", "cine", str(avi), "--out", str(out),
                                   "--workers", "2"], part_path(tmp_path / ".res.xlsx.rows.csv"))
    assert code == 130, err
    assert f"finished frames are in {out}".encode() in err
    rows, run = _sheet(out)
    assert tuple(rows[0]) == COLUMNS and 20 <= len(rows) - 1 < 480
    assert [r[0] for r in rows[1:]] == list(range(len(rows) - 1))
    assert run["summary.complete"] is False and run["summary.frames"] == len(rows) - 1
    assert not list(tmp_path.glob(".res.xlsx*"))


def test_compare_warns_of_an_fps_the_source_overrides(tmp_path, stack):
    res = _ok("compare", stack, "--model", "ww-uni", "--fps", "25", "--out", tmp_path / "c.csv")
    assert "warning: `--fps` 25 Hz ignored: the TIFF stack records its own timing (10 Hz), which is used" in res.stderr
    with open(tmp_path / "c.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert float(rows[1]["time_s"]) == pytest.approx(0.1) and "`--fps` 25 Hz ignored" in rows[-1]["warning"]


# -- output paths: one check for every output option, before any work ------------------------

@pytest.fixture(scope="module")
def still(tmp_path_factory):
    path = tmp_path_factory.mktemp("still") / "still.png"
    cv2.imwrite(str(path), to_u8(make_phantom(shape=(240, 280), thickness_px=120, seed=1).pixels))
    return path


def _outputs(still, avi):
    """(command before the output option, option) for every output option a user names."""
    return [
        (["angle", still, "--json"], "--overlay", "o.png"),
        (["cine", avi, "--quiet", "--workers", "1"], "--out", "r.csv"),
        (["cine", avi, "--quiet", "--workers", "1"], "--plot", "f.png"),
        (["simulate", "ww-uni"], "--out", "s.csv"),
        (["simulate", "ww-uni"], "--plot", "s.png"),
        (["compare", avi, "--model", "ww-uni", "--mm-per-px", "0.1", "--out", "c.csv", "--quiet"], "--plot", "c.png"),
    ]


def test_an_output_that_is_a_folder_fails_before_the_run(tmp_path, still, avi):
    for cmd, option, name in _outputs(still, avi):
        (tmp_path / name).mkdir()
        res = runner.invoke(app, [str(a) for a in cmd] + [option, str(tmp_path / name)])
        line = error_line(res)
        assert line == f"error: `{option}` {tmp_path / name} is a folder; give a file name", line
        assert res.stdout == "" and ".part" not in line  # nothing measured, nothing printed


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux's /proc, where no file can be made")
def test_an_unwritable_output_names_the_option_and_the_path(still, avi):
    for cmd, option, name in _outputs(still, avi):
        line = error_line(runner.invoke(app, [str(a) for a in cmd] + [option, f"/proc/{name}"]))
        assert line == f"error: `{option}` /proc/{name}: cannot write there (No such file or directory)", line


def test_a_missing_folder_is_an_error_and_is_not_made(tmp_path, still, avi):
    for cmd, option, name in _outputs(still, avi):
        target = tmp_path / "typo" / "sub" / name
        line = error_line(runner.invoke(app, [str(a) for a in cmd] + [option, str(target)]))
        assert line == f"error: `{option}` {target}: the folder {target.parent} does not exist (make it first)"
        assert not (tmp_path / "typo").exists()


def test_batch_makes_its_out_dir_but_not_its_parents(tmp_path, still):
    line = error_line(runner.invoke(app, ["batch", str(still), "--out-dir", str(tmp_path / "a" / "b"), "-q"]))
    assert line == f"error: `--out-dir` {tmp_path / 'a' / 'b'}: the folder {tmp_path / 'a'} does not exist (make it first)"
    assert not (tmp_path / "a").exists()
    _ok("batch", still, "--out-dir", tmp_path / "out", "-q")
    assert (tmp_path / "out" / "summary.csv").is_file()


def test_outputs_without_a_folder_part_go_to_the_current_folder(tmp_path, monkeypatch):
    """`--out x.csv`: the folder is the current one, which exists (writable()'s `Path(".")` case)."""
    monkeypatch.chdir(tmp_path)
    assert runner.invoke(app, ["simulate", "ww-uni", "--out", "x.csv"]).exit_code == 0
    assert runner.invoke(app, ["angle", SAMPLE, "--overlay", "ov.png"]).exit_code == 0
    assert (tmp_path / "x.csv").stat().st_size > 0 and (tmp_path / "ov.png").stat().st_size > 0


def test_an_output_never_writes_over_an_input(tmp_path, avi):
    """`--overlay copy.png` of `copy.png` replaced the image with its overlay; a video written over
    the one being read, or a table over its own input series, would lose it likewise."""
    img = tmp_path / "copy.png"
    img.write_bytes(Path(SAMPLE).read_bytes())
    loop = tmp_path / "loop.avi"
    loop.write_bytes(Path(avi).read_bytes())
    series = tmp_path / "x.csv"
    _ok("simulate", "ww-uni", "--out", series)
    cases = [(["angle", img], "--overlay", img), (["cine", loop, "--quiet"], "--overlay-video", loop),
             (["cine", loop, "--quiet"], "--out", loop),
             (["compare", loop, "--model", "ww-uni", "--mm-per-px", "0.1", "--out", tmp_path / "c.csv", "--quiet"],
              "--overlay-video", loop),
             (["simulate", "ww-uni", "--problem", "1", "--x-csv", series], "--out", series)]
    for cmd, option, target in cases:
        before = target.read_bytes()
        line = error_line(runner.invoke(app, [str(a) for a in cmd] + [option, str(target)]))
        assert line == f"error: `{option}` {target} is the input {target}; give another name (it would be written over)"
        assert target.read_bytes() == before


def test_a_folder_of_frames_never_replaces_other_files(tmp_path, avi):
    """`--overlay-video DIR` replaces DIR whole with its frames: a DIR holding the input video (or
    anything but an earlier run's frames) is refused before the run, and left as it was."""
    d = tmp_path / "d"
    d.mkdir()
    loop = d / "loop.avi"
    loop.write_bytes(Path(avi).read_bytes())
    line = error_line(runner.invoke(app, ["cine", str(loop), "--quiet", "--out", str(tmp_path / "o.csv"),
                                          "--overlay-video", str(d)]))
    assert line == (f"error: `--overlay-video` {d} holds other files than frames (loop.avi), and the frames "
                    "replace the folder whole; give a new or empty folder")
    assert loop.read_bytes() == Path(avi).read_bytes()
    frames = tmp_path / "frames"
    _ok("cine", avi, "--quiet", "--out", tmp_path / "a.csv", "--overlay-video", frames)
    _ok("cine", avi, "--quiet", "--out", tmp_path / "b.csv", "--overlay-video", frames)  # its own frames again
    assert sorted(p.name for p in frames.iterdir())[0] == "frame_000000.png"


def test_batch_refuses_a_regions_file_in_its_out_dir(tmp_path, still):
    """batch writes a table per input and summary.csv directly into DIR: a `--regions` file there
    was written over by them."""
    out = tmp_path / "out"
    out.mkdir()
    regions = out / "summary.csv"
    regions.write_text(f"path,roi\n{still},0,0,50,50\n")
    line = error_line(runner.invoke(app, ["batch", "--regions", str(regions), "--out-dir", str(out), "-q"]))
    assert line == (f"error: `--regions` {regions} lies in `--out-dir` {out}, where batch writes a table per "
                    "input and summary.csv; keep it elsewhere")
    assert regions.read_text().startswith("path,roi")
