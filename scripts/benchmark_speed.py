"""Speed of ``pennaview.measurement.measure``: median milliseconds per frame.

Usage: ``.venv/bin/python scripts/benchmark_speed.py [--repeat N] [--threads K]``

Times a given region (``roi`` passed, so the automatic field finder is not timed) of 512x512
(the measurement issue's target: at most 12 ms) and regions of
the real images' sizes (514x458 up to 1665x921), single images, cine-style with ``prior``, and
without the overlay-only fascicle segments (``segments=False``, as cine and batch measure).
The inputs are phantoms (the timing does not depend on the content much); the real labelled
images are timed too when ``../shared/data/us-labelled`` is present.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import cv2

from pennaview.measurement import measure
from pennaview.phantom import make_phantom
from pennaview.types import Roi

SIZES = [(512, 512), (458, 514), (427, 350), (640, 743), (921, 1665)]  # (rows, cols)
DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "us-labelled"


def _time(fn, repeat: int) -> tuple[float, float, float]:
    """(median wall ms, minimum wall ms, mean CPU ms of this process) per call."""
    fn()  # warm-up (first-call costs: FFT plans, caches)
    ts = []
    c0 = time.process_time()
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append((time.perf_counter() - t0) * 1e3)
    cpu = (time.process_time() - c0) * 1e3 / repeat
    return statistics.median(ts), min(ts), cpu


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--threads", type=int, default=None, help="cv2.setNumThreads (1: single-threaded)")
    args = ap.parse_args(argv)
    if args.threads is not None:
        cv2.setNumThreads(args.threads)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"OpenCV threads: {cv2.getNumThreads()}; {args.repeat} runs each; load average {load:.1f} "
          f"on {os.cpu_count()} cores (other work inflates wall times; CPU ms is this process only)")
    print(f"{'region (cols x rows)':<22} {'median ms':>10} {'min ms':>8} {'CPU ms':>8} {'prior: median':>14} "
          f"{'CPU ms':>8} {'frames/s (median)':>18} {'no segments: median':>20}")
    for rows, cols in SIZES:
        thick = 0.5 * rows
        ph = make_phantom(shape=(rows, cols), thickness_px=thick, seed=1)
        roi = Roi.full(ph.pixels.shape)
        first = measure(ph.pixels, roi=roi)
        med, low, cpu = _time(lambda: measure(ph.pixels, roi=roi), args.repeat)
        cmed, _, ccpu = _time(lambda: measure(ph.pixels, roi=roi, prior=first), args.repeat)
        # as cine, batch and model starts measure: without the overlay-only fascicle segments
        smed, _, _ = _time(lambda: measure(ph.pixels, roi=roi, segments=False), args.repeat)
        print(f"{f'{cols} x {rows}':<22} {med:10.2f} {low:8.2f} {cpu:8.2f} {cmed:14.2f} {ccpu:8.2f} {1e3 / med:18.0f}"
              f" {smed:20.2f}")
    if (DATA / "labels.csv").is_file():
        import csv

        from pennaview.io.convert import to_grey

        with open(DATA / "labels.csv", newline="") as fh:
            labels = list(csv.DictReader(fh))
        per_set: dict[str, list[float]] = {}
        for lab in labels[:: max(1, len(labels) // 40)] + [r for r in labels if r["set"] != "vl-ge-logiq"][:10]:
            px = to_grey(cv2.imread(str(DATA / lab["path"]), cv2.IMREAD_UNCHANGED), channel_order="bgr")
            roi = Roi.parse(lab["roi"]) if lab["roi"].strip() else Roi.full(px.shape)
            per_set.setdefault(f"{lab['set']} ({roi.w} x {roi.h})", []).append(
                _time(lambda: measure(px, roi=roi), 3)[0])
        print("real labelled images (median wall ms per image, region from labels.csv):")
        for k, v in per_set.items():
            print(f"  {k:<34} {statistics.median(v):8.2f}  (n={len(v)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
