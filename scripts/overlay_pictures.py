"""Draw the README's overlay pictures in ``docs/`` from synthetic screenshots and loops.

Usage: ``python scripts/overlay_pictures.py [OUT_DIR]`` (default ``docs``). It runs the command
line as a user would (``angle --overlay``, ``cine --overlay-video``, ``compare --overlay-video``)
on inputs it makes itself, so the pictures hold no real recording. Deterministic.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

from pennaview.measurement.result import Rise
from pennaview.phantom import make_phantom, phantom_frames
from pennaview.screenshot import make_screenshot


def _u8(pixels: np.ndarray) -> np.ndarray:
    return np.clip(pixels * 255 + 0.5, 0, 255).astype(np.uint8)


def _run(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "pennaview", *args], check=True, stdout=subprocess.DEVNULL)


def main(out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="pennaview-pictures-"))
    try:
        # a Telemed-style screenshot: the scale is read off its depth ruler
        ph = make_phantom(shape=(440, 620), fascicle_angle_deg=17.0, rise=Rise.LEFT, deep_angle_deg=-4.0,
                          thickness_px=230, seed=7)
        shot = work / "screenshot.png"
        cv2.imwrite(str(shot), _u8(make_screenshot(ph.pixels, "telemed", px_per_cm=84.0).pixels))
        _run("angle", str(shot), "--overlay", str(out_dir / "overlay_screenshot.png"))

        # a loop: every frame with its tracked values, and the model's prediction beside it
        loop = work / "frames"
        loop.mkdir()
        for k, f in enumerate(phantom_frames([16.0 + 0.25 * k for k in range(24)], shape=(300, 420),
                                             thickness_px=150, seed=3)):
            cv2.imwrite(str(loop / f"frame_{k:03d}.png"), _u8(f.pixels))
        _run("cine", str(loop), "--fps", "25", "--mm-per-px", "0.1", "--out", str(work / "loop.csv"),
             "--overlay-video", str(work / "cine"), "--workers", "1", "--quiet")
        shutil.copy(work / "cine" / "frame_000012.png", out_dir / "overlay_cine_frame.png")
        _run("compare", str(loop), "--fps", "25", "--mm-per-px", "0.1", "--model", "ww-uni", "--p", "5",
             "--fext", "1", "--out", str(work / "cmp.csv"), "--overlay-video", str(work / "cmp"))
        shutil.copy(work / "cmp" / "frame_000023.png", out_dir / "overlay_compare_frame.png")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out_dir", nargs="?", type=Path, default=Path("docs"))
    main(ap.parse_args().out_dir)
