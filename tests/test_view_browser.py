"""``pennaview view`` in a real browser: Playwright driving Debian's headless chromium.

Each test starts the real command (a subprocess, stopped with Ctrl-C) and uses the page as a
user would: drag the region, switch the direction, step frames, click a plot, export.
"""

from __future__ import annotations

import csv
import io
import json
import tempfile

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from pennaview.cli import app
from pennaview.phantom import make_phantom, phantom_frames
from viewtools import CHROMIUM_ARGS, ViewProcess, chromium_path
from writers import to_u8, write_avi

sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (pip install -e '.[test]')")
pytest.importorskip("uvicorn", reason="the view extra is not installed (pip install -e '.[view]')")

runner = CliRunner()


@pytest.fixture(scope="module")
def pw():
    """Playwright, once for the module (a second one inside the first is refused)."""
    chromium_path()  # skips, saying why, when there is none
    with sync_api.sync_playwright() as p:
        yield p


@pytest.fixture(scope="module")
def browser(pw):
    exe = chromium_path()
    with tempfile.TemporaryDirectory(prefix="pennaview-chromium-") as profile:
        ctx = pw.chromium.launch_persistent_context(profile, executable_path=exe, headless=True, args=CHROMIUM_ARGS,
                                                    viewport={"width": 1280, "height": 900}, accept_downloads=True,
                                                    bypass_csp=True)  # page.wait_for_function evaluates strings
        try:
            yield ctx
        finally:
            ctx.close()


@pytest.fixture
def page(browser):
    pg = browser.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    yield pg
    pg.close()
    assert not errors, errors


@pytest.fixture(scope="module")
def still(tmp_path_factory):
    path = tmp_path_factory.mktemp("still") / "still.png"
    cv2.imwrite(str(path), to_u8(make_phantom(fascicle_angle_deg=22.0, seed=3).pixels))
    return path


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    frames = [to_u8(p.pixels) for p in phantom_frames([18.0 + 0.5 * k for k in range(12)], shape=(240, 280),
                                                      thickness_px=120, seed=4)]
    frames[10] = np.full_like(frames[10], 128)  # a blank frame: measured with a warning
    return write_avi(tmp_path_factory.mktemp("loop") / "loop.avi", frames, fps=25.0)


def _angle(path, *args) -> dict:
    res = runner.invoke(app, ["angle", str(path), "--json", *map(str, args)])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def _wait_idle(page) -> None:
    page.wait_for_function("document.body.dataset.idle === '1' && !window.pennaview.state.inFlight && !window.pennaview.state.pending")


def _value(page, key: str) -> str:
    return page.get_attribute(f"#v-{key}", "data-value")


def _drag(page, selector: str, dx: float, dy: float) -> None:
    box = page.locator(selector).bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, 6):
        page.mouse.move(x + dx * k / 5, y + dy * k / 5)
    page.mouse.up()


def test_still_drag_direction_and_export(page, still, tmp_path):
    view = ViewProcess(still, "--mm-per-px", "0.1")
    try:
        page.goto(view.url)
        page.wait_for_selector("body[data-ready='1']")
        first = page.input_value("#roi-text")
        assert page.locator("#line-deep").count() == 1 and page.locator("#layer-segments line").count() > 0
        assert _value(page, "thickness_px") and "mm" in page.inner_text("#v-thickness_px")

        # drag the lower-right corner up and left, then move the whole region
        _drag(page, "#handle-se", -120, -80)
        _wait_idle(page)
        _drag(page, "#roi-rect", 40, 20)
        _wait_idle(page)
        roi = page.input_value("#roi-text")
        assert roi != first
        x, y, w, h = map(int, roi.split(","))
        assert w < int(first.split(",")[2])
        want = _angle(still, "--roi", roi, "--mm-per-px", "0.1")
        assert float(_value(page, "fascicle_angle_deg")) == want["fascicle_angle_deg"]
        assert _value(page, "roi") == ",".join(map(str, want["roi"]))
        assert float(_value(page, "thickness_px")) == want["thickness_px"]

        # the direction: given as left, the measurement is `angle --rise left`'s
        page.check("input[name=rise][value=left]")
        _wait_idle(page)
        page.wait_for_function("document.getElementById('v-fascicles_rise').textContent.includes('given')")
        want_left = _angle(still, "--roi", roi, "--mm-per-px", "0.1", "--rise", "left")
        assert _value(page, "fascicles_rise") == "left"
        assert _value(page, "fascicle_angle_deg") == ("" if want_left["fascicle_angle_deg"] is None
                                                       else str(want_left["fascicle_angle_deg"]))
        page.check("input[name=rise][value=auto]")
        _wait_idle(page)
        page.wait_for_function("document.getElementById('v-fascicles_rise').textContent.includes('detected')")

        # a layer toggle hides its layer
        page.uncheck("#layers input[data-layer=fascicle]")
        assert not page.locator("#line-fascicle").is_visible()

        # exports: what is shown, and the command that reproduces it
        got = {}
        for link in ("json", "csv", "xlsx", "png", "command"):
            with page.expect_download() as dl:
                page.click(f"#export-{link}")
            target = tmp_path / (f"export-{link}" + (".xlsx" if link == "xlsx" else ""))
            dl.value.save_as(target)
            got[link] = target
        exported = json.loads(got["json"].read_text())
        assert exported["measurement"]["roi"] == want["roi"]
        assert exported["measurement"]["fascicle_angle_deg"] == want["fascicle_angle_deg"]
        row = next(csv.DictReader(io.StringIO(got["csv"].read_text())))
        assert float(row["fascicle_angle_deg"]) == want["fascicle_angle_deg"] and row["roi_w"] == str(w)
        import openpyxl

        book = openpyxl.load_workbook(got["xlsx"])
        head, first = list(book["rows"].iter_rows(values_only=True))[:2]
        assert dict(zip(head, first))["fascicle_angle_deg"] == want["fascicle_angle_deg"]
        run = dict(book["run"].iter_rows(values_only=True))
        assert run["params.command"] == got["command"].read_text().strip()
        png = cv2.imread(str(got["png"]))
        # the image, with the overlay's text strip below it
        shape = cv2.imread(str(still)).shape
        assert png is not None and png.shape[1] == shape[1] and png.shape[0] > shape[0]
        command = got["command"].read_text().split()
        assert command[:2] == ["pennaview", "angle"] and command[command.index("--roi") + 1] == roi
        assert _angle(still, *command[3:]) == want  # the command line reproduces the measurement
    finally:
        code, err = view.stop()
    assert code == 0 and "stopped" in err


def _cine_rows(path) -> list[dict]:
    res = runner.invoke(app, ["cine", str(path), "--workers", "1", "-q"])
    assert res.exit_code == 0, res.output
    return list(csv.DictReader(io.StringIO(res.stdout)))


def test_loop_frames_plots_and_compare(page, loop, tmp_path):
    rows = _cine_rows(loop)
    compare = tmp_path / "compare.csv"
    with open(compare, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["frame", "time_s", "pennation_measured_deg", "pennation_predicted_deg", "warning"])
        for r in rows:
            p = r["pennation_angle_deg"]
            w.writerow([r["frame"], r["time_s"], p, round(float(p) * 0.98, 3) if p else "", ""])
    view = ViewProcess(loop, "--compare", compare)
    try:
        page.goto(view.url)
        page.wait_for_selector("body[data-ready='1']")
        assert page.locator("#line-deep").count() == 1  # the first frame's overlay, with the page
        page.wait_for_selector("body[data-loop-done='1']", timeout=60_000)
        assert page.locator("#plot-compare canvas").count() == 1
        # raw and tracked, as the `cine` CSV has them
        for plot, key in (("fascicle", "fascicle_angle"), ("pennation", "pennation_angle"),
                          ("thickness", "thickness"), ("length", "fascicle_length")):
            raw, tracked = page.evaluate(f"window.pennaview.state.plots.{plot}.series.map((s) => s.values)")
            unit = "" if key.endswith("angle") else "px"
            col = lambda kind: f"{key}_{kind}{unit}" if unit else f"{key}_{kind}deg"  # noqa: E731
            assert raw == [float(r[col("raw_")]) if r[col("raw_")] else None for r in rows], plot
            # the CSV's tracked values are rounded to 6 digits, the page's to 4 decimals
            assert tracked == [pytest.approx(float(r[col("")]), abs=1e-3) if r[col("")] else None for r in rows], plot
        n = len(rows)
        warned = [int(r["frame"]) for r in rows if r["warning"]]
        assert 10 in warned
        for plot in ("fascicle", "pennation", "thickness", "length", "compare"):  # marked on the time axis
            assert page.evaluate(f"window.pennaview.state.plots.{plot}.marks") == warned
        # step: the next frame's numbers are those `cine` measured for it
        page.click("#next")
        page.wait_for_function("window.pennaview.state.frame === 1")
        assert page.inner_text("#frame-label").startswith("frame 1 / 11")
        assert float(_value(page, "fascicle_angle_deg")) == float(rows[1]["fascicle_angle_raw_deg"])
        page.wait_for_selector("#layer-segments[data-frame='1'] line", state="attached")  # this frame's segments
        page.keyboard.press("ArrowRight")
        page.wait_for_function("window.pennaview.state.frame === 2")
        assert float(_value(page, "pennation_angle_deg")) == float(rows[2]["pennation_angle_raw_deg"])

        # click the fascicle-angle plot where frame 8 is
        box = page.locator("#plot-fascicle canvas").bounding_box()
        left, right = 44, 8  # the plot's margins (plots.js)
        x = box["x"] + left + (box["width"] - left - right) * 8 / (n - 1)
        page.mouse.click(x, box["y"] + box["height"] / 2)
        page.wait_for_function("window.pennaview.state.frame === 8")
        assert page.input_value("#slider") == "8"
        assert float(_value(page, "fascicle_angle_deg")) == float(rows[8]["fascicle_angle_raw_deg"])
        img = page.evaluate("document.getElementById('frame-img').src")
        assert "k=8" in img

        # play runs through the frames at the recording's rate and stops at the last one
        page.click("#play")
        assert page.inner_text("#play") == "Pause"
        page.wait_for_function("window.pennaview.state.frame >= 10")
        page.wait_for_function("!window.pennaview.state.playing && window.pennaview.state.frame === 11")
        assert page.inner_text("#play") == "Play"
        assert float(_value(page, "fascicle_angle_deg")) == float(rows[11]["fascicle_angle_raw_deg"])

        # a new region: the loop is measured again with it (cine --roi)
        page.fill("#roi-text", "30,20,230,200")
        page.click("#roi-set")
        page.wait_for_function("window.pennaview.state.generation >= 2")
        page.wait_for_selector("body[data-loop-done='1']")
        page.wait_for_function("window.pennaview.state.records.length === 12 && window.pennaview.state.done")
        with page.expect_download() as dl:
            page.click("#export-csv")
        dl.value.save_as(tmp_path / "loop.csv")
        exported = list(csv.DictReader(open(tmp_path / "loop.csv")))
        assert [(r["roi_x"], r["roi_w"]) for r in exported] == [("30", "230")] * n
        res = runner.invoke(app, ["cine", str(loop), "--roi", "30,20,230,200", "--workers", "1", "-q"])
        assert res.exit_code == 0
        assert exported == list(csv.DictReader(io.StringIO(res.stdout)))  # exactly the `cine` CSV
        with page.expect_download() as dl:
            page.click("#export-json")
        dl.value.save_as(tmp_path / "loop.json")
        data = json.loads((tmp_path / "loop.json").read_text())
        assert data["command"].split()[:2] == ["pennaview", "cine"] and "--roi 30,20,230,200" in data["command"]
        assert len(data["frames"]) == n and data["compare"]["frame"] == list(range(n))
    finally:
        code, err = view.stop()
    assert code == 0, err


def test_request_without_token_is_refused(still):
    import urllib.error
    import urllib.request

    view = ViewProcess(still)
    try:
        def status(path, headers=None):
            req = urllib.request.Request(view.base + path, headers=headers or {})
            try:
                with urllib.request.urlopen(req, timeout=10) as r:
                    return r.status, r.read()
            except urllib.error.HTTPError as exc:
                return exc.code, exc.read()

        for path in ("/", "/api/info", "/api/frame?k=0", "/export/result.json", "/assets/view.js",
                     f"/api/info?token={view.token[:-1]}", "/api/info?token="):
            code, body = status(path)
            assert code == 403 and b"forbidden" in body, path
        assert status(f"/api/info?token={view.token}")[0] == 200
        assert status("/api/info", {"X-Pennaview-Token": view.token})[0] == 200
        # a malformed query is the client's error, said as such (it was a server error)
        code, body = status(f"/api/series?since=x&token={view.token}")
        assert code == 400 and b"`since` must be an integer" in body
        # a page elsewhere, through a name that resolves here, is refused too
        assert status(f"/api/info?token={view.token}", {"Host": "evil.example:80"})[0] == 403
        # no request path reaches the file system
        for path in ("/assets/..%2f..%2fpyproject.toml", "/assets/../../pyproject.toml", "/assets/index.html.bak",
                     "/etc/passwd"):
            code, body = status(path + f"?token={view.token}")
            assert code == 404 and b"[project]" not in body, path
        code, body = status(f"/assets/view.js?token={view.token}")
        assert code == 200 and b"pennaview" in body
    finally:
        code, err = view.stop()
    assert code == 0 and "stopped" in err


def test_the_loops_own_warnings_are_shown(page, loop):
    # a run-level warning (here: --fps given for a video that records its own rate), as `cine` prints it
    res = runner.invoke(app, ["cine", str(loop), "--fps", "10", "--workers", "1", "-q"])
    assert res.exit_code == 0
    want = [line.removeprefix("warning: ") for line in res.stderr.splitlines() if "`--fps` 10 Hz ignored" in line]
    assert want
    view = ViewProcess(loop, "--fps", "10")
    try:
        page.goto(view.url)
        page.wait_for_selector("body[data-loop-done='1']", timeout=60_000)
        shown = page.locator("#run-warnings li").all_inner_texts()
        assert [w for w in shown if "--fps" in w] == ["loop: " + w for w in want]
        page.click("#next")  # they stay whatever frame is shown
        page.wait_for_function("window.pennaview.state.frame === 1")
        assert page.locator("#run-warnings li").all_inner_texts() == shown
    finally:
        code, err = view.stop()
    assert code == 0, err


def test_the_page_works_under_its_own_policy_and_fetches_nothing_from_elsewhere(pw, still, tmp_path):
    # The other tests bypass the page's Content-Security-Policy (Playwright's waits evaluate
    # strings); here it is enforced, as in a user's browser, and every request is recorded.
    view = ViewProcess(still)
    requests, problems = [], []
    try:
        ctx = pw.chromium.launch_persistent_context(str(tmp_path / "profile"), executable_path=chromium_path(),
                                                    headless=True, args=CHROMIUM_ARGS)
        try:
            pg = ctx.new_page()
            pg.on("request", lambda r: requests.append(r.url))
            pg.on("console", lambda m: problems.append(m.text) if m.type in ("error", "warning") else None)
            pg.on("pageerror", lambda e: problems.append(str(e)))
            pg.goto(view.url)
            pg.wait_for_selector("body[data-ready='1']")
            pg.wait_for_selector("#line-fascicle", state="attached")
            assert pg.locator("#numbers td.v").count() > 0
        finally:
            ctx.close()
    finally:
        code, err = view.stop()
    assert code == 0, err
    assert not problems, problems  # a policy violation is reported on the console
    assert requests and all(u.startswith(view.base + "/") or u.startswith(("data:", "blob:")) for u in requests), requests


def test_a_long_loops_plots_draw_each_pixel_column_once(page, loop):
    # 10,000 frames on a plot some hundred pixels wide: redrawn as frames arrive, it must cost
    # about what a short loop's costs (counted in drawing calls, not timed)
    view = ViewProcess(loop)
    try:
        page.goto(view.url)
        page.wait_for_selector("body[data-loop-done='1']", timeout=60_000)
        calls, width = page.evaluate("""() => {
            const P = window.pennaview.state.plots.fascicle, n = 10000, C = CanvasRenderingContext2D.prototype;
            const count = {fillRect: 0, lineTo: 0, stroke: 0}, orig = {};
            for (const k in count) { orig[k] = C[k]; C[k] = function () { count[k]++; return orig[k].apply(this, arguments); }; }
            try {
                const v = Array.from({length: n}, (_, i) => (i % 7 === 0 ? null : 20 + Math.sin(i / 300)));
                const warned = Array.from({length: 2000}, (_, i) => 5 * i);
                P.setData(n, [{values: v, style: "raw", dots: true}, {values: v, style: "tracked"}], warned);
            } finally { for (const k in count) C[k] = orig[k]; }
            return [count, P.canvas.getBoundingClientRect().width];
        }""")
        cols = int(width) + 1
        assert calls["fillRect"] <= cols + 2, calls  # the background, then one bar a column
        assert calls["lineTo"] <= 3 * cols, calls   # warning ticks and the tracked line's columns
        assert calls["stroke"] <= 10, calls
    finally:
        code, err = view.stop()
    assert code == 0, err
