"""The README's real-image loop figure: a real gm-telemed image steepened and relaxed frame by frame.

A contraction-like loop (s 1 -> 2.2 -> 1 over 2 s at 30 Hz: a line at alpha turns to
atan(s tan alpha), :func:`pennaview.phantom.stretched_loop`) is written as a folder of PNG frames
and run through the command line a user would type; the figure shows the single-frame and
tracked values and, in its title, the one direction decided for the loop.

Usage: ``.venv/bin/python scripts/figure_cine_real.py [OUT.png]`` (default ``docs/cine_real_loop.png``).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

import realdata
from pennaview.phantom import stretched_loop

IMAGE = "gm-telemed/GM_T_1.png"


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else realdata.REPO / "docs" / "cine_real_loop.png"
    lab = next(r for r in realdata.load_labels(realdata.LABELLED_DIR) if r["path"] == IMAGE)
    pixels = realdata.read_grey(realdata.LABELLED_DIR / IMAGE)
    frames, region, s = stretched_loop(pixels, realdata.labelled_roi(lab, pixels.shape), 30)
    loop = frames + frames[::-1]
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp) / "GM_T_1_steepened"  # the folder's name is the figure's title
        d.mkdir()
        for k, f in enumerate(loop):
            cv2.imwrite(str(Path(d) / f"frame_{k:03d}.png"), np.clip(f * 255 + 0.5, 0, 255).astype(np.uint8))
        cmd = [sys.executable, "-m", "pennaview", "cine", str(d), "--fps", "30", "--roi", region.as_text(),
               "--out", str(Path(tmp) / "loop.csv"), "--plot", str(out)]
        print(" ".join(cmd[2:]))
        subprocess.run(cmd, check=True)
    print(f"labelled angle at s = 1: {lab['alpha_mean']} deg; wrote {out}")


if __name__ == "__main__":
    main()
