"""`pennaview batch` from the command line: exit status, hostile paths, a real kill and resume."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from pennaview.cli import app
from pennaview.phantom import make_phantom, phantom_frames
import writers
from writers import error_line, to_u8

runner = CliRunner()
SHAPE = (160, 200)


def write_avi(path: Path, n_frames: int, seed: int) -> Path:
    frames = phantom_frames(np.linspace(18, 22, n_frames), shape=SHAPE, thickness_px=80.0, seed=seed)
    return writers.write_avi(path, [to_u8(ph.pixels) for ph in frames], 25.0, grey=True)


def write_png(path: Path, seed: int) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    ph = make_phantom(shape=SHAPE, fascicle_angle_deg=20.0, thickness_px=80.0, seed=seed)
    cv2.imwrite(str(path), to_u8(ph.pixels))
    return path


def summary(out: Path) -> list[dict]:
    with open(out / "summary.csv", newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_cli_runs_a_batch_with_a_relative_parent_path(tmp_path, monkeypatch):
    write_png(tmp_path / "x.png", seed=1)
    write_avi(tmp_path / "sub" / "loop one.avi", 3, seed=2)
    monkeypatch.chdir(tmp_path / "sub")
    res = runner.invoke(app, ["batch", "../x.png", "loop one.avi", "--out-dir", "out", "-w", "2"])
    assert res.exit_code == 0, res.stderr
    out = tmp_path / "sub" / "out"
    rows = summary(out)
    assert [(r["input"], r["status"], r["result"]) for r in rows] == [
        ("../x.png", "ok", "x.json"),
        ("loop one.avi", "ok", "loop_one.csv"),
    ]
    assert not (tmp_path / "x.json").exists()
    assert "2 inputs: 2 ok, 0 skipped, 0 errors" in res.stderr
    # rerun: nothing to do
    res = runner.invoke(app, ["batch", "../x.png", "loop one.avi", "--out-dir", "out", "--quiet"])
    assert res.exit_code == 0 and res.stderr == ""
    assert [r["status"] for r in summary(out)] == ["skipped", "skipped"]


def test_cli_exits_1_when_an_input_failed_but_finishes_the_others(tmp_path):
    write_png(tmp_path / "good.png", seed=1)
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00" * 20)  # truncated PNG
    missing = tmp_path / "typo.png"
    res = runner.invoke(app, ["batch", str(tmp_path), str(missing), "nothing-*.avi", "--out-dir", str(tmp_path / "out")])
    assert res.exit_code == 1, (res.stderr, res.exception)
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert lines[-1].startswith("4 inputs: 1 ok, 0 skipped, 3 errors") and "summary.csv" in lines[-1]
    errors = [ln for ln in lines if ln.startswith("error: ")]
    assert len(errors) == 3 and any("typo.png" in ln and "no such file" in ln for ln in errors)
    rows = {Path(r["input"]).name: r for r in summary(tmp_path / "out")}
    assert {k: r["status"] for k, r in rows.items()} == {
        "bad.png": "error", "good.png": "ok", "typo.png": "error", "nothing-*.avi": "error"}
    assert "no such file or folder" in rows["typo.png"]["error"]
    assert "no file matches the pattern" in rows["nothing-*.avi"]["error"]
    # the good one has its result and its quality, direction and aponeurosis angles summarised
    good = rows["good.png"]
    assert good["fascicles_rise"] == "right" and 0 < float(good["quality_mean"]) <= 1
    assert good["deep_aponeurosis_angle_deg_mean"] != "" and good["superficial_aponeurosis_angle_deg_mean"] != ""


def test_cli_exit_0_when_all_went_well_and_2_when_it_cannot_start(tmp_path):
    x = write_png(tmp_path / "x.png", seed=1)
    assert runner.invoke(app, ["batch", str(x), "-o", str(tmp_path / "out"), "-q"]).exit_code == 0
    assert "--regions" in error_line(runner.invoke(app, ["batch", "-o", str(tmp_path / "o")]))
    assert "--regions" in error_line(runner.invoke(app, ["batch", "--regions", str(tmp_path / "no.csv"),
                                                         "-o", str(tmp_path / "o")]))


@pytest.mark.parametrize(
    "args, expect",
    [
        (["{x}", "--workers", "0"], "--workers"),
        (["{x}", "--mm-per-px", "-1"], "--mm-per-px"),
        (["{x}", "--roi", "1,2,3"], "roi"),
    ],
)
def test_cli_bad_usage_is_one_error_line(tmp_path, args, expect):
    x = write_png(tmp_path / "x.png", seed=1)
    args = [a.replace("{x}", str(x)) for a in args]
    res = runner.invoke(app, ["batch", *args, "--out-dir", str(tmp_path / "out")])
    assert expect in error_line(res)


def test_an_out_dir_that_is_a_file_is_named_as_such(tmp_path):
    x = write_png(tmp_path / "x.png", seed=1)
    notes = tmp_path / "notes.txt"
    notes.write_text("not a folder")
    assert "notes.txt is a file" in error_line(runner.invoke(app, ["batch", str(x), "--out-dir", str(notes)]))
    assert "is a file" in error_line(runner.invoke(app, ["batch", str(x), "--out-dir", str(notes / "sub")]))


def test_cli_reports_an_unreachable_scheduler(tmp_path):
    x = write_png(tmp_path / "x.png", seed=1)
    dask = pytest.importorskip("dask")
    pytest.importorskip("distributed")
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        res = runner.invoke(
            app,
            ["batch", str(x), "--out-dir", str(tmp_path / "out")],
            env={"PENNAVIEW_SCHEDULER": "tcp://127.0.0.1:9"},
        )
    assert "Dask scheduler at tcp://127.0.0.1:9" in error_line(res)


def test_without_dask_a_scheduler_is_refused_in_the_callers_words(tmp_path, monkeypatch):
    from pennaview.batch import run_batch
    from pennaview.batch.dask_engine import DaskUnavailableError

    x = write_png(tmp_path / "x.png", seed=1)
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed now fails
    with pytest.raises(DaskUnavailableError, match="^`scheduler` needs Dask distributed"):
        run_batch([x], tmp_path / "py", scheduler="tcp://127.0.0.1:9")
    line = error_line(runner.invoke(app, ["batch", str(x), "-o", str(tmp_path / "cli"),
                                          "--scheduler", "tcp://127.0.0.1:9"]))
    assert line.startswith("error: `--scheduler` needs Dask distributed") and "pennaview[dask]" in line


def test_progress_lines_when_stderr_is_not_a_terminal(tmp_path):
    """CliRunner's stderr is no terminal: a plain line at every tenth of the inputs."""
    ins = [write_png(tmp_path / f"in/s{k}.png", seed=k) for k in range(5)]
    res = runner.invoke(app, ["batch", *map(str, ins), "-o", str(tmp_path / "out"), "-w", "1"])
    assert res.exit_code == 0, res.stderr
    lines = res.stderr.strip().splitlines()
    assert "\r" not in res.stderr
    assert [ln.split(" (")[0] for ln in lines[:-1]] == [f"{k}/5 inputs" for k in range(1, 6)]
    assert "(100 %)" in lines[-2] and "0 errors" in lines[-2]
    quiet = runner.invoke(app, ["batch", *map(str, ins), "-o", str(tmp_path / "out"), "--quiet", "--force"])
    assert quiet.exit_code == 0 and quiet.stderr == ""


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs a named pipe")
def test_killed_batch_resumes_without_recomputing_or_losing_anything(tmp_path):
    """Kill -9 a real `pennaview batch` midway; the rerun keeps what was done and finishes."""
    goods = [write_avi(tmp_path / f"in/loop{k}.avi", 3, seed=k) for k in range(3)]
    stall = tmp_path / "in" / "stall.avi"
    os.mkfifo(stall)  # reading it blocks: the batch is surely still running when killed
    last = write_png(tmp_path / "in" / "last.png", seed=9)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "pennaview", "batch", *map(str, goods), str(stall), str(last),
           "--out-dir", str(out), "--workers", "1", "--quiet"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 45
        while time.monotonic() < deadline and proc.poll() is None:
            if (out / "summary.csv").exists() and len(summary(out)) == 3:
                break
            time.sleep(0.1)
        assert proc.poll() is None, proc.communicate()
        assert len(summary(out)) == 3
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the batch and its worker: its own process group
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    done = {f.name: f.stat().st_mtime_ns for f in out.iterdir() if f.name != "summary.csv"}
    assert sorted(done) == sorted(
        [f"loop{k}.csv" for k in range(3)] + [f"loop{k}.provenance.json" for k in range(3)]
    )
    assert not (out / "last.json").exists()

    stall.unlink()
    write_avi(stall, 2, seed=7)  # the stalled input is readable now
    res = runner.invoke(
        app, ["batch", *map(str, goods), str(stall), str(last), "--out-dir", str(out), "-w", "2"]
    )
    assert res.exit_code == 0, res.stderr
    rows = summary(out)
    assert [(Path(r["input"]).name, r["status"]) for r in rows] == [
        ("loop0.avi", "skipped"),
        ("loop1.avi", "skipped"),
        ("loop2.avi", "skipped"),
        ("stall.avi", "ok"),
        ("last.png", "ok"),
    ]
    assert all(int(r["frames"]) > 0 for r in rows)
    assert {n: (out / n).stat().st_mtime_ns for n in done} == done  # nothing complete redone
    assert (out / "stall.csv").is_file() and (out / "last.json").is_file()
    assert [f.name for f in out.iterdir() if f.name.startswith(".")] == []



def test_few_loops_spread_over_the_spare_workers_with_the_same_result(tmp_path):
    loops = [str(write_avi(tmp_path / f"loop{k}.avi", 5, seed=k)) for k in range(2)]
    res = runner.invoke(app, ["batch", *loops, "-o", str(tmp_path / "a"), "-w", "2", "-q"])
    assert res.exit_code == 0, res.stderr
    # 4 workers for 2 inputs: each loop's frames go to 2 processes of its own
    res = runner.invoke(app, ["batch", *loops, "-o", str(tmp_path / "b"), "-w", "4", "-q"])
    assert res.exit_code == 0, res.stderr
    for k in range(2):
        assert (tmp_path / "b" / f"loop{k}.csv").read_bytes() == (tmp_path / "a" / f"loop{k}.csv").read_bytes()


def test_frame_folders_are_cine_inputs_and_need_a_rate(tmp_path):
    frames = tmp_path / "loop 7"
    for k in (1, 2, 10):  # natural order: 1, 2, 10
        write_png(frames / f"f{k}.png", seed=k)
    out = tmp_path / "out"
    res = runner.invoke(app, ["batch", str(frames), "--frame-folders", "--fps", "20", "-o", str(out), "-q"])
    assert res.exit_code == 0, res.stderr
    (row,) = summary(out)
    assert (row["status"], row["result"], row["frames"]) == ("ok", "loop_7.csv", "3")
    with open(out / "loop_7.csv", newline="", encoding="utf-8") as f:
        assert [float(r["time_s"]) for r in csv.DictReader(f)] == [0.0, 0.05, 0.1]
    # the same folder without a frame rate: an error row naming the missing option as typed
    res = runner.invoke(app, ["batch", str(frames), "--frame-folders", "-o", str(tmp_path / "o2")])
    assert res.exit_code == 1
    (row,) = summary(tmp_path / "o2")
    assert row["status"] == "error" and "give `--fps`" in row["error"] and "fps_hz" not in row["error"]
    assert f"error: {row['error']}" in res.stderr


def test_the_library_batch_names_its_arguments_and_the_cli_its_options(tmp_path):
    """The same inputs through `run_batch` and `pennaview batch`: the summary's error and the
    results' warnings say `fps_hz` and `rise` in Python, `--fps` and `rise` in `--regions` (batch has no
    `--rise`) on the command line."""
    from pennaview.batch import run_batch

    frames = tmp_path / "loop"
    for k in range(3):
        write_png(frames / f"f{k}.png", seed=k)
    still = write_png(tmp_path / "s.png", seed=1)
    regions = tmp_path / "r.csv"  # the phantom rises right: given left, the result says to check it
    regions.write_text(f'path,roi,rise\n{still},,left\n{frames},,\n')
    from pennaview.batch import read_regions

    run_batch([], tmp_path / "py", regions=read_regions(regions), frame_folders=True, workers=1)
    res = runner.invoke(app, ["batch", "--regions", str(regions), "--frame-folders", "-o", str(tmp_path / "cli"),
                              "-w", "1", "-q"])
    assert res.exit_code == 1, res.stderr
    for out, rise, fps in (("py", "`rise`", "`fps_hz`"), ("cli", "`rise` in `--regions`", "`--fps`")):
        rows = {Path(r["input"]).name: r for r in summary(tmp_path / out)}
        assert rows["loop"]["status"] == "error" and f"give {fps}" in rows["loop"]["error"], rows["loop"]
        assert f"check {rise}" in rows["s.png"]["warnings"], rows["s.png"]
        assert any(f"check {rise}" in w for w in json.loads((tmp_path / out / "s.json").read_text())["warnings"])


def test_roi_and_scale_reach_every_input_and_are_recorded(tmp_path):
    import json

    still = write_png(tmp_path / "s.png", seed=1)
    loop = write_avi(tmp_path / "l.avi", 3, seed=2)
    out = tmp_path / "out"
    res = runner.invoke(
        app, ["batch", str(still), str(loop), "-o", str(out), "--roi", "10,5,180,150", "--mm-per-px", "0.1", "-q"]
    )
    assert res.exit_code == 0, res.stderr
    obj = json.loads((out / "s.json").read_text())
    assert obj["roi"] == [10, 5, 180, 150]
    assert obj["provenance"]["params"] == {"roi": [10, 5, 180, 150], "fps_hz": None, "mm_per_px": 0.1}
    assert obj["thickness_mm"] == pytest.approx(0.1 * obj["thickness_px"], abs=1e-3)
    with open(out / "l.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert {(r["roi_x"], r["roi_y"], r["roi_w"], r["roi_h"]) for r in rows} == {("10", "5", "180", "150")}
    # an ROI outside an image is that input's error, not the batch's
    res = runner.invoke(app, ["batch", str(still), "-o", str(tmp_path / "o2"), "--roi", "0,0,999,999"])
    assert res.exit_code == 1
    (row,) = summary(tmp_path / "o2")
    assert row["status"] == "error" and "outside" in row["error"]


def test_summary_carries_each_input_s_warnings(tmp_path):
    """The summary's `warnings` column: a still's own warnings, a loop's frames' (counted when repeated)."""
    good = write_png(tmp_path / "good.png", seed=1)
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full(SHAPE, 60, np.uint8))
    frames = [to_u8(ph.pixels) for ph in phantom_frames([18.0, 19.0, 20.0], shape=SHAPE, thickness_px=80.0, seed=2)]
    frames.insert(1, np.full(SHAPE, 60, np.uint8))  # one blank frame in the loop
    loop = writers.write_avi(tmp_path / "loop.avi", frames, 25.0, grey=True)
    out = tmp_path / "out"
    res = runner.invoke(app, ["batch", str(good), str(blank), str(loop), "-o", str(out), "-q", "-w", "1"])
    assert res.exit_code == 0, (res.stderr, res.exception)
    rows = {Path(r["input"]).name: r for r in summary(out)}
    assert rows["good.png"]["warnings"] == ""
    still = json.loads((out / rows["blank.png"]["result"]).read_text())
    assert still["warnings"] and rows["blank.png"]["warnings"] == "; ".join(still["warnings"])
    assert "blank" in rows["blank.png"]["warnings"]
    assert rows["loop.avi"]["status"] == "ok" and rows["loop.avi"]["unmeasured_frames"] == "1"
    assert "blank" in rows["loop.avi"]["warnings"]


def test_a_folder_of_frames_without_fps_names_the_option_as_typed(tmp_path):
    frames = tmp_path / "frames"
    for k in range(3):
        write_png(frames / f"frame_{k}.png", seed=k)
    res = runner.invoke(app, ["batch", str(frames), "--frame-folders", "--out-dir", str(tmp_path / "out"), "-q"])
    assert res.exit_code == 1, (res.stdout, res.stderr)
    errors = [ln for ln in res.stderr.splitlines() if ln.startswith("error: ")]
    assert len(errors) == 1 and errors[0].endswith("records no frame times; give `--fps` (the frame rate in Hz)")
    assert "fps_hz" not in res.stderr
