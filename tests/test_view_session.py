"""``pennaview view`` below the browser: the session, the frame reader, the command line."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import signal
import sys
import time

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from pennaview.cli import app
from pennaview.errors import ImageReadError
from pennaview.io.frames import open_frames
from pennaview.measurement import measure
from pennaview.phantom import make_phantom, phantom_frames
from pennaview.view.frames import FrameReader
from pennaview.view.session import ViewOptions, ViewSession, read_compare_csv
from viewtools import ViewProcess
from writers import error_line, to_u8, write_avi, write_dicom, write_tiff_stack

runner = CliRunner()


@pytest.fixture(scope="module")
def frames():
    return [to_u8(p.pixels) for p in phantom_frames([18.0 + 0.5 * k for k in range(6)], shape=(240, 280),
                                                    thickness_px=120, seed=5)]


@pytest.fixture(scope="module")
def still(tmp_path_factory):
    path = tmp_path_factory.mktemp("still") / "still.png"
    cv2.imwrite(str(path), to_u8(make_phantom(fascicle_angle_deg=24.0, seed=6).pixels))
    return path


def _inputs(tmp_path, frames):
    folder = tmp_path / "folder"
    folder.mkdir()
    for k, f in enumerate(frames):
        cv2.imwrite(str(folder / f"f{k}.png"), f)
    return {
        "video": write_avi(tmp_path / "loop.avi", frames, fps=25.0),
        "tiff": write_tiff_stack(tmp_path / "loop.tif", frames, interval_s=0.04, mm_per_px=0.1),
        "dicom": write_dicom(tmp_path / "loop.dcm", np.stack(frames), FrameTime="40"),
        "folder": folder,
    }


def test_frame_reader_matches_the_stream_in_any_order(tmp_path, frames):
    for kind, path in _inputs(tmp_path, frames).items():
        with open_frames(path, fps_hz=25.0) as src:
            streamed = [f.image.pixels for f in src]
            reader = FrameReader(src)
        try:
            for k in (4, 0, 5, 1, 2, 3, 3):
                np.testing.assert_array_equal(reader.pixels(k), streamed[k], err_msg=f"{kind} frame {k}")
            with pytest.raises(IndexError):
                reader.pixels(len(frames) + (1 if kind != "video" else 5))
        finally:
            reader.close()


def test_still_measures_as_measure_does(still):
    s = ViewSession(still, ViewOptions(mm_per_px=0.2))
    try:
        pixels = s.pixels(0)
        got = s.measure(roi=[50, 70, 420, 300], rise="left")
        want = measure(pixels, roi="50,70,420,300", mm_per_px=0.2, rise="left").to_dict()
        assert {k: got[k] for k in want} == want
        assert s.command().split()[-2:] == ["--mm-per-px", "0.2"]  # not applied: the automatic region still
        s.measure(roi="50,70,420,300", rise="left", apply=True)
        assert "--roi 50,70,420,300 --rise left" in s.command()
        exported = json.loads(s.export_json())
        assert exported["measurement"] == want
        with pytest.raises(ValueError, match="outside"):
            s.measure(roi=[500, 400, 200, 200])
        with pytest.raises(ValueError, match="rise"):
            s.measure(rise="up")
    finally:
        s.close()


def test_loop_session_is_cine(tmp_path, frames):
    avi = write_avi(tmp_path / "loop.avi", frames, fps=25.0)
    s = ViewSession(avi, ViewOptions(workers=1, mm_per_px=0.1))
    try:
        assert s.kind == "loop" and s.n_frames == len(frames)
        assert s.loop.wait(60)
        out = tmp_path / "cine.csv"
        res = runner.invoke(app, ["cine", str(avi), "--workers", "1", "--mm-per-px", "0.1", "--out", str(out), "-q"])
        assert res.exit_code == 0
        assert s.export_csv().decode() == out.read_text()
        series = json.loads(s.series(2))
        assert series["done"] and [f["frame"] for f in series["frames"]] == list(range(2, len(frames)))
        tracked = s.tracked()
        rows = list(csv.DictReader(io.StringIO(out.read_text())))
        assert tracked["fascicle_angle_deg"] == [float(r["fascicle_angle_deg"]) for r in rows]
        png = cv2.imdecode(np.frombuffer(s.overlay_png(3), np.uint8), cv2.IMREAD_COLOR)
        # the frame, with the overlay's text strip below it
        assert png.shape[1] == frames[0].shape[1] and png.shape[0] > frames[0].shape[0]
    finally:
        s.close()


def test_a_loop_whose_first_frame_misleads_is_measured_again_as_cine_does(tmp_path, frames):
    # frame 0 mirrored: the background analysis measures the loop again the other way (a new
    # generation for the page), and its CSV is `cine`'s
    loop = [np.ascontiguousarray(frames[0][:, ::-1])] + list(frames[1:]) + list(frames[1:])
    avi = write_avi(tmp_path / "flip.avi", loop, fps=25.0)
    s = ViewSession(avi, ViewOptions(workers=1))
    try:
        assert s.loop.wait(60)
        assert s.loop.generation == s.info()["generation"] + 1
        out = tmp_path / "cine.csv"
        res = runner.invoke(app, ["cine", str(avi), "--workers", "1", "--out", str(out), "-q"])
        assert res.exit_code == 0
        assert s.export_csv().decode() == out.read_text()
        rows = list(csv.DictReader(io.StringIO(out.read_text())))
        assert {r["fascicles_rise"] for r in rows} == {"right"} and {r["rise_source"] for r in rows} == {"loop"}
    finally:
        s.close()


def test_a_comparison_of_another_loop_is_refused(tmp_path, frames, still):
    from pennaview.errors import UnsupportedFormatError

    avi = write_avi(tmp_path / "loop.avi", frames, fps=25.0)
    rows = "".join(f"{k},{k / 25:.4f},20,20,\n" for k in range(len(frames) + 4))
    longer = tmp_path / "longer.csv"
    longer.write_text("frame,time_s,pennation_measured_deg,pennation_predicted_deg,warning\n" + rows)
    with pytest.raises(UnsupportedFormatError, match="another loop's comparison"):
        ViewSession(avi, ViewOptions(workers=1, compare=longer))
    slower = tmp_path / "slower.csv"  # the same frames at 10 Hz
    slower.write_text("frame,time_s,pennation_measured_deg,pennation_predicted_deg,warning\n"
                      + "".join(f"{k},{k / 10:.4f},20,20,\n" for k in range(len(frames))))
    with pytest.raises(UnsupportedFormatError, match="frame 1 is at 0.1 s"):
        ViewSession(avi, ViewOptions(workers=1, compare=slower))
    with pytest.raises(UnsupportedFormatError, match="belongs to a loop"):
        ViewSession(still, ViewOptions(compare=slower))


def test_compare_csv(tmp_path):
    good = tmp_path / "c.csv"
    good.write_text("frame,time_s,pennation_measured_deg,pennation_predicted_deg,warning\n0,0,20,20,\n1,0.04,21,20.5,\n")
    assert read_compare_csv(good)["pennation_measured_deg"] == [20.0, 21.0]
    bad = tmp_path / "b.csv"
    bad.write_text("frame,time_s,fascicle_angle_deg\n0,0,20\n")
    with pytest.raises(ValueError, match="not a `pennaview compare` table"):
        read_compare_csv(bad)


@pytest.mark.parametrize("args, needle", [
    (["missing.png"], "missing.png"),
    (["{still}", "--roi", "500,400,300,300"], "outside"),
    (["{still}", "--rise", "up"], "--rise"),
    (["{still}", "--mm-per-px", "-1"], "--mm-per-px"),
    (["{still}", "--compare", "{still}"], "--compare"),
])
def test_bad_input_is_one_error_line(still, tmp_path, args, needle):
    res = runner.invoke(app, ["view", *(a.format(still=still) for a in args), "--no-browser"])
    assert res.exit_code == 2
    assert needle in error_line(res)


def test_a_text_file_as_input_names_both_kinds_of_input(tmp_path):
    notes = tmp_path / "notes.txt"
    notes.write_text("not an image\n")
    line = error_line(runner.invoke(app, ["view", str(notes), "--no-browser"]))
    assert "not an image or a loop" in line and "PNG" in line and "video" in line


@pytest.mark.parametrize("ext", ["csv", "json", "xlsx"])
def test_a_compare_result_as_input_says_how(tmp_path, ext):
    from pennaview.io.tables import write_table

    c = write_table(tmp_path / f"compare.{ext}", list(("frame", "time_s", "pennation_measured_deg", "pennation_predicted_deg")),
                    [[0, 0, 20, 20]], params={}, summary={})
    line = error_line(runner.invoke(app, ["view", str(c), "--no-browser"]))
    assert f"--compare {c}" in line and "give the loop it measured as INPUT" in line


def test_without_the_server_packages_it_says_how_to_install_them(still, monkeypatch):
    monkeypatch.setitem(sys.modules, "uvicorn", None)  # import uvicorn now fails
    line = error_line(runner.invoke(app, ["view", str(still), "--no-browser"]))
    assert "pip install 'pennaview[view]'" in line


@pytest.fixture(scope="module")
def longer_loop(tmp_path_factory, frames):
    """A loop long enough to be still measuring when it is stopped (the six frames, 25 times)."""
    return write_avi(tmp_path_factory.mktemp("longer") / "longer.avi", frames * 25, fps=25.0)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_stops_a_loop_being_measured(longer_loop, sig):
    view = ViewProcess(longer_loop)
    children = _children(view.proc.pid)
    assert children, "the loop's worker processes"
    code, err = view.stop(sig)
    assert code == 0 and "stopped" in err and "Traceback" not in err
    deadline = time.monotonic() + 10  # multiprocessing's resource tracker ends once its pipe closes
    while [p for p in children if _alive(p)] and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [p for p in children if _alive(p)], "worker processes left behind"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_as_the_url_is_printed_stops_cleanly(still, sig):
    """The moment a user can first press Ctrl-C: before uvicorn has its own handlers."""
    pytest.importorskip("uvicorn")
    from pennaview.view.server import serve

    session = ViewSession(still, ViewOptions())
    closed, close = [], session.close
    session.close = lambda: (closed.append(True), close())
    after_signal = []

    def ready(url):
        os.kill(os.getpid(), sig)
        after_signal.append(url)  # reached only if the signal did not raise here

    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    with pytest.raises(KeyboardInterrupt):
        serve(session, open_browser=False, on_ready=ready)
    assert after_signal and after_signal[0].startswith("http://127.0.0.1:")
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
    assert closed


def _children(pid: int, timeout_s: float = 20.0) -> list[int]:
    """The process's children (any thread's), once the background run has started its workers."""
    if not os.path.exists(f"/proc/{pid}/task/{pid}/children"):
        pytest.skip("no /proc children list on this system")
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        kids = []
        for task in os.listdir(f"/proc/{pid}/task"):
            with contextlib.suppress(OSError):
                kids += [int(c) for c in open(f"/proc/{pid}/task/{task}/children").read().split()]
        if kids:
            return kids
        time.sleep(0.05)
    return []


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def test_a_loop_frame_is_drawn_and_exported_as_the_loop_measured_it(tmp_path, frames):
    # frame 3 mirrored: alone its fascicles rise left; the loop measures it rising right (the
    # loop's direction, with frame 0 as the prior), as `cine` does. The overlay PNG and the
    # segments drawn on the paused frame are that measurement's, not the frame's alone.
    from pennaview.plot.overlay import render_overlay
    from pennaview.view.geometry import overlay_geometry

    loop = list(frames) + list(frames)
    loop[3] = np.ascontiguousarray(frames[3][:, ::-1])
    avi = write_avi(tmp_path / "mirrored.avi", loop, fps=25.0)
    s = ViewSession(avi, ViewOptions(workers=1))
    try:
        assert s.loop.wait(60)
        records = json.loads(s.series(0))["frames"]
        roi = s.loop_roi
        prior = measure(s.pixels(0), roi=roi, segments=False)
        alone = measure(s.pixels(3), roi=roi)
        assert alone.fascicles_rise.value == "left" and records[3]["m"]["fascicles_rise"] == "right"
        for k in (3, 7):
            want = measure(s.pixels(k), roi=roi, prior=prior, rise="right", rise_source="loop")
            assert want.to_dict()["fascicle_angle_deg"] == records[k]["m"]["fascicle_angle_deg"]
            assert s.segments(k) == overlay_geometry(want)["segments"]
            png = cv2.imdecode(np.frombuffer(s.overlay_png(k), np.uint8), cv2.IMREAD_COLOR)
            np.testing.assert_array_equal(png, render_overlay(s.pixels(k), want))
        assert s.segments(3) != overlay_geometry(alone)["segments"] and s.segments(7)
    finally:
        s.close()


def test_a_still_shows_the_scale_warning_angle_gives(still, monkeypatch):
    # a screenshot whose depth ruler cannot be read: `angle` warns that lengths are in px only
    import pennaview.measurement.scale as scale_mod
    import pennaview.view.session as session_mod
    from pennaview.measurement.scale import Scale

    def unreadable(image, mm_per_px=None, **kw):
        return Scale(None, None, ("no mm scale (the ruler's ticks could not be read), lengths in px only",))

    monkeypatch.setattr(scale_mod, "find_scale", unreadable)
    monkeypatch.setattr(session_mod, "find_scale", unreadable)
    res = runner.invoke(app, ["angle", str(still), "--json"])
    want = json.loads(res.stdout)["warnings"]
    assert any("no mm scale" in w for w in want)
    s = ViewSession(still, ViewOptions())
    try:
        assert s.info()["first"]["warnings"] == want
        assert s.measure(roi="50,70,420,300")["warnings"] == _angle_warnings(still, "--roi", "50,70,420,300")
        assert json.loads(s.export_json())["measurement"]["warnings"] == want
    finally:
        s.close()


def _angle_warnings(path, *args) -> list[str]:
    res = runner.invoke(app, ["angle", str(path), "--json", *args])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)["warnings"]


def test_the_command_lines_wording_reaches_every_warning_shown(tmp_path, frames, still):
    """`view` passes `option_words`: the still's and the loop frames' warnings name `--rise`,
    as `angle` and `cine` write them (the library's own say `rise`)."""
    from pennaview.cli import option_words

    s = ViewSession(still, ViewOptions(rise="left", wording=option_words))
    try:
        want = _angle_warnings(still, "--rise", "left")
        assert any("check `--rise`" in w for w in want)
        assert s.info()["first"]["warnings"] == want
        assert json.loads(s.export_json())["measurement"]["warnings"] == want
    finally:
        s.close()
    avi = write_avi(tmp_path / "loop.avi", frames, fps=25.0)
    s = ViewSession(avi, ViewOptions(rise="left", workers=1, wording=option_words))
    try:
        assert s.loop.wait(60)
        out = tmp_path / "cine.csv"
        res = runner.invoke(app, ["cine", str(avi), "--rise", "left", "--workers", "1", "--out", str(out), "-q"])
        assert res.exit_code == 0
        assert s.export_csv().decode() == out.read_text() and "check `--rise`" in out.read_text()
        assert any("check `--rise`" in w for r in json.loads(s.series(0))["frames"] for w in r["warnings"])
        assert "`rise`" not in s.export_json().decode()
    finally:
        s.close()


def test_a_comparison_is_read_in_any_format_compare_writes(tmp_path, frames):
    # `compare --out` writes .csv, .xlsx or .json; `view --compare` reads each the same
    avi = write_avi(tmp_path / "loop.avi", frames, fps=25.0)
    got = {}
    for ext in ("csv", "xlsx", "json"):
        out = tmp_path / f"cmp.{ext}"
        res = runner.invoke(app, ["compare", str(avi), "--model", "ww-uni", "--mm-per-px", "0.1", "--out", str(out), "-q"])
        assert res.exit_code == 0, res.output
        got[ext] = read_compare_csv(out)
    assert got["csv"]["frame"] == list(range(len(frames)))
    assert got["xlsx"] == got["csv"] and got["json"] == got["csv"]
    s = ViewSession(avi, ViewOptions(workers=1, compare=tmp_path / "cmp.json"))
    try:
        assert s.info()["compare"] == got["csv"]
    finally:
        s.close()
    bad = tmp_path / "other.json"
    bad.write_text('{"columns": ["frame", "x"], "rows": [{"frame": 0, "x": 1}]}')
    with pytest.raises(ValueError, match="not a `pennaview compare` table"):
        read_compare_csv(bad)


def test_a_frame_of_another_size_is_skipped_as_cine_skips_it(tmp_path, frames):
    """A folder whose second frame is larger: cine skips it with why, and so does the view,
    rather than measuring it in the first frame's region."""
    folder = tmp_path / "mixed"
    folder.mkdir()
    for k, f in enumerate(frames[:3]):
        cv2.imwrite(str(folder / f"f{k}.png"), cv2.resize(f, (320, 260)) if k == 1 else f)
    s = ViewSession(folder, ViewOptions(workers=1, mm_per_px=0.1, fps_hz=25.0))
    try:
        assert s.kind == "loop"
        s.measure(frame=2)  # the same size as the first: measured
        with pytest.raises(ImageReadError, match="share one size"):
            s.measure(frame=1)
    finally:
        s.close()
