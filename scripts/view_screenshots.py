"""Screenshots of ``pennaview view`` for the README: ``docs/view-still.png`` and ``docs/view-loop.png``.

The still is a real image of ``../shared/data/us-labelled`` (a vastus lateralis, GE Logiq E9; the
bundled phantom when the data are not beside the repository) with a region dragged as a user
would; the loop is a 120-frame phantom TIFF stack with its scale (0.1 mm/px), shown with the
``pennaview compare`` result of the same loop (``ww-uni``), paused on frame 60 after a click on
the pennation plot. Chromium is Debian's (``/usr/bin/chromium``), driven by Playwright.

Usage: ``.venv/bin/python scripts/view_screenshots.py [--out-dir docs]``
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import tifffile

from pennaview.phantom import phantom_frames

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
from viewtools import CHROMIUM_ARGS, ViewProcess, chromium_path  # noqa: E402

REAL = REPO.parent / "shared" / "data" / "us-labelled" / "vl-ge-logiq" / "S1" / "S1_L20_step_225.png"


def loop_stack(path: Path, n: int = 120) -> Path:
    t = np.arange(n) / 30.0
    angles = 21.0 - 4.0 * np.cos(2 * np.pi * t / (n / 30.0))
    frames = [np.clip(p.pixels * 255 + 0.5, 0, 255).astype(np.uint8)
              for p in phantom_frames(list(angles), shape=(360, 420), thickness_px=180, seed=11)]
    tifffile.imwrite(path, np.stack(frames), imagej=True, resolution=(10.0, 10.0),
                     metadata={"unit": "mm", "finterval": 1 / 30.0, "axes": "TYX"})
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out-dir", type=Path, default=REPO / "docs")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    work = Path(tempfile.mkdtemp(prefix="pennaview-shots-"))
    still = REAL if REAL.is_file() else REPO / "sample_images" / "phantom_right_20deg.png"
    loop = loop_stack(work / "loop.tif")
    compare = work / "compare.csv"
    subprocess.run([sys.executable, "-m", "pennaview", "compare", str(loop), "--model", "ww-uni", "--out", str(compare)],
                   check=True, stdout=subprocess.DEVNULL)

    with sync_playwright() as pw, tempfile.TemporaryDirectory() as profile:
        ctx = pw.chromium.launch_persistent_context(profile, executable_path=chromium_path(), headless=True,
                                                    args=CHROMIUM_ARGS, viewport={"width": 1360, "height": 940},
                                                    bypass_csp=True)
        page = ctx.new_page()

        page.set_viewport_size({"width": 1360, "height": 760})
        view = ViewProcess(os.path.relpath(still, REPO))  # the command line shown, as a user in the repository types it
        try:
            page.goto(view.url)
            page.wait_for_selector("body[data-ready='1']")
            box = page.locator("#handle-se").bounding_box()
            page.mouse.move(box["x"] + 4, box["y"] + 4)
            page.mouse.down()
            page.mouse.move(box["x"] - 90, box["y"] - 40, steps=6)
            page.mouse.up()
            page.wait_for_function("document.body.dataset.idle === '1' && !window.pennaview.state.inFlight")
            page.wait_for_timeout(300)
            page.screenshot(path=str(args.out_dir / "view-still.png"))
        finally:
            view.stop()

        page.set_viewport_size({"width": 1360, "height": 940})
        view = ViewProcess(loop, "--compare", compare)
        try:
            page.goto(view.url)
            page.wait_for_selector("body[data-loop-done='1']", timeout=120_000)
            box = page.locator("#plot-pennation canvas").bounding_box()
            page.mouse.click(box["x"] + 44 + (box["width"] - 52) * 60 / 119, box["y"] + box["height"] / 2)
            page.wait_for_function("window.pennaview.state.frame === 60")
            page.wait_for_timeout(400)
            page.screenshot(path=str(args.out_dir / "view-loop.png"), full_page=True)
        finally:
            view.stop()
        ctx.close()
    print(f"wrote {args.out_dir / 'view-still.png'} and {args.out_dir / 'view-loop.png'}")


if __name__ == "__main__":
    main()
